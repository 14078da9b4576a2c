"""``omnigrasp eval``: the paper's evaluation of a grasp checkpoint."""

from __future__ import annotations

from pathlib import Path

from ._parser import add_device_argument, add_generator_arguments, generator_cfg, nonnegative_float, positive_int
from ._pregrasp import synthesise_missing_pregrasps

DESCRIPTION = """\
Evaluate a grasp checkpoint as the paper does: every object of a split, --repeats episodes each (one episode per
world, batched), the metrics Succ_grasp, Succ_traj, TTR, E_pos, E_rot, E_acc and E_vel as mean ± std over the
repeats, and a per-object breakdown, written as results.json and results.md."""


def _check(args) -> None:
    from ._checks import (
        check_checkpoint_prior,
        check_generator,
        check_object_set,
        check_trajectory,
        read_grasp_checkpoint,
    )

    check_checkpoint_prior(read_grasp_checkpoint(args.checkpoint))
    check_trajectory(args.protocol, args.trajectory)
    check_generator(args.protocol, args.generator, args.pace)
    count = len(check_object_set(args.objects, args.split))
    args.episodes = min(count, args.max_objects or count) * args.repeats


def default_eval_folder(checkpoint: str | Path, what: str) -> Path:
    """Where ``eval`` writes by default: ``eval_<what>`` next to the checkpoint, or ``runs/eval/<name>_<what>`` for a
    checkpoint shipped inside the package (its assets folder is not the user's to write in)."""
    from .._paths import assets_dir

    path = Path(checkpoint).resolve()
    if path.is_relative_to(assets_dir().resolve()):
        return Path("runs") / "eval" / f"{path.stem}_{what}"
    return Path(checkpoint).parent / f"eval_{what}"


def _run(args) -> int:
    from ..motion_prior import checkpoint_action_decoder
    from ..objects import load_objects
    from ..rl.grasp import (
        EvalCfg,
        checkpoint_joint_actions,
        eval_grasp_env_cfg,
        evaluate,
        results_markdown,
        write_results,
    )
    from ..rl.ppo import load_policy

    objects = load_objects(args.objects, args.split, limit=args.max_objects, device=args.device)
    synthesise_missing_pregrasps(objects, args.device, "[eval]")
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
    env_cfg = eval_grasp_env_cfg(action=checkpoint_joint_actions(args.checkpoint), trajectory=generator_cfg(args))
    result = evaluate(lambda env: load_policy(args.checkpoint, env), objects, cfg, env_cfg=env_cfg, action_decoder=decoder)
    out = Path(args.out) if args.out else default_eval_folder(args.checkpoint, f"{args.objects}_{args.split}_{args.protocol}")
    split_name = f"{args.objects} {args.split} ({len(objects)} objects, {args.protocol})"
    js, md = write_results(result, out, split_name)
    print(results_markdown(result, split_name))
    print(f"wrote {js} and {md}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("eval", help="evaluate a checkpoint as the paper does", description=DESCRIPTION)
    p.add_argument("checkpoint", help="a model_<iteration>.pt written by omnigrasp train grasp")
    p.add_argument("--objects", default="procedural", help="object set (see omnigrasp objects list)")
    p.add_argument("--split", default="test", choices=("train", "val", "test", "all"), help="split of the set")
    p.add_argument("--max-objects", type=positive_int, default=None,
                   help="only the first N objects of the split (default: all of them)")
    p.add_argument("--protocol", choices=["generated", "lift", "given"], default="generated",
                   help="reference trajectories: generated (random 6-DoF paths), lift (30 cm up, hold 3 s) or given "
                        "(--trajectory)")
    p.add_argument("--trajectory", default=None, metavar="FILE.npz", help="the reference trajectory of --protocol given")
    add_generator_arguments(p)
    p.add_argument("--repeats", type=positive_int, default=10, help="episodes per object")
    p.add_argument("--noise", type=nonnegative_float, default=0.0,
                   help="uniform noise ±NOISE added to every policy observation value, in its own unit (m, rad, ...; "
                        "the paper's robustness test: 0.01)")
    add_device_argument(p, "device of the simulation and the policy", load=lambda a: (
        min(a.episodes, a.max_worlds), None, "--max-objects 4 --repeats 1"))
    p.add_argument("--max-worlds", type=positive_int, default=4096,
                   help="parallel worlds per batch (objects × repeats run in batches of at most this many)")
    p.add_argument("--seed", type=int, default=1000, help="random seed of the episodes")
    p.add_argument("--out", default=None,
                   help="output folder (default: eval_<objects>_<split>_<protocol> next to the checkpoint; for the "
                        "shipped policy runs/eval/<name>_<objects>_<split>_<protocol>)")
    p.set_defaults(func=_run, check=_check)
