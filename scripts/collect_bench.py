#!/usr/bin/env python3
"""Collects criterion medians from target/criterion into results/bench/<date>-<host>/.

Usage: scripts/collect_bench.py GROUP [GROUP ...] --command "the bench command that ran"

Writes raw.csv (group, bench, median/mean/low/high in seconds) and summary.json with the
commit, machine and command, so that every number in results/ can be traced to a run.
"""

import argparse
import csv
import io
import datetime
import json
import os
import platform
import socket
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def git(*args):
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout.strip()


def cpu_model():
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor()


def atomic_write(path: Path, text: str):
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("groups", nargs="+", help="criterion benchmark groups to collect")
    ap.add_argument("--command", required=True, help="the command that produced the benches")
    ap.add_argument("--out", type=Path, help="output directory (default results/bench/<date>-<host>)")
    args = ap.parse_args()

    dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    commit = git("rev-parse", "HEAD") + ("-dirty" if dirty else "")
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
                "commit": commit,
            })
    if not rows:
        raise SystemExit("no benchmarks found")
    host = socket.gethostname()
    day = datetime.date.today().isoformat()
    out = args.out or ROOT / "results" / "bench" / f"{day}-{host}"
    summary = {
        "provenance": {
            "commit": commit,
            "command": args.command,
            "hostname": host,
            "cpu": cpu_model(),
            "cores": os.cpu_count(),
            "utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        },
        "scale": "paper input (320x160 observation, crop 64, 36 rotations), batch 1, CPU",
        "benches": rows,
    }
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    atomic_write(out / "raw.csv", buf.getvalue())
    atomic_write(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    for r in rows:
        print(f"{r['group']}/{r['bench']}: median {r['median_s']:.4f} s")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
