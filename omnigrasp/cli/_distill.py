"""``omnigrasp train distill``: PULSE-X by online distillation (DAgger) of a PHC-X checkpoint."""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from ._imitate import _dims, _resume_path
from ._parser import CliError, add_device_argument, nonnegative_int, positive_float, positive_int


def _action_loss(text: str) -> str:
    """``--action-loss``: one of the motion prior's ``ACTION_LOSSES`` (read when the option is parsed, so that building
    the parser imports no training code)."""
    from ..motion_prior import ACTION_LOSSES

    if text not in ACTION_LOSSES:
        raise argparse.ArgumentTypeError(f"must be one of {', '.join(ACTION_LOSSES)}, got {text!r}")
    return text


def _check(args) -> None:
    """Before any work: the teacher, the checkpoint a resume continues (its networks become this run's defaults) and
    whether the compact state asked for fits one state file."""
    import torch

    from ..motion_prior import PulseXCfg
    from ..motion_prior.training import (
        check_distillation_state,
        check_resumed_pulsex,
        read_imitation_checkpoint,
        saved_pulsex_cfg,
    )

    if args.evaluate:
        try:
            data = torch.load(args.evaluate, map_location="cpu", weights_only=True)
        except Exception:  # missing, not a torch file, truncated, or pickled objects
            data = None
        if not isinstance(data, dict) or data.get("format") != "omnigrasp.pulsex_distill":
            raise CliError(f"--evaluate {args.evaluate} is not a PULSE-X distillation checkpoint; pass a "
                           "model_<it>.pt or state file written by `omnigrasp train distill`")
        args.trained = data.get("cfg") or {}
        return
    if not args.teacher:
        raise CliError("train distill needs --teacher CKPT (a PHC-X checkpoint of `omnigrasp train imitate`), or "
                       "--evaluate STATE to evaluate a distillation")
    try:
        args.teacher_cfg = read_imitation_checkpoint(args.teacher)[0]
    except (FileNotFoundError, ValueError) as err:
        raise CliError(f"--teacher: {err}") from None
    resume = _resume_path(args, "distill")
    saved = None
    if resume is not None:
        try:
            data = torch.load(resume, map_location="cpu", weights_only=True)
        except Exception:  # not a torch file, truncated, or pickled objects
            data = None
        if not isinstance(data, dict) or data.get("format") != "omnigrasp.pulsex_distill":
            raise CliError(f"--resume {resume} is not a PULSE-X distillation checkpoint; pass a model_<it>.pt or "
                           "state file written by `omnigrasp train distill`")
        saved = saved_pulsex_cfg(data)
    try:
        if args.small_net:
            dims = {k: (256, 256) for k in ("encoder", "prior", "decoder")}
        else:
            base = _dims(args.hidden) if args.hidden else None
            dims = {}
            for part in ("encoder", "prior", "decoder"):
                given = getattr(args, f"{part}_hidden")
                fallback = base or getattr(saved or PulseXCfg(), f"{part}_hidden_dims")
                dims[part] = _dims(given) if given else tuple(fallback)
        latent = args.latent_dim or (saved.latent_dim if saved else 48)
        args.pulse = PulseXCfg(latent_dim=latent, encoder_hidden_dims=dims["encoder"],
                               prior_hidden_dims=dims["prior"], decoder_hidden_dims=dims["decoder"])
        if saved is not None:
            check_resumed_pulsex(resume, data, args.pulse)
        if args.compact_checkpoint:
            check_distillation_state(args.pulse, args.compact_checkpoint)
    except ValueError as err:
        raise CliError(str(err)) from None


def _run(args) -> int:
    import contextlib

    if args.evaluate:
        from ..motion_prior.training import load_pulsex, pulsex_policy
        from ._imitate import evaluate_clips

        checkpoint = Path(args.evaluate)
        return evaluate_clips(args, lambda e: pulsex_policy(load_pulsex(checkpoint, device=args.device)),
                              args.trained.get("env", {}), Path(args.out or checkpoint.parent), what="pulsex")

    from ..motion_prior.training import DistillCfg, train_distillation
    from ..rl.imitation import ImitationEnvCfg
    from ._run_folder import discard_if_unstarted, new_run_dir

    run_dir = args.run_dir or str(new_run_dir("distill"))
    t_env = args.teacher_cfg.get("env", {})
    env = ImitationEnvCfg(
        num_envs=args.envs,
        device=args.device,
        seed=args.seed,
        motions=args.motions or t_env.get("motions", "procedural"),
        procedural_clips=args.clips or t_env.get("procedural_clips", 400),
        motion_seed=t_env.get("motion_seed", 0),
        max_clips=args.max_clips if args.max_clips is not None else t_env.get("max_clips"),
    )
    substeps = args.substeps if args.substeps is not None else t_env.get("scene", {}).get("substeps")
    if substeps is not None:  # the student acts in the teacher's physics unless told otherwise
        env.scene.substeps = substeps
    cfg = DistillCfg(
        teacher=args.teacher,
        env=env,
        pulse=args.pulse,
        num_steps_per_env=args.horizon,
        learning_rate=args.lr,
        kl_coef_min=args.kl_min,
        kl_coef_max=args.kl_max,
        kl_anneal_iterations=args.kl_anneal,
        action_loss=args.action_loss,
        max_iterations=args.max_iterations,
        max_wall_s=None if args.minutes is None else 60.0 * args.minutes,
        save_interval=args.save_interval,
        compact_checkpoint=args.compact_checkpoint,
        keep_checkpoints=args.keep_checkpoints,
        run_dir=run_dir,
        resume=args.resume,
        seed=args.seed,
    )
    with discard_if_unstarted(run_dir) if not args.resume else contextlib.nullcontext():
        result = train_distillation(cfg)
    print(f"run directory: {result.run_dir}")
    prior = result.prior_path
    if args.out and Path(args.out).resolve() != Path(result.prior_path).resolve():  # --out may name the run's own file
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        prior = Path(shutil.copyfile(result.prior_path, args.out))
    print(f"motion prior (decoder + prior): {prior}  -> omnigrasp train grasp --action latent --prior {prior}")
    return 0


def register(tasks) -> None:
    """Add ``distill`` to the ``omnigrasp train`` tasks."""
    p = tasks.add_parser(
        "distill", help="distil PHC-X into the PULSE-X motion prior",
        description="Online distillation (DAgger) of a PHC-X checkpoint into PULSE-X: encoder, prior, decoder.",
    )
    p.add_argument("--teacher", default=None, metavar="CKPT",
                   help="PHC-X checkpoint or state file (omnigrasp train imitate); needed to train")
    p.add_argument("--envs", type=positive_int, default=4096, help="parallel worlds")
    add_device_argument(p, "device of the simulation and the networks", load=lambda a: (
        a.envs, a.envs * a.horizon * a.max_iterations, "--envs 4 --small-net --max-iterations 5"))
    p.add_argument("--motions", default=None, help="motion data (default: the teacher's)")
    p.add_argument("--clips", type=positive_int, default=None, help="clips of the procedural set (default: the teacher's)")
    p.add_argument("--max-clips", type=positive_int, default=None, help="use only the first N clips (default: the teacher's)")
    p.add_argument("--max-iterations", type=positive_int, default=1000,
                   help="iterations to run; with --resume: this many more, after the checkpoint's own")
    p.add_argument("--horizon", type=positive_int, default=32, help="rollout length per iteration, in policy steps of 1/30 s")
    p.add_argument("--latent-dim", type=positive_int, default=None,
                   help="latent size (default: a resumed checkpoint's, else the paper's 48)")
    p.add_argument("--hidden", default=None,
                   help="encoder, prior and decoder MLP sizes (default: a resumed checkpoint's, else the paper's "
                        "3096,2048,1024)")
    for part, bounded in (("encoder", "384,256"), ("prior", "256,256"), ("decoder", "512,512")):
        p.add_argument(f"--{part}-hidden", default=None,
                       help=f"{part} MLP sizes, instead of --hidden's (resumable pieces: {bounded})")
    p.add_argument("--small-net", action="store_true", help="MLPs 256,256 (quick CPU runs)")
    p.add_argument("--lr", type=positive_float, default=5.0e-4, help="learning rate (paper 5e-4)")
    p.add_argument("--kl-min", type=positive_float, default=1.0e-3, help="KL weight β at the start of the warm-up")
    p.add_argument("--kl-max", type=positive_float, default=1.0e-2, help="KL weight β after the warm-up")
    p.add_argument("--kl-anneal", type=positive_int, default=1000, help="iterations of the linear β warm-up")
    p.add_argument("--action-loss", default="norm", type=_action_loss, metavar="LOSS",
                   help="reduction of the action error over the hinges: norm (its norm, PULSE's code) or mse (its "
                        "mean square)")
    p.add_argument("--substeps", type=positive_int, default=None,
                   help="integrator substeps per 1/60 s sim step (default: SceneCfg.substeps)")
    p.add_argument("--save-interval", type=positive_int, default=50, help="iterations between checkpoints")
    p.add_argument("--minutes", type=positive_float, default=None,
                   help="stop after the first iteration that ends past this many minutes, with a checkpoint written "
                        "(default: no limit)")
    p.add_argument("--compact-checkpoint", metavar="FILE", default=None,
                   help="also keep the whole training state in FILE with every checkpoint, compact (bf16 optimizer "
                        "moments; at most 16 MiB; resume from it with --resume FILE)")
    p.add_argument("--keep-checkpoints", type=nonnegative_int, default=3,
                   help="full checkpoints kept in the run folder (older ones are deleted; 0: keep all)")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--run-dir", default=None, help="run folder (default runs/distill/<date_time>)")
    p.add_argument("--resume", default=None, help='checkpoint to continue from, or "auto": the latest model_<iteration>.pt in --run-dir; '
                        "--max-iterations N then runs N more iterations")
    p.add_argument("--out", default=None,
                   help="also copy the prior file here (e.g. assets/priors/mine.pt); --evaluate: the output folder "
                        "(default: next to the checkpoint)")
    p.add_argument("--evaluate", metavar="CKPT", default=None,
                   help="evaluate this distillation checkpoint's encoder → decoder over the clips (success, E_g-mpjpe, "
                        "E_mpjpe, E_acc, E_vel; the teacher's numbers come from train imitate --evaluate) instead of "
                        "training")
    p.add_argument("--split", choices=["train", "heldout"], default="train",
                   help="--evaluate on the run's own clips (train) or on as many procedural clips of another seed "
                        "(heldout)")
    p.set_defaults(func=_run, check=_check)
