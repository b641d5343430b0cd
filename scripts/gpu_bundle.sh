#!/usr/bin/env bash
# `make gpu-bundle`: a self-contained folder for a GPU machine that has a Python with torch but
# no cargo, no pip and no network (a bare lent machine, a cluster node with a module-provided
# torch). Its one entry point is `gpu-check.sh` (bundle/gpu-check.sh); nothing in it needs
# building or installing.
#
#   scripts/gpu_bundle.sh OUT DATA
#
# TPTF_BIN (default target/release/tptf) is the binary bundled.
# OUT (created; must not exist or be empty) receives
#   bin/tptf         the release binary, stripped; it links the libtorch of the machine's own
#                    torch, which gpu-check.sh puts on the library path;
#   gpu-check.sh     the entry point;
#   TORCH_VERSION    the torch version the binary was built against (gpu-check.sh refuses
#                    another); BUILD (commit, build date, this machine's CPU);
#   configs/         models/, grid/ and the check's training configs (paper/ and smoke/
#                    gpu-check/);
#   data/            the block-insertion train-split episodes in DATA the training configs read.
# The folder must stay under 60 MiB (what travels to a lent machine is capped at 64 MiB).
set -euo pipefail
cd "$(dirname "$0")/.."
die() { echo "gpu-bundle: $*" >&2; exit 1; }
[ $# -eq 2 ] || die "usage: scripts/gpu_bundle.sh OUT DATA"
out=$1 data=$2
limit_mib=60
bin=${TPTF_BIN:-target/release/tptf}
[ -x "$bin" ] || die "$bin is missing: run make build"
[ ! -e "$out" ] || [ -z "$(ls -A "$out")" ] || die "$out exists and is not empty"

# The episodes the check's configs train on: the largest demo count of each size.
need_paper=10 need_smoke=1
have=$(ls "$data/block-insertion-train" 2>/dev/null | grep -c '\.npz$' || true)
[ "$have" -ge "$need_smoke" ] || die "$data/block-insertion-train holds no episodes: make them with \
\`target/release/tptf demos --task block-insertion --split train --n $need_paper --root $data\`"
[ "$have" -ge "$need_paper" ] \
  || echo "gpu-bundle: $data/block-insertion-train holds $have episodes; the paper-size check needs $need_paper (smoke size only)" >&2

tmp="$out.partial.$$"
rm -rf "$tmp"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/bin" "$tmp/configs/paper" "$tmp/configs/smoke" "$tmp/data"
objcopy --strip-all "$bin" "$tmp/bin/tptf"
cp bundle/gpu-check.sh "$tmp/gpu-check.sh"
cp -r configs/models configs/grid "$tmp/configs/"
cp -r configs/paper/gpu-check "$tmp/configs/paper/"
cp -r configs/smoke/gpu-check "$tmp/configs/smoke/"
mkdir -p "$tmp/data/block-insertion-train"
for f in $(ls "$data/block-insertion-train" | grep '\.npz$' | sort | head -n "$need_paper"); do
  cp "$data/block-insertion-train/$f" "$tmp/data/block-insertion-train/"
done
# The dataset's own index files (everything that is not an episode), as `tptf demos` wrote them.
for f in $(ls "$data/block-insertion-train" | grep -v '\.npz$' || true); do
  cp -r "$data/block-insertion-train/$f" "$tmp/data/block-insertion-train/"
done
.venv/bin/python -c 'import torch; print(torch.__version__)' > "$tmp/TORCH_VERSION"
{
  echo "commit $(git rev-parse HEAD)$(git diff --quiet HEAD -- . ':!results' ':!paper' || echo -dirty)"
  echo "built $(date -u +%Y-%m-%dT%H:%M:%SZ) on $("$bin" machine --key)"
} > "$tmp/BUILD"

size_kib=$(du -sk "$tmp" | cut -f1)
[ "$size_kib" -le $((limit_mib * 1024)) ] \
  || die "the bundle is $((size_kib / 1024)) MiB, over its $limit_mib MiB limit"
mkdir -p "$(dirname "$out")"
rm -rf "$out"
mv "$tmp" "$out"
trap - EXIT
echo "gpu-bundle: $out ($((size_kib / 1024)) MiB, torch $(cat "$out/TORCH_VERSION")); on the GPU machine run: $out/gpu-check.sh --out DIR"
