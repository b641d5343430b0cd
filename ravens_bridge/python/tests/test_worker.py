"""The worker protocol of `python -m ravens_sim worker` (ravens_sim.worker) and the
resumable oracle report of `python -m ravens_sim oracle`."""

from __future__ import annotations

import io
import json
import math
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ravens_sim import __main__ as cli
from ravens_sim import worker as worker_module
from ravens_sim.constants import AGENT_BOUNDS, AGENT_CAMERAS, HEIGHTMAP_SHAPE, PIXEL_SIZE
from ravens_sim.provenance import source_digest
from ravens_sim.tasks import TASKS
from ravens_sim.worker import (
    DTYPES,
    PROTOCOL_VERSION,
    ProtocolError,
    Server,
    check_step_values,
    hello_reply,
    read_frame,
    write_frame,
)


def _request(proc, header):
    body = json.dumps(header).encode()
    proc.stdin.write(struct.pack("<I", len(body)) + body)
    proc.stdin.flush()
    (length,) = struct.unpack("<I", proc.stdout.read(4))
    reply = json.loads(proc.stdout.read(length))
    arrays = {}
    for spec in reply.get("arrays", []):
        dtype = np.dtype(DTYPES[spec["dtype"]]).newbyteorder("<")
        count = math.prod(spec["shape"])
        arrays[spec["name"]] = np.frombuffer(proc.stdout.read(count * dtype.itemsize),
                                             dtype).reshape(spec["shape"])
    return reply, arrays


def test_frame_round_trip_keeps_header_and_arrays():
    buf = io.BytesIO()
    depth = np.arange(6, dtype=np.float32).reshape(2, 3)
    write_frame(buf, {"ok": True, "x": 1}, {"depth": depth})
    buf.seek(0)
    header = read_frame(buf)
    assert header["x"] == 1
    assert header["arrays"] == [{"name": "depth", "dtype": "f32", "shape": [2, 3]}]
    assert np.array_equal(np.frombuffer(buf.read(), "<f4").reshape(2, 3), depth)


def test_step_values_that_cannot_be_right_are_refused_naming_the_element():
    color = np.zeros((3, 480, 640, 3), np.uint8)
    depth = np.ones((3, 480, 640), np.float32)
    check_step_values(-0.25, {"color": color, "depth": depth})  # a delta reward may be negative
    check_step_values(1.0, None)
    bad = depth.copy()
    bad[1, 7, 9] = np.nan
    with pytest.raises(ValueError, match=r"depth holds 1 non-finite .* nan at camera 1, row 7, col 9"):
        check_step_values(0.0, {"color": color, "depth": bad})
    bad[1, 7, 9] = -0.5
    with pytest.raises(ValueError, match=r"negative values, the first -0.5 at camera 1"):
        check_step_values(0.0, {"color": color, "depth": bad})
    with pytest.raises(ValueError, match=r"reward nan"):
        check_step_values(float("nan"), None)
    with pytest.raises(ValueError, match=r"reward 1.5"):
        check_step_values(1.5, None)
    with pytest.raises(ValueError, match=r"color is float32"):
        check_step_values(0.0, {"color": color.astype(np.float32), "depth": depth})


def test_truncated_frame_is_a_protocol_error():
    with pytest.raises(ProtocolError, match="truncated"):
        read_frame(io.BytesIO(struct.pack("<I", 10) + b"{}"))
    assert read_frame(io.BytesIO(b"")) is None


def test_hello_reply_carries_the_shared_constants_exactly():
    reply, arrays = Server(env=None).handle({"op": "hello"})
    assert arrays is None
    assert list(reply) == ["ok", "protocol", "pid", "source_digest", "package", "tasks",
                           "workspace", "cameras"]
    assert reply["ok"] is True and reply["protocol"] == PROTOCOL_VERSION == 4
    assert reply["source_digest"] == source_digest()
    assert Path(reply["package"]) / "worker.py" == Path(worker_module.__file__).resolve()
    assert reply["tasks"] == sorted(TASKS) and len(reply["tasks"]) == 10
    assert reply["workspace"] == {"bounds": AGENT_BOUNDS.tolist(), "pixel_size": PIXEL_SIZE,
                                  "heightmap_shape": list(HEIGHTMAP_SHAPE)}
    assert [c["name"] for c in reply["cameras"]] == ["front", "left", "right"]
    for cam, const in zip(reply["cameras"], AGENT_CAMERAS, strict=True):
        assert list(cam) == ["name", "image_size", "intrinsics", "position", "rotation", "zrange"]
        assert cam == {"name": const.name, "image_size": list(const.image_size),
                       "intrinsics": list(const.intrinsics), "position": list(const.position),
                       "rotation": list(const.rotation), "zrange": list(const.zrange)}
    # Plain Python floats and ints (no numpy scalars), which JSON round-trips bit for bit.
    workspace, cameras = reply["workspace"], reply["cameras"]
    floats = [v for bound in workspace["bounds"] for v in bound] + [workspace["pixel_size"]] + [
        v for cam in cameras for key in ("intrinsics", "position", "rotation", "zrange")
        for v in cam[key]]
    ints = workspace["heightmap_shape"] + [n for cam in cameras for n in cam["image_size"]]
    assert {type(v) for v in floats} == {float} and {type(n) for n in ints} == {int}
    assert json.loads(json.dumps(reply)) == reply


def test_worker_serves_an_oracle_episode_and_reports_errors(assets_root):
    proc = subprocess.Popen([sys.executable, "-m", "ravens_sim", "worker", "--assets", assets_root],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    try:
        hello, _ = _request(proc, {"op": "hello"})
        assert hello == {**hello_reply(), "pid": proc.pid}
        reset, arrays = _request(proc, {"op": "reset", "task": "block-insertion", "seed": 1})
        assert reset["ok"] and reset["reward"] == 0.0 and not reset["done"]
        assert reset["max_steps"] == 3
        assert arrays["color"].shape == (3, 480, 640, 3) and arrays["color"].dtype == np.uint8
        assert arrays["depth"].shape == (3, 480, 640) and arrays["depth"].dtype == np.float32
        assert len(reset["info"]) == 2  # the fixture and the block
        oracle, _ = _request(proc, {"op": "oracle"})
        assert len(oracle["action"]["pose0"][0]) == 3 and len(oracle["action"]["pose1"][1]) == 4
        step, arrays = _request(proc, {"op": "step", "action": oracle["action"]})
        assert step["ok"] and step["reward"] == pytest.approx(1.0) and step["done"]
        assert arrays["color"].shape == (3, 480, 640, 3), "observe defaults to always"
        bad_observe, _ = _request(proc, {"op": "step", "action": None, "observe": "maybe"})
        assert bad_observe["error"]["type"] == "ValueError"
        assert "unless-done" in bad_observe["error"]["message"]
        # A policy's step: images while the episode goes on, none once it has ended.
        _request(proc, {"op": "reset", "task": "block-insertion", "seed": 1})
        going, arrays = _request(proc, {"op": "step", "action": None, "observe": "unless-done"})
        assert not going["done"] and arrays["depth"].shape == (3, 480, 640)
        blind, arrays = _request(proc, {"op": "step", "action": None, "observe": "never"})
        assert blind["ok"] and "arrays" not in blind and arrays == {}
        oracle, _ = _request(proc, {"op": "oracle"})
        last, arrays = _request(proc, {"op": "step", "action": oracle["action"],
                                       "observe": "unless-done"})
        assert last["done"] and last["reward"] == step["reward"] and arrays == {}
        bad, _ = _request(proc, {"op": "reset", "task": "no-such-task", "seed": 1})
        assert not bad["ok"] and bad["error"]["type"] == "KeyError"
        assert "no-such-task" in bad["error"]["message"]
        unknown, _ = _request(proc, {"op": "fly"})
        assert unknown["error"]["type"] == "ValueError"
        closed, _ = _request(proc, {"op": "close"})
        assert closed == {"ok": True}
        assert proc.wait(timeout=10) == 0
    finally:
        proc.kill()


def test_oracle_report_is_written_per_episode_and_resumes(tmp_path, assets_root, capsys):
    out = tmp_path / "report.json"
    base = ["oracle", "--task", "block-insertion", "--no-obs", "--assets", assets_root,
            "--json", str(out)]
    assert cli.main([*base, "--n", "1"]) == 0
    first = json.loads(out.read_text())
    assert first["complete"] and [e["seed"] for e in first["episodes"]] == [1]
    assert list(first) == ["provenance", "scale", "complete", "summary", "episodes"]
    assert first["provenance"]["command"].endswith(" -m ravens_sim " + " ".join([*base, "--n", "1"]))
    assert cli.main([*base, "--n", "2", "--resume"]) == 0
    assert "resuming after 1 finished episodes" in capsys.readouterr().out
    second = json.loads(out.read_text())
    assert [e["seed"] for e in second["episodes"]] == [1, 3]
    assert second["episodes"][0] == first["episodes"][0]
    assert second["summary"]["episodes"] == 2 and second["complete"]
    assert not list(tmp_path.glob(".*.tmp"))
