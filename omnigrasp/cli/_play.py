"""``omnigrasp play``: roll a checkpoint out and write the episode as USD, video and a plot."""

from __future__ import annotations

from pathlib import Path


def _run(args) -> int:
    from .._warp import quiet_warp
    from ..objects import load_objects
    from ..rl.grasp_env import GraspEnv, eval_grasp_env_cfg
    from ..rl.rollout import plot_trajectory, record_episode
    from ..rl.train import checkpoint_action_decoder, checkpoint_joint_actions, load_policy

    quiet_warp()
    objects = load_objects(args.objects, args.split, limit=args.max_objects, device=args.device)
    if args.object:
        names = [o.name for o in objects]
        if args.object not in names:
            raise SystemExit(f"object {args.object!r} is not in {args.objects}/{args.split}; choose one of {names[:20]}")
        objects = [objects[names.index(args.object)]]
    env = GraspEnv(
        eval_grasp_env_cfg(
            num_envs=len(objects), device=args.device, protocol=args.protocol, given_trajectory=args.trajectory,
            seed=args.seed, action=checkpoint_joint_actions(args.checkpoint),
        ),
        objects=objects,
        object_ids=list(range(len(objects))),
        action_decoder=checkpoint_action_decoder(args.checkpoint, args.device),
    )
    if args.onnx or args.torchscript:
        from ..rl.train import export_policy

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
    if args.video:
        from ..export import render_video

        print(f"wrote {render_video(recording, args.video, width=args.width, height=args.height, device=args.device)}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("play", help="roll a checkpoint out; write USD / video / plot", description=__doc__)
    p.add_argument("checkpoint")
    p.add_argument("--objects", default="procedural")
    p.add_argument("--split", default="test")
    p.add_argument("--max-objects", type=int, default=4, help="objects rolled out together (world 0 is recorded)")
    p.add_argument("--object", default=None, help="the one object to play (by name)")
    p.add_argument("--protocol", choices=["generated", "lift", "given"], default="lift")
    p.add_argument("--trajectory", default=None, help="the .npz of --protocol given")
    p.add_argument("--usd", default=None, help="write the episode as USD (.usda/.usdc)")
    p.add_argument("--video", default=None, help="render the episode to an MP4 or GIF")
    p.add_argument("--onnx", default=None, help="also export the policy to this ONNX file")
    p.add_argument("--torchscript", default=None, help="also export the policy to this TorchScript file")
    p.add_argument("--export-only", action="store_true", help="export the policy and stop (no rollout)")
    p.add_argument("--max-steps", type=int, default=None, help="stop the rollout after this many steps")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--device", default="cpu")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="runs/play")
    p.set_defaults(func=_run)
