#!/usr/bin/env bash
# The towers-of-hanoi diagnosis (issue "every scored task learned"): the checks of one
# checkpoint of a run, written into OUT with their provenance, then the conclusion
# (scripts/towers_diagnosis.py). The sampler and oracle checks need no checkpoint:
#
#   tptf diagnose steps --config CONFIG --data DATA --iterations N --out OUT/steps.json
#   tptf diagnose oracle --task towers-of-hanoi --data DATA --episodes 50 --out OUT/oracle.json
#
#   scripts/diagnose_towers.sh RUN ITERATION DATA OUT [CURVE_RESULTS]
#
# The checkpoint is copied into a scratch run directory beside RUN (`<RUN>-diag-<ITERATION>`),
# so a run still training (it holds its directory's lock) can be diagnosed. There: the probe
# by move (`tptf probe --validation 5`: train-split episodes after the demonstration pool),
# the replay on the demonstrations' own scenes and on test seeds (`tptf diagnose replay`) and
# the film of the first test episode (`tptf viz --episode`). TPTF gives the binary (default
# target/release/tptf).
set -euo pipefail
die() { echo "diagnose_towers: $*" >&2; exit 1; }
[ $# -ge 4 ] || die "usage: scripts/diagnose_towers.sh RUN ITERATION DATA OUT [CURVE_RESULTS]"
run=$1 iteration=$2 data=$3 out=$4 curve=${5:-}
tptf=${TPTF:-target/release/tptf}
name=$(printf 'iter-%06d' "$iteration")
[ -f "$run/checkpoints/$name.json" ] || die "$run has no complete checkpoint $iteration"
scratch="$run-diag-$iteration"
rm -rf "$scratch"
mkdir -p "$scratch/checkpoints" "$out"
cp "$run/config.yaml" "$run/loss.csv" "$scratch/"
cp "$run/checkpoints/$name".* "$scratch/checkpoints/"
# The scratch directory reads the same demonstrations as the run.
sed -i "s#^  root: .*#  root: $data#" "$scratch/config.yaml"
"$tptf" probe --run "$scratch" --validation 5 --quiet
cp "$scratch/eval/probe.json" "$out/probe.json"
"$tptf" diagnose replay --run "$scratch" --iteration "$iteration" --out "$out/replay.json"
seed=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['sets'][1]['episodes'][0]['seed'])" "$out/replay.json")
"$tptf" viz --run "$scratch" --iteration "$iteration" --seed "$seed" --episode \
  --out "$out/towers-of-hanoi-$seed-iter-$iteration-episode.png"
.venv/bin/python scripts/towers_diagnosis.py "$out" ${curve:+"$curve"}
