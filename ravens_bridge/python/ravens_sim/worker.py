"""Simulator worker process for the Rust bridge (`ravens_bridge` crate).

`python -m ravens_sim worker` serves one `Environment` over its standard
streams. Every message in either direction is one frame:

    u32 little-endian N | N bytes of UTF-8 JSON header | array payloads

The header's optional "arrays" list describes the payloads that follow it, in
order: {"name": str, "dtype": "u8" | "f32" | "f64", "shape": [int, ...]},
each stored C-contiguous and little-endian. Requests carry no arrays.

Requests (header "op"):

* {"op": "hello"}: replies with the protocol version, the worker's pid and
  the benchmark constants that the Rust side also uses, so that it can check
  its own against them (`hello_reply`):

      {"ok": true, "protocol": 4, "pid": int,
       "source_digest": str,                       `provenance.source_digest()`
       "package": str,                             the directory this package runs from
       "tasks": [str, ...],                        sorted names of `tasks.TASKS`
       "workspace": {"bounds": [[x0, x1], [y0, y1], [z0, z1]],  AGENT_BOUNDS
                     "pixel_size": float,                        PIXEL_SIZE
                     "heightmap_shape": [rows, cols]},           HEIGHTMAP_SHAPE
       "cameras": [{"name": str, "image_size": [h, w],
                    "intrinsics": [fx, fy, cx, cy], "position": [x, y, z],
                    "rotation": [qx, qy, qz, qw], "zrange": [near, far]},
                   ...]}                           AGENT_CAMERAS: front, left, right

  Floats are the constants' float64 values (JSON round-trips them exactly). The bridge
  refuses a worker whose source digest is not the one it was built with.
* {"op": "reset", "task": str, "seed": int}: starts an episode; replies with a
  step result.
* {"op": "step", "action": {"pose0": [[x, y, z], [qx, qy, qz, qw]],
  "pose1": [...]} | null, "observe": "always" | "unless-done" | "never"}: one
  primitive; replies with a step result. "observe" (default "always") says
  whether the agent cameras are rendered after it: a policy needs no image of
  the state an episode ends in, while a demonstration records it.
* {"op": "oracle"}: the scripted demonstrator's next action for the current
  state: {"ok": true, "action": {...} | null} (null = the oracle gives up).
* {"op": "close"}: replies {"ok": true} and exits.

A step result is {"ok": true, "reward": float, "done": bool,
"timed_out": bool, "info": {"<body id>": {"position", "orientation",
"dimensions"}}, "max_steps": int} with two arrays, "color" uint8
(3, 480, 640, 3) and "depth" float32 (3, 480, 640) (docs/benchmark.md §2.7),
unless the step was not to be observed: then it has no arrays.

A step result's values are checked before it is sent (`check_step_values`): a NaN or a
negative depth, a reward outside [0, 1], is an error reply, never an observation.

Any exception while serving a request is reported, and the worker carries on:
{"ok": false, "error": {"type": "KeyError", "message": str, "traceback": str}}.

PyBullet and other C code print to file descriptor 1, so the worker moves the
protocol stream to a private duplicate of it and points fd 1 at stderr before
anything else runs.
"""

from __future__ import annotations

import json
import os
import struct
import sys
import traceback
from typing import Any, BinaryIO

import numpy as np

from .constants import AGENT_BOUNDS, AGENT_CAMERAS, HEIGHTMAP_SHAPE, PIXEL_SIZE
from .provenance import PACKAGE_DIR, source_digest
from .tasks import TASKS

#: Version 2 added the constants to the hello reply, version 3 the step's "observe",
#: version 4 the hello's source digest and package directory.
PROTOCOL_VERSION = 4
#: The values of a step request's "observe" (`Environment.step`).
OBSERVE = ("always", "unless-done", "never")
DTYPES = {"u8": np.uint8, "f32": np.float32, "f64": np.float64}
#: Rounding allowed beyond a step reward's [-1, 1] (the Rust side's `REWARD_SLACK` too).
REWARD_SLACK = 1e-9


class ProtocolError(Exception):
    """A frame could not be read (truncated stream or bad header)."""


def read_frame(stream: BinaryIO) -> dict[str, Any] | None:
    """Read one frame's header (requests carry no arrays).

    Args:
        stream: binary input.

    Returns:
        The decoded header, or None at a clean end of stream.

    Raises:
        ProtocolError: on a truncated frame or a header that is not a JSON object.
    """
    prefix = stream.read(4)
    if not prefix:
        return None
    if len(prefix) < 4:
        raise ProtocolError("truncated frame length")
    (length,) = struct.unpack("<I", prefix)
    body = stream.read(length)
    if len(body) < length:
        raise ProtocolError(f"truncated frame: expected {length} header bytes, got {len(body)}")
    try:
        header = json.loads(body.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ProtocolError(f"frame header is not JSON: {err}") from err
    if not isinstance(header, dict):
        raise ProtocolError("frame header must be a JSON object")
    return header


def write_frame(stream: BinaryIO, header: dict[str, Any],
                arrays: dict[str, np.ndarray] | None = None) -> None:
    """Write one frame: the header with an "arrays" description, then the payloads.

    Args:
        stream: binary output.
        header: JSON-serialisable header.
        arrays: named arrays (dtype one of `DTYPES`) to append.
    """
    payloads = []
    if arrays:
        header = dict(header, arrays=[])
        for name, array in arrays.items():
            code = next(k for k, v in DTYPES.items() if np.dtype(v) == array.dtype)
            header["arrays"].append({"name": name, "dtype": code, "shape": list(array.shape)})
            payloads.append(np.ascontiguousarray(array).astype(array.dtype.newbyteorder("<"),
                                                               copy=False))
    body = json.dumps(header).encode("utf-8")
    stream.write(struct.pack("<I", len(body)))
    stream.write(body)
    for payload in payloads:
        stream.write(memoryview(payload).cast("B"))
    stream.flush()


def _info_json(info: dict) -> dict[str, dict[str, list[float]]]:
    """The info dict (docs/benchmark.md §2.8) as plain JSON."""
    return {str(body): {"position": [float(v) for v in pos],
                        "orientation": [float(v) for v in quat],
                        "dimensions": [float(v) for v in dims]}
            for body, (pos, quat, dims) in info.items()}


def _action_json(action: dict | None) -> dict | None:
    """An oracle action as plain JSON: {"pose0": [[3], [4]], "pose1": [[3], [4]]}."""
    if action is None:
        return None
    return {key: [[float(v) for v in action[key][0]], [float(v) for v in action[key][1]]]
            for key in ("pose0", "pose1")}


def hello_reply() -> dict[str, Any]:
    """The reply to {"op": "hello"} (see the module doc): version, pid, source and constants.

    Returns:
        {"ok", "protocol", "pid", "source_digest", "package", "tasks", "workspace",
        "cameras"} as plain JSON values.
    """
    return {
        "ok": True,
        "protocol": PROTOCOL_VERSION,
        "pid": os.getpid(),
        "source_digest": source_digest(),
        "package": str(PACKAGE_DIR),
        "tasks": sorted(TASKS),
        "workspace": {
            "bounds": [[float(lo), float(hi)] for lo, hi in AGENT_BOUNDS],
            "pixel_size": float(PIXEL_SIZE),
            "heightmap_shape": [int(n) for n in HEIGHTMAP_SHAPE],
        },
        "cameras": [
            {"name": cam.name,
             "image_size": [int(n) for n in cam.image_size],
             "intrinsics": [float(v) for v in cam.intrinsics],
             "position": [float(v) for v in cam.position],
             "rotation": [float(v) for v in cam.rotation],
             "zrange": [float(v) for v in cam.zrange]}
            for cam in AGENT_CAMERAS
        ],
    }


def check_step_values(reward: float, obs: dict | None) -> None:
    """Refuse a step result whose values cannot be right, before it is sent.

    The reward must be finite and in [-1, 1] (a delta of the episode's progress, which
    lies in [0, 1], so it can be negative; docs/benchmark.md §7.3), with `REWARD_SLACK` for
    rounding; the observation's depth images finite and
    non-negative (metres along the camera axis), its colours uint8 of the documented shapes.
    The Rust side names the task and seed of the episode in the error it reports.

    Args:
        reward: the step's reward.
        obs: the observation ({"color", "depth"}) or None.

    Raises:
        ValueError: naming the array and the first offending element.
    """
    if not (np.isfinite(reward) and abs(reward) <= 1.0 + REWARD_SLACK):
        raise ValueError(f"simulator step: reward {reward} is not finite and in [-1, 1]")
    if obs is None:
        return
    color, depth = obs["color"], obs["depth"]
    if color.dtype != np.uint8 or color.shape != (3, 480, 640, 3):
        raise ValueError(f"simulator observation: color is {color.dtype} {color.shape}, "
                         "expected uint8 (3, 480, 640, 3)")
    if depth.shape != (3, 480, 640):
        raise ValueError(f"simulator observation: depth has shape {depth.shape}, "
                         "expected (3, 480, 640)")
    bad = ~np.isfinite(depth) | (depth < 0)
    if bad.any():
        camera, row, col = (int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"simulator observation: depth holds {int(bad.sum())} non-finite or "
                         f"negative values, the first {depth[camera, row, col]} at camera "
                         f"{camera}, row {row}, col {col}")


class Server:
    """Dispatches requests to one `Environment`."""

    def __init__(self, env) -> None:
        self.env = env

    def _step_reply(self, result: dict) -> tuple[dict, dict[str, np.ndarray] | None]:
        header = {"ok": True, "reward": float(result["reward"]), "done": bool(result["done"]),
                  "timed_out": bool(result["timed_out"]), "info": _info_json(result["info"]),
                  "max_steps": int(self.env.task.max_steps)}
        obs = result["obs"]
        check_step_values(header["reward"], obs)
        if obs is None:
            return header, None
        return header, {"color": obs["color"], "depth": obs["depth"]}

    def handle(self, request: dict) -> tuple[dict, dict[str, np.ndarray] | None]:
        """Serve one request.

        Args:
            request: a decoded request header.

        Returns:
            (reply header, reply arrays or None).

        Raises:
            ValueError: for an unknown op or missing fields; anything the environment raises.
        """
        op = request.get("op")
        if op == "hello":
            return hello_reply(), None
        if op == "reset":
            for key in ("task", "seed"):
                if key not in request:
                    raise ValueError(f"reset needs {key!r}")
            return self._step_reply(self.env.reset(request["task"], int(request["seed"])))
        if op == "step":
            if "action" not in request:
                raise ValueError("step needs 'action' (an action object or null)")
            observe = request.get("observe", "always")
            if observe not in OBSERVE:
                raise ValueError(f"step's 'observe' must be one of {', '.join(OBSERVE)}; "
                                 f"got {observe!r}")
            return self._step_reply(self.env.step(request["action"], observe=observe))
        if op == "oracle":
            if self.env.task is None:
                raise RuntimeError("call reset before oracle")
            return {"ok": True, "action": _action_json(self.env.task.oracle(self.env))}, None
        raise ValueError(f"unknown op {op!r}; valid: hello, reset, step, oracle, close")


def serve(assets_root: str | None = None, renderer: str = "tiny") -> int:
    """Run the worker loop on the process's standard streams until "close" or end of input.

    Args:
        assets_root: asset cache directory (default: the package's default cache).
        renderer: "tiny" or "egl".

    Returns:
        Process exit code.
    """
    sys.stdout.flush()
    protocol_out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    protocol_in = sys.stdin.buffer

    from .env import Environment

    with Environment(assets_root=assets_root, renderer=renderer) as env:
        server = Server(env)
        while True:
            try:
                request = read_frame(protocol_in)
            except ProtocolError as err:
                print(f"ravens_sim worker: {err}", file=sys.stderr)
                return 2
            if request is None:
                return 0
            if request.get("op") == "close":
                write_frame(protocol_out, {"ok": True})
                return 0
            try:
                header, arrays = server.handle(request)
            except Exception as err:  # noqa: BLE001 - every failure is reported to the caller
                header = {"ok": False, "error": {"type": type(err).__name__, "message": str(err),
                                                 "traceback": traceback.format_exc()}}
                arrays = None
            write_frame(protocol_out, header, arrays)
