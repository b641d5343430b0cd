#!/usr/bin/env python3
"""Our oracle and the original Ravens' oracle on the same test seeds, one after the other.

    scripts/side_by_side.py --original ORIG --original-python PY --out DIR [--tasks T,...] [--n N]
                            [--rounds R]

ORIG is an extracted copy of the original Ravens repository (the directory holding its
`ravens/` package; `../shared/reference/ravens-original/README.md` says how to unpack it and
which venv it needs, PY). The original is run, never copied: its own episode loop is
`run_oracle.py` beside the archive (`--runner`), which this script calls as a subprocess.

For each task, ours (`python -m ravens_sim oracle`, agent cameras rendered as in data
collection) and the original run alone on the machine, each as one process on the test
seeds 1, 3, 5, ... (`--n` of them), in `--rounds` rounds that alternate which goes first
(ours then the original, then the original then ours, ...), so that a drift of the host
within the hour falls on both tools. Writes `DIR/ours-TASK-rR.json`, `DIR/original-TASK-rR.json`
(each tool's own episode records per round) and `DIR/side-by-side.json` + `.md`: per task both
success rates, seconds per episode and per step, our time over the original's (the median of
the rounds' ratios, each round's beside it), both times by stage
(the original's timed by wrapping three pybullet calls, see BOOTSTRAP), and
the machine, commit and load average of the hour it ran in. Nothing else may run meanwhile:
the original's `movej` has a wall-clock timeout, and any timing shares the cores. The script
refuses to start above `--max-load` (1-minute load average) and records the load before each
run. Its episodes are the tools' own: a seed of ours is not the original's scene.
"""

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from functools import partial
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_RUNNER = ROOT.parent / "shared" / "reference" / "ravens-original" / "run_oracle.py"
DEFAULT_TASKS = "block-insertion,towers-of-hanoi,stack-block-pyramid,palletizing-boxes"
STAGES = ("physics", "ik", "render_agent", "render_oracle", "other")
# The original's stages, timed from outside: the runner is started under this bootstrap, which
# wraps the three pybullet calls that make our stages (physics steps, IK, camera renders) with
# wall-clock accumulators before the runner imports anything, and writes their totals to
# $OUT.stages.json at exit. The original renders only its agent cameras; the oracle reads poses.
ORIGINAL_STAGES = {"physics": "stepSimulation", "ik": "calculateInverseKinematics",
                   "render_agent": "getCameraImage"}
BOOTSTRAP = """
import atexit, json, os, runpy, sys, time
import pybullet
stages = {stage: 0.0 for stage in %r}
def timed(stage, call):
    def wrapper(*args, **kwargs):
        began = time.perf_counter()
        try:
            return call(*args, **kwargs)
        finally:
            stages[stage] += time.perf_counter() - began
    return wrapper
for stage, name in %r.items():
    setattr(pybullet, name, timed(stage, getattr(pybullet, name)))
def write():
    with open(os.environ["OUT"] + ".stages.json", "w") as f:
        json.dump(stages, f)
atexit.register(write)
runner = sys.argv[1]
sys.argv = sys.argv[1:]
runpy.run_path(runner, run_name="__main__")
""" % (tuple(ORIGINAL_STAGES), ORIGINAL_STAGES)


def cpu_model():
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def commit():
    out = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True)
    dirty = subprocess.run(
        ["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no"],
        capture_output=True,
        text=True,
    ).stdout.strip()
    return out.stdout.strip() + ("-dirty" if dirty else "")


def load1():
    return os.getloadavg()[0]


def run(cmd, env=None):
    began = time.time()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(
            f"side_by_side: {' '.join(map(str, cmd))} failed ({proc.returncode}):\n{proc.stderr[-4000:]}"
        )
    return time.time() - began


def summary(command, load, wall, episodes, steps, seconds, stages, **extra):
    """One tool's measurement of a task: what ran, the load before it, and its rates."""
    return {
        "command": command,
        "load_before": load,
        "process_seconds": wall,
        "episodes": len(episodes),
        "successes": sum(bool(e["success"]) for e in episodes),
        "mean_steps": steps / len(episodes),
        "seconds_per_episode": seconds / len(episodes),
        "seconds_per_step": seconds / steps,
        **extra,
        "seconds_per_episode_by_stage": stages,
    }


def provenance(command):
    """Where and from what a tool's episode file was made: the machine, our commit, the command."""
    return {"command": command, "commit": commit(), "cpu": cpu_model(), "cores": os.cpu_count(),
            "utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


def ours(task, n, out):
    cmd = [
        str(ROOT / ".venv" / "bin" / "python"),
        "-m",
        "ravens_sim",
        "oracle",
        "--task",
        task,
        "--split",
        "test",
        "--n",
        str(n),
        "--json",
        str(out),
    ]
    load = load1()
    wall = run(cmd, env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
    report = json.loads(out.read_text())
    episodes = report["episodes"]
    steps = sum(e["steps"] for e in episodes)
    seconds = sum(e["time"]["total"] for e in episodes)
    stages = {s: sum(e["time"][s] for e in episodes) / len(episodes) for s in STAGES + ("reset",)}
    return summary(" ".join(cmd[1:]), load, wall, episodes, steps, seconds, stages,
                   timeouts=sum(bool(e["timed_out"]) for e in episodes))


def original(task, n, out, orig_root, python, runner):
    cmd = [python, "-c", BOOTSTRAP, str(runner), task, str(n)]
    env = {**os.environ, "RAVENS_ROOT": str(orig_root), "OUT": str(out)}
    load = load1()
    wall = run(cmd, env=env)
    report = json.loads(out.read_text())
    episodes = report["episodes"]
    steps = sum(e["steps"] for e in episodes)
    seconds = sum(e["wall_s"] for e in episodes)
    stages_file = Path(str(out) + ".stages.json")
    totals = json.loads(stages_file.read_text())
    stages_file.unlink()
    # The process's totals per episode (its set-up's few calls included); the rest of the
    # episode time is everything else.
    stages = {k: v / len(episodes) for k, v in totals.items()}
    stages["other"] = seconds / len(episodes) - sum(stages.values())
    command = (f"RAVENS_ROOT={orig_root} OUT={out} {python} {runner} {task} {n}, under a "
               "bootstrap that times pybullet's " + ", ".join(ORIGINAL_STAGES.values()))
    # The original's runner records episodes only: the file gets where and how it was made.
    out.write_text(json.dumps({**report, "provenance": provenance(command)}, indent=2) + "\n")
    return summary(command, load, wall, episodes, steps, seconds, stages,
                   episodes_with_timeout=sum(e["timeouts"] > 0 for e in episodes))


def pooled(rounds):
    """One tool's rounds of a task as one measurement: episodes and seconds summed over them."""
    episodes = sum(r["episodes"] for r in rounds)
    seconds = sum(r["seconds_per_episode"] * r["episodes"] for r in rounds)
    steps = sum(r["mean_steps"] * r["episodes"] for r in rounds)
    stages = {s: sum(r["seconds_per_episode_by_stage"][s] * r["episodes"] for r in rounds) / episodes
              for s in rounds[0]["seconds_per_episode_by_stage"]}
    return {"episodes": episodes, "successes": sum(r["successes"] for r in rounds),
            "seconds_per_episode": seconds / episodes, "seconds_per_step": seconds / steps,
            "seconds_per_episode_by_stage": stages}


def side_by_side(task, args):
    """`args.rounds` rounds of both tools on `task`, alternating which runs first: the rounds'
    own measurements, both tools pooled over them, and the ratios (per round and their median)."""
    per_round = []
    for r in range(args.rounds):
        tools = {
            "ours": partial(ours, task, args.n, args.out / f"ours-{task}-r{r}.json"),
            "original": partial(original, task, args.n, args.out / f"original-{task}-r{r}.json",
                                args.original.resolve(), args.original_python,
                                args.runner.resolve()),
        }
        order = ("ours", "original") if r % 2 == 0 else ("original", "ours")
        got = {tool: tools[tool]() for tool in order}
        m, g = got["ours"], got["original"]
        per_round.append({"round": r, "first": order[0], "ours": m, "original": g,
                          "ratio_per_step": m["seconds_per_step"] / g["seconds_per_step"],
                          "ratio_per_episode": m["seconds_per_episode"] / g["seconds_per_episode"]})
        print(f"{task} round {r} ({order[0]} first): ours {m['seconds_per_step']:.2f} s/step "
              f"({m['successes']}/{m['episodes']}), original {g['seconds_per_step']:.2f} s/step "
              f"({g['successes']}/{g['episodes']}), ratio {per_round[-1]['ratio_per_step']:.2f}",
              flush=True)
    mine, theirs = pooled([r["ours"] for r in per_round]), pooled([r["original"] for r in per_round])
    return {
        "task": task,
        "ours": mine,
        "original": theirs,
        "ratio_per_step": statistics.median(r["ratio_per_step"] for r in per_round),
        "ratio_per_episode": statistics.median(r["ratio_per_episode"] for r in per_round),
        "rounds": per_round,
    }


def markdown(report):
    lines = [
        "# Our oracle against the original Ravens', same host, same hour",
        "",
        f"Made by `{report['command']}` on {report['machine']['cpu']} ({report['machine']['cores']} cores), "
        f"{report['utc_start']} to {report['utc_end']}, commit {report['commit']}. Test seeds 1, 3, 5, ...; "
        f"each tool alone on the machine, one process, in {report['rounds']} round(s) per task that "
        "alternate which tool goes first (ours in the first); the ratio is the median of the rounds' "
        "ratios, each round's in the last column, and the other columns pool the rounds. "
        "Seconds are wall seconds per episode "
        "(reset included) and per step; a seed of ours is not the original's scene, so the success rates "
        "are two samples, not pairs. Our breakdown: physics / IK / agent cameras / oracle renders / "
        "everything else (reset's own time inside them); the original's: physics / IK / agent cameras / "
        "everything else, timed by wrapping pybullet's stepSimulation, calculateInverseKinematics and "
        "getCameraImage (it renders no oracle view).",
        "",
        "| task | episodes | success ours | success original | s/episode ours | s/episode original "
        "| s/step ours | s/step original | ours / original (per step) | ours by stage "
        "| original by stage | per round |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for t in report["tasks"]:
        o, g = t["ours"], t["original"]
        stages = " / ".join(f"{o['seconds_per_episode_by_stage'][s]:.2f}" for s in STAGES)
        theirs = g.get("seconds_per_episode_by_stage")
        original_stages = (
            " / ".join(f"{theirs[s]:.2f}" for s in (*ORIGINAL_STAGES, "other")) if theirs else "-"
        )
        cells = [
            t["task"],
            o["episodes"],
            f"{o['successes']}/{o['episodes']}",
            f"{g['successes']}/{g['episodes']}",
            f"{o['seconds_per_episode']:.2f}",
            f"{g['seconds_per_episode']:.2f}",
            f"{o['seconds_per_step']:.2f}",
            f"{g['seconds_per_step']:.2f}",
            f"{t['ratio_per_step']:.2f}",
            stages,
            original_stages,
            " / ".join(f"{r['ratio_per_step']:.2f}" for r in t["rounds"]),
        ]
        lines.append("| " + " | ".join(map(str, cells)) + " |")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--original", required=True, type=Path, help="extracted original repository (holds ravens/)"
    )
    ap.add_argument("--original-python", required=True, help="python of the original's venv")
    ap.add_argument("--runner", type=Path, default=DEFAULT_RUNNER, help="the original's episode loop")
    ap.add_argument("--tasks", default=DEFAULT_TASKS)
    ap.add_argument("--n", type=int, default=10, help="test episodes per task and tool")
    ap.add_argument("--rounds", type=int, default=1,
                    help="rounds per task, alternating which tool goes first")
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--max-load", type=float, default=0.5, help="refuse to start above this load average")
    args = ap.parse_args()
    if not (args.original / "ravens" / "environments").is_dir():
        sys.exit(
            f"side_by_side: --original {args.original}: no ravens/environments (unpack the archive there)"
        )
    if not args.runner.is_file():
        sys.exit(f"side_by_side: --runner {args.runner}: no such file")
    if args.n < 1:
        sys.exit("side_by_side: --n must be >= 1")
    if args.rounds < 1:
        sys.exit("side_by_side: --rounds must be >= 1")
    if load1() > args.max_load:
        sys.exit(
            f"side_by_side: load average {load1():.2f} > --max-load {args.max_load}: "
            "something else runs, and the timings would share its cores"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    began = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    tasks = [side_by_side(task, args) for task in args.tasks.split(",")]
    report = {
        "command": "scripts/side_by_side.py " + " ".join(sys.argv[1:]),
        "commit": commit(),
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(), "hostname": platform.node()},
        "utc_start": began,
        "utc_end": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "rounds": args.rounds,
        "tasks": tasks,
    }
    (args.out / "side-by-side.json").write_text(json.dumps(report, indent=1) + "\n")
    (args.out / "side-by-side.md").write_text(markdown(report))
    print(markdown(report))


if __name__ == "__main__":
    main()
