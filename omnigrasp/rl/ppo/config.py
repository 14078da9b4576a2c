"""PPO and network settings (:class:`PPOCfg`) and the nested dict rsl-rl's runner takes."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

RECURRENT_MODELS = {
    "indexed": "omnigrasp.rl.ppo.rnn:IndexedRNNModel",
    "masked": "RNNModel",
}
"""rsl-rl model class of each ``PPOCfg.recurrent_update``."""

SMALL_NETWORK = {"mlp_hidden_dims": (128, 64), "critic_hidden_dims": (128, 64)}
"""``PPOCfg`` network fields of the small actor and critic that quick CPU runs use (``--small-net``, the demo's
fallback training)."""


@dataclass(kw_only=True)
class PPOCfg:
    """PPO and network settings. Paper: lr 5e-4, fixed σ 0.36, γ 0.99, clip 0.2, GRU 512 then a 3-layer MLP;
    the rest (horizon, minibatch, epochs, λ, critic coefficient, grad norm, MLP sizes) from the ref impl."""

    num_steps_per_env: int = 32
    """Rollout horizon per iteration (ref impl 32)."""
    learning_rate: float = 5.0e-4
    """Adam learning rate: throughout with "fixed", the start with "adaptive" (paper 5e-4; ref impl 2e-5)."""
    schedule: str = "adaptive"
    """"adaptive": rsl-rl's KL-adaptive rate, steered to ``desired_kl`` (docs/training.md); "fixed": the paper's."""
    desired_kl: float = 0.05
    """KL divergence per minibatch the adaptive rate steers to (summed over the action's dimensions)."""
    max_learning_rate: float | None = None
    """Upper bound of the adaptive rate (None: ``learning_rate``, its start; rsl-rl's own bound is 1e-2, under which a
    fresh policy's rate climbed to 3.8e-3 in its first update and the next one's KL reached 1,000: docs/training.md).
    Needs ``host_light_update``."""
    gamma: float = 0.99
    """Discount factor γ (paper 0.99)."""
    lam: float = 0.95
    """GAE λ (ref impl 0.95)."""
    clip_param: float = 0.2
    """Clip range of PPO's probability ratio (paper 0.2)."""
    num_learning_epochs: int = 6
    """Passes over the rollout per update (ref impl 6)."""
    minibatch_size: int = 16384
    """Samples per minibatch (ref impl); the number of minibatches is derived from it."""
    value_loss_coef: float = 5.0
    """Weight of the value loss (ref impl's critic coefficient 5)."""
    entropy_coef: float = 0.0
    """0: σ is fixed, so entropy is constant."""
    max_grad_norm: float = 50.0
    """Gradient norm clip (ref impl 50)."""
    bounds_loss_coef: float = 0.0
    """Weight of a penalty on action means beyond ±1.1 (ref impl 10; needs ``host_light_update``)."""
    value_normalization: bool = False
    """Train the critic on normalised value targets clamped to ±5 (ref impl's; needs ``host_light_update``)."""
    clip_value_loss: bool = True
    """rsl-rl's clipped value loss: each value moves at most ``clip_param`` from its rollout value per update (in
    return units, or normalised ones with ``value_normalization``). False: the plain squared error (PHC's and the
    Omnigrasp reference's ``clip_value: False``)."""
    init_std: float = 0.36
    """Fixed action standard deviation."""
    learn_std: bool = False
    """Learn σ (False: fixed at ``init_std``, as the paper)."""
    rnn_type: str | None = None
    """Recurrent layer before the MLP ("gru", "lstm"; the paper's GRU 512), or None: a plain MLP (docs/training.md)."""
    rnn_hidden_dim: int = 512
    """Hidden units of the recurrent layer."""
    rnn_input_align: int = 8
    """Widen the RNN input with zeros to a multiple of this, for aligned GEMMs (1: not; with "indexed" only)."""
    mlp_hidden_dims: tuple[int, ...] = (512, 256, 128)
    """Actor MLP hidden layers."""
    critic_hidden_dims: tuple[int, ...] | None = (256, 256, 128)
    """Critic MLP hidden layers (None: the actor's)."""
    activation: str = "swish"
    """SiLU (= swish), as the ref impl."""
    obs_normalization: bool = True
    """Normalise the observations by their running mean and std (rsl-rl's normaliser)."""
    obs_clip: float | None = 5.0
    """Clamp the normalised observations to ±obs_clip, as the paper's code does (None: rsl-rl's, unbounded)."""
    save_interval: int = 50
    """Iterations between checkpoints (one is always written at the end)."""
    check_for_nan: bool = False
    """rsl-rl's per-step NaN check syncs the host; the scene already resets non-finite worlds."""
    logger: str = "tensorboard"
    """"tensorboard", or "jsonl" (scalars.jsonl in the run folder; needs no TensorBoard install)."""
    tf32_matmul: bool = True
    """On CUDA, run the networks' fp32 matmuls on TF32 tensor cores (process-wide; False: full fp32)."""
    host_light_update: bool = True
    """Run PPO's update as :class:`omnigrasp.rl.ppo.update.HostLightPPO` (rsl-rl's maths, less host work); False: rsl-rl's."""
    recurrent_update: str = "indexed"
    """How the update drops the RNN's padding: "indexed" (needs ``host_light_update``) or "masked" (rsl-rl's)."""

    def __post_init__(self):
        if self.schedule not in ("fixed", "adaptive"):
            raise ValueError(f'PPOCfg.schedule must be "fixed" or "adaptive", got {self.schedule!r}')
        if self.bounds_loss_coef < 0.0 or (self.bounds_loss_coef and not self.host_light_update):
            raise ValueError(f"PPOCfg.bounds_loss_coef must be >= 0 and needs host_light_update=True (HostLightPPO "
                             f"computes it), got {self.bounds_loss_coef!r} with host_light_update={self.host_light_update}")
        if self.value_normalization and not self.host_light_update:
            raise ValueError("PPOCfg.value_normalization needs host_light_update=True (HostLightPPO computes the "
                             "normalised value loss)")
        if self.recurrent_update not in RECURRENT_MODELS:
            raise ValueError(f"PPOCfg.recurrent_update must be one of {sorted(RECURRENT_MODELS)}, got "
                             f"{self.recurrent_update!r}")
        if not (isinstance(self.rnn_input_align, int) and self.rnn_input_align >= 1):
            raise ValueError(f"PPOCfg.rnn_input_align must be a positive integer, got {self.rnn_input_align!r}")
        if not self.learning_rate > 0.0:
            raise ValueError(f"PPOCfg.learning_rate must be > 0, got {self.learning_rate!r}")
        if not self.desired_kl > 0.0:
            raise ValueError(f"PPOCfg.desired_kl must be > 0, got {self.desired_kl!r}")

    @classmethod
    def from_checkpoint(cls, ppo: dict):
        """The settings stored in a checkpoint's ``infos["omnigrasp"]["ppo"]`` (YAML lists back to tuples); a field
        it predates takes its default, one retired since is dropped."""
        known = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in ppo.items() if k in known})

    def runner_dict(self, num_envs: int) -> dict:
        """The nested dict rsl-rl 5.5 takes (the typed config stays on our side)."""
        batch = num_envs * self.num_steps_per_env

        def model(hidden: tuple[int, ...]) -> dict:
            m = {
                "class_name": "MLPModel" if self.rnn_type is None
                else RECURRENT_MODELS[self.recurrent_update],
                "hidden_dims": list(hidden),
                "activation": self.activation,
                "obs_normalization": self.obs_normalization,
            }
            if self.rnn_type is not None:
                m.update(rnn_type=self.rnn_type, rnn_hidden_dim=self.rnn_hidden_dim, rnn_num_layers=1)
                if self.recurrent_update == "indexed":
                    m["input_align"] = self.rnn_input_align
            return m

        return {
            "num_steps_per_env": self.num_steps_per_env,
            "save_interval": self.save_interval,
            "check_for_nan": self.check_for_nan,
            "tf32_matmul": self.tf32_matmul,
            "obs_clip": self.obs_clip if self.obs_normalization else None,
            "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
            "logger": "tensorboard" if self.logger == "tensorboard" else {"class_name": "omnigrasp.rl.ppo.log_writer:JsonlLogWriter"},
            "algorithm": {
                "class_name": "omnigrasp.rl.ppo.update:HostLightPPO" if self.host_light_update else "PPO",
                "learning_rate": self.learning_rate,
                "schedule": self.schedule,
                "desired_kl": self.desired_kl,
                "gamma": self.gamma,
                "lam": self.lam,
                "clip_param": self.clip_param,
                "num_learning_epochs": self.num_learning_epochs,
                "num_mini_batches": max(1, batch // self.minibatch_size),
                "value_loss_coef": self.value_loss_coef,
                "entropy_coef": self.entropy_coef,
                "max_grad_norm": self.max_grad_norm,
                "use_clipped_value_loss": self.clip_value_loss,
                **({"bounds_loss_coef": self.bounds_loss_coef} if self.bounds_loss_coef else {}),
                **({"value_normalization": True} if self.value_normalization else {}),
                **({"max_learning_rate": self.max_learning_rate or self.learning_rate} if self.host_light_update else {}),
            },
            "actor": {
                **model(self.mlp_hidden_dims),
                "distribution_cfg": {
                    "class_name": "GaussianDistribution",
                    "init_std": self.init_std,
                    "learn_std": self.learn_std,
                },
            },
            "critic": model(self.critic_hidden_dims or self.mlp_hidden_dims),
        }
