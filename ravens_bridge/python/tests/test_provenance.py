"""Atomic result files and the provenance record (ravens_sim.provenance)."""

from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path

import pytest

from ravens_sim import provenance as prov

PROVENANCE_KEYS = ["commit", "command", "hostname", "cpu", "cpu_flags", "cores", "torch_threads",
                   "device", "utc"]


def _leftovers(directory: Path) -> list[str]:
    """Hidden (temporary) files in a directory."""
    return sorted(f for f in os.listdir(directory) if f.startswith("."))


def _failing(message: str):
    """A stand-in for an os function that raises OSError(message)."""
    def fail(*args, **kwargs):
        raise OSError(message)
    return fail


def test_write_atomic_writes_bytes_and_str_and_creates_parents(tmp_path):
    target = tmp_path / "a" / "b" / "out.bin"
    assert prov.write_atomic(target, b"\x00\xffraw") == target
    assert target.read_bytes() == b"\x00\xffraw"
    prov.write_atomic(str(target), "caf\u00e9\n")
    assert target.read_bytes() == "caf\u00e9\n".encode()
    assert target.stat().st_mode & 0o777 == prov.FILE_MODE
    assert _leftovers(target.parent) == []


@pytest.mark.parametrize("failing", ["fsync", "replace"])
def test_failed_write_keeps_the_old_file_and_removes_the_temporary(tmp_path, monkeypatch, failing):
    target = tmp_path / "report.json"
    target.write_text("old")
    monkeypatch.setattr(prov.os, failing, _failing(f"simulated {failing} failure"))
    with pytest.raises(OSError, match=f"simulated {failing}"):
        prov.write_atomic(target, "new content that must not appear")
    assert target.read_text() == "old"
    assert _leftovers(tmp_path) == []


def test_failed_first_write_leaves_no_file(tmp_path, monkeypatch):
    monkeypatch.setattr(prov.os, "replace", _failing("disk full"))
    with pytest.raises(OSError, match="disk full"):
        prov.write_atomic(tmp_path / "new.txt", "x")
    assert os.listdir(tmp_path) == []


def test_write_atomic_rejects_other_types_without_touching_the_directory(tmp_path):
    with pytest.raises(TypeError, match="needs bytes or str, got dict"):
        prov.write_atomic(tmp_path / "x.json", {"a": 1})
    assert os.listdir(tmp_path) == []


def test_write_json_atomic_is_indented_with_a_trailing_newline(tmp_path):
    path = prov.write_json_atomic(tmp_path / "r.json", {"b": [1, 2], "a": None})
    text = path.read_text()
    assert text == json.dumps({"b": [1, 2], "a": None}, indent=2) + "\n"
    with pytest.raises(TypeError):
        prov.write_json_atomic(path, {"bad": object()})
    assert path.read_text() == text and _leftovers(tmp_path) == []


def test_provenance_has_exactly_the_documented_keys(monkeypatch):
    monkeypatch.setattr(sys, "argv", ["prog.py", "--flag"])
    record = prov.provenance(device="cuda:0 (H100)", torch_threads=3)
    assert list(record) == PROVENANCE_KEYS
    assert record["command"] == f"{Path(sys.executable).name} prog.py --flag"
    assert record["device"] == "cuda:0 (H100)" and record["torch_threads"] == 3
    assert record["cores"] == os.cpu_count()
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", record["utc"])
    assert record["cpu_flags"] == sorted(record["cpu_flags"])
    assert json.loads(json.dumps(record)) == record
    defaults = prov.provenance(command="make bench")
    assert defaults["command"] == "make bench"
    assert defaults["device"] == "cpu" and defaults["torch_threads"] is None


@pytest.mark.parametrize(
    ("head", "status", "expected"),
    [("abc123", "", "abc123"), ("abc123", " M cli/src/main.rs", "abc123-dirty"),
     ("abc123", None, "abc123"), (None, " M x", "unknown")],
)
def test_commit_is_marked_dirty_only_with_tracked_changes(monkeypatch, head, status, expected):
    calls = []

    def fake_git(*args):
        calls.append(args)
        return head if args == ("rev-parse", "HEAD") else status

    monkeypatch.setattr(prov, "_git", fake_git)
    assert prov.commit() == expected
    assert prov.provenance(command="c")["commit"] == expected
    if head:
        assert ("status", "--porcelain", "--untracked-files=no") in calls


def test_commit_of_this_checkout_is_a_sha_with_optional_dirty_suffix():
    assert re.fullmatch(r"[0-9a-f]{40}(-dirty)?|unknown", prov.commit())


def test_cpu_model_and_all_flags_of_the_first_processor_come_from_cpuinfo(tmp_path):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nmodel name\t: Test CPU @ 2GHz\n"
                       "flags\t\t: fpu sse2 fma avx2 avx512f amx_tile avx512_bf16 avx512bw\n\n"
                       "processor\t: 1\nmodel name\t: Other\nflags\t\t: fpu\n")
    assert prov.cpu_model_and_flags(cpuinfo) == (
        "Test CPU @ 2GHz",
        ["amx_tile", "avx2", "avx512_bf16", "avx512bw", "avx512f", "fma", "fpu", "sse2"])
    assert prov.cpu_model_and_flags(tmp_path / "missing") == ("unknown", [])


def test_steal_is_the_stolen_share_of_the_ticks_between_two_readings(tmp_path):
    stat = tmp_path / "stat"
    stat.write_text("cpu  100 0 50 800 10 0 5 35 0 0\ncpu0 50 0 25 400 5 0 2 18 0 0\n")
    before = prov.cpu_times(stat)
    assert before == (1000, 35)
    stat.write_text("cpu  160 0 60 830 10 0 5 135 0 0\n")
    # 200 ticks passed, 100 of them stolen.
    assert prov.steal_fraction(before, prov.cpu_times(stat)) == 0.5
    assert prov.steal_fraction(before, before) is None
    assert prov.steal_fraction(None, before) is None
    stat.write_text("cpu0 1 2 3\n")
    assert prov.cpu_times(stat) is None
    assert prov.cpu_times(tmp_path / "absent") is None


def test_source_digest_follows_every_source_file_and_ignores_bytecode(tmp_path):
    import shutil

    package = tmp_path / "ravens_sim"
    shutil.copytree(Path(prov.__file__).parent, package,
                    ignore=shutil.ignore_patterns("__pycache__"))
    original = prov.source_digest()
    assert prov.source_digest(package) == original, "a copy of the source is the same source"
    (package / "tasks" / "__pycache__").mkdir(exist_ok=True)
    (package / "tasks" / "__pycache__" / "base.cpython-311.pyc").write_bytes(b"\0bytecode")
    assert prov.source_digest(package) == original, "bytecode is not source"
    with open(package / "tasks" / "base.py", "a") as f:
        f.write("# an edit\n")
    edited = prov.source_digest(package)
    assert edited != original
    (package / "extra.py").write_text("X = 1\n")
    assert prov.source_digest(package) not in (original, edited), "a new module counts"
    (package / "extra.py").rename(package / "tasks" / "extra.py")
    assert prov.source_digest(package) not in (original, edited), "so does where it is"
