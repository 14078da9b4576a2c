"""Evaluation as the paper does it (docs/evaluation.md): every object, R repeats, metrics as mean ± std over repeats,
a per-object breakdown, and the paper's table layout."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ...objects import ObjectAsset
from .env import GraspEnv, GraspEnvCfg, eval_grasp_env_cfg
from .metrics import METRIC_NAMES
from .rollout import FirstEpisodes

TABLE_COLUMNS = (
    ("succ_grasp", "Succ_grasp", "%"),
    ("succ_traj", "Succ_traj", "%"),
    ("ttr", "TTR", "%"),
    ("e_pos", "E_pos (mm)", ""),
    ("e_rot", "E_rot (rad)", ""),
    ("e_acc", "E_acc (mm/frame²)", ""),
    ("e_vel", "E_vel (mm/frame)", ""),
)
"""Columns of the results table: the paper's five, then the two motion-quality errors."""

ERRORS_OVER_SUCCESS = ("ttr", "e_pos", "e_rot", "e_acc", "e_vel")
"""Metrics averaged over successful trajectories only (as the ref impl's evaluation)."""


@dataclass(kw_only=True)
class EvalCfg:
    """One evaluation."""

    repeats: int = 10
    """Episodes per object (the paper averages over 10 runs)."""
    protocol: str = "generated"
    """"generated", "lift" or "given"."""
    given_trajectory: str | None = None
    obs_noise: float = 0.0
    """Uniform observation noise ±obs_noise (robustness: 0.01)."""
    seed: int = 1000
    device: str = "cpu"
    max_worlds: int = 4096
    """Worlds per batch (objects × repeats are run in batches of at most this many)."""


def evaluate(
    policy_factory: Callable[[GraspEnv], Callable],
    objects: Sequence[ObjectAsset],
    cfg: EvalCfg,
    *,
    env_cfg: GraspEnvCfg | None = None,
    action_decoder=None,
    progress: bool = True,
) -> dict:
    """Run every object ``cfg.repeats`` times (one episode per world) and collect the metrics.

    Args:
        policy_factory: builds the policy for an env (e.g. ``lambda env: load_policy(ckpt, env)``); the
            policy maps observations to actions and may have ``reset(dones)``.
        objects: the objects to evaluate.
        env_cfg: base env settings (defaults: the evaluation setting, termination at 0.25 m).
        action_decoder: the latent-action decoder of a latent-action policy (see ``checkpoint_action_decoder``).

    Returns:
        {"episodes": {metric: [O, R] list}, "per_object": {...}, "overall": {metric: {"mean", "std"}}, ...}
    """
    base = env_cfg or eval_grasp_env_cfg()
    o, r = len(objects), cfg.repeats
    values = np.full((len(METRIC_NAMES), o, r), np.nan)
    pairs = [(i, k) for i in range(o) for k in range(r)]
    batch = max(1, min(cfg.max_worlds, len(pairs)))
    for start in range(0, len(pairs), batch):
        chunk = pairs[start : start + batch]
        ids = sorted({i for i, _ in chunk})
        local = {obj: j for j, obj in enumerate(ids)}
        env = GraspEnv(
            GraspEnvCfg(
                **{
                    **base.__dict__,
                    "num_envs": len(chunk),
                    "device": cfg.device,
                    "seed": cfg.seed + start,
                    "protocol": cfg.protocol,
                    "given_trajectory": cfg.given_trajectory,
                    "obs_noise": cfg.obs_noise,
                    "table_remove_time_s": base.table_remove_time_s,
                }
            ),
            objects=[objects[i] for i in ids],
            object_ids=[local[i] for i, _ in chunk],
            action_decoder=action_decoder,
        )
        metrics = _run_one_episode_each(env, policy_factory(env), progress=progress)
        for name_index, name in enumerate(METRIC_NAMES):
            col = metrics[name]
            for w, (i, k) in enumerate(chunk):
                values[name_index, i, k] = col[w]
    return summarize(values, [a.name for a in objects], cfg)


def _run_one_episode_each(env: GraspEnv, policy, *, progress: bool) -> dict[str, np.ndarray]:
    episodes = FirstEpisodes(env, policy)
    bar = tqdm(total=env.max_episode_length + 1, desc=f"eval {env.num_envs} worlds", disable=not progress, leave=False)
    for step in range(env.max_episode_length + 1):
        episodes.step()
        bar.update(1)
        if step % 30 == 29 and bool(episodes.finished.all()):
            break
    bar.total = bar.n  # every episode ended before the step limit: the bar ends full at the steps it took
    bar.refresh()
    bar.close()
    return episodes.metrics()


def summarize(values: np.ndarray, names: list[str], cfg: EvalCfg) -> dict:
    """Per-object means, and mean ± std over repeats of the per-repeat means over objects."""
    idx = {k: i for i, k in enumerate(METRIC_NAMES)}
    succ = values[idx["succ_traj"]] > 0.5  # [O, R]

    def masked(name: str) -> np.ndarray:
        v = values[idx[name]].copy()
        if name in ERRORS_OVER_SUCCESS:
            v[~succ] = np.nan
        return v

    def nanmean(a, axis=None):
        with np.errstate(all="ignore"):
            return np.nanmean(a, axis=axis) if np.isfinite(a).any() else np.full(np.mean(a, axis=axis).shape, np.nan)

    overall, per_object = {}, {n: {} for n in names}
    for name in METRIC_NAMES:
        v = masked(name)
        per_repeat = np.array([nanmean(v[:, k]) for k in range(v.shape[1])])
        finite = per_repeat[np.isfinite(per_repeat)]
        overall[name] = {
            "mean": float(finite.mean()) if len(finite) else math.nan,
            "std": float(finite.std()) if len(finite) else math.nan,
        }
        for i, n in enumerate(names):
            row = v[i][np.isfinite(v[i])]
            per_object[n][name] = float(row.mean()) if len(row) else math.nan
    return {
        "protocol": cfg.protocol,
        "repeats": cfg.repeats,
        "obs_noise": cfg.obs_noise,
        "objects": names,
        "overall": overall,
        "per_object": per_object,
        "episodes": {name: values[idx[name]].tolist() for name in METRIC_NAMES},
    }


def _fmt(name: str, mean: float, std: float | None = None) -> str:
    if not math.isfinite(mean):
        return "–"
    scale = 100.0 if name in ("succ_grasp", "succ_traj", "ttr") else 1.0
    unit = "%" if scale == 100.0 else ""
    text = f"{scale * mean:.1f}{unit}" if scale == 100.0 else f"{mean:.3g}"
    if std is not None and math.isfinite(std):
        text += f" ± {scale * std:.1f}{unit}" if scale == 100.0 else f" ± {std:.2g}"
    return text


def results_markdown(result: dict, split_name: str) -> str:
    """The paper's table layout plus the per-object breakdown, as Markdown."""
    head = "| split | " + " | ".join(c[1] for c in TABLE_COLUMNS) + " |"
    sep = "|---" * (len(TABLE_COLUMNS) + 1) + "|"
    o = result["overall"]
    row = f"| {split_name} | " + " | ".join(_fmt(k, o[k]["mean"], o[k]["std"]) for k, _, _ in TABLE_COLUMNS) + " |"
    lines = [
        f"# Evaluation: {split_name}",
        "",
        f"Protocol `{result['protocol']}`, {result['repeats']} repeats per object, observation noise ±{result['obs_noise']}. "
        "Mean ± std over repeats; TTR and errors over successful trajectories.",
        "",
        head,
        sep,
        row,
        "",
        "## Per object",
        "",
        "| object | " + " | ".join(c[1] for c in TABLE_COLUMNS) + " |",
        sep,
    ]
    for name, m in result["per_object"].items():
        lines.append(f"| {name} | " + " | ".join(_fmt(k, m[k]) for k, _, _ in TABLE_COLUMNS) + " |")
    return "\n".join(lines) + "\n"


def write_results(result: dict, out_dir: str | Path, split_name: str) -> tuple[Path, Path]:
    """Write results.json and results.md into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    js = out / "results.json"
    md = out / "results.md"
    js.write_text(json.dumps(result, indent=2, allow_nan=True))
    md.write_text(results_markdown(result, split_name))
    return js, md
