"""``omnigrasp train``: train policies (grasp; imitate and distill for the motion prior)."""

from __future__ import annotations

import importlib


def _launch_ranks(args) -> int:
    """Re-run this command under torch.distributed (torchrun), one rank per GPU."""
    import sys
    import time

    from torch.distributed.run import main as torchrun

    run_dir = args.run_dir or f"runs/grasp/{time.strftime('%Y-%m-%d_%H-%M-%S')}"
    argv = [a for a in sys.argv[1:]]
    i = argv.index("--gpus")
    del argv[i : i + 2]
    if "--run-dir" not in argv:
        argv += ["--run-dir", run_dir]
    torchrun(["--standalone", f"--nproc_per_node={args.gpus}", "-m", "omnigrasp.cli", *argv])
    return 0


def _grasp(args) -> int:
    import os

    from .._warp import quiet_warp

    if args.gpus > 1 and "LOCAL_RANK" not in os.environ:
        return _launch_ranks(args)
    if "LOCAL_RANK" in os.environ:  # one rank of torchrun: its own GPU, its own seed
        rank = int(os.environ["RANK"])
        if args.device.startswith("cuda"):
            args.device = f"cuda:{os.environ['LOCAL_RANK']}"
        args.seed += rank
    from ..rl.actions import JointActionCfg
    from ..rl.grasp_env import GraspEnvCfg
    from ..rl.start_states import StartCfg
    from ..rl.train import PPOCfg, TrainCfg, train_grasp

    quiet_warp()
    anneal = None if args.pregrasp_share_end is None else args.anneal_iterations * args.horizon
    env = GraspEnvCfg(
        num_envs=args.envs,
        device=args.device,
        seed=args.seed,
        objects=args.objects,
        split=args.split,
        max_objects=args.max_objects,
        protocol=args.protocol,
        action=JointActionCfg(mode=args.joint_actions),
        start=StartCfg(pregrasp_share=args.pregrasp_share, pregrasp_share_end=args.pregrasp_share_end,
                       anneal_steps=anneal or 0),
    )
    if args.substeps is not None:
        env.scene.substeps = args.substeps
    net = {"mlp_hidden_dims": (128, 64), "critic_hidden_dims": (128, 64)} if args.small_net else {}
    ppo = PPOCfg(num_steps_per_env=args.horizon, save_interval=args.save_interval, tf32_matmul=not args.fp32_matmul,
                 learning_rate=args.learning_rate, schedule=args.schedule, desired_kl=args.desired_kl,
                 bounds_loss_coef=args.bounds_loss_coef, value_normalization=args.value_normalization,
                 logger=args.logger, **net)
    from ..rl.mining import MiningCfg

    cfg = TrainCfg(
        env=env, ppo=ppo, max_iterations=args.max_iterations, run_dir=args.run_dir, resume=args.resume,
        mining=MiningCfg(interval=args.mining_interval, seed=args.seed),
        action=args.action,
        prior=args.prior,
        stagger_episodes=not args.no_stagger,
        max_minutes=args.minutes,
        compact_checkpoint=args.compact_checkpoint,
        keep_checkpoints=args.keep_checkpoints,
    )
    _, run_dir = train_grasp(cfg)
    print(f"run directory: {run_dir}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("train", help="train a policy", description="Train a policy with PPO (rsl-rl).")
    tasks = p.add_subparsers(dest="task", metavar="TASK", required=True)
    g = tasks.add_parser("grasp", help="grasp objects and carry them along trajectories")
    g.add_argument("--action", choices=["joint", "latent"], default="joint",
                   help="joint (default): PPO on the 153 PD targets (the paper's PPO baseline), as --joint-actions says; "
                        "latent: the motion prior's 48-d space, the paper's method (the shipped prior does not steer yet)")
    g.add_argument("--joint-actions", choices=["delta", "absolute"], default="delta",
                   help="delta (default): each action moves the PD targets a little from where they are, a zero "
                        "action holds the pose; absolute: target = scale·action (the reference implementation)")
    g.add_argument("--pregrasp-share", type=float, default=0.5,
                   help="share of training episodes that start with the hands at their pre-grasp (the rest start "
                        "standing; evaluation always starts standing)")
    g.add_argument("--pregrasp-share-end", type=float, default=0.0,
                   help="the share reached after --anneal-iterations, linearly (equal to --pregrasp-share: constant)")
    g.add_argument("--anneal-iterations", type=int, default=600,
                   help="PPO iterations over which the pre-grasp share goes from --pregrasp-share to --pregrasp-share-end")
    g.add_argument("--minutes", type=float, default=None,
                   help="stop after this many minutes of training, with a checkpoint written (default: no limit)")
    g.add_argument("--compact-checkpoint", metavar="FILE", default=None,
                   help="also keep the whole training state in FILE after every 10 iterations (bf16 optimizer "
                        "moments; resume from it with --resume FILE)")
    g.add_argument("--keep-checkpoints", type=int, default=3,
                   help="full checkpoints kept in the run folder (older ones are deleted; 0: keep all)")
    g.add_argument("--logger", choices=["tensorboard", "jsonl"], default="tensorboard",
                   help="rsl-rl's scalar log (curves.jsonl in the run folder is written either way)")
    g.add_argument("--prior", metavar="FILE", default=None,
                   help="motion prior file for --action latent (default: the shipped assets/priors/pulsex_small.pt, a 4-minute GPU prior)")
    g.add_argument("--envs", type=int, default=4096, help="parallel worlds")
    g.add_argument("--device", default="cuda:0", help='"cuda:0" or "cpu"')
    g.add_argument("--objects", default="procedural", help="object set (omnigrasp objects list)")
    g.add_argument("--split", default="train", help="split of the object set")
    g.add_argument("--max-objects", type=int, default=None, help="use only the first N objects of the split")
    g.add_argument("--protocol", choices=["generated", "lift", "given"], default="generated", help="reference trajectories")
    g.add_argument("--max-iterations", type=int, default=1000)
    g.add_argument("--horizon", type=int, default=32, help="rollout steps per iteration")
    g.add_argument("--substeps", type=int, default=None,
                   help="integrator substeps per 1/60 s sim step (default: SceneCfg.substeps)")
    g.add_argument("--save-interval", type=int, default=50, help="iterations between checkpoints")
    g.add_argument("--small-net", action="store_true", help="a small network (quick CPU runs)")
    g.add_argument("--mining-interval", type=int, default=0,
                   help="hard-negative mining: reassign objects to worlds every N iterations (0: off)")
    g.add_argument("--gpus", type=int, default=1,
                   help="GPUs (ranks) to train on through torch.distributed; same as torchrun --nproc_per_node N -m omnigrasp.cli train grasp ...")
    g.add_argument("--no-stagger", action="store_true",
                   help="start every world's first episode together (default: each delayed by a random part of the "
                        "grasp phase, so episodes do not end in lockstep)")
    g.add_argument("--fp32-matmul", action="store_true",
                   help="full-fp32 network matmuls on CUDA (default: TF32 tensor cores, PPOCfg.tf32_matmul)")
    g.add_argument("--learning-rate", type=float, default=5e-4,
                   help="Adam learning rate, the start of --schedule adaptive (the paper's 5e-4; the reference "
                        "implementation trains with a constant 2e-5)")
    g.add_argument("--schedule", choices=["fixed", "adaptive"], default="adaptive",
                   help="learning rate: adaptive (default), steered to --desired-kl per minibatch as rsl-rl does, or "
                        "fixed (the paper's; collapsed in long runs, PPOCfg.schedule)")
    g.add_argument("--desired-kl", type=float, default=0.05,
                   help="KL divergence per minibatch for --schedule adaptive (a sum over the action dimensions)")
    g.add_argument("--bounds-loss-coef", type=float, default=0.0,
                   help="penalty on action means beyond ±1.1 (the reference implementation's 10; default 0, the paper's)")
    g.add_argument("--value-normalization", action="store_true",
                   help="train the critic on normalised returns (the reference implementation's normalize_value)")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--run-dir", default=None, help="run folder (default runs/grasp/<date_time>)")
    g.add_argument("--resume", default=None, help='checkpoint to resume from, or "auto" (latest in --run-dir)')
    g.set_defaults(func=_grasp)
    for name in ("imitate", "distill"):
        try:
            mod = importlib.import_module(f"omnigrasp.motion_prior._cli_{name}")
        except ModuleNotFoundError:
            continue
        mod.register(tasks)
