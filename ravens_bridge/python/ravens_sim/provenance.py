"""Atomic result files and their provenance, for the package and `scripts/*.py`.

Every file that records a result (an oracle report, a benchmark summary, a
cached asset) is written with `write_atomic`: a reader, a concurrent writer
or an interrupted run never sees a partial file.

`provenance()` says where a result came from. Its keys are those of the Rust
side's `Provenance` struct (`runner/src/provenance.rs`; the `tptf` binary adds
`build_commit`, the commit it was built from), so that every result file in
`results/` carries the same record:

    commit         `git rev-parse HEAD` of the repository holding this package,
                   with "-dirty" when tracked files have uncommitted changes;
                   "unknown" when git fails
    command        the command line that produced the result
    hostname       host name
    cpu            CPU model name from /proc/cpuinfo ("unknown" elsewhere)
    cpu_flags      every flag of /proc/cpuinfo, sorted ([] if unknown): the ISA the kernels chose from
    cores          logical cores (os.cpu_count())
    torch_threads  libtorch intra-op threads, or None where torch is not used
    device         "cpu" or "cuda:N (name)"
    utc            UTC time, RFC 3339 to the second, e.g. 2026-12-15T08:00:00Z
"""

from __future__ import annotations

import datetime
import hashlib
import json
import os
import socket
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

#: Where Linux describes the CPU.
CPUINFO = Path("/proc/cpuinfo")
#: Where Linux counts the machine's CPU time.
PROC_STAT = Path("/proc/stat")
#: Permissions of a file made by `write_atomic` (mkstemp would leave 0600).
FILE_MODE = 0o644

#: The directory this package runs from.
PACKAGE_DIR = Path(__file__).resolve().parent


def write_atomic(path: str | os.PathLike, data: bytes | str) -> Path:
    """Write `data` to `path` so that `path` never holds a partial file.

    The data goes to a uniquely named hidden temporary file in the same
    directory (`.<name>.<random>.tmp`), is flushed and fsynced, and the
    temporary file is renamed onto `path` with `os.replace`. Concurrent
    writers of the same path each rename a complete file; the last one wins.

    Args:
        path: destination; missing parent directories are created.
        data: the content; a str is encoded as UTF-8.

    Returns:
        The destination as a `Path`.

    Raises:
        TypeError: if `data` is neither bytes-like nor str.
        OSError: if the file cannot be written; `path` then keeps its old
            content (or stays absent) and the temporary file is removed.
    """
    path = Path(path)
    if isinstance(data, str):
        data = data.encode("utf-8")
    elif not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError(f"write_atomic({str(path)!r}) needs bytes or str, got {type(data).__name__}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fchmod(handle.fileno(), FILE_MODE)
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def write_json_atomic(path: str | os.PathLike, obj: Any) -> Path:
    """Write `obj` as indented JSON with a trailing newline through `write_atomic`.

    Args:
        path: destination.
        obj: a JSON-serialisable object.

    Returns:
        The destination as a `Path`.

    Raises:
        TypeError: if `obj` is not JSON-serialisable (nothing is written then).
    """
    return write_atomic(path, json.dumps(obj, indent=2) + "\n")


def _git(*args: str) -> str | None:
    """Stripped stdout of `git ARGS` run in this package's directory, or None if git fails."""
    try:
        done = subprocess.run(["git", *args], cwd=PACKAGE_DIR, capture_output=True, text=True,
                              check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    return done.stdout.strip()


def commit() -> str:
    """The commit of the repository holding this package.

    Returns:
        `git rev-parse HEAD`, with "-dirty" appended when
        `git status --porcelain --untracked-files=no` lists changes;
        "unknown" when git or the repository is missing.
    """
    head = _git("rev-parse", "HEAD")
    if not head:
        return "unknown"
    return f"{head}-dirty" if _git("status", "--porcelain", "--untracked-files=no") else head


def source_digest(package_dir: Path = PACKAGE_DIR) -> str:
    """SHA-256 of a package's Python source: which simulator code a worker runs.

    The Rust bridge's build script computes the same digest of the tree it is built from
    (`ravens_bridge/build.rs`) and refuses a worker whose digest differs, so a binary never
    drives another version of the simulator unnoticed.

    Args:
        package_dir: the package directory (default: this package's).

    Returns:
        The hex SHA-256 of the lines `PATH` and `SHA-256 of the file, in hex` for every
        `*.py` file below `package_dir` (none inside `__pycache__`), PATH relative to
        `package_dir` with "/" separators, in the sorted order of PATH.
    """
    paths = sorted(f.relative_to(package_dir).as_posix() for f in package_dir.rglob("*.py")
                   if "__pycache__" not in f.parts)
    digest = hashlib.sha256()
    for path in paths:
        content = hashlib.sha256((package_dir / path).read_bytes()).hexdigest()
        digest.update(f"{path}\n{content}\n".encode())
    return digest.hexdigest()


def cpu_model_and_flags(cpuinfo: Path = CPUINFO) -> tuple[str, list[str]]:
    """The CPU's model name and all its flags.

    Args:
        cpuinfo: a file in the format of /proc/cpuinfo (the first processor's
            "model name" and "flags" lines are read).

    Returns:
        (model name or "unknown", sorted list of flags; [] when unknown).
    """
    try:
        lines = cpuinfo.read_text().splitlines()
    except OSError:
        return "unknown", []
    model, flags = "unknown", []
    for line in lines:
        key, _, value = line.partition(":")
        key = key.strip()
        if key == "model name" and model == "unknown":
            model = value.strip()
        elif key == "flags" and not flags:
            present = set(value.split())
            flags = sorted(present)
    return model, flags


def cpu_times(stat: Path = PROC_STAT) -> tuple[int, int] | None:
    """The machine's CPU time so far, summed over its cores, in clock ticks.

    The `cpu` line of /proc/stat, as the Rust side's `CpuTimes` reads it: on a
    shared VM the hypervisor's "steal" slows every wall-time measurement without
    showing in the process's own counters.

    Returns:
        (all ticks: user, nice, system, idle, iowait, irq, softirq, steal;
        the stolen ones), or None where the file cannot be read or parsed.
    """
    try:
        line = next(row for row in stat.read_text().splitlines() if row.split()[:1] == ["cpu"])
        ticks = [int(t) for t in line.split()[1:9]]
    except (OSError, StopIteration, ValueError):
        return None
    return (sum(ticks), ticks[7]) if len(ticks) == 8 else None


def steal_fraction(before: tuple[int, int] | None,
                   after: tuple[int, int] | None) -> float | None:
    """The share (0 to 1) of the machine's time stolen between two `cpu_times()`.

    None when either is unknown or no tick passed.
    """
    if before is None or after is None or after[0] <= before[0]:
        return None
    return (after[1] - before[1]) / (after[0] - before[0])


def utc_now() -> str:
    """The current UTC time, RFC 3339 to the second (e.g. 2026-12-15T08:00:00Z)."""
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def provenance(command: str | None = None, device: str = "cpu",
               torch_threads: int | None = None) -> dict[str, Any]:
    """Where a result comes from (the keys of the module doc, in that order).

    Args:
        command: the command line that produced the result; default this
            process's `<python> <argv...>`.
        device: "cpu" or "cuda:N (name)".
        torch_threads: libtorch intra-op threads, None where torch is not used.

    Returns:
        A JSON-serialisable dict: commit, command, hostname, cpu, cpu_flags,
        cores, torch_threads, device, utc.
    """
    if command is None:
        command = " ".join([Path(sys.executable).name, *sys.argv])
    cpu, cpu_flags = cpu_model_and_flags()
    return {
        "commit": commit(),
        "command": command,
        "hostname": socket.gethostname(),
        "cpu": cpu,
        "cpu_flags": cpu_flags,
        "cores": os.cpu_count(),
        "torch_threads": torch_threads,
        "device": device,
        "utc": utc_now(),
    }
