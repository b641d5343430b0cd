#!/usr/bin/env python3
"""Writes the conclusion of the towers-of-hanoi diagnosis (results/diagnosis/towers-of-hanoi/).

Why does every model make only the first of towers-of-hanoi's seven moves at the cpu grid's
2 000 iterations? Each check below is a file of this directory, written by a `tptf` command
(the command is in the file's provenance); this script reads them and applies rules that were
written down before the files existed:

* steps.json (`tptf diagnose steps`): the training draws of the run, per demonstration step.
  A sampler bug if the chi-square against uniform steps exceeds the 0.1% critical value.
* oracle.json (`tptf diagnose oracle`): the oracle as the policy of the evaluation loop on
  test seeds. A harness bug if it scores under 98%, or if any seed scores otherwise than its
  recorded demonstration.
* replay.json (`tptf diagnose replay`): one checkpoint on the scenes of its own
  demonstrations and on test seeds. If it makes no more moves on the scenes it was trained on
  than on new ones, it has not learned the later moves at all (not a generalisation gap).
* probe.json (`tptf probe --validation 5`, by step): the pick and place errors per move on
  held-out train-split episodes. Which moves are learned.
* film (`tptf viz --episode`): what the policy does after the first move, step by step.
* the learning curve (results/curves/curve-sptptf-towers-of-hanoi-10/): whether the same run,
  trained on, leaves the one-move plateau. If it does, the plateau is the schedule.

Nothing is measured here; every number is read from those files.

Usage: scripts/towers_diagnosis.py [DIAGNOSIS_DIR [CURVE_DIR]]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ravens_sim.provenance import write_atomic

# The 0.999 quantiles of the chi-square distribution by degrees of freedom (a table).
CHI2_999 = {1: 10.83, 2: 13.82, 3: 16.27, 4: 18.47, 5: 20.52, 6: 22.46, 7: 24.32, 8: 26.12}
ORACLE_FLOOR = 98.0
# A checkpoint "leaves the plateau" when it scores this far above one move of seven.
PLATEAU_PERCENT = 100.0 / 7.0
LEFT_PLATEAU = 2.0 * PLATEAU_PERCENT
# A pick this close to the previous place (pixels) takes the disk just placed (a disk is ~15 px).
UNDO_PX = 15.0


def _load(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.exists() else None


def _moves(episode: dict) -> int:
    return sum(1 for r in episode["rewards"] if r > 0)


def _command(record: dict) -> str:
    p = record.get("provenance", {})
    return f"`{p.get('command', '?')}` (commit {p.get('commit', '?')[:7]}, {p.get('cpu', '?')})"


def _steps(d: Path, out: list[str]) -> bool | None:
    rec = _load(d / "steps.json")
    if rec is None:
        out.append("* Sampler: not run (no steps.json).")
        return None
    bug = False
    for t in rec["tasks"]:
        crit = CHI2_999.get(t["degrees_of_freedom"])
        over = crit is not None and t["chi_square"] > crit
        bug |= over
        out.append(
            f"* Sampler ({_command(rec)}): {t['draws']} draws of {rec['iterations']} iterations "
            f"over the {len(t['counts'])} moves: {t['counts']}; chi-square "
            f"{t['chi_square']:.1f} on {t['degrees_of_freedom']} degrees of freedom "
            f"({'above' if over else 'below'} the 0.1% critical value {crit}): "
            f"{'NOT uniform' if over else 'uniform'}."
        )
    return bug


def _oracle(d: Path, out: list[str]) -> bool | None:
    rec = _load(d / "oracle.json")
    if rec is None:
        out.append("* Oracle through the evaluation loop: not run (no oracle.json).")
        return None
    n = len(rec["episodes"])
    bug = rec["mean_reward_percent"] < ORACLE_FLOOR or bool(rec["differ_from_recorded"])
    out.append(
        f"* Oracle through the evaluation loop ({_command(rec)}): "
        f"{rec['mean_reward_percent']:.1f}% mean reward on {n} test seeds, {rec['solved']} "
        f"solved, {rec['timed_out']} with a timed-out primitive, {rec['gave_up']} given up; "
        f"{len(rec['differ_from_recorded'])} seeds score otherwise than their recorded "
        f"demonstration (floor {ORACLE_FLOOR:.0f}%): "
        f"{'the harness loses score' if bug else 'the harness scores what the oracle does'}."
    )
    return bug


def _replay(d: Path, out: list[str]) -> tuple[float, float] | None:
    rec = _load(d / "replay.json")
    if rec is None:
        out.append("* Replay on the demonstrations' own scenes: not run (no replay.json).")
        return None
    means = {}
    for s in rec["sets"]:
        moves = [_moves(e) for e in s["episodes"]]
        means[s["split"]] = sum(moves) / max(len(moves), 1)
        out.append(
            f"* Replay of {rec['model']} iteration {rec['iteration']} on {len(moves)} "
            f"{s['split']} scenes ({_command(rec)}): {s['mean_reward_percent']:.1f}% mean "
            f"reward, {s['solved']} solved, moves per episode {moves}."
        )
    return means.get("train", 0.0), means.get("test", 0.0)


def _probe(d: Path, out: list[str]) -> None:
    rec = _load(d / "probe.json")
    if rec is None:
        out.append("* Probe by move: not run (no probe.json).")
        return
    out.append(
        f"* Probe by move ({_command(rec)}; validation seeds {rec['seeds']}, train split, "
        "never test seeds):"
    )
    out.append("")
    out.append("  | iteration | move | steps | pick px | pick hit | place px | place hit | "
               "rotation exact | pick / place loss |")
    out.append("  |---|---|---|---|---|---|---|---|---|")
    for it, steps in rec["by_step"]:
        for k, m in enumerate(steps):
            out.append(
                f"  | {it} | {k + 1} | {m['steps']} | {m['pick_error_px']:.1f} | "
                f"{100 * m['pick_hit']:.0f}% | {m['place_error_px']:.1f} | "
                f"{100 * m['place_hit']:.0f}% | {100 * m['rotation_exact']:.0f}% | "
                f"{m['pick_loss']:.2f} / {m['place_loss']:.2f} |"
            )
    out.append("")


def _pixel(p: dict) -> tuple[int, int]:
    return p["row"], p["col"]


def _film(d: Path, out: list[str]) -> None:
    films = sorted(d.glob("*-episode.json"))
    if not films:
        out.append("* Film: not made (no *-episode.json).")
        return
    for f in films:
        rec = _load(f)
        rewards = [f"{r:.2f}" for r in rec["result"]["rewards"]]
        picks = [_pixel(s["pick"][0]) for s in rec["steps"]]
        places = [_pixel(s["place"][0]) for s in rec["steps"]]
        out.append(
            f"* Film of {rec['model']} iteration {rec['iteration']} on {rec['task']} seed "
            f"{rec['seed']} ([{f.with_suffix('.png').name}]({f.with_suffix('.png').name}), "
            f"{_command(rec)}): {len(rec['steps'])} steps, rewards {rewards}; pick (row, col) "
            f"per step {picks}, place {places}."
        )
        # What the policy does right after its first move: a pick within UNDO_PX of where the
        # first move placed picks that disk up again.
        if len(picks) > 1:
            d = ((picks[1][0] - places[0][0]) ** 2 + (picks[1][1] - places[0][1]) ** 2) ** 0.5
            what = ("picks up again the disk its first move placed"
                    if d <= UNDO_PX else "picks another disk")
            out.append(
                f"  After the first move, step 2's pick is {d:.0f} px from step 1's place: it "
                f"{what}."
            )


def _curve(c: Path, out: list[str]) -> int | None:
    rec = _load(c / "eval" / "summary.json")
    if rec is None:
        out.append(f"* Learning curve: none yet ({c}).")
        return None
    pts = [(it, s["mean_percent"]) for it, s in rec["checkpoints"]]
    out.append(
        f"* Learning curve of the same run ({c}, {len(pts)} checkpoints of 20 test episodes): "
        + ", ".join(f"{it}: {m:.1f}" for it, m in pts)
        + "."
    )
    left = [it for it, m in pts if m >= LEFT_PLATEAU]
    return left[0] if left else None


def main(argv: list[str]) -> int:
    d = Path(argv[1] if len(argv) > 1 else "results/diagnosis/towers-of-hanoi")
    c = Path(argv[2] if len(argv) > 2 else "results/curves/curve-sptptf-towers-of-hanoi-10")
    out = [
        "# Why towers-of-hanoi stops at one move at 2 000 iterations",
        "",
        (
            "Generated by `scripts/towers_diagnosis.py` from the files of this directory and the "
            "learning curve; the rules are in the script's docstring, written before the runs."
        ),
        "",
        "## Checks",
        "",
    ]
    sampler_bug = _steps(d, out)
    harness_bug = _oracle(d, out)
    replay = _replay(d, out)
    _probe(d, out)
    _film(d, out)
    left = _curve(c, out)
    out += ["", "## Conclusion", ""]
    if sampler_bug or harness_bug:
        out.append(
            "A bug: " + ", ".join(
                w for w, b in [("the sampler", sampler_bug), ("the evaluation harness", harness_bug)] if b
            ) + " (see above)."
        )
    elif sampler_bug is None or harness_bug is None:
        out.append("Not decided: a check is missing.")
    else:
        parts = [
            (
                "No bug: the sampler draws the seven moves uniformly and the evaluation loop "
                "scores the oracle as the oracle scores itself."
            )
        ]
        if replay is not None:
            train, test = replay
            parts.append(
                f"At the diagnosed checkpoint the policy makes {train:.1f} moves per episode on "
                f"the scenes of its own demonstrations and {test:.1f} on test scenes: "
                + ("it has not learned the later moves even where it was shown them, so this is "
                   "under-training, not a generalisation gap." if train <= test + 1.0 else
                   "it reproduces more of what it was shown than it generalises.")
            )
        if left is not None:
            parts.append(
                f"The same run, trained on, leaves the one-move plateau at iteration {left} "
                f"(first checkpoint at {LEFT_PLATEAU:.1f}% or more): the plateau is the "
                "schedule. The cpu grid's 2 000 iterations are too few for this task."
            )
        else:
            parts.append(
                "The learning curve has not yet left the one-move plateau: schedule and "
                "capacity are not told apart yet."
            )
        out.append(" ".join(parts))
    write_atomic(d / "README.md", ("\n".join(out) + "\n").encode())
    print(d / "README.md")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
