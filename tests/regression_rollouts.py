"""Fixed-seed rollouts of the two task envs whose every output is recorded in ``tests/data/env_regression.npz``.

The env code may be restructured; what a policy sees and is paid must not change. ``rollouts()`` runs both envs on
CPU from fixed seeds with seeded actions and returns their observations, rewards, reward terms, dones and body
states step by step; ``tests/test_env_regression.py`` compares them with the recorded file.

    python tests/regression_rollouts.py      # re-record (only when a change of behaviour is intended)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

RECORD = Path(__file__).parent / "data" / "env_regression.npz"
STEPS = 12


def grasp_rollout() -> dict[str, np.ndarray]:
    """Two worlds, two boxes, lift protocol, one pre-grasp start and one plain start, seeded delta actions."""
    from omnigrasp.objects import box_asset
    from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg, StartCfg

    objects = [box_asset((0.06, 0.06, 0.06), name="cube"), box_asset((0.1, 0.05, 0.04), name="flat")]
    cfg = GraspEnvCfg(num_envs=2, seed=3, protocol="lift", log_interval=4, start=StartCfg(pregrasp_share=0.5))
    env = GraspEnv(cfg, objects=objects, object_ids=[0, 1])
    gen = torch.Generator().manual_seed(11)
    out = {k: [] for k in ("policy", "critic", "reward", "terms", "done", "body_q")}
    out["start_policy"] = [env.get_observations()["policy"].numpy().copy()]
    for _ in range(STEPS):
        actions = 0.5 * torch.randn(2, env.num_actions, generator=gen)
        obs, reward, done, extras = env.step(actions)
        out["policy"].append(obs["policy"].numpy().copy())
        out["critic"].append(obs["critic"].numpy().copy())
        out["reward"].append(reward.numpy().copy())
        out["terms"].append(np.array([float(extras["log"][f"/reward/{k}"]) for k in _terms()]))
        out["done"].append(done.numpy().copy())
        out["body_q"].append(env.scene.body_q.numpy().copy())
    return {f"grasp_{k}": np.stack(v) for k, v in out.items()}


def imitation_rollout() -> dict[str, np.ndarray]:
    """Two worlds on two short procedural clips, seeded actions."""
    from omnigrasp.motion import MotionLib, ProceduralMotionCfg, generate_procedural_motions
    from omnigrasp.rl.imitation import ImitationEnv, ImitationEnvCfg

    lib = MotionLib(generate_procedural_motions(
        ProceduralMotionCfg(clip_count=2, duration_range=(1.0, 1.2), kind_weights=(1, 1, 0, 0, 0, 0, 0, 0, 0))))
    env = ImitationEnv(ImitationEnvCfg(num_envs=2, seed=5, log_interval=4), motion_lib=lib)
    gen = torch.Generator().manual_seed(13)
    out = {k: [] for k in ("policy", "reward", "done", "body_q")}
    for _ in range(STEPS):
        actions = 0.3 * torch.randn(2, env.num_actions, generator=gen)
        obs, reward, done, _ = env.step(actions)
        out["policy"].append(obs["policy"].numpy().copy())
        out["reward"].append(reward.numpy().copy())
        out["done"].append(done.numpy().copy())
        out["body_q"].append(env.scene.body_q.numpy().copy())
    return {f"imitation_{k}": np.stack(v) for k, v in out.items()}


def _terms() -> tuple[str, ...]:
    return ("approach", "pregrasp_pos", "pregrasp_rot", "object_pos", "object_rot", "object_vel", "object_ang_vel",
            "contact", "power")


def rollouts() -> dict[str, np.ndarray]:
    return {**grasp_rollout(), **imitation_rollout()}


if __name__ == "__main__":
    data = rollouts()
    RECORD.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(RECORD, **data)
    print(f"wrote {RECORD}: " + ", ".join(f"{k} {v.shape}" for k, v in data.items()))
