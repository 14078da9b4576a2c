"""Inputs checked before any work starts (no objects built, no env): grasp checkpoints, the motion prior they
were trained through, trajectory files and object sets. Each failure is a :class:`CliError` of one line that
names the file or value and the fix."""

from __future__ import annotations

import hashlib
import zipfile
from dataclasses import dataclass
from pathlib import Path

from ._parser import CliError

GRASP_CHECKPOINT_HINT = "pass a model_<iteration>.pt written by `omnigrasp train grasp` (in runs/grasp/<date_time>/)"
"""The fix named by every error about a checkpoint that is not a usable grasp checkpoint."""

_OTHER_FORMATS = {
    "omnigrasp.pulsex_prior": "a motion prior file (decoder + prior), not a policy: train a grasp policy through it "
    "with `omnigrasp train grasp --prior FILE`",
    "omnigrasp.pulsex_distill": "a PULSE-X distillation checkpoint (`omnigrasp train distill`), not a grasp policy: "
    "its run folder's prior file goes to `omnigrasp train grasp --prior FILE`",
}
"""The ``format`` tags of omnigrasp's other files, and what to do with them instead."""


@dataclass(frozen=True, kw_only=True)
class GraspCheckpoint:
    """What a grasp checkpoint says about itself, read without loading its networks."""

    path: Path
    config: dict
    """The run configuration under ``infos["omnigrasp"]`` (``TrainCfg`` as YAML data, plus ``prior_fingerprint``)."""
    iteration: int
    """The last finished iteration of the run that wrote it."""
    resumable: bool = True
    """Whether it holds the critic and the optimizer (a training state); a policy file (``policy_checkpoint``) does not."""

    @property
    def action(self) -> str:
        """"latent" or "joint"."""
        return self.config.get("action", "joint")

    @property
    def joint_actions(self) -> str:
        """The joint-action mapping it was trained with ("delta" or "absolute"; absolute before delta actions)."""
        return ((self.config.get("env") or {}).get("action") or {}).get("mode", "absolute")


def read_grasp_checkpoint(path: str | Path) -> GraspCheckpoint:
    """The header of a grasp checkpoint; raises :class:`CliError` for a file that is missing, empty, truncated,
    not a PyTorch checkpoint, not written by omnigrasp, or of another task (PHC-X, PULSE-X, a prior file).

    Reads with ``weights_only=True`` and memory-mapped: nothing in the file is executed and its tensors are not
    read into memory.
    """
    path = Path(path)
    if path.is_dir():
        from ..rl.ppo import latest_checkpoint

        latest = latest_checkpoint(path)
        hint = f"e.g. its latest, {latest}" if latest else GRASP_CHECKPOINT_HINT
        raise CliError(f"checkpoint {path} is a folder, not a file; pass one of its model_<iteration>.pt ({hint})")
    if not path.is_file():
        raise CliError(f"checkpoint {path} does not exist; {GRASP_CHECKPOINT_HINT}")
    size = path.stat().st_size
    if size == 0:
        raise CliError(f"checkpoint {path} is empty (0 bytes); {GRASP_CHECKPOINT_HINT}")
    if not zipfile.is_zipfile(path):
        with path.open("rb") as f:
            starts_as_zip = f.read(4) == b"PK\x03\x04"
        what = (f"is truncated ({size:,} bytes, the end of the file is missing: an interrupted copy or write?)"
                if starts_as_zip else "is not a PyTorch checkpoint (not a torch.save file)")
        raise CliError(f"checkpoint {path} {what}; {GRASP_CHECKPOINT_HINT}")
    data = _load_header(path)
    if isinstance(data, dict) and data.get("format") in _OTHER_FORMATS:
        raise CliError(f"{path} is {_OTHER_FORMATS[data['format']]}; for this command {GRASP_CHECKPOINT_HINT}")
    infos = data.get("infos") if isinstance(data, dict) else None
    config = infos.get("omnigrasp") if isinstance(infos, dict) else None
    if not isinstance(config, dict) or not config:
        raise CliError(f"{path} is a PyTorch file without omnigrasp's run config (infos['omnigrasp']): it was not "
                       f"written by omnigrasp; {GRASP_CHECKPOINT_HINT}")
    if config.get("task") == "imitate":
        raise CliError(f"{path} is a PHC-X imitation checkpoint (`omnigrasp train imitate`), not a grasp policy: "
                       f"evaluate it with `omnigrasp train imitate --evaluate {path}`; for this command "
                       f"{GRASP_CHECKPOINT_HINT}")
    if config.get("task") not in (None, "grasp") or not isinstance(config.get("ppo"), dict):
        raise CliError(f"{path} holds an omnigrasp config of task {config.get('task')!r} without grasp PPO settings; "
                       f"{GRASP_CHECKPOINT_HINT}")
    if config.get("action", "joint") not in ("latent", "joint"):
        raise CliError(f"{path} names the action space {config.get('action')!r}, expected 'latent' or 'joint'; "
                       f"{GRASP_CHECKPOINT_HINT}")
    from ..rl.ppo import is_training_state

    resumable = is_training_state(data)
    return GraspCheckpoint(path=path, config=config, iteration=int(data.get("iter", 0)), resumable=resumable)


def _load_header(path: Path):
    import pickle

    import torch

    try:
        return torch.load(path, map_location="cpu", weights_only=True, mmap=True)
    except pickle.UnpicklingError as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise CliError(f"checkpoint {path} holds objects other than tensors and plain data ({first[:80]}): it is "
                       f"not an omnigrasp checkpoint; {GRASP_CHECKPOINT_HINT}") from None
    except (RuntimeError, OSError, EOFError, ValueError, KeyError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise CliError(f"checkpoint {path} cannot be read as a PyTorch checkpoint ({first[:120]}); "
                       f"{GRASP_CHECKPOINT_HINT}") from None


def prior_path_of(prior: str | None) -> Path:
    """The motion prior file a ``--prior`` value (or a checkpoint's recorded ``prior``) names; None: the shipped one."""
    from ..motion_prior import default_prior_path

    return Path(prior) if prior else default_prior_path()


def check_checkpoint_prior(ckpt: GraspCheckpoint, prior: str | None = None, *, for_resume: bool = False) -> None:
    """Raise :class:`CliError` unless the latent-action ``ckpt`` can run through the motion prior ``prior`` (None:
    the one the checkpoint names): the file must exist and be the one it was trained through (same SHA-256).
    Joint-action checkpoints and older ones without a recorded fingerprint pass."""
    if ckpt.action != "latent":
        return
    named = prior if prior is not None else ckpt.config.get("prior")
    path = prior_path_of(named)
    fix = ("pass the prior file it was trained with (--prior FILE)" if for_resume else
           "restore that file (the priors shipped earlier are in the git history of assets/priors/pulsex_small.pt)")
    if not path.is_file():
        raise CliError(f"{ckpt.path} acts through the motion prior {path}, which does not exist; {fix}")
    expected = ckpt.config.get("prior_fingerprint")
    if expected is None:
        return
    actual = hashlib.sha256(path.read_bytes()).hexdigest()
    if actual != expected:
        trained = ckpt.config.get("prior") or "the shipped prior (assets/priors/pulsex_small.pt)"
        raise CliError(f"{ckpt.path} was trained through the motion prior {trained} with SHA-256 {expected[:12]}…, "
                       f"but {path} is now {actual[:12]}…: {fix}")


def check_resume(ckpt: GraspCheckpoint, *, action: str, prior: str | None, ppo, joint_actions: str | None = None) -> None:
    """Raise :class:`CliError` unless a run with ``action``, ``prior``, PPO settings ``ppo`` (a ``PPOCfg``) and joint-
    action mapping ``joint_actions`` can continue ``ckpt``: a training state, the same action space and mapping, the
    same motion prior, the same network sizes."""
    if ckpt.action != action:
        raise CliError(f"--resume {ckpt.path}: it was trained with --action {ckpt.action}, this run asks for --action "
                       f"{action}; pass --action {ckpt.action} (or start a new run without --resume)")
    check_checkpoint_prior(ckpt, prior, for_resume=True)
    saved = type(ppo).from_checkpoint(ckpt.config["ppo"])
    layout = ("rnn_type", "rnn_hidden_dim", "mlp_hidden_dims", "critic_hidden_dims")
    if any(getattr(saved, k) != getattr(ppo, k) for k in layout):
        raise CliError(f"--resume {ckpt.path}: its network is {_network(saved)}, this run builds {_network(ppo)}; "
                       "pass the size options it was trained with (--small-net or not)")
    if action == "joint" and joint_actions is not None and ckpt.action == "joint" and ckpt.joint_actions != joint_actions:
        raise CliError(f"--resume {ckpt.path}: it was trained with --joint-actions {ckpt.joint_actions}, this run asks "
                       f"for --joint-actions {joint_actions}; pass --joint-actions {ckpt.joint_actions}")
    if not ckpt.resumable:
        raise CliError(f"--resume {ckpt.path}: it is a policy file (actor only, for play, eval and the demo), not a "
                       "training state; resume from the run's model_<iteration>.pt or its --compact-checkpoint file")


def _network(ppo) -> str:
    rnn = f"{ppo.rnn_type.upper()} {ppo.rnn_hidden_dim} + " if ppo.rnn_type else ""
    return f"{rnn}MLP {list(ppo.mlp_hidden_dims)}"


def check_trajectory(protocol: str, trajectory: str | None) -> None:
    """``--protocol given`` needs ``--trajectory FILE``, an existing file; the other protocols take none."""
    if protocol == "given" and not trajectory:
        raise CliError("--protocol given needs --trajectory FILE.npz (the reference trajectory to follow)")
    if protocol != "given" and trajectory:
        raise CliError(f"--trajectory {trajectory} is only read with --protocol given (this run: --protocol {protocol})")
    if trajectory and not Path(trajectory).is_file():
        raise CliError(f"--trajectory {trajectory} does not exist; pass the .npz of the reference trajectory")


def check_generator(protocol: str, generator: str, pace: float) -> None:
    """``--generator`` and ``--pace`` shape the random trajectories: only ``--protocol generated`` reads them."""
    if protocol != "generated" and (generator != "paper" or pace != 1.0):
        raise CliError(f"--generator {generator} --pace {pace:g} shape the random trajectories of --protocol generated; "
                       f"this run's --protocol is {protocol}: drop them or pass --protocol generated")


def check_suffix(option: str, path: str | None, suffixes: tuple[str, ...]) -> None:
    """An output file ``path`` given to ``option`` must end in one of ``suffixes`` (checked before the work that
    would write it)."""
    if path and Path(path).suffix.lower() not in suffixes:
        raise CliError(f"{option} {path}: the file name must end in one of {', '.join(suffixes)}")


def check_object_set(name: str, split: str) -> list:
    """The sources of set ``name``'s ``split`` (nothing is built); :class:`CliError` for an unknown set or split, or
    an empty split."""
    from ..objects import ObjectSetError, object_sources

    try:
        sources = object_sources(name, split)
    except ObjectSetError as err:
        raise CliError(str(err)) from None
    if not sources:
        raise CliError(f"object set {name!r} has no objects in split {split!r}; see `omnigrasp objects show {name}`")
    return sources
