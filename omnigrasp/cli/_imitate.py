"""``omnigrasp train imitate``: PHC-X, the motion imitator (PPO), and its evaluation over clips."""

from __future__ import annotations

from pathlib import Path

from ._parser import CliError, add_device_argument, nonnegative_int, positive_float, positive_int, unit_interval


def _dims(text: str) -> tuple[int, ...]:
    try:
        dims = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ValueError(f"layer sizes must be comma-separated integers like 2048,1024,512; got {text!r}") from None
    if not dims:
        raise ValueError(f"layer sizes must name at least one layer; got {text!r}")
    return dims


def _resume_path(args, task: str = "imitate") -> Path | None:
    """The checkpoint ``--resume`` names (``auto``: the latest in ``--run-dir``, None if there is none yet) of an
    ``omnigrasp train <task>`` run."""
    if not args.resume:
        return None
    if args.resume == "auto":
        from ..rl.ppo import latest_checkpoint

        if not args.run_dir:
            raise CliError("--resume auto continues the latest checkpoint in --run-dir; pass --run-dir "
                           f"runs/{task}/<date_time> (the run to continue)")
        return latest_checkpoint(args.run_dir) if Path(args.run_dir).is_dir() else None
    path = Path(args.resume)
    if not path.is_file():
        raise CliError(f"--resume {path}: no such checkpoint; pass a model_<iteration>.pt or state file written by "
                       f"`omnigrasp train {task}`, or --resume auto with --run-dir")
    return path


def _check(args) -> None:
    """Before any work: the checkpoint a resume continues (its network and data become this run's defaults) and
    whether the compact state asked for fits one state file."""
    from ..motion_prior.training import (
        PHC_X_HIDDEN_DIMS,
        ImitationPPOCfg,
        check_imitation_state,
        check_resumed_network,
        read_imitation_checkpoint,
    )

    args.trained = {}
    if args.export_policy:
        if args.evaluate or args.resume:
            raise CliError("--export-policy writes a file and trains nothing: leave out --evaluate and --resume")
        try:
            read_imitation_checkpoint(args.export_policy[0])
        except (FileNotFoundError, ValueError) as err:
            raise CliError(f"--export-policy: {err}") from None
        return
    if args.evaluate:
        try:
            args.trained = read_imitation_checkpoint(args.evaluate)[0]
        except (FileNotFoundError, ValueError) as err:
            raise CliError(f"--evaluate: {err}") from None
        return
    resume = _resume_path(args)
    saved = None
    if resume is not None:
        try:
            args.trained, saved = read_imitation_checkpoint(resume)
        except (FileNotFoundError, ValueError) as err:
            raise CliError(f"--resume: {err}") from None
    try:
        critic = _dims(args.critic_hidden) if args.critic_hidden else None
        if args.small_net:
            actor = (256, 256, 128)
        elif args.hidden:
            actor = _dims(args.hidden)
        elif saved is not None:
            actor, critic = saved.mlp_hidden_dims, critic or saved.critic_hidden_dims
        else:
            actor = PHC_X_HIDDEN_DIMS
        # a resumed run keeps its critic's form (a value normaliser is part of the critic's saved state)
        critic_form = {} if saved is None else {"value_normalization": saved.value_normalization,
                                                "clip_value_loss": saved.clip_value_loss}
        args.ppo = ImitationPPOCfg(
            num_steps_per_env=args.horizon, save_interval=args.save_interval, learning_rate=args.lr, init_std=args.std,
            mlp_hidden_dims=tuple(actor), critic_hidden_dims=None if critic is None else tuple(critic),
            logger=args.logger, **critic_form,
        )
        if resume is not None:
            check_resumed_network(resume, args.ppo)
        if args.compact_checkpoint:
            check_imitation_state(args.ppo, args.compact_checkpoint)
    except ValueError as err:
        raise CliError(str(err)) from None


def _env_cfg(args, trained: dict | None = None):
    """The imitation env of the arguments; a resumed or evaluated run's own data where they say nothing."""
    from ..rl.imitation import ImitationEnvCfg

    trained = trained or {}
    cfg = ImitationEnvCfg(
        num_envs=args.envs,
        device=args.device,
        seed=args.seed,
        motions=args.motions or trained.get("motions", "procedural"),
        procedural_clips=args.clips or trained.get("procedural_clips", 400),
        motion_seed=trained.get("motion_seed", 0),
        max_clips=args.max_clips if args.max_clips is not None else trained.get("max_clips"),
    )
    if args.substeps is not None:
        cfg.scene.substeps = args.substeps
    return cfg


def _run(args) -> int:
    import contextlib

    from ._run_folder import discard_if_unstarted, new_run_dir

    if args.export_policy:
        from ..motion_prior.training import export_imitation_policy

        src, dst = args.export_policy
        out = export_imitation_policy(src, dst)
        print(f"wrote {out} ({out.stat().st_size / 2**20:.1f} MiB; from {src}, {Path(src).stat().st_size / 2**20:.1f} "
              "MiB): the policy alone, for --evaluate and `train distill --teacher`; it cannot be resumed")
        return 0
    if args.evaluate:
        return _evaluate(args, Path(args.evaluate))
    from ..motion_prior.training import ClipMiningCfg, ImitationTrainCfg, train_imitation

    run_dir = args.run_dir or str(new_run_dir("imitate"))
    cfg = ImitationTrainCfg(
        env=_env_cfg(args, args.trained.get("env")), ppo=args.ppo, max_iterations=args.max_iterations, run_dir=run_dir,
        resume=args.resume, bc_iterations=args.bc_iterations, max_minutes=args.minutes,
        compact_checkpoint=args.compact_checkpoint, keep_checkpoints=args.keep_checkpoints,
        clip_mining=ClipMiningCfg(interval=args.clip_mining_interval, share=args.clip_mining_share,
                                  weighting=args.clip_mining_weighting),
    )
    with discard_if_unstarted(run_dir) if not args.resume else contextlib.nullcontext():
        runner, run_dir = train_imitation(cfg)
    print(f"run directory: {run_dir}")
    if args.eval_clips > 0:
        from ..rl.ppo import latest_checkpoint

        args.max_clips = args.eval_clips
        args.trained = runner.omnigrasp_cfg
        return _evaluate(args, latest_checkpoint(run_dir), env=runner.env)
    return 0


def _evaluate(args, checkpoint: Path, env=None) -> int:
    from ..motion_prior.training import load_imitation_policy

    return evaluate_clips(args, lambda e: load_imitation_policy(checkpoint, e), args.trained.get("env", {}),
                          Path(args.out or checkpoint.parent), env=env)


def evaluate_clips(args, policy_factory, trained: dict, out: Path, *, env=None, what: str = "imitation") -> int:
    """Play ``--split``'s clips once each with the policy ``policy_factory(env)`` builds and write
    ``<out>/<what>_eval[_heldout].json|md`` (shared by ``train imitate`` and ``train distill --evaluate``).
    ``trained``: the env config the policy was trained on (its data is the default); ``env``: a built env whose
    clips are the train split."""
    from ..motion_prior.training import (
        ImitationEvalCfg,
        evaluate_imitation,
        heldout_motion_seed,
        imitation_results_markdown,
        write_imitation_results,
    )
    from ..rl.imitation import load_motion_lib

    motions = args.motions or trained.get("motions", "procedural")  # default: the checkpoint's own data
    seed = trained.get("motion_seed", 0)
    if args.split == "heldout":
        if motions != "procedural":
            raise CliError("--split heldout plays procedural clips of another seed than the checkpoint's; for "
                           "other data pass the held-out clips themselves (--motions FOLDER_OR_PT, --split train)")
        seed = heldout_motion_seed(seed)
    clips = args.clips or trained.get("procedural_clips", 400)
    if env is not None and args.split == "train":
        lib = env.motion_lib
    else:
        lib = load_motion_lib(motions, device=args.device, procedural_clips=clips, seed=seed)
    cfg = ImitationEvalCfg(device=args.device, max_clips=args.max_clips, max_worlds=args.envs)
    result = evaluate_imitation(policy_factory, lib, cfg)
    data = f"procedural seed {seed}" if motions == "procedural" else motions
    title = f"{args.split} split: {data} ({result['overall']['clips']} clips)"
    name = f"{what}_eval" if args.split == "train" else f"{what}_eval_{args.split}"
    js, md = write_imitation_results(result, out, title, name=name)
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
    add_device_argument(
        p, "device of the simulation and the networks", used_when=lambda a: not a.export_policy,
        load=lambda a: (a.envs, a.envs * a.horizon * a.max_iterations, "--envs 4 --small-net --max-iterations 5"))
    p.add_argument("--motions", default=None,
                   help='"procedural" (the generated dexterous set, the default), a folder of AMASS SMPL-X .npz files, '
                        "or a MotionLib .pt (--evaluate: default the checkpoint's data)")
    p.add_argument("--clips", type=positive_int, default=None,
                   help="clips of the procedural set (default: a resumed or evaluated checkpoint's, else 400)")
    p.add_argument("--max-clips", type=positive_int, default=None, help="use only the first N clips")
    p.add_argument("--max-iterations", type=positive_int, default=1000,
                   help="iterations to run; with --resume: this many more, after the checkpoint's own")
    p.add_argument("--horizon", type=positive_int, default=32, help="rollout length per iteration, in policy steps of 1/30 s")
    p.add_argument("--hidden", default=None,
                   help="actor MLP sizes, and the critic's unless --critic-hidden (default: a resumed checkpoint's, "
                        "else the paper's 2048,1536,1024,1024,512,512; resumable pieces: 512,512,256)")
    p.add_argument("--critic-hidden", default=None,
                   help="critic MLP sizes (default: a resumed checkpoint's, else the actor's; resumable pieces: 256,128)")
    p.add_argument("--small-net", action="store_true", help="MLP 256,256,128 (quick CPU runs)")
    p.add_argument("--lr", type=positive_float, default=2.0e-5, help="learning rate (paper 2e-5)")
    p.add_argument("--std", type=positive_float, default=0.05, help="fixed action σ (paper 0.05)")
    p.add_argument("--bc-iterations", type=nonnegative_int, default=0,
                   help="behaviour-cloning warm start on the reference poses before PPO (0: off, as the paper)")
    p.add_argument("--clip-mining-interval", type=nonnegative_int, default=0,
                   help="hard-negative mining of clips (PHC): re-weight the episode starts by the clips' failure "
                        "rates every N iterations (0: off, starts drawn by duration)")
    p.add_argument("--clip-mining-share", type=unit_interval, default=0.5,
                   help="share of the starts drawn by failure rate under clip mining; the rest by duration")
    p.add_argument("--clip-mining-weighting", choices=("rate", "count"), default="rate",
                   help="clip mining by failures over episodes (rate) or by failures (count, PHC's form)")
    p.add_argument("--substeps", type=positive_int, default=None,
                   help="integrator substeps per 1/60 s sim step (default: SceneCfg.substeps)")
    p.add_argument("--save-interval", type=positive_int, default=50, help="iterations between checkpoints")
    p.add_argument("--minutes", type=positive_float, default=None,
                   help="stop after this many minutes (checked every 10 iterations), with a checkpoint written "
                        "(default: no limit)")
    p.add_argument("--compact-checkpoint", metavar="FILE", default=None,
                   help="also keep the whole training state in FILE after every 10 iterations, compact (bf16 optimizer "
                        "moments; at most 16 MiB; resume from it with --resume FILE)")
    p.add_argument("--keep-checkpoints", type=nonnegative_int, default=3,
                   help="full checkpoints kept in the run folder (older ones are deleted; 0: keep all)")
    p.add_argument("--logger", choices=["tensorboard", "jsonl"], default="tensorboard",
                   help="rsl-rl's scalar log (curves.jsonl in the run folder is written either way)")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--run-dir", default=None, help="run folder (default runs/imitate/<date_time>)")
    p.add_argument("--resume", default=None, help='checkpoint to continue from, or "auto": the latest model_<iteration>.pt in --run-dir; '
                        "--max-iterations N then runs N more iterations")
    p.add_argument("--eval-clips", type=nonnegative_int, default=0, help="after training, evaluate on the first N clips (0: no)")
    p.add_argument("--evaluate", metavar="CKPT", default=None,
                   help="evaluate this checkpoint over the clips (success, E_g-mpjpe, E_mpjpe, E_acc, E_vel) instead of training")
    p.add_argument("--export-policy", nargs=2, metavar=("CKPT", "FILE"), default=None,
                   help="write CKPT's policy alone (actor and its normaliser, no critic or optimizer: a third of a "
                        "bounded state) to FILE, as a distillation teacher or for --evaluate, and exit")
    p.add_argument("--split", choices=["train", "heldout"], default="train",
                   help="--evaluate on the checkpoint's own clips (train) or on as many procedural clips of another "
                        "seed, which it never saw (heldout)")
    p.add_argument("--out", default=None, help="evaluation output folder (default: next to the checkpoint)")
    p.set_defaults(func=_run, check=_check)
