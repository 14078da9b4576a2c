"""Run folders and checkpoint files: the config a checkpoint carries, compact and policy-only copies, pruning,
resume lookup."""

from __future__ import annotations

import dataclasses
import os
import re
import time
from pathlib import Path

import torch


def checkpoint_cfg(checkpoint: str | Path) -> dict:
    """The run configuration a checkpoint carries under ``infos["omnigrasp"]`` ({} if none). Memory-mapped: the
    networks' tensors are not read, so asking a checkpoint for its config costs no full load."""
    return _infos(checkpoint).get("omnigrasp") or {}


def checkpoint_progress(checkpoint: str | Path) -> dict:
    """The run's totals a checkpoint carries under ``infos["progress"]`` (samples, wall-clock, env steps, the
    hard-negative miner's counts; {} if none), read memory-mapped as :func:`checkpoint_cfg` is."""
    return dict(_infos(checkpoint).get("progress") or {})


def _infos(checkpoint: str | Path) -> dict:
    data = torch.load(Path(checkpoint), map_location="cpu", weights_only=False, mmap=True)
    return data.get("infos") or {}


def compact_checkpoint(source: str | Path, target: str | Path) -> Path:
    """Write ``source``'s whole training state to ``target`` with the optimizer's moments in bf16 (the networks,
    normalisers, counters and infos unchanged): about half the size, and it resumes as the original does (torch's
    optimizer casts its state back to the parameters' fp32 on load). The optimizer is rsl-rl's
    ``optimizer_state_dict`` or, in a PULSE-X distillation checkpoint, ``optimizer``. Written atomically; returns
    ``target``."""
    data = torch.load(Path(source), map_location="cpu", weights_only=False)
    for optimizer in ("optimizer_state_dict", "optimizer"):
        opt = data.get(optimizer)
        if opt is None:
            continue
        for state in opt["state"].values():
            for key, value in state.items():
                if torch.is_tensor(value) and value.is_floating_point() and value.numel() > 1:
                    state[key] = value.to(torch.bfloat16)
    return _save_atomic(data, target)


def is_training_state(data: dict) -> bool:
    """Whether a loaded checkpoint holds the critic and the optimizer a resume needs (a :func:`policy_checkpoint`
    file holds the actor alone)."""
    return "critic_state_dict" in data and "optimizer_state_dict" in data


def policy_checkpoint(source: str | Path, target: str | Path) -> Path:
    """Write what playing and evaluating need of ``source`` to ``target``: the actor (with its observation
    normaliser), the iteration and the infos, without the critic and the optimizer. ``eval``, ``play``, the demo and
    :func:`load_policy` read it; it cannot be resumed. Written atomically; returns ``target``."""
    data = torch.load(Path(source), map_location="cpu", weights_only=False)
    keep = {k: data[k] for k in ("actor_state_dict", "iter", "infos") if k in data}
    return _save_atomic(keep, target)


def _save_atomic(data: dict, target: str | Path) -> Path:
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(target.name + ".tmp")
    torch.save(data, tmp)
    os.replace(tmp, target)
    return target


def prune_checkpoints(run_dir: str | Path, keep: int) -> list[Path]:
    """Delete all but the ``keep`` latest ``model_<it>.pt`` of ``run_dir`` (``keep`` 0: none); returns the deleted."""
    if keep <= 0:
        return []
    found = sorted(
        (int(m.group(1)), p) for p in Path(run_dir).glob("model_*.pt") if (m := re.fullmatch(r"model_(\d+)\.pt", p.name))
    )
    gone = [p for _, p in found[:-keep]]
    for p in gone:
        p.unlink(missing_ok=True)
    return gone


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The model_<iteration>.pt with the highest iteration in ``run_dir`` (None if there is none)."""
    best, best_it = None, -1
    for p in Path(run_dir).glob("model_*.pt"):
        m = re.fullmatch(r"model_(\d+)\.pt", p.name)
        if m and int(m.group(1)) > best_it:
            best, best_it = p, int(m.group(1))
    return best


def to_yaml_dict(obj) -> dict:
    """A dataclass config as plain YAML-able data: tuples become lists, functions (a reward or termination term's
    ``func``) their ``module:qualname``."""

    def clean(x):
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if callable(x):
            return f"{getattr(x, '__module__', '?')}:{getattr(x, '__qualname__', repr(x))}"
        return x

    return clean(dataclasses.asdict(obj))


def prepare_run_dir(run_dir: str | None, task: str, resume: str | None) -> tuple[Path, Path | None]:
    """Create a run folder (None: ``runs/<task>/<date_time>``) and find the checkpoint to resume from.

    Args:
        run_dir: the folder, or None for a new dated one.
        task: subfolder of ``runs/`` for new folders ("grasp", "imitate", "distill").
        resume: None (start afresh), "auto" (the latest ``model_<it>.pt`` in the folder, if any) or a path.

    Returns:
        (the folder, the checkpoint or None).
    """
    folder = Path(run_dir or Path("runs") / task / time.strftime("%Y-%m-%d_%H-%M-%S"))
    folder.mkdir(parents=True, exist_ok=True)
    checkpoint = None
    if resume == "auto":
        checkpoint = latest_checkpoint(folder)
    elif resume:
        checkpoint = Path(resume)
        if not checkpoint.is_file():
            raise FileNotFoundError(f"checkpoint {checkpoint} does not exist; pass a model_<it>.pt or --resume auto")
    return folder, checkpoint


def distributed_rank() -> tuple[int, int]:
    """(rank, world size) of this process under torchrun (0, 1 without it)."""
    return int(os.getenv("RANK", "0")), int(os.getenv("WORLD_SIZE", "1"))
