# tptf: the two commands a newcomer needs are `make complexity` (the main job for now) and
# `make test` (everything CI runs). Both bootstrap the toolchain first (`make setup`).
SHELL := /bin/bash
CARGO ?= cargo
VENV := .venv
PYTEST := $(VENV)/bin/python -m pytest
TPTF := target/release/tptf

.PHONY: setup build test check fmt-check clippy cargo-test pytest pytest-all complexity bench clean-venv

## Create .venv with the pinned torch/numpy/pybullet and install ravens_sim (idempotent, fast).
setup:
	@scripts/setup.sh

## Release build of the `tptf` binary.
build: setup
	$(CARGO) build --release -p tptf-cli

## Everything CI runs, cheapest first.
test: setup fmt-check clippy cargo-test pytest

check: test

fmt-check:
	$(CARGO) fmt --all -- --check

clippy: setup
	$(CARGO) clippy --workspace --all-targets -- -D warnings

cargo-test: setup
	$(CARGO) test --workspace

## The fast Python suite (the long per-task sweeps are marked `slow`).
pytest: setup
	$(PYTEST) ravens_bridge/python -m "not slow" -q

pytest-all: setup
	$(PYTEST) ravens_bridge/python -q

## Thesis Table 4.3 for every model, written to results/complexity/ with provenance.
complexity: build
	$(TPTF) complexity --out results/complexity/table-4-3-$$(hostname).json

## Criterion benches of one training iteration per model and the Transporter's parts (CPU:
## about a quarter of an hour; run on a quiet machine), collected into results/bench/.
bench: setup
	$(CARGO) bench -p tptf-baselines --bench transporter
	$(CARGO) bench -p tptf --bench tptf
	$(CARGO) bench -p sptptf --bench sptptf
	$(VENV)/bin/python scripts/collect_bench.py transporter_iteration transporter_parts \
	  tptf_iteration tptf_parts sptptf_iteration --command "make bench"

clean-venv:
	rm -rf $(VENV)
