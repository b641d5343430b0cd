#!/usr/bin/env bash
# The GPU check, from a bundle (`make gpu-bundle`) on a machine with a Python torch and nothing
# else: no cargo, pip, pybullet or network. Within about 8 minutes on one GPU it writes to OUT
#   results.tar.xz, holding
#   reports/bench.json   every model's training-step time at the paper size, batch 1 and 8, fp32
#                        and bf16 (`tptf bench`; `tptf grid plan --scale paper` reads it as the
#                        paper scale's step times once copied to results/bench/gpu/iterations.json);
#   reports/complexity.json  the peak GPU memory of training each model beside thesis Table 4.3
#                        (`tptf complexity`; CUDA only);
#   runs/                the check's training runs (configs/<size>/gpu-check/: SpTpTf and the
#                        Transporter on block-insertion, a checkpoint every 500 iterations): their
#                        configs, loss logs, run records and checkpoint markers;
#   <run>.weights.tar.xz[.part-NN]  a run's last checkpoint's weights, split into parts under
#                        16 MiB, for as many runs as the 8-file budget holds (MANIFEST says which
#                        were left out and why); unpack with `cat PARTS | tar -xJ` where
#                        results.tar.xz was unpacked, then score here with
#                        `tptf eval --run runs/<run> --data <a root with block-insertion-test>`;
#   reports/MANIFEST     which weights came back; log.txt: everything printed.
#
#   ./gpu-check.sh [--out DIR] [--device cuda|cpu] [--size paper|smoke]
#
# --device cpu --size smoke runs the same path on a CPU in seconds (the repository's test of
# the bundle). The bundle's torch version (TORCH_VERSION) must be the local one; the script
# finds it with `${TPTF_PYTHON:-python3} -c 'import torch'` and refuses another, naming both.
# bench.json and complexity.json stay loose in OUT until the end, so a check cut short by a
# time limit still leaves what it measured.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
die() { echo "gpu-check: $*" >&2; exit 1; }

out=${OUT:-$PWD/gpu-check-out} device=cuda size=paper
while [ $# -gt 0 ]; do
  case $1 in
    --out) out=$2; shift 2 ;;
    --device) device=$2; shift 2 ;;
    --size) size=$2; shift 2 ;;
    *) die "unknown argument $1 (usage: gpu-check.sh [--out DIR] [--device cuda|cpu] [--size paper|smoke])" ;;
  esac
done
case $device in cuda|cpu) ;; *) die "--device $device: cuda or cpu" ;; esac
case $size in paper|smoke) ;; *) die "--size $size: paper or smoke" ;; esac
mkdir -p "$out"
out=$(cd "$out" && pwd)
exec > >(tee -a "$out/log.txt") 2>&1
began=$(date +%s)
step() { echo "gpu-check: [$(( $(date +%s) - began )) s] $*"; }

# The local torch: its version must be the bundle's, and its lib/ holds the libtorch the binary
# links against.
python=${TPTF_PYTHON:-python3}
command -v "$python" >/dev/null 2>&1 || die "no $python on PATH (set TPTF_PYTHON to a Python with torch)"
read -r found torch_dir < <("$python" -W ignore -c 'import torch, os; print(torch.__version__, os.path.dirname(torch.__file__))') \
  || die "$python cannot import torch"
want=$(cat "$here/TORCH_VERSION")
[ "${found%%+*}" = "${want%%+*}" ] \
  || die "the local torch is $found ($torch_dir), but this bundle was built against torch $want: use a Python with torch ${want%%+*} (TPTF_PYTHON)"
export LD_LIBRARY_PATH="$torch_dir/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
tptf="$here/bin/tptf"
"$tptf" --version >/dev/null || die "$tptf does not start against $torch_dir/lib"
step "torch $found from $torch_dir; bundle $(head -1 "$here/BUILD"); device $device, size $size"
if [ "$device" = cuda ]; then
  command -v nvidia-smi >/dev/null 2>&1 && nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader || true
fi

cd "$here"
if [ "$size" = paper ]; then
  bench=(--scale paper --batch 1,8 --precision fp32,bf16 --iterations 5)
else
  bench=(--scale smoke --models sptptf,transporter --batch 1,2 --precision fp32 --iterations 1)
fi
step "bench: ${bench[*]}"
"$tptf" bench --device "$device" "${bench[@]}" --configs configs --out "$out/bench.json"
if [ "$device" = cuda ]; then
  step "complexity (peak GPU memory per model)"
  "$tptf" complexity --device cuda --configs configs --out "$out/complexity.json"
fi

work=$(mktemp -d "$out/.work.XXXXXX")
mkdir -p "$work/runs"
# A config names its model by configs/models/<name>.yaml, searched from the config's folder up.
cp -r configs/models "$work/"
runs=()
for config in configs/"$size"/gpu-check/*.yaml; do
  name=$(sed -n 's/^name: *//p' "$config" | head -1)
  # The run directory under the work folder (runs_dir: runs is read relative to the config's
  # working directory, so the copy says where).
  sed "s|^runs_dir: .*|runs_dir: $work/runs|" "$config" > "$work/$name.yaml"
  step "train $name on $device"
  "$tptf" train --config "$work/$name.yaml" --device "$device" --quiet
  runs+=("$name")
done

step "packing"
# Everything but the weights and Adam's state, with the reports: one small archive.
mkdir -p "$work/reports"
for f in bench.json complexity.json; do
  [ ! -f "$out/$f" ] || cp "$out/$f" "$work/reports/"
done
budget=8
# results.tar.xz and log.txt come back besides the weights.
files=2
part_bytes=$((15 * 1024 * 1024))
: > "$work/reports/MANIFEST"
for name in "${runs[@]}"; do
  ckpt="runs/$name/checkpoints"
  last=$(ls "$work/$ckpt" | sed -n 's/^iter-\([0-9]*\)\.safetensors$/\1/p' | sort | tail -1)
  [ -n "$last" ] || die "$name wrote no checkpoint"
  packed="$work/$name.weights.tar.xz"
  (cd "$work" && tar -cJf "$packed" "$ckpt/iter-$last.safetensors" "$ckpt/iter-$last.json")
  bytes=$(stat -c %s "$packed")
  parts=$(( (bytes + part_bytes - 1) / part_bytes ))
  if [ $((files + parts)) -le "$budget" ]; then
    split -b "$part_bytes" -d -a 2 "$packed" "$out/$name.weights.tar.xz.part-"
    files=$((files + parts))
    echo "$name: iteration $last weights, $bytes bytes xz in $parts part(s)" >> "$work/reports/MANIFEST"
  else
    echo "$name: iteration $last weights left out: $bytes bytes xz need $parts part(s) of 15 MiB, over the $budget-file budget; its loss log and markers are in results.tar.xz" >> "$work/reports/MANIFEST"
  fi
  rm -f "$packed"
done
(cd "$work" && tar -cJf "$out/results.tar.xz" --exclude=checkpoints reports runs)
rm -f "$out/bench.json" "$out/complexity.json"
rm -rf "$work"
step "done: $(ls "$out" | wc -l) files in $out"
tar -xJOf "$out/results.tar.xz" reports/MANIFEST
ls -l "$out"
