"""How long the generated reference trajectories stay where a standing humanoid can hold the object.

    python -m benchmarks.trajectory_reach                         # paper and ref-impl presets, pace 0.25 and 1
    python -m benchmarks.trajectory_reach --generators paper --paces 0.1 0.25 0.5 1 --json out.json

Draws ``--worlds`` paths per (generator preset, pace) from the object's start on the table (the humanoid's pelvis at
the origin, as in the grasp env's plain start) and reports when each path first leaves the standing reach: farther
than ``--reach`` horizontally from the pelvis, or outside the ``--heights`` band. Past that time a policy must step,
crouch or stretch to follow the path; a policy that follows for about that long is limited by locomotion, not by
holding. No physics: the trajectory generator alone.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def reach_times(generator: str, pace: float, *, worlds: int, start: tuple[float, float, float], reach: float,
                heights: tuple[float, float], seed: int = 1) -> dict:
    """One (preset, pace): the time [s] each of ``worlds`` paths first leaves the standing reach, summarised."""
    import torch

    from omnigrasp.rl.grasp.trajectories import TrajectoryGenerator, generator_trajectory_cfg

    cfg = generator_trajectory_cfg(generator, pace)
    poses = torch.zeros(worlds, 7)
    poses[:, :3] = torch.tensor(start)
    poses[:, 6] = 1.0
    gen = TrajectoryGenerator(worlds, cfg=cfg, seed=seed)
    gen.reset_random(poses)
    steps = round(cfg.episode_length_s * cfg.fps)
    p = gen.positions.numpy()[:, :steps]
    horizontal = np.linalg.norm(p[..., :2], axis=-1)
    far = horizontal > reach
    out = far | (p[..., 2] < heights[0]) | (p[..., 2] > heights[1])

    def first(mask: np.ndarray) -> np.ndarray:
        return np.where(mask.any(1), mask.argmax(1), steps) / cfg.fps

    leave, leave_far = first(out), first(far)
    return {
        "generator": generator,
        "pace": pace,
        "paths": worlds,
        "episode_s": cfg.episode_length_s,
        "leaves_reach_s_median": round(float(np.median(leave)), 2),
        "leaves_reach_s_quartiles": [round(float(q), 2) for q in np.percentile(leave, [25, 75])],
        "leaves_horizontally_s_median": round(float(np.median(leave_far)), 2),
        "share_within_reach_whole_episode": float(np.mean(leave >= cfg.episode_length_s)),
        "farthest_horizontal_m_median": round(float(np.median(horizontal.max(1))), 2),
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--generators", nargs="+", default=["paper", "ref-impl"], help="TRAJECTORY_GENERATORS presets")
    p.add_argument("--paces", nargs="+", type=float, default=[0.25, 1.0])
    p.add_argument("--worlds", type=int, default=512, help="paths per preset and pace")
    p.add_argument("--start", type=float, nargs=3, default=(0.40, 0.0, 0.80), metavar=("X", "Y", "Z"),
                   help="the object's start on the table [m], pelvis at the origin")
    p.add_argument("--reach", type=float, default=0.65, help="horizontal reach from the pelvis [m]")
    p.add_argument("--heights", type=float, nargs=2, default=(0.5, 1.5), metavar=("LOW", "HIGH"),
                   help="heights a standing humanoid holds an object at [m]")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--json", default=None, help="also write the records to this file")
    args = p.parse_args(argv)
    from omnigrasp.warp_setup import quiet_warp

    quiet_warp()
    records = [
        {**reach_times(g, pace, worlds=args.worlds, start=tuple(args.start), reach=args.reach,
                       heights=tuple(args.heights), seed=args.seed),
         "reach_m": args.reach, "heights_m": list(args.heights), "start_m": list(args.start)}
        for g in args.generators for pace in args.paces
    ]
    for r in records:
        print(json.dumps(r))
    if args.json:
        Path(args.json).write_text(json.dumps(records, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
