"""Command line: run the scripted oracle (docs/benchmark.md §7.6) and report or dump what it does.

    python -m ravens_sim run --task T --seed S --out DIR [--renderer tiny|egl]
        One episode; writes PNGs of the three agent cameras and the fused
        colour/height maps (docs/benchmark.md §4.2) after every step, prints step rewards.

    python -m ravens_sim oracle --task T --split test --n N --json OUT
        N episodes on the split's seeds (train even, test odd; docs/benchmark.md §14);
        writes success rate, mean total reward, mean steps and the wall time
        per episode split into physics, IK, agent-camera and oracle renders,
        under the command's provenance (commit at its start, machine; see
        ravens_sim.provenance). The report is rewritten atomically after
        every episode; --resume continues it.

    python -m ravens_sim digest --tasks T,...|all --seeds 1,3 --json OUT
        SHA-256 digests of every part of every step of the oracle's episodes
        (ravens_sim.digest): what tests/test_digest.py replays to show that a
        change of the simulator changed no episode.

    python -m ravens_sim worker [--renderer tiny|egl]
        Serves one environment over stdin/stdout for the Rust bridge
        (framed JSON + arrays; see ravens_sim.worker).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from .constants import AGENT_BOUNDS
from .digest import episode_digests
from .env import RENDERERS, Environment
from .heightmap import fuse
from .png import depth_to_uint8, write_png
from .provenance import provenance, write_json_atomic
from .tasks import TASKS, seeds
from .worker import serve

#: Height mapped to white in the height-map PNGs (m): the agent bounds' z-max.
HEIGHT_PNG_MAX = float(AGENT_BOUNDS[2, 1])


def _dump_step(out: Path, index: int, obs: dict) -> None:
    """Write one step's camera views and fused maps as PNGs."""
    for cam, name in enumerate(("front", "left", "right")):
        write_png(out / f"step{index:02d}_{name}_color.png", obs["color"][cam])
        write_png(out / f"step{index:02d}_{name}_depth.png", depth_to_uint8(obs["depth"][cam], 2.0))
    cmap, hmap = fuse(obs["color"], obs["depth"])
    write_png(out / f"step{index:02d}_fused_color.png", cmap)
    write_png(out / f"step{index:02d}_fused_height.png", depth_to_uint8(hmap, HEIGHT_PNG_MAX))


def run_episode(env: Environment, task: str, seed: int, on_step=None) -> dict:
    """Run the oracle for one episode (the collection loop of docs/benchmark.md §10.1).

    Args:
        env: the environment.
        task: task name.
        seed: episode seed.
        on_step: optional callback(step_index, step_result, action) after reset (action
            None) and every step.

    Returns:
        {"seed", "total_reward", "success", "steps", "rewards", "timed_out",
        "physics_steps", "time": {"total", "reset", "physics", "ik",
        "render_agent", "render_oracle", "other"}, "calls": {...}}; "calls"
        counts the timed sections (physics steps, IK solves, renders).
    """
    env.timers.reset()
    env.physics_steps = 0
    start = time.perf_counter()
    result = env.reset(task, seed)
    reset_time = time.perf_counter() - start
    if on_step:
        on_step(0, result, None)
    rewards, timed_out = [], False
    for step in range(env.task.max_steps):
        if result["done"]:
            break
        action = env.task.oracle(env)
        result = env.step(action)
        if action is None:
            break
        rewards.append(result["reward"])
        timed_out |= result["timed_out"]
        if on_step:
            on_step(step + 1, result, action)
    total_time = time.perf_counter() - start
    spent = env.timers.snapshot()
    times = {k: spent.get(k, 0.0) for k in ("physics", "ik", "render_agent", "render_oracle")}
    times["other"] = total_time - sum(times.values())
    times.update(total=total_time, reset=reset_time)
    total = float(np.sum(rewards)) if rewards else 0.0
    return {"seed": seed, "total_reward": total, "success": total > 0.99, "steps": len(rewards),
            "rewards": rewards, "timed_out": timed_out, "physics_steps": env.physics_steps,
            "time": times, "calls": dict(env.timers.counts)}


def cmd_run(args: argparse.Namespace) -> int:
    """`run` sub-command."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with Environment(assets_root=args.assets, renderer=args.renderer) as env:
        def on_step(index, result, _action):
            _dump_step(out, index, result["obs"])
            if index:
                print(f"step {index}: reward {result['reward']:+.4f} done {result['done']}"
                      f"{' TIMEOUT' if result['timed_out'] else ''}")

        ep = run_episode(env, args.task, args.seed, on_step)
    print(f"total reward {ep['total_reward']:.4f} success {ep['success']} steps {ep['steps']} "
          f"wall {ep['time']['total']:.2f} s; images in {out}")
    return 0


def _oracle_report(args: argparse.Namespace, episode_seeds: list[int], episodes: list[dict],
                   origin: dict) -> dict:
    """The `oracle` JSON report over the episodes finished so far.

    Args:
        args: the parsed `oracle` arguments.
        episode_seeds: the seeds of all episodes the command runs.
        episodes: the finished episodes (`run_episode` results), in seed order.
        origin: `provenance()` collected when the command started (its commit
            is the code's commit at that time).

    Returns:
        {"provenance", "scale", "complete", "summary", "episodes"}; "summary"
        is None before the first episode.
    """
    report = {
        "provenance": origin,
        "scale": {"task": args.task, "split": args.split, "episodes": args.n,
                  "seeds": episode_seeds, "renderer": args.renderer,
                  "agent_observations": not args.no_obs},
        "complete": len(episodes) == len(episode_seeds),
        "summary": None,
        "episodes": episodes,
    }
    if episodes:
        keys = episodes[0]["time"].keys()
        report["summary"] = {
            "episodes": len(episodes),
            "success_rate": float(np.mean([e["success"] for e in episodes])),
            "mean_total_reward": float(np.mean([e["total_reward"] for e in episodes])),
            "mean_steps": float(np.mean([e["steps"] for e in episodes])),
            "timeouts": int(sum(e["timed_out"] for e in episodes)),
            "mean_time_per_episode": {k: float(np.mean([e["time"][k] for e in episodes]))
                                      for k in keys},
        }
    return report


def _resumable_episodes(path: Path, args: argparse.Namespace, episode_seeds: list[int]) -> list[dict]:
    """Episodes of an unfinished report at `path` made with the same scale, else []."""
    if not path.exists():
        return []
    try:
        old = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return []
    same = (old.get("scale", {}).get("renderer") == args.renderer
            and old.get("scale", {}).get("agent_observations") == (not args.no_obs)
            and old.get("scale", {}).get("task") == args.task)
    done = old.get("episodes", []) if same else []
    # A report may hold fewer episodes than this command runs (or more, with a smaller --n).
    return [e for e, s in zip(done, episode_seeds, strict=False) if e["seed"] == s]


def cmd_oracle(args: argparse.Namespace) -> int:
    """`oracle` sub-command: writes the report after every episode (atomically), and with
    `--resume` continues an unfinished report of the same task and renderer."""
    episode_seeds = seeds(args.split, args.n)
    origin = provenance(command=args.command_line, device="cpu")
    out = Path(args.json)
    episodes = _resumable_episodes(out, args, episode_seeds) if args.resume else []
    if episodes:
        print(f"resuming after {len(episodes)} finished episodes", flush=True)
    with Environment(assets_root=args.assets, renderer=args.renderer,
                     render_observations=not args.no_obs) as env:
        for seed in episode_seeds[len(episodes):]:
            ep = run_episode(env, args.task, seed)
            episodes.append(ep)
            write_json_atomic(out, _oracle_report(args, episode_seeds, episodes, origin))
            t = ep["time"]
            print(f"seed {seed}: reward {ep['total_reward']:.3f} steps {ep['steps']} "
                  f"wall {t['total']:.2f} s (physics {t['physics']:.2f}, ik {t['ik']:.2f}, "
                  f"agent render {t['render_agent']:.2f}, oracle render {t['render_oracle']:.2f})",
                  flush=True)
    report = _oracle_report(args, episode_seeds, episodes, origin)
    write_json_atomic(out, report)
    print(json.dumps(report["summary"], indent=2))
    return 0


def cmd_digest(args: argparse.Namespace) -> int:
    """`digest` sub-command: the step digests of the oracle's episodes, every task and seed."""
    tasks = sorted(TASKS) if args.tasks == "all" else args.tasks.split(",")
    unknown = sorted(set(tasks) - set(TASKS))
    if unknown:
        raise SystemExit(f"--tasks: unknown task(s) {', '.join(unknown)}; valid: {', '.join(sorted(TASKS))}")
    episode_seeds = [int(s) for s in args.seeds.split(",")]
    report = {"provenance": provenance(command=args.command_line, device="cpu"),
              "renderer": args.renderer, "episodes": []}
    with Environment(assets_root=args.assets, renderer=args.renderer) as env:
        for task in tasks:
            for seed in episode_seeds:
                digests = episode_digests(env, task, seed)
                report["episodes"].append({"task": task, "seed": seed, "digests": digests})
                print(f"{task} seed {seed}: {len(digests)} steps", flush=True)
    write_json_atomic(Path(args.json), report)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Parse arguments and dispatch.

    Args:
        argv: arguments (default: sys.argv[1:]).

    Returns:
        Process exit code.
    """
    parser = argparse.ArgumentParser(prog="python -m ravens_sim", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--task", required=True, choices=sorted(TASKS), help="task name")
    common.add_argument("--renderer", choices=RENDERERS, default="tiny",
                        help="TinyRenderer (CPU, default, as the published data) or EGL")
    common.add_argument("--assets", default=None, help="asset cache directory")
    run = sub.add_parser("run", parents=[common], help="one oracle episode with image dumps")
    run.add_argument("--seed", type=int, required=True, help="episode seed")
    run.add_argument("--out", required=True, help="output directory for PNGs")
    run.set_defaults(func=cmd_run)
    oracle = sub.add_parser("oracle", parents=[common], help="oracle statistics over N episodes")
    oracle.add_argument("--split", choices=("train", "test"), default="test",
                        help="seed split: train = even seeds, test = odd seeds")
    oracle.add_argument("--n", type=int, required=True, help="number of episodes")
    oracle.add_argument("--json", required=True, help="output JSON file")
    oracle.add_argument("--no-obs", action="store_true",
                        help="skip rendering the agent cameras (oracle-only timing)")
    oracle.add_argument("--resume", action="store_true",
                        help="continue an unfinished report at --json (same task and renderer)")
    oracle.set_defaults(func=cmd_oracle)
    digest = sub.add_parser("digest", help="step digests of oracle episodes (ravens_sim.digest)")
    digest.add_argument("--tasks", required=True, help="comma-separated task names, or all")
    digest.add_argument("--seeds", required=True, help="comma-separated episode seeds")
    digest.add_argument("--json", required=True, help="output JSON file")
    digest.add_argument("--renderer", choices=RENDERERS, default="tiny", help="renderer")
    digest.add_argument("--assets", default=None, help="asset cache directory")
    digest.set_defaults(func=cmd_digest)
    worker = sub.add_parser("worker", help="serve an environment to the Rust bridge on stdin/stdout")
    worker.add_argument("--renderer", choices=RENDERERS, default="tiny", help="renderer")
    worker.add_argument("--assets", default=None, help="asset cache directory")
    worker.set_defaults(func=lambda a: serve(assets_root=a.assets, renderer=a.renderer))
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    args.command_line = " ".join([Path(sys.executable).name, "-m", "ravens_sim", *argv])
    if getattr(args, "n", 1) < 1:
        parser.error("--n must be at least 1")
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
