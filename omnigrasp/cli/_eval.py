"""``omnigrasp eval``: the paper's evaluation of a checkpoint (SPEC §9)."""

from __future__ import annotations

from pathlib import Path


def _run(args) -> int:
    from .._warp import quiet_warp
    from ..objects import load_objects
    from ..rl.evaluate import EvalCfg, evaluate, results_markdown, write_results
    from ..rl.grasp_env import eval_grasp_env_cfg
    from ..rl.train import checkpoint_action_decoder, checkpoint_joint_actions, load_policy

    quiet_warp()
    objects = load_objects(args.objects, args.split, limit=args.max_objects, device=args.device)
    cfg = EvalCfg(
        repeats=args.repeats,
        protocol=args.protocol,
        given_trajectory=args.trajectory,
        obs_noise=args.noise,
        seed=args.seed,
        device=args.device,
        max_worlds=args.max_worlds,
    )
    decoder = checkpoint_action_decoder(args.checkpoint, args.device)
    env_cfg = eval_grasp_env_cfg(action=checkpoint_joint_actions(args.checkpoint))
    result = evaluate(lambda env: load_policy(args.checkpoint, env), objects, cfg, env_cfg=env_cfg, action_decoder=decoder)
    out = Path(args.out or Path(args.checkpoint).parent / f"eval_{args.objects}_{args.split}_{args.protocol}")
    split_name = f"{args.objects} {args.split} ({len(objects)} objects, {args.protocol})"
    js, md = write_results(result, out, split_name)
    print(results_markdown(result, split_name))
    print(f"wrote {js} and {md}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("eval", help="evaluate a checkpoint as the paper does", description=__doc__)
    p.add_argument("checkpoint", help="a model_<it>.pt written by omnigrasp train")
    p.add_argument("--objects", default="procedural", help="object set")
    p.add_argument("--split", default="test", help="split (train, val, test, all)")
    p.add_argument("--max-objects", type=int, default=None, help="only the first N objects of the split")
    p.add_argument("--protocol", choices=["generated", "lift", "given"], default="generated")
    p.add_argument("--trajectory", default=None, help="the .npz of --protocol given")
    p.add_argument("--repeats", type=int, default=10, help="episodes per object")
    p.add_argument("--noise", type=float, default=0.0, help="uniform observation noise (robustness: 0.01)")
    p.add_argument("--device", default="cuda:0")
    p.add_argument("--max-worlds", type=int, default=4096, help="worlds per batch")
    p.add_argument("--seed", type=int, default=1000)
    p.add_argument("--out", default=None, help="output folder (default: next to the checkpoint)")
    p.set_defaults(func=_run)
