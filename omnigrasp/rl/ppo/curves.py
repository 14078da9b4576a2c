"""Per-iteration learning curves: JSONL records flushed as they come, and a hook that turns each PPO iteration of
an rsl-rl runner into a record (used by ``train_grasp`` and by the benchmark scripts)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import torch
from rsl_rl.modules import EmpiricalNormalization

from .update import UPDATE_DIAGNOSTICS


class Curve:
    """Records appended to a JSONL file (one write per record) and kept in memory.

    ``fields`` (e.g. ``stage="imitation"``) lead every record; ``fresh`` empties the file first.
    """

    def __init__(self, path: str | Path, *, fresh: bool = False, **fields):
        self.path, self.fields = Path(path), fields
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if fresh:
            self.path.write_text("")
        self.records: list[dict] = []

    def add(self, rec: dict) -> None:
        rec = {**self.fields, **rec}
        self.records.append(rec)
        with self.path.open("a") as f:
            f.write(json.dumps(rec) + "\n")


def extras_mean(ep_extras: list[dict], key: str) -> float | None:
    """Mean of one logged key over the episode extras rsl-rl gathered in an iteration (None if never logged)."""
    vals = [torch.as_tensor(e[key], dtype=torch.float32).reshape(-1) for e in ep_extras if key in e]
    return float(torch.cat(vals).mean()) if vals else None


def ppo_state(kw: dict, storage=None, normalizer=None) -> dict:
    """The optimiser's state after one PPO iteration, from what rsl-rl's ``logger.log`` receives (``kw``): the
    learning rate the adaptive schedule set, the policy's mean action std, the update's mean losses (value,
    surrogate, entropy) and how far it moved the policy (``omnigrasp.rl.ppo.update.UPDATE_DIAGNOSTICS``). A curve that
    carries them shows why a run stalls or collapses. With the runner's rollout ``storage``
    (``runner.alg.storage``: cleared, not overwritten, by the update) also the iteration's extremes: the largest
    |reward|, |return| and |raw observation| of any world and step, which show whether an outlier (a world whose
    physics blew up, a reward term without bound) came before a collapse. With the actor's observation
    ``normalizer`` (``runner.alg.actor.obs_normalizer``) also the largest |normalised policy observation| before
    any clip (``PPOCfg.obs_clip``): whether a long-silent dimension came in large."""
    state = {
        "learning_rate": float(kw["learning_rate"]),
        "action_std": float(torch.as_tensor(kw["action_std"]).float().mean()),
        # rsl-rl's losses as <name>_loss; HostLightPPO's diagnostics under their own names
        **{name if name in UPDATE_DIAGNOSTICS else f"{name}_loss": float(value)
           for name, value in kw["loss_dict"].items()},
    }
    if storage is not None:
        state["reward_max_abs"] = float(storage.rewards.abs().max())
        state["return_max_abs"] = float(storage.returns.abs().max())
        for group, obs in storage.observations.items():
            state[f"obs_{group}_max_abs"] = float(obs.abs().max())
        if isinstance(normalizer, EmpiricalNormalization) and "policy" in storage.observations.keys():
            # rsl-rl's normalisation without the clip, one step at a time (the whole rollout at once is ~1 GB)
            unclipped = EmpiricalNormalization.forward
            peak = max(unclipped(normalizer, step).abs().max() for step in storage.observations["policy"])
            state["obs_policy_normalised_max"] = float(peak)
    return state


def on_ppo_iteration(runner, callback: Callable[[dict], None]) -> None:
    """Call ``callback(kw)`` after each PPO iteration of ``runner``, just before rsl-rl logs it (``kw``: what its
    ``logger.log`` receives — ``it``, ``collect_time``, ``learn_time``, ...; ``runner.logger.ep_extras`` holds
    the iteration's episode extras)."""
    original = runner.logger.log

    def log(**kw):
        callback(kw)
        original(**kw)

    runner.logger.log = log


TRAINING_CURVE_KEYS = (
    "/reward/total", "/reward/approach", "/reward/pregrasp_pos", "/reward/object_pos", "/reward/contact",
    "/metrics/succ_grasp", "/metrics/succ_traj", "/metrics/ttr", "/metrics/episodes", "/task/contact_rate",
    "/metrics/succ_grasp_plain_start", "/metrics/succ_traj_plain_start", "/metrics/episodes_plain_start",
    "/metrics/succ_grasp_pregrasp_start", "/metrics/succ_traj_pregrasp_start", "/metrics/episodes_pregrasp_start",
    "/task/object_error_m", "/task/pregrasp_start_share", "/health/max_body_speed",
)  # fmt: skip
"""Episode extras each row of :func:`record_training_curve` carries (their mean over the iteration)."""


def record_training_curve(
    runner, path: str | Path, *, env_getter: Callable[[], object], keys: tuple[str, ...] = TRAINING_CURVE_KEYS, **fields
) -> Curve:
    """Append one record per PPO iteration of ``runner`` to the JSONL file ``path``: the iteration, the samples and
    training wall-clock [s] over the run and its resumes (``runner.progress``, which this also keeps up to date,
    together with the env's ``schedule_steps``), the iteration's mean episode reward, the task's extras (``keys``,
    by default the grasp task's :data:`TRAINING_CURVE_KEYS`) and the optimiser's state (:func:`ppo_state`).
    ``env_getter`` returns the env being trained (it changes when mining rebuilds it); ``fields`` lead every record
    (:class:`Curve`)."""
    curve = Curve(path, **fields)
    progress = runner.progress if runner.progress is not None else {}
    runner.progress = progress
    for key in ("samples", "wall_s", "env_steps"):
        progress.setdefault(key, 0)

    def record(kw: dict) -> None:
        env = env_getter()
        steps = runner.cfg["num_steps_per_env"]
        progress["samples"] += steps * env.num_envs * max(1, getattr(runner, "gpu_world_size", 1))
        progress["wall_s"] += kw["collect_time"] + kw["learn_time"]
        progress["env_steps"] = int(getattr(env, "schedule_steps", progress["env_steps"] + steps))
        rewards = runner.logger.rewbuffer
        curve.add({
            "iteration": int(kw["it"]),
            "samples": int(progress["samples"]),
            "wall_s": round(float(progress["wall_s"]), 2),
            "iteration_s": round(kw["collect_time"] + kw["learn_time"], 3),
            "mean_episode_reward": sum(rewards) / len(rewards) if rewards else None,
            **{key: extras_mean(runner.logger.ep_extras, key) for key in keys},
            **ppo_state(kw),
        })  # fmt: skip

    on_ppo_iteration(runner, record)
    return curve
