#!/usr/bin/env python3
"""Summarises results/ravens/oracle/<task>.json (from `python -m ravens_sim oracle`) into
results/ravens/oracle/summary.md, beside the original benchmark's figures.

The "original" columns are the reference measurements of the original Ravens code quoted in the
benchmark fact sheet (docs/benchmark.md, section 18): they are the original's
numbers, not ours, and were measured on train seeds.
"""

import json
from pathlib import Path

import numpy as np

from ravens_sim.provenance import write_atomic

ROOT = Path(__file__).resolve().parent.parent
DIR = ROOT / "results" / "ravens" / "oracle"

# task: (episodes, successes, mean total reward, mean steps, max steps, original s/episode)
ORIGINAL = {
    "block-insertion": (10, 10, 1.00, 1.0, 3, "~7"),
    "place-red-in-green": (10, 10, 1.00, 1.6, 10, None),
    "towers-of-hanoi": (10, 10, 1.00, 7.2, 14, None),
    "align-box-corner": (10, 10, 1.00, 1.0, 3, None),
    "stack-block-pyramid": (10, 10, 1.00, 6.4, 12, None),
    "assembling-kits": (8, 8, 1.00, 5.0, 10, None),
    "packing-boxes": (8, 8, 1.00, 7.0, 20, None),
    "manipulating-rope": (8, 8, 1.00, 6.4, 20, None),
    "sweeping-piles": (10, 10, 1.00, 11.7, 20, "70-100"),
    "palletizing-boxes": (8, 7, 0.993, 18.1, 30, "70-100"),
}


# The original Ravens code's oracle episodes, run alone (nothing else on the machine) on a
# 2-core VM of this project's kind, in wall seconds per episode: the figures issue 13 quotes
# (stack-block-pyramid, palletizing-boxes) and the fact sheet's block-insertion (about 7 s).
ORIGINAL_ALONE = {"block-insertion": 7.0, "stack-block-pyramid": 15.1, "palletizing-boxes": 58.4}

# Where a task's time columns come from a separate quiet-machine run (timing/<task>.json),
# because its 50-seed sweep shared the machine with other work.
TIMING_NOTE = []
# Tasks whose 50-seed sweep shared the two cores with other jobs (builds, a training run) and
# that have no quiet-machine timing file: their time columns overstate the cost.
SHARED_MACHINE = {"place-red-in-green", "manipulating-rope"}

# Why the oracle fails where it does: traced seed by seed (place a pick, follow the contacts,
# replay the action); every failure follows behaviour the original code has too.
FAILURES = [
    "## Why the oracle fails on the seeds it fails",
    "",
    "Reproduce any of these with `python -m ravens_sim run --task T --seed S --out DIR`",
    "(PNGs after every step). Section numbers (§) are those of `docs/benchmark.md`.",
    "",
    "* **Edge picks that miss the object** (stack-block-pyramid 87, palletizing-boxes 3, and",
    "  place-red-in-green 79 in the sweep before the bowl got the original's off-centre geometry",
    "  (§9.2), which moves the bowls' footprints and so where the sampler puts the distractors;",
    "  seed 79 now succeeds). The",
    "  oracle samples a pick pixel from the object's mask and `pix_to_xyz` returns the cell's",
    "  corner (§17.13; the original's mask erosion is commented out), so a few mask pixels",
    "  lie just outside the block's face. The suction tip then descends beside the block while",
    "  the wider head lands on its edge; only the tip's contacts count (§5.1) and the",
    "  descent has no floor (6.1), so the arm presses the block into the floor until the tip",
    "  touches the plane, the gripper activates on the plane with nothing attached (17.4), the",
    "  grasp check fails and the arm retreats to the pre-pick pose (6.1 step 7). The released",
    "  block is flung out of the workspace and the oracle, seeing no object, gives up (7.6).",
    "  On palletizing seed 3 the same jam (head on the box edge, the wrist then against the",
    "  head) stops the arm short of its descent target until movej's step budget runs out; a",
    "  larger budget would not help, and the original's wall-clock timeout fires the same way.",
    "  Replaying place-red-in-green 79's first action (centred bowls) from every pixel of the",
    "  mask reproduced this only for the handful of pixels furthest outside the face.",
    "* **IK converging to the wrong arm configuration** (align-box-corner 95,",
    "  stack-block-pyramid 55). From the post-pick joints, PyBullet's damped least squares",
    "  (parameters of §2.4) lands on a flipped elbow far from the target for a wide range",
    "  of place yaws, and `movep` has no check on the solution (as in the original), so every",
    "  later Cartesian step stays in that configuration. Solving from the home pose succeeds.",
    "  Palletizing-boxes 21 and 31 fail the same way on the transfer to a top-layer slot",
    "  (bottom-layer boxes are paired with top-layer slots, §17.9, so the approach point is",
    "  high, near the arm's reach): the arm flips, drops the box off the pallet, and because IK",
    "  always starts from the current joints it stays on that branch for the rest of the",
    "  episode. Solving IK from simulated lifts to random top-layer approach poses flips the",
    "  arm for a small fraction of placements; over the six top-layer placements of an",
    "  episode that matches the failure rate here. (The original's 8-episode sample had one",
    "  failure, of another kind: the \"last box\" rule.)",
    "* **Edge-pick drag on palletizing** (palletizing-boxes 45, 67, 73, 87): with a pick",
    "  point a few millimetres from a box's edge, the suction head's body rests against the",
    "  box's side and drags or tips it when it rises after the release; a box later paired",
    "  with the slot above the gap rests on a neighbour's edge and falls. 67, 73 and 87 then",
    "  end through the \"last box\" rule of §8.6 after the 18th spawn (73 at 17/18 boxes,",
    "  as the original's one failure), 45 retries the unsupported slot until max steps.",
    "  Palletizing-boxes 61 and 69 are the IK flip above.",
    "* **Blocks that slip after release** (stack-block-pyramid 47, 61, 71): the held block",
    "  arrives fast, sinks slightly into its support and, with an off-centre suction point,",
    "  tumbles when released; completed goal stages are never re-checked (7.3), so a displaced",
    "  lower block leaves the top slot unsupported for every retry.",
    "* **Upside-down cubes** (stack-block-pyramid 53, 75): the yaw convention of §0 reads",
    "  a flipped cube's yaw mirrored, so each correction turns it the wrong way.",
    "* **Rope** (manipulating-rope 59): picks aimed at a bead's visual sphere miss its smaller",
    "  collision shape (8.9) and one pick drags the rope away; chaotic, one episode in 50.",
    "* **Sweeping: the cube counted outside is not the one pushed** (sweeping-piles 53, 49/50",
    "  cubes at max steps). The zone test point of a cube is its corner (8.10), but the oracle",
    "  pushes the cube whose *centre* is farthest from the zone centre (7.6), as the original's",
    "  does. After the 15th push the one cube counted outside (body 30) has its centre inside",
    "  the zone (5.8 cm from its centre line, its corner 6.5 cm), while cubes in the zone's",
    "  corners are farther from the centre, so pushes 16-19 go to cubes that already count",
    "  (one knocks two out) and body 30 gets only the 20th and last push. With the centre as",
    "  the test point (the port before) this seed finished in 15 steps.",
    "",
]


def origin(report: dict) -> dict:
    """A report's provenance record (ravens_sim.provenance).

    Reports made before that record existed (the committed ones) carry `command`, `commit`
    and `machine` (hostname, cpu, cores) at the top level instead; they are read as one.

    Args:
        report: a decoded `python -m ravens_sim oracle` report.

    Returns:
        A dict with at least command, commit, hostname, cpu and cores.
    """
    if "provenance" in report:
        return report["provenance"]
    return {"command": report["command"], "commit": report["commit"], **report["machine"]}


def alone_section() -> list[str]:
    """The `alone/<renderer>-<task>.json` runs (one process, quiet machine) against the original.

    Returns:
        Markdown lines (none when the directory holds no report).
    """
    reports = [json.loads(path.read_text()) for path in (DIR / "alone").glob("*.json")]
    reports.sort(key=lambda d: (d["scale"]["task"], d["scale"]["renderer"], origin(d)["utc"]))
    rows = []
    for d in reports:
        s, t = d["summary"], d["summary"]["mean_time_per_episode"]
        task, where = d["scale"]["task"], origin(d)
        original = ORIGINAL_ALONE.get(task)
        ratio = f"{t['total'] / original:.3f}" if original else "-"
        steps = sum(e["physics_steps"] for e in d["episodes"])
        per_step = sum(e["time"]["physics"] for e in d["episodes"]) / steps * 1e3
        rows.append(
            f"| {task} | {d['scale']['renderer']} | {sum(e['success'] for e in d['episodes'])}/"
            f"{s['episodes']} | {s['mean_steps']:.2f} | {t['total']:.2f} "
            f"| {t['total'] / s['mean_steps']:.2f} | {t['physics']:.2f} / {t['ik']:.2f} / "
            f"{t['render_agent']:.2f} / {t['render_oracle']:.2f} / {t['other']:.2f} "
            f"| {per_step:.3f} | {original if original else '-'} | {ratio} "
            f"| {where['cpu']}, {where['commit'][:7]}, {where['utc'][:10]} |")
    if not rows:
        return []
    return [
        "## Alone, against the original's time",
        "",
        "One oracle process on an otherwise idle 2-core machine, the first 10 test seeds",
        "(`python -m ravens_sim oracle --task T --split test --n 10 --renderer R --json",
        "results/ravens/oracle/alone/R-T.json`; files with a commit in their name are earlier",
        "runs, kept for comparison). `original` is the original Ravens code's wall time per",
        "episode, alone on a 2-core VM of this kind but another host, on another day",
        "(block-insertion: the fact sheet's about 7 s); `ratio` is ours over it. Hosts of this",
        "kind differ: `ms/physics step` is one `stepSimulation` of the same simulation (the",
        "episodes' physics-step counts do not depend on the host), so where it differs between",
        "rows of one task the ratio compares hosts as much as code; only the original run on",
        "the same host, in the same hour, decides \"half the original's time\". Episodes in",
        "which the oracle fails take more steps, so s/step is given too. Breakdown: physics /",
        "IK / agent cameras / oracle renders / other.",
        "",
        "| task | renderer | success | mean steps | s/episode | s/step | breakdown "
        "| ms/physics step | original s/episode | ratio | machine, commit, day |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
    ]


def egl_probe_section() -> list[str]:
    """What EGL renders differently (`renderer/probe/egl.json`, from `scripts/egl_probe.py`).

    Returns:
        Markdown lines (none when the probe has not been run).
    """
    path = ROOT / "results" / "ravens" / "renderer" / "probe" / "egl.json"
    if not path.exists():
        return []
    d = json.loads(path.read_text())
    near = d["scale"]["egl_agent_near_m"]
    mat_rows = []
    for m in d["mat"]:
        for e in m["egl"]:
            mat_rows.append(
                f"| {m['camera']} | {e['egl_near_m']:g} | {m['median_mat_depth_m']:.2f} "
                f"| {100 * e['plane_through_fraction']:.1f}% | {1000 * e['median_depth_step_m']:.2f} "
                f"| {1000 * e['max_depth_difference_from_tiny_m']:.1f} "
                f"| {e['mean_abs_colour_difference_from_tiny']:.1f} |")
    tiny_change = ", ".join(f"{m['camera']} {m['tiny_mean_abs_colour_change_at_egl_near']:.1f}"
                            for m in d["mat"])
    shifts = ", ".join(f"{e['camera']} ({e['centroid_shift_px'][0]:+.2f}, "
                       f"{e['centroid_shift_px'][1]:+.2f})" for e in d["edges"])
    # Bodies more than a millimetre apart: the placement differs, not only the settling.
    moved = []
    for r in d["resets"]:
        far = [g for g in r["start_distances_m"] if g > 1e-3]
        if far:
            moved.append((r, len(far), float(np.median(far))))
    same = sorted({r["task"] for r in d["resets"]} - {r["task"] for r, _, _ in moved})
    seeds = ", ".join(str(s) for s in d["scale"]["reset_seeds"])
    return [
        "### What EGL renders differently",
        "",
        f"From `scripts/egl_probe.py` (`results/ravens/renderer/probe/egl.json`, commit "
        f"{origin(d)['commit'][:7]}, {origin(d)['cpu']}). An empty scene, per agent camera, with "
        "EGL's near plane at the benchmark's 0.01 m and at `EGL_AGENT_NEAR` "
        f"({near:g} m): the share of the mat's interior where the ground plane, 1 mm below the "
        "mat's top, wins the depth test; the median step between distinct depths on the mat; the "
        "largest depth difference from TinyRenderer's on the mat; the mean absolute colour "
        "difference from TinyRenderer's (of 255, per channel).",
        "",
        "| camera | EGL near (m) | mat distance (m) | plane through the mat | depth step (mm) "
        "| max depth difference (mm) | colour difference |",
        "|---|---|---|---|---|---|---|",
        *mat_rows,
        "",
        f"- TinyRenderer's own colours change with the near plane: mean absolute difference "
        f"between 0.01 m and {near:g} m, {tiny_change}; so TinyRenderer keeps 0.01 m.",
        f"- The nearest depth any agent camera sees, over the oracle episode of every task's "
        f"first test seed (TinyRenderer): {d['nearest_agent_depth_m']:.3f} m, beyond "
        f"{near:g} m.",
        f"- The mat mask's centroid moves from TinyRenderer to EGL by (rows, columns) pixels: "
        f"{shifts}.",
        f"- Resets of seeds {seeds}: in "
        + (", ".join(f"{r['task']} seed {r['seed']} ({n} of {r['rigid_bodies'][0]} bodies, "
                     f"median {100 * gap:.1f} cm)" for r, n, gap in moved)
           or "no task")
        + " bodies start more than 1 mm from their TinyRenderer start; "
        + (", ".join(same) or "no task") + " start within 1 mm.",
        "",
    ]


def main():
    """Read the reports, write summary.md atomically and print it."""
    rows, commits = [], set()
    for task in ORIGINAL:
        path = DIR / f"{task}.json"
        if not path.exists():
            rows.append(f"| {task} | not run yet | | | | | | | | |")
            continue
        d = json.loads(path.read_text())
        s, t = d["summary"], d["summary"]["mean_time_per_episode"]
        timing = DIR / "timing" / f"{task}.json"
        if timing.exists():
            td = json.loads(timing.read_text())
            t = td["summary"]["mean_time_per_episode"]
            task_label = f"{task}*"
            timed = origin(td)
            TIMING_NOTE.append(
                f"\\* {task}: time columns from `{timed['command']}` ({td['summary']['episodes']} "
                f"episodes, commit {timed['commit'][:7]}), run on a quiet machine two tasks at a "
                "time like the others, because its 50-seed sweep shared the machine with a "
                "training run.")
        elif task in SHARED_MACHINE:
            task_label = f"{task}†"
            TIMING_NOTE.append(
                f"† {task}: its sweep (commit {origin(d)['commit'][:7]}) ran two tasks at a time but "
                "shared the machine with other jobs (builds, a training run), so its time columns "
                "overstate the cost on a quiet machine; success, reward and steps do not depend "
                "on load.")
        else:
            task_label = task
        commits.add(origin(d)["commit"])
        n = d["scale"]["episodes"]
        wins = sum(e["success"] for e in d["episodes"])
        o = ORIGINAL[task]
        rows.append(
            f"| {task_label} | {wins}/{n} | {s['mean_total_reward']:.3f} | {s['mean_steps']:.2f} "
            f"| {t['total']:.1f} | {t['physics']:.1f} / {t['ik']:.1f} / "
            f"{t['render_agent']:.1f} / {t['render_oracle']:.1f} / {t['other']:.1f} / {t['reset']:.1f} "
            f"| {s['timeouts']} | {o[1]}/{o[0]} | {o[2]:.3f} / {o[3]:.1f} ({o[4]}) | {o[5] or '-'} |"
        )
    machine = {}
    if TIMING_NOTE:
        TIMING_NOTE.append("")
    renderer_rows = []
    for path in sorted((ROOT / "results" / "ravens" / "renderer").glob("*.json")):
        d = json.loads(path.read_text())
        s, t = d["summary"], d["summary"]["mean_time_per_episode"]
        renderer_rows.append(
            f"| {d['scale']['task']} | {d['scale']['renderer']} | "
            f"{sum(e['success'] for e in d['episodes'])}/{s['episodes']} | {s['mean_steps']:.2f} "
            f"| {t['total']:.2f} | {t['render_agent']:.2f} | {t['render_oracle']:.2f} "
            f"| {origin(d)['commit'][:7]} |")
    if renderer_rows:
        TIMING_NOTE.extend([
            "## Renderers",
            "",
            "TinyRenderer (CPU, the default, as the published datasets) against PyBullet's EGL",
            "plugin (here on Mesa's llvmpipe, i.e. still the CPU; a GPU driver would be faster).",
            "Same seeds, the first test seeds of each task; files in `results/ravens/renderer/`",
            "(`python -m ravens_sim oracle --task T --split test --n N --renderer R --json ...`).",
            "Seconds per episode: total, agent cameras, oracle camera. Once loaded, the EGL plugin",
            "also renders the oracle camera, whose view places the objects at reset and picks the",
            "oracle's grasps, and OpenGL puts edges elsewhere than TinyRenderer (below): a seed's",
            "episode under EGL is not its TinyRenderer episode, so success rates of the two",
            "renderers are two samples, not pairs (`ravens_sim/env.py`).",
            "",
            "| task | renderer | success | mean steps | s/episode | agent cameras | oracle camera | commit |",
            "|---|---|---|---|---|---|---|---|",
            *renderer_rows,
            "",
        ])
    TIMING_NOTE.extend(egl_probe_section())
    TIMING_NOTE.extend(alone_section())
    for p in sorted(DIR.glob("*.json")):
        machine = origin(json.loads(p.read_text()))
    text = "\n".join([
        "# Oracle demonstrators on the test split (50 seeds each)",
        "",
        "Made by `scripts/oracle_summary.py` from the JSON files beside it; each JSON holds its",
        "command, commit, machine and every episode. Command per task:",
        "`python -m ravens_sim oracle --task T --split test --n 50 --json results/ravens/oracle/T.json`",
        "(TinyRenderer, agent cameras rendered as in data collection; two tasks ran at a time,",
        "one per core).",
        "",
        f"Commits: {', '.join(sorted(commits))}. Machine: {machine.get('cpu', '?')}, "
        f"{machine.get('cores', '?')} cores.",
        "",
        "Time columns: wall seconds per episode (reset included); the breakdown is physics / IK /",
        "agent cameras / oracle renders / everything else, then the reset's own wall time (its",
        "physics and renders are inside the other columns). The `original` columns are the",
        "original Ravens code's figures from the benchmark fact sheet (section 18, train seeds).",
        "",
        "| task | success | mean reward | mean steps | s/episode | breakdown | timeouts "
        "| original success | original reward / steps (max) | original s/episode |",
        "|---|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        *TIMING_NOTE,
        *FAILURES,
    ])
    write_atomic(DIR / "summary.md", text)
    print(text)


if __name__ == "__main__":
    main()
