"""A random walk through a motion prior's latent space: the humanoid of the grasp scene driven by PULSE-X's decoder
alone, each step's latent drawn from the learned prior (σ_P(s)·ε, :meth:`LatentActionDecoder.prior_sample`), as PULSE
shows its prior. A prior that learned human motion moves the body like a person; one that did not stands still
or falls. Writes a PNG strip of world 0 (and a video with ``--video``) and prints how much the body moved::

    python -m benchmarks.prior_walk --png walk.png                          # the shipped prior, 2-core CPU: ~40 s
    python -m benchmarks.prior_walk --prior checkpoints/prior_distill/prior.pt --png walk.png --json walk.json

The same episode at temperature 0 (the prior's mean only, no sampling) runs beside it, in the same worlds, as the
baseline the sampled walk must move beyond. The episode is one lift-protocol episode of the grasp scene (its object
and table stay; the object is ignored: no termination by distance).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from benchmarks.prior_common import emit_report


def walk_stats(recording) -> dict:
    """How far and how fast the recorded body moved, and whether it stayed up."""
    pos = recording.body_pos  # [T, B, 3]
    root = pos[:, 0]
    local = pos - root[:, None]  # the posture, without the root's travel
    head = recording.body_names.index("Head") if "Head" in recording.body_names else int(np.argmax(pos[0, :, 2]))
    return {
        "frames": int(pos.shape[0]),
        "seconds": round(pos.shape[0] / recording.fps, 2),
        "root_travel_m": round(float(np.linalg.norm(root[-1, :2] - root[0, :2])), 3),
        "root_path_m": round(float(np.linalg.norm(np.diff(root[:, :2], axis=0), axis=-1).sum()), 3),
        "posture_speed_m_s": round(float(np.linalg.norm(np.diff(local, axis=0), axis=-1).mean() * recording.fps), 4),
        "head_height_start_m": round(float(pos[0, head, 2]), 3),
        "head_height_min_m": round(float(pos[:, head, 2].min()), 3),
        "fell": bool(pos[:, head, 2].min() < 0.6 * pos[0, head, 2]),
    }


def run_walk(env, decoder, *, temperature: float, seed: int):
    """The first episode of every world of a fresh ``env`` under the prior's samples at ``temperature``; world 0's
    recording."""
    from omnigrasp.rl.grasp import record_episode

    generator = torch.Generator(device=env.device).manual_seed(seed)

    def policy(obs):
        return decoder.prior_sample(obs["policy"], temperature=temperature, generator=generator)

    recording, _ = record_episode(env, policy, world=0)
    return recording


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--prior", default=None, help="prior file (default: the shipped assets/priors/pulsex_small.pt)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--worlds", type=int, default=1, help="worlds walked together (world 0 is drawn)")
    p.add_argument("--temperature", type=float, default=1.0, help="scale of the prior's σ in each draw")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--start-pose", default="relaxed", choices=["relaxed", "tpose"],
                   help="the standing start: arms hanging (the grasp task's) or every hinge at 0")
    p.add_argument("--png", type=Path, default=None, help="frame strip of world 0's sampled walk (.png)")
    p.add_argument("--video", type=Path, default=None, help="video of world 0's sampled walk (.mp4/.gif)")
    p.add_argument("--json", type=Path, default=None, help="write the stats here too")
    args = p.parse_args(argv)

    import warp as wp

    wp.config.quiet = True
    from omnigrasp.motion_prior import latent_action_decoder
    from omnigrasp.objects import load_objects
    from omnigrasp.rl.grasp import GraspEnv, StartCfg, eval_grasp_env_cfg

    decoder = latent_action_decoder(args.prior, device=args.device)
    objects = load_objects("procedural", "train", limit=1, device=args.device)
    cfg = eval_grasp_env_cfg(num_envs=args.worlds, device=args.device, protocol="lift", seed=args.seed,
                             terminate_distance=1.0e3, start=StartCfg(pose=args.start_pose))
    t0 = time.perf_counter()
    walks = {}
    for name, temperature in (("prior_mean", 0.0), ("sampled", args.temperature)):
        env = GraspEnv(cfg, objects=objects, action_decoder=decoder)  # the same start states for both
        recording = run_walk(env, decoder, temperature=temperature, seed=args.seed)
        walks[name] = (recording, walk_stats(recording))
    authority = decoder.training_record.get("authority") if isinstance(decoder.training_record, dict) else None
    report = {
        "prior": decoder.source,
        "device": args.device,
        "temperature": args.temperature,
        "seed": args.seed,
        "start_pose": args.start_pose,
        "wall_s": round(time.perf_counter() - t0, 1),
        **{name: stats for name, (_, stats) in walks.items()},
        **({"authority": authority} if authority else {}),
    }
    recording = walks["sampled"][0]
    recording.meta.update({"prior": decoder.source, "temperature": args.temperature})
    if args.png:
        from omnigrasp.export import render_strip

        seconds = recording.frame_count / recording.fps
        times = tuple(round(seconds * k / 4, 2) for k in range(5))
        report["png"] = str(render_strip(recording, args.png, times_s=times, device=args.device))
    if args.video:
        from omnigrasp.export import render_video

        report["video"] = str(render_video(recording, args.video, device=args.device))
    emit_report(report, args.json)


if __name__ == "__main__":
    main()
