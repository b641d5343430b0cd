#!/usr/bin/env bash
# A learning curve in evaluated chunks: trains CONFIG to each CHUNK-th iteration in turn
# (`tptf run --until`), scores the new checkpoints and exports the run into RESULTS after
# every chunk, so a curve can be read (and committed) while it is still being trained. Each
# chunk resumes from the last checkpoint as an interrupted run does, so the checkpoints are
# those of one uninterrupted call; killed at any point, the same command goes on where it
# stopped. Prints one line per chunk with the rate and an ETA.
#
#   scripts/curve.sh CONFIG RUNS DATA RESULTS [CHUNK]
#
# TPTF (default target/release/tptf) is the binary: a snapshot's wrapper for a run that
# outlives edits of the tree (`make snapshot`). CHUNK defaults to 2000 and must be a multiple
# of the config's train.interval.
set -euo pipefail
die() { echo "curve: $*" >&2; exit 1; }
[ $# -ge 4 ] || die "usage: scripts/curve.sh CONFIG RUNS DATA RESULTS [CHUNK]"
config=$1 runs=$2 data=$3 results=$4 chunk=${5:-2000}
tptf=${TPTF:-target/release/tptf}
[ -f "$config" ] || die "$config: no such config"
total=$(sed -n 's/^  iterations: *\([0-9]*\).*/\1/p' "$config" | head -1)
interval=$(sed -n 's/^  interval: *\([0-9]*\).*/\1/p' "$config" | head -1)
[ -n "$total" ] && [ -n "$interval" ] || die "$config: no train.iterations or train.interval"
[ $((chunk % interval)) -eq 0 ] || die "chunk $chunk is not a multiple of train.interval = $interval"
began=$(date +%s)
for ((until = chunk; ; until += chunk)); do
  [ "$until" -lt "$total" ] || until=$total
  t=$(date +%s)
  "$tptf" run --quiet --config "$config" --runs "$runs" --data "$data" --until "$until" \
    --results "$results" > /dev/null
  now=$(date +%s)
  left=$(( (total - until) / chunk + ((total - until) % chunk > 0) ))
  echo "curve: $(basename "$config" .yaml) at $until of $total iterations" \
    "($((now - t)) s this chunk, $((now - began)) s in all; ETA about $((left * (now - t) / 60)) min)"
  [ "$until" -lt "$total" ] || break
done
