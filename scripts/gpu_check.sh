#!/usr/bin/env bash
# The GPU check (`make gpu-check`), for a machine with a CUDA GPU: builds the release binary
# against .venv's libtorch (the pinned torch wheel is a CUDA build), then measures, on the
# first GPU,
#   * every model's training iteration at the paper size (320x160) in fp32 and bf16 at batch
#     1, 4, 8 and 16: results/bench/gpu/iterations.json (`tptf bench`; `tptf grid plan --scale
#     paper` reads its fp32 batch-1 rows as the paper scale's step times, for GPU-hours);
#   * the peak GPU memory of training each model, beside thesis Table 4.3's memory column:
#     results/complexity/gpu-<gpu>.json, named by the GPU's model (host names do not tell
#     machines apart here; `tptf complexity --device cuda`, via nvidia-smi).
# Both files carry provenance (commit, host, CPU, device, torch threads). A few minutes.
set -euo pipefail
cd "$(dirname "$0")/.."

die() { echo "gpu-check: $*" >&2; exit 1; }
command -v nvidia-smi >/dev/null 2>&1 || die "nvidia-smi not found: this check needs a CUDA GPU"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader \
  || die "nvidia-smi sees no GPU"

# e.g. "NVIDIA H100 80GB HBM3" -> nvidia-h100-80gb-hbm3
GPU_KEY=$(nvidia-smi --query-gpu=name --format=csv,noheader | head -1 \
  | tr '[:upper:]' '[:lower:]' | sed -E 's/[^a-z0-9]+/-/g; s/^-+|-+$//g')
[ -n "$GPU_KEY" ] || die "nvidia-smi printed no GPU name"

scripts/setup.sh
cargo build --release -p tptf-cli
TPTF=target/release/tptf
"$TPTF" bench --device cuda --scale paper --batch 1,4,8,16 --precision fp32,bf16 \
  --iterations 5 --out results/bench/gpu/iterations.json
"$TPTF" complexity --device cuda --out "results/complexity/gpu-$GPU_KEY.json"
echo "gpu-check: wrote results/bench/gpu/iterations.json and results/complexity/gpu-$GPU_KEY.json"
