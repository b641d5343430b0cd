#!/usr/bin/env python3
"""Tabulates the TpTf family's learning runs into results/diagnosis/summary.md.

Two parts: the CPU protocol's block-insertion runs of the four models
(results/grid/cpu/cpu-<model>-block-insertion-10/: the runs the cpu-scale grid uses), with
the score of every checkpoint, the first checkpoint at 80% or more, the L4 aggregate and the
wall time of each stage; and the diagnosis runs (results/diagnosis/<run>/), with the score
of every checkpoint (eval/summary.json) and the probe on held-out train-split episodes
(eval/probe.json, from `tptf probe`). Each with the commit and machine it came from. Nothing is
measured here; every number is read from the runs' own files.

Usage: scripts/diagnosis_summary.py [RESULTS_DIR [GRID_DIR]]
       (default: results/diagnosis results/grid/cpu)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ravens_sim.provenance import write_atomic


def _load(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.exists() else None


def _config_value(config: Path, key: str) -> str:
    """The value of the first `key:` line of a resolved config.yaml (flat scan, no YAML lib)."""
    for line in config.read_text().splitlines():
        stripped = line.strip()
        if stripped.startswith(f"{key}:"):
            return stripped.split(":", 1)[1].strip()
    return "?"


def _rows(run: Path) -> list[str]:
    summary = _load(run / "eval" / "summary.json")
    if summary is None:
        return []
    probe = _load(run / "eval" / "probe.json") or {"checkpoints": []}
    probes = {it: means for it, means in probe["checkpoints"]}
    scale = _config_value(run / "config.yaml", "logit_scale")
    rows = []
    for it, score in summary["checkpoints"]:
        p = probes.get(it)
        probe_cells = (
            f"{p['pick_error_px']:.1f} | {p['place_error_px']:.1f} | {100 * p['rotation_exact']:.0f}% | "
            f"{p['pick_loss']:.2f} / {p['place_loss']:.2f} | {p['steps']}"
            if p else "- | - | - | - | -"
        )
        rows.append(
            f"| {run.name} | {summary['model']} | {scale} | {it} | "
            f"{score['mean_percent']:.1f} ({score['sd_percent']:.1f}, n={score['episodes']}) | "
            f"{probe_cells} |"
        )
    allc = summary["all"]
    rows.append(
        f"| {run.name} | {summary['model']} | {scale} | all | "
        f"{allc['mean_percent']:.1f} ({allc['sd_percent']:.1f}, n={allc['episodes']}) | "
        "- | - | - | - | - |"
    )
    return rows


MODELS = ("transporter", "tptf", "tptf-xs", "sptptf")


def _checkpoints(run: Path) -> list[dict]:
    """Every eval/iter-*.json of a single-task run, by iteration."""
    evals = [json.loads(p.read_text()) for p in (run / "eval").glob("iter-*.json")]
    return sorted(evals, key=lambda e: e["iteration"])


def _protocol(grid: Path) -> list[str]:
    runs = [(m, grid / f"cpu-{m}-block-insertion-10") for m in MODELS]
    runs = [(m, r) for m, r in runs if (r / "run.json").exists()]
    if not runs:
        return []
    its = sorted({e["iteration"] for _, r in runs for e in _checkpoints(r)})
    lines = [
        "## The CPU protocol on block-insertion",
        "",
        "Every model at half its paper width, 10 demonstrations, Adam lr 1e-4, batch 1, SE(2)",
        "augmentation, seed 0; a checkpoint every 250 iterations, each scored on the same 20 test",
        "episodes (`configs/cpu/protocol/`, the cpu-scale grid's block-insertion runs). Score: mean",
        "total reward in %. L4: the last four checkpoints pooled (pooled SD; the thesis's SD",
        "convention, the mean of the per-checkpoint SDs). Hours: wall time of training and of",
        "evaluation (two workers) from `run.json` (of the call that finished the run: a resumed",
        "run's hours cover the iterations named); each run had one torch thread and shared the",
        "2-core machine with another run and with builds, so these are upper bounds.",
        "",
        "| model | " + " | ".join(str(i) for i in its) + " | first >= 80% | L4 | train h | eval h |",
        "|---|" + "---|" * (len(its) + 4),
    ]
    for model, run in runs:
        evals = {e["iteration"]: e for e in _checkpoints(run)}
        cells = [f"{evals[i]['score']['mean_percent']:.0f}" if i in evals else "-" for i in its]
        first = next((i for i in its if i in evals and evals[i]["score"]["mean_percent"] >= 80), None)
        last = [evals[i] for i in its if i in evals][-4:]
        rewards = [100 * ep["total_reward"] for e in last for ep in e["episodes"]]
        mean = sum(rewards) / len(rewards)
        pooled = (sum((r - mean) ** 2 for r in rewards) / len(rewards)) ** 0.5
        thesis_sd = sum(e["score"]["sd_percent"] for e in last) / len(last)
        report = json.loads((run / "run.json").read_text())
        stages = report["stages"]
        train = stages["train"]
        hours = f"{train['seconds'] / 3600:.2f}"
        if train.get("resumed_from"):
            # The last call's wall time only: say which iterations it covers.
            first_it = train["resumed_from"] + 1
            hours += f" (iterations {first_it}-{first_it + train['iterations'] - 1})"
        lines.append(
            f"| {model} | " + " | ".join(cells) + f" | {first if first else 'never'} | "
            f"{mean:.1f} ({pooled:.1f} pooled, {thesis_sd:.1f} thesis; n={len(rewards)}) | "
            f"{hours} | {stages['eval_seconds'] / 3600:.2f} |"
        )
    lines += [
        "",
        "Probe of the last checkpoint (`tptf probe --validation 5`, train-split episodes 10-14):",
        "",
        "| model | pick px | place px (expert pick) | rotation exact | pick / place loss |",
        "|---|---|---|---|---|",
    ]
    for model, run in runs:
        probe = _load(run / "eval" / "probe.json")
        if probe and probe["checkpoints"]:
            it, p = probe["checkpoints"][-1]
            lines.append(
                f"| {model} (iteration {it}) | {p['pick_error_px']:.1f} | {p['place_error_px']:.1f} | "
                f"{100 * p['rotation_exact']:.0f}% | {p['pick_loss']:.2f} / {p['place_loss']:.2f} |"
            )
    lines += ["", "Runs:", ""]
    for _, run in runs:
        prov = json.loads((run / "run.json").read_text())["provenance"]
        lines.append(
            f"* {run}: `{prov.get('command', '?')}`; commit {prov.get('commit', '?')}; "
            f"{prov.get('cpu', '?')}, {prov.get('cores', '?')} cores, "
            f"{prov.get('torch_threads', '?')} torch threads"
        )
    return lines + [""]


def _before_after(root: Path, grid: Path) -> list[str]:
    """The fix's before/after at the CPU protocol's width: each `<model>-half-...-none` run
    (raw place logits) beside the protocol run (scaled), checkpoint by checkpoint."""
    rows = []
    for model in MODELS:
        before = root / f"{model}-half-block-insertion-none"
        after = grid / f"cpu-{model}-block-insertion-10"
        if not (before / "eval").exists() or not (after / "eval").exists():
            continue
        b = {e["iteration"]: e["score"]["mean_percent"] for e in _checkpoints(before)}
        a = {e["iteration"]: e["score"]["mean_percent"] for e in _checkpoints(after)}
        its = sorted(b)
        rows.append(f"| {model} | none (before) | " + " | ".join(f"{b[i]:.0f}" for i in its) + " |")
        rows.append(
            f"| {model} | inv-sqrt-d (after) | "
            + " | ".join(f"{a[i]:.0f}" if i in a else "-" for i in its)
            + " |"
        )
    if not rows:
        return []
    return [
        "",
        "### Before and after the place-logit scale, at the protocol's width",
        "",
        "Test score (%) at each checkpoint of two runs identical but for `transport.logit_scale`:",
        "`results/diagnosis/<model>-half-block-insertion-none` (750 iterations) and the protocol run",
        "`results/grid/cpu/cpu-<model>-block-insertion-10` (its first checkpoints).",
        "",
        "| model | logit scale | 250 | 500 | 750 |",
        "|---|---|---|---|---|",
        *rows,
    ]


def _group(block: str) -> str:
    """The part of a model a parameter block belongs to, for the gradient table."""
    head = block.split(".")[0]
    if head == "encoder":
        return "shared encoder"
    if head in ("pick", "attention"):
        return "pick head"
    return "place heads"


def _grad_norms(runs: list[Path]) -> list[str]:
    """Per run and checkpoint with `tptf probe --grad-norms`: the gradient norm of each part of
    the model (the root of the summed squares of its blocks' norms) under each loss."""
    rows = []
    for run in runs:
        probe = _load(run / "eval" / "probe.json") or {"checkpoints": []}
        for it, means in probe["checkpoints"]:
            norms = means.get("grad_norms")
            if not norms:
                continue
            parts: dict[str, list[float]] = {}
            for block, g in norms.items():
                acc = parts.setdefault(_group(block), [0.0, 0.0])
                acc[0] += g["pick"] ** 2
                acc[1] += g["place"] ** 2
            cell = {k: (v[0] ** 0.5, v[1] ** 0.5) for k, v in parts.items()}
            enc = cell.get("shared encoder")
            ratio = f"{enc[1] / enc[0]:.1f}" if enc and enc[0] > 0 else "-"
            shown = [
                f"{cell[k][i]:.3g}" if k in cell else "-"
                for k, i in [("shared encoder", 0), ("shared encoder", 1), ("pick head", 0)]
            ]
            place = f"{cell['place heads'][1]:.3g}" if "place heads" in cell else "-"
            rows.append(
                f"| {run.name} | {it} | {shown[0]} | {shown[1]} | {ratio} | {shown[2]} | {place} |"
            )
    if not rows:
        return []
    return [
        "",
        "### Gradient norms per part of the model",
        "",
        "`tptf probe --grad-norms --validation 5`: at each checkpoint, the L2 norm of the gradient",
        "of each part of the model under the pick loss and under the place loss, at batch 1, the",
        "mean over the probed train-split steps (never test seeds). A part's norm is the root of",
        "the summed squares of its blocks' norms (`eval/probe.json` has every block).",
        "",
        "| run | iteration | encoder, pick loss | encoder, place loss | place / pick | pick head, "
        "pick loss | place heads, place loss |",
        "|---|---|---|---|---|---|---|",
        *rows,
    ]


def main(argv: list[str]) -> int:
    root = Path(argv[1]) if len(argv) > 1 else Path("results/diagnosis")
    grid = Path(argv[2]) if len(argv) > 2 else Path("results/grid/cpu")
    runs = sorted(p for p in root.iterdir() if (p / "eval" / "summary.json").exists())
    lines = [
        "# The TpTf family's learning runs (cpu scale)",
        "",
        *_protocol(grid),
        "## Diagnosis runs",
        "",
        "Generated by `scripts/diagnosis_summary.py` from each run's `eval/summary.json` (test",
        "episodes) and `eval/probe.json` (`tptf probe --validation 5`: train-split episodes after",
        "the demonstration pool, never test seeds). Test score: mean total reward in % (population",
        "SD, episodes). Probe: pick argmax to the expert pick, place argmax given the expert pick to",
        "the expert place (pixels of 3.125 mm), place rotation bin exact, pick / place cross-entropy,",
        "steps probed. On block-insertion the expert's pick is a random pixel of the block's mask, so",
        "the pick distance measures spread over the block rather than a miss.",
        "",
        "| run | model | logit scale | iteration | test score | pick px | place px | rotation exact "
        "| losses | steps |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    provenance = []
    for run in runs:
        lines.extend(_rows(run))
        report = _load(run / "run.json") or {}
        prov = report.get("provenance") or {}
        provenance.append(
            f"* {run.name}: `{report.get('command', prov.get('command', '?'))}`; commit "
            f"{prov.get('commit', '?')}; {prov.get('cpu', '?')}, {prov.get('cores', '?')} cores, "
            f"{prov.get('torch_threads', '?')} torch threads"
        )
    lines += _before_after(root, grid)
    protocol = [grid / f"cpu-{m}-block-insertion-10" for m in MODELS]
    lines += _grad_norms(runs + [r for r in protocol if (r / "eval" / "probe.json").exists()])
    lines += ["", "Runs (command, commit, machine; from each `run.json`):", "", *provenance, ""]
    write_atomic(root / "summary.md", "\n".join(lines))
    print(f"wrote {root / 'summary.md'} ({len(runs)} runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
