#!/usr/bin/env python3
"""Collects criterion medians from target/criterion into results/bench/<date>-<machine>/.

Usage: scripts/collect_bench.py GROUP [GROUP ...] --command "the bench command that ran" --out DIR

Writes raw.csv (group, bench, median/mean/low/high in seconds) and summary.json with the
provenance (commit, machine and command; ravens_sim.provenance), so that every number in
results/ can be traced to a run.
"""

import argparse
import csv
import io
import json
from pathlib import Path

from ravens_sim.provenance import provenance, write_atomic, write_json_atomic

ROOT = Path(__file__).resolve().parent.parent


def main():
    """Parse the arguments, collect the groups' medians and write raw.csv and summary.json."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("groups", nargs="+", help="criterion benchmark groups to collect")
    ap.add_argument("--command", required=True, help="the command that produced the benches")
    ap.add_argument("--out", type=Path, required=True,
                    help="output directory (`make bench-parts`: results/bench/<date>-<machine>, the key of "
                         "`tptf machine --key`)")
    args = ap.parse_args()

    origin = provenance(command=args.command, device="cpu")
    rows = []
    for group in args.groups:
        gdir = ROOT / "target" / "criterion" / group
        if not gdir.is_dir():
            raise SystemExit(f"{gdir}: no criterion results for group {group!r}")
        for est in sorted(gdir.glob("*/new/estimates.json")):
            e = json.loads(est.read_text())
            bench = est.parent.parent.name
            med = e["median"]
            rows.append({
                "group": group,
                "bench": bench,
                "median_s": med["point_estimate"] / 1e9,
                "median_low_s": med["confidence_interval"]["lower_bound"] / 1e9,
                "median_high_s": med["confidence_interval"]["upper_bound"] / 1e9,
                "mean_s": e["mean"]["point_estimate"] / 1e9,
                "commit": origin["commit"],
            })
    if not rows:
        raise SystemExit("no benchmarks found")
    out = args.out
    summary = {
        "provenance": origin,
        "scale": "paper input (320x160 observation, crop 64, 36 rotations), batch 1, CPU",
        "benches": rows,
    }
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    write_atomic(out / "raw.csv", buf.getvalue())
    write_json_atomic(out / "summary.json", summary)
    for r in rows:
        print(f"{r['group']}/{r['bench']}: median {r['median_s']:.4f} s")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
