"""Shared pieces of the motion-prior scripts: time-boxed PHC-X and PULSE-X stages whose per-iteration records
are flushed to JSONL as they come, a sub-library of the shortest clips for evaluation, the plots and the reports."""

from __future__ import annotations

import json
import time
from pathlib import Path

import torch

from omnigrasp.rl.ppo import Curve, extras_mean, on_ppo_iteration, ppo_state


def imitation_stage(
    env, *, ppo, run_dir: Path, budget_s: float, bc_iterations: int, curve: Curve, chunk: int = 2, on_chunk=None
):
    """BC warm start, then PPO in chunks of ``chunk`` iterations until ``budget_s`` is spent (from this call);
    ``on_chunk()`` runs after each chunk (e.g. to redraw the plots).

    Returns (runner, info): info holds the iteration counts, samples, wall time and the last records.
    """
    from omnigrasp.motion_prior.training import ImitationTrainCfg, behaviour_cloning_warmstart
    from omnigrasp.rl.ppo import Runner, to_yaml_dict

    t0 = time.perf_counter()
    cfg = ImitationTrainCfg(env=env.cfg, ppo=ppo, max_iterations=0, run_dir=str(run_dir), bc_iterations=bc_iterations)
    run_dir.mkdir(parents=True, exist_ok=True)
    runner = Runner(env, ppo.runner_dict(env.num_envs), log_dir=str(run_dir), device=str(env.device))
    runner.omnigrasp_cfg = {"task": "imitate", **to_yaml_dict(cfg)}
    samples_per_it = env.num_envs * ppo.num_steps_per_env
    bc_losses: list[float] = []

    def on_bc(it: int, loss: float) -> None:
        bc_losses.append(loss)
        curve.add({"phase": "bc", "iteration": it, "bc_action_mse": loss, "wall_s": time.perf_counter() - t0,
                   "samples": (it + 1) * samples_per_it})

    if bc_iterations > 0:
        behaviour_cloning_warmstart(runner, env, cfg, on_iteration=on_bc)

    def record(kw: dict) -> None:
        ex = runner.logger.ep_extras
        episodes = extras_mean(ex, "/imitation/episodes")
        successes = extras_mean(ex, "/imitation/successes")
        rec = {
            "phase": "ppo",
            "iteration": kw["it"],
            "wall_s": time.perf_counter() - t0,
            "samples": (bc_iterations + kw["it"] + 1) * samples_per_it,
            "iteration_s": kw["collect_time"] + kw["learn_time"],
            "reward": extras_mean(ex, "/reward/total"),
            "e_mpjpe_mm": extras_mean(ex, "/imitation/e_mpjpe_mm"),
            "e_g_mpjpe_mm": extras_mean(ex, "/imitation/e_g_mpjpe_mm"),
            "terminated_rate": extras_mean(ex, "/imitation/terminated_rate"),
            "episodes": episodes,
            "success_rate": successes / episodes if episodes else None,
            **ppo_state(kw, runner.alg.storage, runner.alg.actor.obs_normalizer),
        }
        curve.add(rec)

    on_ppo_iteration(runner, record)
    ppo_iterations = 0
    while ppo_iterations == 0 or time.perf_counter() - t0 < budget_s:
        runner.learn(chunk)
        runner.current_learning_iteration += 1  # learn() leaves it at its last, finished iteration
        ppo_iterations += chunk
        if on_chunk is not None:
            on_chunk()
    ppo_records = [r for r in curve.records if r.get("phase") == "ppo"]
    info = {
        "bc_iterations": bc_iterations,
        "bc_final_action_mse": bc_losses[-1] if bc_losses else None,
        "ppo_iterations": ppo_iterations,
        "samples": (bc_iterations + ppo_iterations) * samples_per_it,
        "wall_s": time.perf_counter() - t0,
        "last": ppo_records[-1] if ppo_records else None,
    }
    return runner, info


def shortest_clips(lib, k: int):
    """A library of the ``k`` shortest clips of ``lib`` (evaluation within a time budget)."""
    from omnigrasp.motion import MotionLib

    order = torch.argsort(lib.clip_duration).tolist()[:k]
    return MotionLib([lib.clip(i) for i in order], spec=lib.spec, device=lib.device)


def plot_curves(records: list[dict], path: Path, title: str) -> None:
    """Imitation reward / success / E_mpjpe and the distillation losses against wall time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (
        ("imitation", "reward", "PHC-X mean step reward"),
        ("imitation", "success_rate", "PHC-X success (finished episodes)"),
        ("imitation", "e_mpjpe_mm", "PHC-X E_mpjpe [mm]"),
        ("distillation", "action_mse", "PULSE-X action MSE"),
        ("distillation", "kl", "PULSE-X KL(q‖p)"),
        ("distillation", "e_mpjpe_mm", "PULSE-X rollout E_mpjpe [mm]"),
    )
    fig, axes = plt.subplots(2, 3, figsize=(14, 7))
    for ax, (stage, key, label) in zip(axes.flat, panels):
        pts = [(r["wall_s"], r[key]) for r in records if r.get("stage") == stage and r.get(key) is not None]
        if pts:
            ax.plot([p[0] / 60 for p in pts], [p[1] for p in pts], marker=".")
        ax.set_xlabel("wall time of the stage [min]")
        ax.set_title(label)
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def emit_report(report: dict, path: Path | None) -> None:
    """Print ``report`` as JSON and, given a ``path``, write it there too (its folder made if need be)."""
    text = json.dumps(report, indent=1)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text + "\n")
    print(text)
