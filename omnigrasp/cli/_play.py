"""``omnigrasp play``: roll a checkpoint out and write the episode as USD, video and a plot."""

from __future__ import annotations

from pathlib import Path

from ._parser import CliError, add_device_argument, add_generator_arguments, generator_cfg, positive_int
from ._pregrasp import synthesise_missing_pregrasps

DESCRIPTION = """\
Roll a grasp checkpoint out on a few objects together (one world each) and record world 0's first episode:
episode.npz and trajectory.png (object against reference) in --out, and on request the episode as USD (--usd)
and a video (--video). --onnx / --torchscript export the policy (with --export-only: and stop)."""


def _check(args) -> None:
    from ..export import USD_SUFFIXES, VIDEO_SUFFIXES
    from ._checks import (
        check_checkpoint_prior,
        check_generator,
        check_object_set,
        check_suffix,
        check_trajectory,
        read_grasp_checkpoint,
    )

    check_checkpoint_prior(read_grasp_checkpoint(args.checkpoint))
    check_trajectory(args.protocol, args.trajectory)
    check_generator(args.protocol, args.generator, args.pace)
    check_suffix("--usd", args.usd, USD_SUFFIXES)
    check_suffix("--video", args.video, VIDEO_SUFFIXES)
    check_suffix("--png", args.png, (".png",))
    check_suffix("--onnx", args.onnx, (".onnx",))
    if args.export_only and not (args.onnx or args.torchscript):
        raise CliError("--export-only needs --onnx FILE and/or --torchscript FILE (what to export)")
    sources = check_object_set(args.objects, args.split)
    names = [s.name for s in sources]
    if args.object and args.object not in names:
        more = f" (+{len(names) - 12} more)" if len(names) > 12 else ""
        raise CliError(f"--object {args.object!r} is not in {args.objects}/{args.split}; choose one of "
                       f"{', '.join(names[:12])}{more} (omnigrasp objects show {args.objects})")


def _objects(args):
    """The objects to roll out: ``--object`` alone, or the first ``--max-objects`` of the split."""
    from ..objects import ObjectSetError, build_objects, load_objects, object_sources

    if not args.object:
        return load_objects(args.objects, args.split, limit=args.max_objects, device=args.device)
    source = next(s for s in object_sources(args.objects, args.split) if s.name == args.object)
    report = build_objects([source], device=args.device)
    if report.failures:
        raise ObjectSetError(next(iter(report.failures.values())))
    return report.assets


def _run(args) -> int:
    objects = _objects(args)
    synthesise_missing_pregrasps(objects, args.device, "[play]")

    from ..export import plot_trajectory
    from ..motion_prior import checkpoint_action_decoder
    from ..rl.grasp import GraspEnv, checkpoint_joint_actions, eval_grasp_env_cfg, record_episode
    from ..rl.ppo import load_policy

    env = GraspEnv(
        eval_grasp_env_cfg(
            num_envs=len(objects), device=args.device, protocol=args.protocol, given_trajectory=args.trajectory,
            seed=args.seed, action=checkpoint_joint_actions(args.checkpoint), trajectory=generator_cfg(args),
        ),
        objects=objects,
        object_ids=list(range(len(objects))),
        action_decoder=checkpoint_action_decoder(args.checkpoint, args.device),
    )
    if args.onnx or args.torchscript:
        from ..rl.ppo import export_policy

        for path in export_policy(args.checkpoint, env, onnx=args.onnx, torchscript=args.torchscript):
            print(f"wrote {path}")
        if args.export_only:
            return 0
    recording, metrics = record_episode(env, load_policy(args.checkpoint, env), world=0, max_steps=args.max_steps)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    recording.save(out / "episode.npz")
    print(f"object {recording.meta['object']}: " + ", ".join(f"{k} {v[0]:.3g}" for k, v in metrics.items()))
    print(f"wrote {out / 'episode.npz'} and {plot_trajectory(recording, out / 'trajectory.png')}")
    if args.usd:
        from ..export import write_usd

        print(f"wrote {write_usd(recording, args.usd)}")
    if args.png:
        from ..export import render_strip

        print(f"wrote {render_strip(recording, args.png, device=args.device)}")
    if args.video:
        from ..export import render_video

        print(f"wrote {render_video(recording, args.video, width=args.width, height=args.height, device=args.device)}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("play", help="roll a checkpoint out; write USD / video / plot", description=DESCRIPTION)
    p.add_argument("checkpoint", help="a model_<iteration>.pt written by omnigrasp train grasp")
    p.add_argument("--objects", default="procedural", help="object set (see omnigrasp objects list)")
    p.add_argument("--split", default="test", choices=("train", "val", "test", "all"), help="split of the set")
    p.add_argument("--max-objects", type=positive_int, default=4,
                   help="objects rolled out together, one world each (world 0 is recorded)")
    p.add_argument("--object", default=None, metavar="NAME",
                   help="play this one object of the split (by name) instead of the first --max-objects")
    p.add_argument("--protocol", choices=["generated", "lift", "given"], default="lift",
                   help="reference trajectory: generated (a random 6-DoF path), lift (30 cm up, hold 3 s) or given "
                        "(--trajectory)")
    p.add_argument("--trajectory", default=None, metavar="FILE.npz", help="the reference trajectory of --protocol given")
    add_generator_arguments(p)
    p.add_argument("--usd", default=None, metavar="FILE", help="also write the episode as USD (.usd, .usda or .usdc)")
    p.add_argument("--video", default=None, metavar="FILE", help="also render the episode to FILE (.mp4 or .gif)")
    p.add_argument("--png", default=None, metavar="FILE",
                   help="also render four frames side by side to FILE (.png): start, grasp, lifted, held")
    p.add_argument("--width", type=positive_int, default=640, help="video width [px]")
    p.add_argument("--height", type=positive_int, default=480, help="video height [px]")
    p.add_argument("--onnx", default=None, metavar="FILE", help="also export the policy to this ONNX file")
    p.add_argument("--torchscript", default=None, metavar="FILE", help="also export the policy to this TorchScript file")
    p.add_argument("--export-only", action="store_true", help="export the policy (--onnx/--torchscript) and stop: no rollout")
    p.add_argument("--max-steps", type=positive_int, default=None,
                   help="stop the rollout after this many policy steps of 1/30 s (default: when world 0's episode ends)")
    add_device_argument(p, "device of the simulation, the policy and the video rendering")
    p.add_argument("--seed", type=int, default=0, help="random seed of the episode")
    p.add_argument("--out", default="runs/play", help="folder of episode.npz and trajectory.png")
    p.set_defaults(func=_run, check=_check)
