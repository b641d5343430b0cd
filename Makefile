# tptf: the two commands a newcomer needs are `make quickstart` (the main job: demos, training
# and evaluation of SpTpTf on block-insertion) and `make test` (everything CI runs).
# Both bootstrap the toolchain first (`make setup`).
SHELL := /bin/bash
CARGO ?= cargo
VENV := .venv
PYTEST := $(VENV)/bin/python -m pytest
TPTF := target/release/tptf
## No Python bytecode in the simulator's package: its build scripts watch that directory, so
## bytecode written there would rebuild the binary (build/sim_source.rs).
export PYTHONDONTWRITEBYTECODE := 1
## This machine's key (`tptf machine --key`: its CPU model and cores), the name of its result
## files: host names do not tell this project's VMs apart. Expanded when a recipe uses it,
## after the binary is built.
MACHINE ?= $(shell $(TPTF) machine --key)

.PHONY: ablation-head-stages hotpath snapshot setup build test check fmt-check clippy doc cargo-test pytest pytest-all ruff quickstart quickstart-bf16 smoke \
	throughput complexity bench bench-parts egl-probe gpu-check gpu-bundle clean-venv test-slow reproduce grid-reproduce paper reproduce-smoke

## Create .venv with the pinned torch/numpy/pybullet and install ravens_sim (idempotent, fast).
setup:
	@scripts/setup.sh

## Release build of the `tptf` binary.
build: setup
	$(CARGO) build --release -p tptf-cli

## Everything CI runs, cheapest first.
test: setup fmt-check ruff clippy doc cargo-test pytest reproduce-smoke

check: test

fmt-check:
	$(CARGO) fmt --all -- --check

clippy: setup
	$(CARGO) clippy --workspace --all-targets -- -D warnings

## The API docs, with every rustdoc warning (broken links included) an error.
doc: setup
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --workspace --no-deps --lib

cargo-test: setup
	$(CARGO) test --workspace

## The fast Python suite (the long per-task sweeps are marked `slow`).
pytest: setup
	$(PYTEST) ravens_bridge/python -m "not slow" -q

## The slow tests, run apart from `make test`: fault injection (workers killed at random
## during an evaluation and a demo collection, a full disk during an evaluation;
## docs/faults.md), the ten-task scene figure and a SLURM array task requeued mid-training.
## About ten minutes on 2 cores.
test-slow: setup
	$(CARGO) test -p tptf-cli -- --ignored --nocapture --test-threads 1

pytest-all: setup
	$(PYTEST) ravens_bridge/python -q

## Lint the Python package, its tests and the scripts.
ruff: setup
	$(VENV)/bin/ruff check --config ravens_bridge/python/pyproject.toml ravens_bridge/python scripts \
	  ravens_bridge/tests/fixture.py

## The main command: oracle demos for block-insertion, SpTpTf trained at the CPU-sized config
## (configs/cpu/quickstart.yaml, chosen to finish within 15 minutes on 2 cores), every
## checkpoint evaluated on 20 test seeds; resumable; results (config, losses, scores, curves,
## wall times) in results/quickstart/.
quickstart: build
	$(TPTF) run --config configs/cpu/quickstart.yaml --results results/quickstart

## The same run in bf16 (configs/cpu/quickstart-bf16.yaml): does bf16 learn as well, to the same
## 80% bar? Into results/quickstart-bf16/. Fast only on a CPU with bf16 units (`tptf machine`)
## or a GPU; elsewhere emulated, several times slower than fp32.
quickstart-bf16: build
	$(TPTF) run --config configs/cpu/quickstart-bf16.yaml --results results/quickstart-bf16

## The same pipeline at the smoke config (1 demo, 4 iterations, 1 test episode).
smoke: build
	$(TPTF) run --config configs/smoke/block-insertion.yaml

## Demo-generation and evaluation throughput with 1 and 2 simulator workers, and heightmap
## fusion in Rust vs numpy, into results/bridge/. The evaluation runs the last checkpoint of
## each of THROUGHPUT_RUNS: by default the quickstart's SpTpTf (the cheapest policy) and the
## Transporter of configs/cpu/throughput/ (the heaviest; `tptf train` it first); any trained
## runs will do, of any task.
THROUGHPUT_RUNS ?= runs/quickstart-sptptf-block-insertion runs/throughput-transporter-block-insertion
throughput: build
	$(VENV)/bin/python scripts/throughput.py $(foreach r,$(THROUGHPUT_RUNS),--run $(r)) \
	  --out results/bridge/throughput-$(MACHINE).json

## Thesis Table 4.3 for every model, written to results/complexity/ with provenance.
complexity: build
	$(TPTF) complexity --out results/complexity/table-4-3-$(MACHINE).json

## One training iteration of every model at the 320x160 input, in fp32 and bf16, at batch 1,
## 4 and 8 (bf16 at batch 1 only on a CPU without bf16 units, where it is emulated): median
## wall times and samples/s, with the CPU's flags in the provenance, into
## results/bench/$(MACHINE)/iterations-$(BENCH_SCALE).json. Run it on a quiet machine.
## BENCH_SCALE=paper (default) times the paper-size models, BENCH_SCALE=cpu the CPU grid's
## half-width ones (configs/grid/cpu.yaml names the file its cost estimate reads).
BENCH_SCALE ?= paper
BENCH_OUT ?= results/bench/$(MACHINE)/iterations-$(BENCH_SCALE).json
bench: build
	$(TPTF) bench --scale $(BENCH_SCALE) --iterations 2 --out $(BENCH_OUT)

## The Transporter's paper-size fp32 step against an eager PyTorch implementation of the same
## network and against this machine's floor (true-step FLOPs over the measured fp32 rate):
## results/bench/$(MACHINE)/transporter-hotpath.json. Quiet machine; about five minutes.
HOTPATH_DIR ?= results/bench/$(MACHINE)
hotpath: build
	$(TPTF) bench --scale paper --models transporter --precision fp32 --batch 1 --iterations 4 \
	  --out $(HOTPATH_DIR)/transporter-paper.json
	$(VENV)/bin/python scripts/transporter_hotpath.py --ours $(HOTPATH_DIR)/transporter-paper.json \
	  --out $(HOTPATH_DIR)/transporter-hotpath.json

## Criterion benches of one training iteration per model and the Transporter's parts (CPU:
## about a quarter of an hour; run on a quiet machine), collected into
## results/bench/<date>-$(MACHINE)/.
bench-parts: setup build
	$(CARGO) bench -p tptf-baselines --bench transporter
	$(CARGO) bench -p tptf --bench tptf
	$(CARGO) bench -p sptptf --bench sptptf
	$(VENV)/bin/python scripts/collect_bench.py transporter_iteration transporter_parts \
	  tptf_iteration tptf_parts sptptf_iteration --command "make bench-parts" \
	  --out results/bench/$$(date -u +%F)-$(MACHINE)

## What PyBullet's EGL plugin renders differently from TinyRenderer (the near plane's depth
## steps, edges, colours, resets): results/ravens/renderer/probe/egl.json, then the oracle
## summary that reports it. Needs the plugin to load; about four minutes on 2 cores.
egl-probe: setup
	$(VENV)/bin/python scripts/egl_probe.py
	$(VENV)/bin/python scripts/oracle_summary.py > /dev/null

## On a machine with a CUDA GPU: build, then per model the iteration time at batch 1, 4, 8
## and 16 in fp32 and bf16 (results/bench/gpu/iterations.json, which `tptf grid plan
## --scale paper` reads for its GPU-hours) and the peak GPU memory of training against Table
## 4.3's column (results/complexity/gpu-<host>.json). A few minutes.
gpu-check:
	scripts/gpu_check.sh

## For a GPU machine without cargo, pip or network (a Python with torch 2.11 is all it needs):
## a self-contained folder under 60 MiB, the stripped binary, configs and the block-insertion
## demonstrations of $(BUNDLE_DATA) (10 train episodes; `tptf demos` makes them), whose one
## entry point is `$(BUNDLE)/gpu-check.sh --out DIR` (bundle/gpu-check.sh says what comes back).
BUNDLE ?= target/gpu-bundle
BUNDLE_DATA ?= data
gpu-bundle: build
	rm -rf $(BUNDLE)
	scripts/gpu_bundle.sh $(BUNDLE) $(BUNDLE_DATA)

## The thesis's tables at a scale: `make reproduce SCALE=smoke|cpu|paper [TABLES=4.1,4.2,...]
## [JOBS=n]`. Plans the runs the tables need (configs/tables/, configs/grid/$(SCALE).yaml), runs
## the unfinished ones on this machine (finished runs are skipped, interrupted ones resume),
## collects them into results/grid/$(SCALE)/ and regenerates paper/. `ONLY='cpu-sptptf-multi-*'`
## (comma-separated run-name patterns) plans and runs just those runs: the ones that fit in the
## hours a machine is lent for. `PAPER_TPTF=<binary>` renders paper/ with another binary than the
## one that trains: with a snapshot's TPTF, pass the tree's (`PAPER_TPTF=target/release/tptf`,
## after `make build`), so that paper/ comes from the tree's paper code, not the snapshot's.
SCALE ?= smoke
TABLES ?= all
JOBS ?= 1
GRID_RUNS ?= runs/grid-$(SCALE)
GRID_RESULTS ?= results/grid/$(SCALE)
GRID_DATA ?= data
PAPER_RESULTS ?= results
PAPER_OUT ?= paper
PAPER_TPTF ?= $(TPTF)
GRID = --scale $(SCALE) --tables $(TABLES) --runs $(GRID_RUNS) --results $(GRID_RESULTS) \
	--data $(GRID_DATA)
ONLY ?=
GRID_ONLY = $(if $(ONLY),--only '$(ONLY)')
reproduce: build grid-reproduce

grid-reproduce:
	$(TPTF) grid plan $(GRID) $(GRID_ONLY)
	$(TPTF) grid run $(GRID) --executor local --jobs $(JOBS) $(GRID_ONLY)
	$(TPTF) grid collect $(GRID)
	$(PAPER_TPTF) paper --results $(PAPER_RESULTS) --out $(PAPER_OUT)

## Issue 14's head-stage ablation: the variant of the TpTf family's heads that the CPU grid
## does not train (one patch-expansion stage, where the grid has two since the ablation's
## decision), one config per model, task and demo count in configs/cpu/ablation/head-stages/,
## named <model>-<task>-<demos>.yaml (the three
## family models on block-insertion and align-box-corner; the decision is TpTf's), under the
## CPU protocol on the grid's demonstrations. Each run is exported under the grid's run name
## into results/ablation/head-stages/cpu/ for `tptf paper` (paper/cpu-scale.md). Resumable;
## about 1-1.5 h per run on a 2-core machine. Keep the run directories outside the work tree:
## `make ablation-head-stages ABLATION_RUNS=/work/grid/ablation ABLATION_DATA=/work/grid/data`.
ABLATION_RUNS ?= runs
ABLATION_DATA ?= data
ablation-head-stages: build
	for f in configs/cpu/ablation/head-stages/*.yaml; do \
	  run=cpu-$$(basename $$f .yaml); demos=$${run##*-}; \
	  grep -Eq "^  n_demos: $$demos$$" $$f || { echo "$$f: train.n_demos must be $$demos, the demo count its file name gives the run"; exit 1; }; \
	  $(TPTF) run --config $$f --runs $(ABLATION_RUNS) --data $(ABLATION_DATA) \
	    --results results/ablation/head-stages/cpu/$$run || exit 1; \
	done

## A frozen copy of this commit's binary and simulator source (scripts/snapshot.sh), for a long
## grid that must outlive edits of the tree: a binary refuses workers running other simulator
## source than its own. `make snapshot SNAPSHOT=/somewhere/snapshots` prints the wrapper to run
## the grid with: `make grid-reproduce TPTF=/somewhere/snapshots/<commit>/tptf ...`.
## `COMMIT=<rev>` freezes that earlier commit instead, built in a temporary worktree: how a grid
## started at it goes on with the same binary on a new machine.
SNAPSHOT ?= snapshots
ifdef COMMIT
snapshot: setup
	CARGO=$(CARGO) scripts/snapshot.sh --commit $(COMMIT) $(SNAPSHOT)
else
snapshot: build
	scripts/snapshot.sh $(SNAPSHOT) $(TPTF)
endif

## One table: `make table-4.1 SCALE=cpu` (the same as `make reproduce TABLES=4.1`).
table-%:
	$(MAKE) reproduce TABLES=$*

## paper/ regenerated from results/ (runs nothing).
paper: build
	$(TPTF) paper --results $(PAPER_RESULTS) --out $(PAPER_OUT)

## CI: the smoke grid of a single-task (4.1) and a multi-task (4.2) table through the local
## executor, in a scratch directory under target/, with the debug binary of `cargo-test`.
CI_SMOKE := target/ci-smoke
CI_SMOKE_GRID = TPTF=target/debug/tptf SCALE=smoke TABLES=4.1,4.2 \
	GRID_RUNS=$(CI_SMOKE)/runs GRID_RESULTS=$(CI_SMOKE)/results/grid/smoke \
	GRID_DATA=$(CI_SMOKE)/data PAPER_RESULTS=$(CI_SMOKE)/results PAPER_OUT=$(CI_SMOKE)/paper
reproduce-smoke: cargo-test
	rm -rf $(CI_SMOKE)
	$(MAKE) grid-reproduce $(CI_SMOKE_GRID)
	grep -q "smoke" $(CI_SMOKE)/paper/table-4.2.md
	# The same grid again trains nothing: every run is counted as done before.
	$(MAKE) -s grid-reproduce $(CI_SMOKE_GRID) > $(CI_SMOKE)/rerun.txt
	grep -Eq "^0 runs trained here, ([1-9][0-9]*) done before, 0 running elsewhere \(of \1\)" \
	  $(CI_SMOKE)/rerun.txt || { cat $(CI_SMOKE)/rerun.txt; exit 1; }

clean-venv:
	rm -rf $(VENV)
