"""``omnigrasp train``: train policies (grasp; imitate and distill for the motion prior)."""

from __future__ import annotations

from . import _distill, _imitate
from ._parser import (
    CliError,
    add_device_argument,
    add_generator_arguments,
    generator_cfg,
    nonnegative_float,
    nonnegative_int,
    positive_float,
    positive_int,
    unit_interval,
)


def _launch_ranks(args) -> None:
    """Re-run this command under torch.distributed (torchrun), one rank per GPU, in the run folder ``args.run_dir``."""
    import sys

    from torch.distributed.run import main as torchrun

    argv = list(sys.argv[1:])
    i = next(k for k, a in enumerate(argv) if a == "--gpus" or a.startswith("--gpus="))
    del argv[i : i + (1 if "=" in argv[i] else 2)]
    if "--run-dir" not in argv:
        argv += ["--run-dir", args.run_dir]
    torchrun(["--standalone", f"--nproc_per_node={args.gpus}", "-m", "omnigrasp.cli", *argv])


def _train_cfg(args):
    """The ``TrainCfg`` of ``omnigrasp train grasp``'s arguments."""
    from ..rl import JointActionCfg
    from ..rl.grasp import MiningCfg, StartCfg, TrainCfg, train_grasp_env_cfg
    from ..rl.ppo import SMALL_NETWORK, PPOCfg

    anneal = args.anneal_iterations * args.horizon
    env = train_grasp_env_cfg(
        num_envs=args.envs,
        device=args.device,
        seed=args.seed,
        objects=args.objects,
        split=args.split,
        max_objects=args.max_objects,
        protocol=args.protocol,
        action=JointActionCfg(mode=args.joint_actions),
        start=StartCfg(pregrasp_share=args.pregrasp_share, pregrasp_share_end=args.pregrasp_share_end,
                       anneal_steps=anneal, reach_progress=tuple(sorted(args.reach_progress))),
        terminate_distance=args.terminate_distance,
        trajectory=generator_cfg(args),
    )
    if args.substeps is not None:
        env.scene.substeps = args.substeps
    net = SMALL_NETWORK if args.small_net else {}
    ppo = PPOCfg(num_steps_per_env=args.horizon, save_interval=args.save_interval, tf32_matmul=not args.fp32_matmul,
                 learning_rate=args.learning_rate, schedule=args.schedule, desired_kl=args.desired_kl,
                 bounds_loss_coef=args.bounds_loss_coef, value_normalization=args.value_normalization,
                 logger=args.logger, **net)
    return TrainCfg(
        env=env, ppo=ppo, max_iterations=args.max_iterations, run_dir=args.run_dir, resume=args.resume,
        mining=MiningCfg(interval=args.mining_interval, weighting=args.mining_weighting, seed=args.seed),
        action=args.action,
        prior=args.prior,
        stagger_episodes=not args.no_stagger,
        max_minutes=args.minutes,
        compact_checkpoint=args.compact_checkpoint,
        keep_checkpoints=args.keep_checkpoints,
    )


def _check_grasp_inputs(args, cfg) -> None:
    """Everything ``train grasp`` reads, checked before anything is built; says what a resume will do."""
    from pathlib import Path

    from ._checks import check_generator, check_object_set, check_resume, prior_path_of, read_grasp_checkpoint

    check_object_set(args.objects, args.split)
    check_generator(args.protocol, args.generator, args.pace)
    if args.action == "latent" and not prior_path_of(args.prior).is_file():
        raise CliError(f"--prior {args.prior}: no such motion prior file; train one with `omnigrasp train distill "
                       "--teacher CKPT`, or leave --prior out for the shipped one")
    if args.action == "joint" and args.prior:
        raise CliError(f"--prior {args.prior} is only used with --action latent (this run: --action joint)")
    if not args.resume:
        return
    if args.resume == "auto":
        from ..rl.ppo import latest_checkpoint

        if not args.run_dir_given:
            raise CliError("--resume auto continues the latest checkpoint in --run-dir; pass --run-dir "
                           "runs/grasp/<date_time> (the run to continue)")
        path = latest_checkpoint(args.run_dir) if Path(args.run_dir).is_dir() else None
        if path is None:
            print(f"[train] --resume auto: no checkpoint in {args.run_dir} yet, starting a new run there")
            return
    else:
        path = Path(args.resume)
    ckpt = read_grasp_checkpoint(path)
    check_resume(ckpt, action=args.action, prior=args.prior, ppo=cfg.ppo, joint_actions=args.joint_actions)
    args.resuming = True
    first, last = ckpt.iteration + 1, ckpt.iteration + args.max_iterations
    span = f"iteration {first}" if first == last else f"iterations {first}–{last}"
    print(f"[train] resuming {path} (iteration {ckpt.iteration} done): --max-iterations {args.max_iterations} "
          f"means {args.max_iterations} more, {span}")


def _check_grasp(args) -> None:
    """Name the run folder, build the run's config and check its inputs (in torchrun's ranks: only the first two;
    the launcher checked the inputs)."""
    import os

    from ._run_folder import new_run_dir

    args.rank_process = "LOCAL_RANK" in os.environ  # one rank of torchrun: its own GPU (see resolve_device), seed
    if args.rank_process:
        args.seed += int(os.environ["RANK"])
    args.run_dir_given = args.run_dir is not None
    if args.run_dir is None:
        args.run_dir = str(new_run_dir("grasp"))
    args.train_cfg = _train_cfg(args)
    args.resuming = False  # set by the checks when there is a checkpoint to continue
    if not args.rank_process:
        _check_grasp_inputs(args, args.train_cfg)


def _grasp(args) -> int:
    import contextlib

    from ..motion_prior import action_decoder_for
    from ..rl.grasp import train_grasp
    from ._run_folder import discard_if_unstarted

    cfg = args.train_cfg
    if args.rank_process:
        train_grasp(cfg, action_decoder=action_decoder_for(cfg.action, cfg.prior, cfg.env.device))
        return 0
    # a fresh run writes model_0.pt after its first iteration: a folder without one never started. A resumed run
    # writes its first checkpoint only at a multiple of --save-interval, so its folder is kept in any case.
    with discard_if_unstarted(args.run_dir) if not args.resuming else contextlib.nullcontext():
        if args.gpus > 1:
            _launch_ranks(args)
            run_dir = args.run_dir
        else:
            _, run_dir = train_grasp(cfg, action_decoder=action_decoder_for(cfg.action, cfg.prior, cfg.env.device))
    print(f"run directory: {run_dir}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("train", help="train a policy", description="Train a policy with PPO (rsl-rl).")
    tasks = p.add_subparsers(dest="task", metavar="TASK", required=True)
    g = tasks.add_parser(
        "grasp", help="grasp objects and carry them along trajectories",
        description="PPO on the grasp-and-carry task: config.yaml, curves.jsonl, logs and model_<iteration>.pt "
                    "checkpoints in --run-dir; --resume continues a run (--max-iterations then counts the iterations "
                    "to add).",
    )
    g.add_argument("--action", choices=["joint", "latent"], default="joint",
                   help="joint: PPO on the 153 PD targets, as --joint-actions maps them (the paper's PPO baseline); "
                        "latent: the motion prior's 48-d space (the paper's method; the shipped prior does not steer "
                        "the body yet)")
    g.add_argument("--joint-actions", choices=["delta", "absolute"], default="delta",
                   help="delta: each action moves the PD targets a little from where they are (a zero action holds the "
                        "pose) plus one closure synergy per hand; absolute: target = scale·action (the reference "
                        "implementation)")
    g.add_argument("--pregrasp-share", type=unit_interval, default=0.8,
                   help="share of training episodes that start along the reach to their pre-grasp (--reach-progress), "
                        "in [0, 1]; the rest start standing, as evaluation always does")
    g.add_argument("--pregrasp-share-end", type=unit_interval, default=None,
                   help="the share reached after --anneal-iterations, linearly (default: --pregrasp-share throughout)")
    g.add_argument("--reach-progress", type=unit_interval, nargs=2, default=(0.0, 1.0), metavar=("LO", "HI"),
                   help="a pre-grasp start begins this far along the joint-space path from standing to its reaching "
                        "pose, uniform in [LO, HI], its clock advanced in proportion (0 1: a backward curriculum from "
                        "the grasp to the plain start; 1 1: at the reaching pose)")
    g.add_argument("--anneal-iterations", type=nonnegative_int, default=600,
                   help="PPO iterations over which the share goes from --pregrasp-share to --pregrasp-share-end")
    g.add_argument("--minutes", type=positive_float, default=None,
                   help="stop after this many minutes of training, with a checkpoint written (default: no limit)")
    g.add_argument("--compact-checkpoint", metavar="FILE", default=None,
                   help="also keep the whole training state in FILE after every 10 iterations, compact (bf16 optimizer "
                        "moments; resume from it with --resume FILE)")
    g.add_argument("--keep-checkpoints", type=nonnegative_int, default=3,
                   help="full checkpoints kept in the run folder (older ones are deleted; 0: keep all)")
    g.add_argument("--logger", choices=["tensorboard", "jsonl"], default="tensorboard",
                   help="rsl-rl's scalar log (curves.jsonl in the run folder is written either way)")
    g.add_argument("--prior", metavar="FILE", default=None,
                   help="motion prior file of --action latent (default: the shipped assets/priors/pulsex_small.pt, a "
                        "4-minute GPU prior)")
    g.add_argument("--envs", type=positive_int, default=4096,
                   help="parallel worlds (one humanoid, table and object each; 1-16 for a CPU)")
    add_device_argument(g, "device of the simulation and the networks", load=lambda a: (
        a.envs, a.envs * a.horizon * a.max_iterations, "--envs 4 --small-net --max-iterations 5"))
    g.add_argument("--objects", default="procedural", help="object set (see omnigrasp objects list)")
    g.add_argument("--split", default="train", choices=("train", "val", "test", "all"), help="split of the object set")
    g.add_argument("--max-objects", type=positive_int, default=None,
                   help="use only the first N objects of the split (default: all of them)")
    g.add_argument("--protocol", choices=["generated", "lift", "given"], default="generated",
                   help="reference trajectories: generated (random 6-DoF paths), lift (30 cm up, hold 3 s) or given")
    add_generator_arguments(g)
    g.add_argument("--max-iterations", type=positive_int, default=1000,
                   help="PPO iterations to run; with --resume: this many more, after the checkpoint's own")
    g.add_argument("--terminate-distance", type=positive_float, default=0.25, metavar="M",
                   help="end a training episode once the object is this far from its reference [m] (evaluation's; the "
                        "reference implementation trains with 0.12)")
    g.add_argument("--horizon", type=positive_int, default=32,
                   help="rollout length per iteration, in policy steps of 1/30 s")
    g.add_argument("--substeps", type=positive_int, default=None,
                   help="integrator substeps per 1/60 s sim step (default: SceneCfg.substeps, 2, i.e. steps of 1/120 s)")
    g.add_argument("--save-interval", type=positive_int, default=50,
                   help="iterations between checkpoints (model_0.pt and the last one are always written)")
    g.add_argument("--small-net", action="store_true",
                   help="a small network, MLP 128-64 for actor and critic (quick CPU runs; default: actor 512-256-128, "
                        "critic 256-256-128)")
    g.add_argument("--mining-interval", type=nonnegative_int, default=0,
                   help="hard-negative mining: reassign objects to worlds every N iterations (0: off)")
    g.add_argument("--mining-weighting", choices=("rate", "count"), default="rate",
                   help="worlds per object in proportion to its failure rate, or to its failure count (the paper's "
                        "form, which grows with the worlds an object already holds)")
    g.add_argument("--gpus", type=positive_int, default=1,
                   help="ranks (one per GPU) to train on through torch.distributed; the same as torchrun "
                        "--nproc_per_node N -m omnigrasp.cli train grasp ...")
    g.add_argument("--no-stagger", action="store_true",
                   help="start every world's first episode together (by default each is delayed by a random part of "
                        "the 1.5 s grasp phase, so that episodes do not end in lockstep)")
    g.add_argument("--fp32-matmul", action="store_true",
                   help="full-fp32 network matmuls on CUDA (by default TF32 tensor cores, PPOCfg.tf32_matmul)")
    g.add_argument("--learning-rate", type=positive_float, default=5e-4,
                   help="Adam learning rate, the start of --schedule adaptive (the paper's 5e-4; the reference "
                        "implementation trains with a constant 2e-5)")
    g.add_argument("--schedule", choices=["fixed", "adaptive"], default="adaptive",
                   help="learning rate: adaptive, steered to --desired-kl per minibatch as rsl-rl does, or fixed (the "
                        "paper's; it collapsed in long runs, PPOCfg.schedule)")
    g.add_argument("--desired-kl", type=positive_float, default=0.05,
                   help="KL divergence per minibatch that --schedule adaptive steers to (a sum over the action's "
                        "dimensions)")
    g.add_argument("--bounds-loss-coef", type=nonnegative_float, default=0.0,
                   help="weight of a penalty on action means beyond ±1.1 (the paper's 0; the reference "
                        "implementation's 10)")
    g.add_argument("--value-normalization", action="store_true",
                   help="train the critic on normalised returns (the reference implementation's normalize_value)")
    g.add_argument("--seed", type=int, default=0, help="random seed (each rank adds its rank)")
    g.add_argument("--run-dir", default=None,
                   help="run folder (default: a new runs/grasp/<date_time>; a new run's folder is removed again if it "
                        "fails before its first iteration)")
    g.add_argument("--resume", default=None, metavar="CKPT|auto",
                   help='checkpoint to continue from, or "auto": the latest model_<iteration>.pt in --run-dir; '
                        "--max-iterations N then runs N more iterations")
    g.set_defaults(func=_grasp, check=_check_grasp)
    _imitate.register(tasks)
    _distill.register(tasks)
