#!/usr/bin/env python3
"""Measures the simulator pipeline's throughput and writes results/bridge/throughput-<machine>.json.

* Demonstrations: `tptf demos` for N block-insertion train episodes into a fresh dataset root,
  with 1 and with 2 workers (episodes attempted per minute, as the command reports them).
* Evaluation: `tptf eval` of the last two checkpoints of each run given (`--run`,
  repeatable: a cheap and a heavy policy, other tasks) on N test episodes each, with 1 and
  with 2 workers, in three rounds of one worker then two: the whole call's episodes per
  minute (the evaluation summary's) and the steady rate, the second checkpoint's (the
  simulator processes are started by the first checkpoint, once per evaluation, as in a
  grid run's evaluation of all its checkpoints). A run's speed-up (`speedup`, steady;
  `call_speedup`, whole calls) is the median of its rounds' ratios. Every evaluation of a
  run must score the same episodes (seeds, rewards, steps) as its first, or the script
  fails.
* Heightmap fusion: the criterion median of `fusion/rust_fuse` (cargo bench -p ravens-bridge
  --bench fusion) and the numpy reference's median on the same recorded observation, in three
  alternating rounds; the speed-up is the median of the rounds' ratios.

Run on a quiet machine: every number is wall time. Usage:
    scripts/throughput.py --run runs/quickstart-sptptf-block-insertion [--run RUN ...] [--n 10]
"""

import argparse
import json
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from ravens_sim.provenance import cpu_times, provenance, steal_fraction, write_json_atomic

ROOT = Path(__file__).resolve().parent.parent
TPTF = ROOT / "target" / "release" / "tptf"


def sh(*cmd, **kw):
    """Run a command in the repository root, echoing it; exit with its output if it fails."""
    print("+", " ".join(map(str, cmd)), flush=True)
    done = subprocess.run(list(map(str, cmd)), capture_output=True, text=True, cwd=ROOT, **kw)
    if done.returncode:
        sys.exit(f"{cmd[0]} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}")
    return done


def demos_rate(tmp, workers, n):
    """`tptf demos` of n block-insertion train episodes with `workers` workers: its rate."""
    root = Path(tmp) / f"demos-w{workers}"
    out = sh(TPTF, "demos", "--quiet", "--task", "block-insertion", "--split", "train", "--n", n,
             "--workers", workers, "--root", root).stdout
    m = re.search(r"(\d+) attempted in ([\d.]+) s \(([\d.]+) episodes/min\)", out)
    if not m:
        sys.exit(f"cannot parse the demos report: {out!r}")
    return {"workers": workers, "episodes": int(m[1]), "seconds": float(m[2]),
            "episodes_per_minute": float(m[3])}


def eval_rate(tmp, run, workers, n, tag):
    """`tptf eval` of the last two checkpoints of `run` (copied afresh under `tag`) on n test
    episodes each: the whole call's rate and the steady rate of the second checkpoint, whose
    simulator workers the first one started (an evaluation starts them once, not once per
    checkpoint)."""
    states = sorted((run / "checkpoints").glob("iter-*.json"))
    if len(states) < 2:
        sys.exit(f"{run} has fewer than two checkpoints")
    kept = [s.name[: -len(".json")] for s in states[-2:]]
    copy = Path(tmp) / f"eval-{tag}-w{workers}" / run.name
    (copy / "checkpoints").mkdir(parents=True)
    shutil.copy(run / "config.yaml", copy / "config.yaml")
    shutil.copy(run / "loss.csv", copy / "loss.csv")
    for name in kept:
        for ext in (".json", ".safetensors", ".adam.safetensors"):
            shutil.copy(run / "checkpoints" / f"{name}{ext}", copy / "checkpoints" / f"{name}{ext}")
    sh(TPTF, "eval", "--quiet", "--run", copy, "--workers", workers, "--episodes", n)
    summary = json.loads((copy / "eval" / "summary.json").read_text())
    evals = [json.loads((copy / "eval" / f"{name}.json").read_text()) for name in kept]
    second = evals[1]
    rate = {"workers": workers, "episodes": sum(e["score"]["episodes"] for e in evals),
            "checkpoints": [e["iteration"] for e in evals],
            "mean_percent": [e["score"]["mean_percent"] for e in evals],
            "episodes_per_minute": summary["episodes_per_minute"],
            "steady_episodes_per_minute": second["score"]["episodes"] * 60.0 / second["seconds"]}
    return rate, {"model": summary["model"], "task": summary["task"]}, [e["episodes"] for e in evals]


def eval_rounds(tmp, run, n, rounds=3):
    """Evaluation of `run` with 1 then 2 workers, `rounds` times: each round's rates and their
    ratios; the speed-ups are the median of the rounds' ratios (as for fusion, so that the
    machine's drift between two measurements does not decide it), of the whole calls and of
    the steady state (`speedup`, the second checkpoint's). Fails unless every evaluation
    scored the same episodes."""
    per_round, first, what = [], None, None
    for r in range(rounds):
        rates = []
        for w in (1, 2):
            rate, what, episodes = eval_rate(tmp, run, w, n, f"{run.name}-round{r}")
            if first is None:
                first = episodes
            elif episodes != first:
                sys.exit(f"{run}: the evaluation with {w} workers in round {r} scored other "
                         f"episodes than the first:\n{episodes}\n{first}")
            rates.append(rate)
        one, two = rates
        per_round.append({
            "one_worker": one, "two_workers": two,
            "speedup": two["steady_episodes_per_minute"] / one["steady_episodes_per_minute"],
            "call_speedup": two["episodes_per_minute"] / one["episodes_per_minute"]})
    return {"run": str(run), **what, "same_episodes": True, "rounds": per_round,
            "speedup": statistics.median(r["speedup"] for r in per_round),
            "call_speedup": statistics.median(r["call_speedup"] for r in per_round)}


def fusion_times(rounds=3):
    """Rust fusion (criterion median) against the numpy reference (its median), in `rounds`
    alternating rounds: each round records a fresh fixture, so numpy is timed then, then runs
    the bench. The speed-up is the median of the per-round ratios, so that a machine whose
    speed drifts between the two measurements does not decide it."""
    per_round = []
    for _ in range(rounds):
        shutil.rmtree(ROOT / "target/fusion-fixture", ignore_errors=True)
        sh("cargo", "bench", "-p", "ravens-bridge", "--bench", "fusion")
        est = json.loads((ROOT / "target/criterion/fusion_rust_fuse/new/estimates.json")
                         .read_text())
        numpy = float((ROOT / "target/fusion-fixture/block-insertion-1/numpy_fuse_seconds.txt")
                      .read_text())
        rust = est["median"]["point_estimate"] / 1e9
        per_round.append({"rust_median_seconds": rust, "numpy_median_seconds": numpy,
                          "speedup": numpy / rust})
    keys = ("rust_median_seconds", "numpy_median_seconds", "speedup")
    return {"observation": "block-insertion seed 1, three 480x640 RGB-D images",
            "rounds": per_round,
            **{k: statistics.median(r[k] for r in per_round) for k in keys}}


def main():
    """Parse the arguments, measure, and write the report atomically."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", type=Path, action="append", required=True,
                        help="a trained run directory (repeat for several policies or tasks)")
    parser.add_argument("--n", type=int, default=10, help="episodes per measurement")
    parser.add_argument("--out", type=Path, required=True,
                        help="output JSON (`make throughput`: results/bridge/throughput-<machine>.json, "
                             "the key of `tptf machine --key`)")
    args = parser.parse_args()
    sh("cargo", "build", "--release", "-p", "tptf-cli")
    before = cpu_times()
    with tempfile.TemporaryDirectory() as tmp:
        report = {
            "provenance": provenance(command=" ".join(["scripts/throughput.py", *sys.argv[1:]]),
                                     device="cpu"),
            "demos": [demos_rate(tmp, w, args.n) for w in (1, 2)],
            "eval": [eval_rounds(tmp, run.resolve(), args.n) for run in args.run],
            "fusion": fusion_times(),
        }
    # The share of the machine's time the hypervisor stole while measuring: above a few
    # percent the rates timed the host's other guests as much as this machine.
    report["steal_fraction"] = steal_fraction(before, cpu_times())
    write_json_atomic(args.out, report)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
