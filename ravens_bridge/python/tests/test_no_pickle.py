"""No pickle anywhere: the project's Python never unpickles (data files are read with
`allow_pickle=False`), so a malicious or corrupted `.npy`/`.npz` cannot run code."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
SOURCES = [ROOT / "ravens_bridge" / "python", ROOT / "scripts"]


def _python_files() -> list[Path]:
    files = []
    for base in SOURCES:
        files += [p for p in base.rglob("*.py") if ".venv" not in p.parts and p.name != Path(__file__).name]
    return sorted(files)


def test_no_module_imports_pickle_or_loads_arrays_with_pickle_allowed():
    offenders = []
    for path in _python_files():
        text = path.read_text()
        if re.search(r"^\s*(import pickle|from pickle|import cPickle|import dill)", text, re.M):
            offenders.append(f"{path}: imports a pickle module")
        for call in re.finditer(r"\b(?:np|numpy)\.load\((?P<args>[^)]*)\)", text):
            if "allow_pickle=False" not in call.group("args"):
                offenders.append(f"{path}: {call.group(0)} without allow_pickle=False")
        if "allow_pickle=True" in text:
            offenders.append(f"{path}: allow_pickle=True")
    assert not offenders, "\n".join(offenders)


def test_the_scan_sees_the_package_and_the_scripts():
    names = {p.name for p in _python_files()}
    assert {"worker.py", "provenance.py", "diagnosis_summary.py"} <= names
