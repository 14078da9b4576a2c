"""PHC-X: PPO training of the motion imitator with rsl-rl, run directories, atomic checkpoints and resume."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import torch
import yaml
from tensordict import TensorDict

from ..rl.imitation_env import ImitationEnv, ImitationEnvCfg
from ..rl.train import PPOCfg, Runner, prepare_run_dir, to_yaml_dict

PHC_X_HIDDEN_DIMS = (2048, 1536, 1024, 1024, 512, 512)
"""The paper's PHC-X MLP."""


@dataclass(kw_only=True)
class ImitationPPOCfg(PPOCfg):
    """PPO and network settings of PHC-X: the grasp policy's PPO with the paper's imitator values — an MLP
    [2048, 1536, 1024, 1024, 512, 512] (no recurrent layer), fixed σ 0.05, a constant lr 2e-5 (the grasp policy's
    KL-adaptive default is not measured for the imitator)."""

    learning_rate: float = 2.0e-5
    schedule: str = "fixed"
    init_std: float = 0.05
    rnn_type: str | None = None
    mlp_hidden_dims: tuple[int, ...] = PHC_X_HIDDEN_DIMS
    critic_hidden_dims: tuple[int, ...] | None = None


@dataclass(kw_only=True)
class ImitationTrainCfg:
    """One PHC-X training run."""

    env: ImitationEnvCfg = field(default_factory=ImitationEnvCfg)
    ppo: ImitationPPOCfg = field(default_factory=ImitationPPOCfg)
    max_iterations: int = 1000
    """PPO iterations of this call (a resumed run continues its count)."""
    run_dir: str | None = None
    """Folder of the run (config, TensorBoard logs, checkpoints); None: runs/imitate/<date_time>."""
    resume: str | None = None
    """A checkpoint to continue from, or "auto": the latest checkpoint in ``run_dir``."""
    bc_iterations: int = 0
    """Behaviour-cloning warm start before PPO (0: off, the paper): iterations of rolling out the actor and
    regressing it onto :meth:`ImitationEnv.reference_actions` (PD targets at the reference's next hinge
    angles). Short CPU runs use it; it is skipped when resuming."""
    bc_learning_rate: float = 1.0e-3
    """Adam learning rate of the warm start."""
    bc_epochs: int = 4
    """Full-batch gradient steps per warm-start iteration."""


def _rollout_obs(policy: torch.Tensor) -> TensorDict:
    return TensorDict({"policy": policy, "critic": policy}, batch_size=[policy.shape[0]], device=policy.device)


def behaviour_cloning_warmstart(
    runner: Runner, env: ImitationEnv, cfg: ImitationTrainCfg, *, on_iteration: Callable[[int, float], None] | None = None
) -> list[float]:
    """Regress the actor's mean onto the reference actions along its own rollouts (DAgger-style); returns
    the loss of each iteration (also passed to ``on_iteration(iteration, loss)``). Updates the actor's
    observation normaliser with the visited states."""
    actor = runner.alg.actor
    opt = torch.optim.Adam(actor.parameters(), lr=cfg.bc_learning_rate)
    horizon = cfg.ppo.num_steps_per_env
    losses = []
    for it in range(cfg.bc_iterations):
        obs_buf, target_buf = [], []
        actor.train()
        with torch.no_grad():
            for _ in range(horizon):
                obs = env.get_observations()
                actor.update_normalization(obs)
                obs_buf.append(obs["policy"].clone())
                target_buf.append(env.reference_actions().clone())
                env.step(actor(obs))
        x = torch.cat(obs_buf)
        y = torch.cat(target_buf)
        batch = _rollout_obs(x)
        for _ in range(cfg.bc_epochs):
            loss = (actor(batch) - y).square().mean()
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(actor.parameters(), cfg.ppo.max_grad_norm)
            opt.step()
        losses.append(loss.item())
        print(f"[bc warm start] iteration {it}: action MSE {losses[-1]:.4f}")
        if on_iteration is not None:
            on_iteration(it, losses[-1])
    return losses


def train_imitation(cfg: ImitationTrainCfg, *, env: ImitationEnv | None = None) -> tuple[Runner, Path]:
    """Train (or resume) a PHC-X imitator; returns the runner and the run directory.

    The run directory holds ``config.yaml``, TensorBoard logs and ``model_<it>.pt`` checkpoints whose
    ``infos["omnigrasp"]`` carries the run's config (``"task": "imitate"``), so a checkpoint loads on its own
    (:func:`load_imitation_policy`).
    """
    run_dir, resume = prepare_run_dir(cfg.run_dir, "imitate", cfg.resume)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(to_yaml_dict(cfg), sort_keys=False))
    torch.manual_seed(cfg.env.seed)
    env = env or ImitationEnv(cfg.env)
    runner = Runner(env, cfg.ppo.runner_dict(env.num_envs), log_dir=str(run_dir), device=str(env.device))
    runner.omnigrasp_cfg = {"task": "imitate", **to_yaml_dict(cfg)}
    if resume is not None:
        runner.load(str(resume))
        runner.current_learning_iteration += 1  # the checkpoint's iteration is done
        print(f"resumed from {resume} at iteration {runner.current_learning_iteration}")
    elif cfg.bc_iterations > 0:
        behaviour_cloning_warmstart(runner, env, cfg)
    runner.learn(cfg.max_iterations)
    return runner, run_dir


def read_imitation_checkpoint(checkpoint: str | Path) -> tuple[dict, ImitationPPOCfg]:
    """The run config stored in a PHC-X checkpoint and its PPO settings (raises if it is not one)."""
    path = Path(checkpoint)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    data = torch.load(path, map_location="cpu", weights_only=False)
    cfg = (data.get("infos") or {}).get("omnigrasp")
    if not cfg or cfg.get("task") != "imitate":
        raise ValueError(f"{path} is not a PHC-X checkpoint (infos['omnigrasp']['task'] != 'imitate'); "
                         "pass a model_<it>.pt written by `omnigrasp train imitate`")
    ppo = ImitationPPOCfg.from_checkpoint(cfg["ppo"])
    return cfg, ppo


def load_imitation_policy(checkpoint: str | Path, env: ImitationEnv):
    """The deterministic PHC-X policy of a checkpoint for ``env`` (network rebuilt from the checkpoint's config).

    Returns rsl-rl's actor model (its observation normaliser included): ``policy(obs)`` → actions [N, 153].
    """
    _, ppo = read_imitation_checkpoint(checkpoint)
    runner = Runner(env, ppo.runner_dict(env.num_envs), log_dir=None, device=str(env.device))
    runner.load(str(checkpoint), map_location=str(env.device))
    return runner.get_inference_policy(device=str(env.device))
