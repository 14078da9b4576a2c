"""``omnigrasp demo``: the main job on the shipped defaults, on a CPU in a few minutes."""

from __future__ import annotations

import time
from pathlib import Path

from ._parser import add_device_argument, positive_int
from ._pregrasp import synthesise_missing_pregrasps


def shipped_policy() -> Path | None:
    """The policy checkpoint shipped in assets/policies/, if there is one."""
    from .._paths import shipped_policy_path

    path = shipped_policy_path()
    return path if path.is_file() else None


def _check(args) -> None:
    if args.policy:
        from ._checks import check_checkpoint_prior, read_grasp_checkpoint

        check_checkpoint_prior(read_grasp_checkpoint(args.policy))


def _run(args) -> int:
    from ..export import plot_trajectory, write_usd
    from ..motion_prior import action_decoder_for, checkpoint_action_decoder
    from ..objects import load_objects
    from ..rl.grasp import (
        METRIC_NAMES,
        EvalCfg,
        GraspEnv,
        GraspEnvCfg,
        TrainCfg,
        checkpoint_joint_actions,
        eval_grasp_env_cfg,
        record_episode,
        results_markdown,
        summarize,
        train_grasp,
    )
    from ..rl.ppo import SMALL_NETWORK, PPOCfg, latest_checkpoint, load_policy
    from ..warp_setup import quiet_warp

    quiet_warp()
    t0 = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"[demo] loading {args.objects} procedural objects (built once, then cached)")
    objects = load_objects("procedural", "train", limit=args.objects, device=args.device)
    synthesise_missing_pregrasps(objects, args.device, "[demo]")
    checkpoint = Path(args.policy) if args.policy else shipped_policy()
    if checkpoint is None:
        print(f"[demo] no shipped policy: a short training run ({args.iterations} PPO iterations, small network, delta "
              "joint actions)")
        env_cfg = GraspEnvCfg(num_envs=args.objects, device=args.device, protocol="lift", max_objects=args.objects)
        ppo = PPOCfg(num_steps_per_env=16, save_interval=10**6, **SMALL_NETWORK)
        cfg = TrainCfg(env=env_cfg, ppo=ppo, max_iterations=args.iterations, run_dir=str(out / "train"))
        train_grasp(cfg, env=GraspEnv(env_cfg, objects=objects, action_decoder=action_decoder_for(cfg.action, cfg.prior, args.device)))
        checkpoint = latest_checkpoint(out / "train")
    print(f"[demo] policy {checkpoint}; lift protocol (lift 30 cm, hold 3 s), one episode per object")
    env = GraspEnv(
        eval_grasp_env_cfg(num_envs=len(objects), device=args.device, protocol="lift", seed=args.seed,
                           action=checkpoint_joint_actions(checkpoint)),
        objects=objects,
        object_ids=list(range(len(objects))),
        action_decoder=checkpoint_action_decoder(checkpoint, args.device),
    )
    recording, metrics = record_episode(env, load_policy(checkpoint, env), world=0)
    import numpy as np

    values = np.stack([metrics[k] for k in METRIC_NAMES])[:, :, None]  # [metric, object, 1 repeat]
    result = summarize(values, [o.name for o in objects], EvalCfg(repeats=1, protocol="lift"))
    print(results_markdown(result, f"procedural train ({len(objects)} objects, lift)"))
    usd = write_usd(recording, out / "demo.usdc")
    png = plot_trajectory(recording, out / "trajectory.png", title=f"{recording.meta.get('object', '')}: object vs reference")
    recording.save(out / "episode.npz")
    (out / "results.md").write_text(results_markdown(result, "demo"))
    print(f"[demo] wrote {usd}, {png}, {out / 'episode.npz'}, {out / 'results.md'} in {time.perf_counter() - t0:.0f} s")
    return 0


def register(sub) -> None:
    p = sub.add_parser(
        "demo", help="the main job on the shipped defaults (CPU, a few minutes)",
        description="The main job on the shipped defaults: a few procedural objects, the shipped policy (or, where "
                    "none is shipped, a short PPO run), the lift protocol (lift 30 cm, hold 3 s), the metrics table, "
                    "and the episode as USD, a plot, .npz and Markdown in --out.",
    )
    add_device_argument(p, "device of the simulation and the policy")
    p.add_argument("--objects", type=positive_int, default=4, help="procedural objects, one world each")
    p.add_argument("--policy", default=None, metavar="CKPT",
                   help="a grasp checkpoint (model_<iteration>.pt) to use instead of the shipped policy")
    p.add_argument("--iterations", type=positive_int, default=5, help="PPO iterations when no policy is shipped")
    p.add_argument("--seed", type=int, default=0, help="random seed of the episodes")
    p.add_argument("--out", default="runs/demo", help="output folder")
    p.set_defaults(func=_run, check=_check)
