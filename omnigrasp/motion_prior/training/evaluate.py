"""Imitation evaluation as PHC / PULSE report it: every clip played once from its first frame.

A clip succeeds when it plays to its end without the mean body distance exceeding 0.5 m
(:func:`~omnigrasp.rl.imitation.env.eval_imitation_env_cfg`). The errors are PHC's
(:data:`~omnigrasp.rl.imitation.env.IMITATION_ERROR_NAMES`: E_g-mpjpe, E_mpjpe [mm], E_acc [mm/frame²], E_vel
[mm/frame], each a mean over the 52 bodies of one frame) and are reduced as PHC's ``compute_metrics_lite`` and its
player do: the frames of all successful clips concatenated, then one mean over them (a long clip weighs more than a
short one; ``*_all``: over the frames of every clip). ``per_clip`` holds each clip's own means.

Held-out clips are procedural clips of another seed (:func:`heldout_motion_seed`): clip i of a set depends only on
(seed, i), so they come from the same generator and never from the training set::

    omnigrasp train imitate --evaluate CKPT                    # the checkpoint's own (train) clips
    omnigrasp train imitate --evaluate CKPT --split heldout    # as many clips it never saw
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from ...rl.imitation import IMITATION_ERROR_NAMES, ImitationEnv, eval_imitation_env_cfg
from ...sim import SceneCfg

TABLE_COLUMNS = (
    ("success", "Succ", "%"),
    ("e_g_mpjpe", "E_g-mpjpe (mm)", ""),
    ("e_mpjpe", "E_mpjpe (mm)", ""),
    ("e_acc", "E_acc (mm/frame²)", ""),
    ("e_vel", "E_vel (mm/frame)", ""),
)
"""Columns of the paper's imitation table (appendix, dexterous AMASS)."""


@dataclass(kw_only=True)
class ImitationEvalCfg:
    """One imitation evaluation."""

    device: str = "cpu"
    """Torch / Warp device."""
    max_worlds: int = 4096
    """Worlds per batch (clips are run in batches of at most this many)."""
    max_clips: int | None = None
    """Evaluate only the first clips of the library."""
    seed: int = 1000
    """Seed of the env (only the auto-resets after a clip ends draw from it)."""
    scene: SceneCfg = field(default_factory=SceneCfg)
    """Physics settings."""


def heldout_motion_seed(train_seed: int) -> int:
    """The procedural seed of the held-out clips of an imitator trained on the procedural set of ``train_seed``."""
    return int(train_seed) + 1


def evaluate_imitation(
    policy_factory: Callable[[ImitationEnv], Callable],
    motion_lib,
    cfg: ImitationEvalCfg | None = None,
    *,
    progress: bool = True,
) -> dict:
    """Play every clip of ``motion_lib`` once with the policy and collect success and tracking errors.

    Args:
        policy_factory: builds the policy for an env (e.g. ``lambda env: load_imitation_policy(ckpt, env)``);
            the policy maps observations to actions and may have ``reset(dones)``.
        motion_lib: the clips (on ``cfg.device``).

    Returns:
        {"clips": [names], "per_clip": {metric: [C]}, "overall": {metric: value}} (JSON-serialisable; NaN
        as None).
    """
    cfg = cfg or ImitationEvalCfg()
    count = motion_lib.clip_count if cfg.max_clips is None else min(cfg.max_clips, motion_lib.clip_count)
    names = ["success", "frames", *IMITATION_ERROR_NAMES, *(f"{k}_frames" for k in IMITATION_ERROR_NAMES)]
    values = {k: np.full(count, np.nan) for k in names}
    batch = max(1, min(cfg.max_worlds, count))
    for start in range(0, count, batch):
        ids = torch.arange(start, min(start + batch, count), device=motion_lib.device)
        env = ImitationEnv(
            eval_imitation_env_cfg(num_envs=len(ids), device=cfg.device, seed=cfg.seed + start, scene=cfg.scene),
            motion_lib=motion_lib,
        )
        env.start_clips(ids)
        out = _run_clips(env, policy_factory(env), progress=progress)
        for k in names:
            values[k][start : start + len(ids)] = out[k]
    return summarize_imitation(values, motion_lib.names[:count])


def _run_clips(env: ImitationEnv, policy, *, progress: bool) -> dict[str, np.ndarray]:
    n = env.num_envs
    recorded = torch.zeros(n, dtype=torch.bool, device=env.device)
    keys = ["success", "frames", *IMITATION_ERROR_NAMES, *(f"{k}_frames" for k in IMITATION_ERROR_NAMES)]
    results = {k: torch.full((n,), float("nan"), device=env.device) for k in keys}
    longest = float(env.motion_lib.clip_duration[env.clip_ids].max())
    steps = math.ceil(longest / env.dt) + 2
    obs = env.get_observations()
    bar = tqdm(total=steps, desc=f"imitation eval, {n} clips", disable=not progress, leave=False)
    for step in range(steps):
        with torch.inference_mode():
            obs, _, done, _ = env.step(policy(obs))
            if hasattr(policy, "reset"):
                policy.reset(done)
        new = done & ~recorded
        for k in results:
            results[k] = torch.where(new, env.last_episode[k], results[k])
        recorded |= new
        bar.update(1)
        if step % 16 == 15 and bool(recorded.all()):
            break
    bar.close()
    return {k: v.cpu().numpy() for k, v in results.items()}


def summarize_imitation(values: dict[str, np.ndarray], clip_names: list[str]) -> dict:
    """Overall numbers from per-clip values: the success rate over clips, and each error over the frames of the
    successful clips (``*_all``: of every clip), PHC's reduction. ``values[f"{error}_frames"]`` weighs each clip's
    mean by its frames; without it every clip weighs the same."""
    ok = values["success"] == 1.0

    def mean(x: np.ndarray) -> float | None:
        x = x[np.isfinite(x)]
        return float(x.mean()) if len(x) else None

    def frame_mean(k: str, rows: np.ndarray) -> float | None:
        weights = values.get(f"{k}_frames")
        if weights is None:
            return mean(values[k][rows])
        x, w = values[k][rows], weights[rows]
        keep = np.isfinite(x) & np.isfinite(w) & (w > 0)
        return float((x[keep] * w[keep]).sum() / w[keep].sum()) if keep.any() else None

    every = np.ones_like(ok)
    overall = {"clips": len(clip_names), "success": mean(values["success"])}
    for k in IMITATION_ERROR_NAMES:
        overall[k] = frame_mean(k, ok)
        overall[f"{k}_all"] = frame_mean(k, every)
    per_clip = {k: [None if not np.isfinite(v) else float(v) for v in values[k]] for k in values}
    return {"clips": list(clip_names), "per_clip": per_clip, "overall": overall}


def imitation_results_markdown(result: dict, title: str) -> str:
    """The paper's imitation table row for one result."""
    o = result["overall"]
    head = "| " + " | ".join(["data"] + [label for _, label, _ in TABLE_COLUMNS]) + " |"
    sep = "|" + "---|" * (len(TABLE_COLUMNS) + 1)
    cells = [title]
    for key, _, unit in TABLE_COLUMNS:
        v = o.get(key)
        cells.append("n/a" if v is None else (f"{100 * v:.1f}%" if unit == "%" else f"{v:.1f}"))
    return "\n".join([head, sep, "| " + " | ".join(cells) + " |"])


def write_imitation_results(result: dict, out: str | Path, title: str, *, name: str = "imitation_eval") -> tuple[Path, Path]:
    """Write ``<out>/<name>.json`` and ``<out>/<name>.md``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    js = out / f"{name}.json"
    md = out / f"{name}.md"
    js.write_text(json.dumps(result, indent=2))
    md.write_text(f"# Imitation evaluation: {title}\n\n{imitation_results_markdown(result, title)}\n")
    return js, md
