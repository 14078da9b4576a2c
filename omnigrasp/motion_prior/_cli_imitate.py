"""``omnigrasp train imitate``: PHC-X, the motion imitator (PPO), and its evaluation over clips."""

from __future__ import annotations

from pathlib import Path

from ..cli._parser import add_device_argument, nonnegative_int, positive_float, positive_int


def _dims(text: str) -> tuple[int, ...]:
    try:
        dims = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ValueError(f"layer sizes must be comma-separated integers like 2048,1024,512; got {text!r}") from None
    if not dims:
        raise ValueError(f"layer sizes must name at least one layer; got {text!r}")
    return dims


def _env_cfg(args):
    from ..rl.imitation_env import ImitationEnvCfg

    cfg = ImitationEnvCfg(
        num_envs=args.envs,
        device=args.device,
        seed=args.seed,
        motions=args.motions or "procedural",
        procedural_clips=args.clips or 400,
        max_clips=args.max_clips,
    )
    if args.substeps is not None:
        cfg.scene.substeps = args.substeps
    return cfg


def _run(args) -> int:
    import contextlib

    from ..cli._run_folder import discard_if_unstarted, new_run_dir

    if args.evaluate:
        return _evaluate(args, Path(args.evaluate))
    from ._imitation import ImitationPPOCfg, ImitationTrainCfg, train_imitation

    hidden = (256, 256, 128) if args.small_net else _dims(args.hidden)
    ppo = ImitationPPOCfg(
        num_steps_per_env=args.horizon,
        save_interval=args.save_interval,
        learning_rate=args.lr,
        init_std=args.std,
        mlp_hidden_dims=hidden,
    )
    run_dir = args.run_dir or str(new_run_dir("imitate"))
    cfg = ImitationTrainCfg(
        env=_env_cfg(args), ppo=ppo, max_iterations=args.max_iterations, run_dir=run_dir, resume=args.resume,
        bc_iterations=args.bc_iterations,
    )
    with discard_if_unstarted(run_dir) if not args.resume else contextlib.nullcontext():
        runner, run_dir = train_imitation(cfg)
    print(f"run directory: {run_dir}")
    if args.eval_clips > 0:
        from ..rl.train import latest_checkpoint

        args.max_clips = args.eval_clips
        return _evaluate(args, latest_checkpoint(run_dir), env=runner.env)
    return 0


def _evaluate(args, checkpoint: Path, env=None) -> int:
    from ..rl.imitation_env import load_motion_lib
    from ._evaluate import ImitationEvalCfg, evaluate_imitation, imitation_results_markdown, write_imitation_results
    from ._imitation import load_imitation_policy, read_imitation_checkpoint

    trained = read_imitation_checkpoint(checkpoint)[0].get("env", {})
    motions = args.motions or trained.get("motions", "procedural")  # default: the checkpoint's own data
    if env is not None:
        lib = env.motion_lib
    else:
        lib = load_motion_lib(
            motions, device=args.device, procedural_clips=args.clips or trained.get("procedural_clips", 400),
            seed=trained.get("motion_seed", 0),
        )
    cfg = ImitationEvalCfg(device=args.device, max_clips=args.max_clips, max_worlds=args.envs)
    result = evaluate_imitation(lambda e: load_imitation_policy(checkpoint, e), lib, cfg)
    title = f"{motions} ({result['overall']['clips']} clips)"
    js, md = write_imitation_results(result, Path(args.out or checkpoint.parent), title)
    print(imitation_results_markdown(result, title))
    print(f"wrote {js} and {md}")
    return 0


def register(tasks) -> None:
    """Add ``imitate`` to the ``omnigrasp train`` tasks."""
    p = tasks.add_parser(
        "imitate", help="train the motion imitator PHC-X (PPO)",
        description="Train PHC-X, the dexterous motion imitator, with PPO; or evaluate a checkpoint (--evaluate).",
    )
    p.add_argument("--envs", type=positive_int, default=4096, help="parallel worlds (evaluation: worlds per batch)")
    add_device_argument(p, "device of the simulation and the networks", load=lambda a: (
        a.envs, a.envs * a.horizon * a.max_iterations, "--envs 4 --small-net --max-iterations 5"))
    p.add_argument("--motions", default=None,
                   help='"procedural" (the generated dexterous set, the default), a folder of AMASS SMPL-X .npz files, '
                        "or a MotionLib .pt (--evaluate: default the checkpoint's data)")
    p.add_argument("--clips", type=positive_int, default=None, help="clips of the procedural set (default 400)")
    p.add_argument("--max-clips", type=positive_int, default=None, help="use only the first N clips")
    p.add_argument("--max-iterations", type=positive_int, default=1000,
                   help="iterations to run; with --resume: this many more, after the checkpoint's own")
    p.add_argument("--horizon", type=positive_int, default=32, help="rollout length per iteration, in policy steps of 1/30 s")
    p.add_argument("--hidden", default="2048,1536,1024,1024,512,512", help="actor and critic MLP sizes (paper)")
    p.add_argument("--small-net", action="store_true", help="MLP 256,256,128 (quick CPU runs)")
    p.add_argument("--lr", type=positive_float, default=2.0e-5, help="learning rate (paper 2e-5)")
    p.add_argument("--std", type=positive_float, default=0.05, help="fixed action σ (paper 0.05)")
    p.add_argument("--bc-iterations", type=nonnegative_int, default=0,
                   help="behaviour-cloning warm start on the reference poses before PPO (0: off, as the paper)")
    p.add_argument("--substeps", type=positive_int, default=None,
                   help="integrator substeps per 1/60 s sim step (default: SceneCfg.substeps)")
    p.add_argument("--save-interval", type=positive_int, default=50, help="iterations between checkpoints")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--run-dir", default=None, help="run folder (default runs/imitate/<date_time>)")
    p.add_argument("--resume", default=None, help='checkpoint to continue from, or "auto": the latest model_<iteration>.pt in --run-dir; '
                        "--max-iterations N then runs N more iterations")
    p.add_argument("--eval-clips", type=nonnegative_int, default=0, help="after training, evaluate on the first N clips (0: no)")
    p.add_argument("--evaluate", metavar="CKPT", default=None,
                   help="evaluate this checkpoint over the clips (success, E_g-mpjpe, E_mpjpe, E_acc, E_vel) instead of training")
    p.add_argument("--out", default=None, help="evaluation output folder (default: next to the checkpoint)")
    p.set_defaults(func=_run)
