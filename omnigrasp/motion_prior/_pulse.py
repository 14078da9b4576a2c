"""PULSE-X (docs/motion_prior.md): encoder q(z | s_p, s_g-mimic), learned prior p(z | s_p) and decoder D(a | s_p, z).

Both distributions are diagonal Gaussians. As in PULSE, the encoder is residual to the prior: it outputs
(μ_e, log σ_q) and q = N(μ_p + μ_e, σ_q), so KL(q ‖ p) = Σ_k [log σ_p − log σ_q + (σ_q² + μ_e²) / (2σ_p²) − ½].
Inputs are normalised by running statistics (rsl-rl's formula, then clipped).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from ._decoder import LOG_STD_MAX, LOG_STD_MIN, MLP, PRIOR_FORMAT, PRIOR_VERSION


@dataclass(kw_only=True)
class PulseXCfg:
    """Sizes of the PULSE-X networks (paper: latent 48, MLPs [3096, 2048, 1024]) and their input handling."""

    latent_dim: int = 48
    """Size of the latent code z."""
    encoder_hidden_dims: tuple[int, ...] = (3096, 2048, 1024)
    """Hidden layers of the encoder."""
    prior_hidden_dims: tuple[int, ...] = (3096, 2048, 1024)
    """Hidden layers of the prior."""
    decoder_hidden_dims: tuple[int, ...] = (3096, 2048, 1024)
    """Hidden layers of the decoder."""
    activation: str = "silu"
    """Activation between layers ("silu", "elu", "relu", "tanh")."""
    log_std_min: float = LOG_STD_MIN
    """Lower clamp of log σ of the encoder and prior."""
    log_std_max: float = LOG_STD_MAX
    """Upper clamp of log σ (variance ≤ 2, the PULSE family's ``vae_var_clamp_max``)."""
    obs_clip: float = 5.0
    """Normalised inputs are clipped to ±obs_clip (PHC / PULSE clip at 5)."""
    norm_eps: float = 1.0e-2
    """ε of the normaliser (x − mean) / (std + ε), as rsl-rl's."""
    action_norm_eps: float = 1.0e-2
    """ε of the teacher-action scale std + ε used to weigh the action error."""


class RunningNorm(nn.Module):
    """Running mean and variance of a feature vector (batch-merged, as rsl-rl's EmpiricalNormalization)."""

    def __init__(self, dim: int, eps: float = 1.0e-2, clip: float = 5.0):
        super().__init__()
        self.eps, self.clip = eps, clip
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("var", torch.ones(dim))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))

    @property
    def std(self) -> torch.Tensor:
        return self.var.sqrt()

    def set(self, mean: torch.Tensor, std: torch.Tensor, count: float) -> None:
        """Start from known statistics (e.g. the teacher's normaliser)."""
        self.mean.copy_(mean.reshape(-1))
        self.var.copy_(std.reshape(-1).square())
        self.count.fill_(float(count))

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Merge the statistics of a batch x [B, dim]."""
        b = x.shape[0]
        mean_x = x.mean(dim=0)
        var_x = x.var(dim=0, unbiased=False)
        total = self.count + b
        rate = (b / total).to(x.dtype)
        delta = mean_x - self.mean
        self.mean += rate * delta
        self.var += rate * (var_x - self.var + delta * (mean_x - self.mean))
        self.count.copy_(total)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return ((x - self.mean) / (self.std + self.eps)).clamp(-self.clip, self.clip)


ACTION_LOSSES = ("norm", "mse")
"""The reductions of the distillation's action error (``DistillCfg.action_loss``)."""


def action_fit(err: torch.Tensor, kind: str = "norm") -> torch.Tensor:
    """The reconstruction term of a batch of action errors [B, A]: mean over B of ‖e‖₂ ("norm") or mean of
    e² over B and A ("mse")."""
    if kind == "norm":
        return err.norm(dim=-1).mean()
    if kind == "mse":
        return err.square().mean()
    raise ValueError(f"action_fit kind = {kind!r}; use one of {ACTION_LOSSES}")


def gaussian_kl(mu_q: torch.Tensor, log_std_q: torch.Tensor, mu_p: torch.Tensor, log_std_p: torch.Tensor) -> torch.Tensor:
    """KL(N(μ_q, σ_q) ‖ N(μ_p, σ_p)) of diagonal Gaussians, summed over the last axis [...]."""
    var_q = torch.exp(2.0 * log_std_q)
    var_p = torch.exp(2.0 * log_std_p)
    kl = log_std_p - log_std_q + (var_q + (mu_q - mu_p).square()) / (2.0 * var_p) - 0.5
    return kl.sum(dim=-1)


class PulseX(nn.Module):
    """Encoder, prior and decoder of PULSE-X with their input normalisers.

    Args:
        proprio_dim: size of s_p (778).
        goal_dim: size of the imitation goal s_g-mimic (1248).
        action_dim: size of the normalised PD action (153).
    """

    def __init__(self, proprio_dim: int, goal_dim: int, action_dim: int, cfg: PulseXCfg | None = None):
        super().__init__()
        self.cfg = cfg = cfg or PulseXCfg()
        self.proprio_dim, self.goal_dim, self.action_dim = proprio_dim, goal_dim, action_dim
        lat = cfg.latent_dim
        self.proprio_norm = RunningNorm(proprio_dim, cfg.norm_eps, cfg.obs_clip)
        self.goal_norm = RunningNorm(goal_dim, cfg.norm_eps, cfg.obs_clip)
        self.action_norm = RunningNorm(action_dim, cfg.action_norm_eps, float("inf"))
        """Running statistics of the teacher's actions (scale of the distillation's action error)."""
        self.encoder = MLP(proprio_dim + goal_dim, cfg.encoder_hidden_dims, 2 * lat, cfg.activation)
        self.prior = MLP(proprio_dim, cfg.prior_hidden_dims, 2 * lat, cfg.activation)
        self.decoder = MLP(proprio_dim + lat, cfg.decoder_hidden_dims, action_dim, cfg.activation)

    def _split(self, out: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        lat = self.cfg.latent_dim
        return out[..., :lat], out[..., lat:].clamp(self.cfg.log_std_min, self.cfg.log_std_max)

    def update_normalization(self, obs: torch.Tensor) -> None:
        """Merge a batch of imitation observations [B, proprio_dim + goal_dim] into the normalisers."""
        self.proprio_norm.update(obs[..., : self.proprio_dim])
        self.goal_norm.update(obs[..., self.proprio_dim :])

    def distributions(self, obs: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """(s_n, μ_q, log σ_q, μ_p, log σ_p) for imitation observations [B, proprio_dim + goal_dim]."""
        s = self.proprio_norm(obs[..., : self.proprio_dim])
        g = self.goal_norm(obs[..., self.proprio_dim :])
        mu_p, ls_p = self._split(self.prior(s))
        mu_e, ls_q = self._split(self.encoder(torch.cat([s, g], dim=-1)))
        return s, mu_p + mu_e, ls_q, mu_p, ls_p

    def decode(self, s_n: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """Actions [B, action_dim] of normalised proprioception and latent codes."""
        return self.decoder(torch.cat([s_n, z], dim=-1))

    def act(self, obs: torch.Tensor, *, sample: bool = False, generator: torch.Generator | None = None) -> torch.Tensor:
        """Encoder → decoder actions for imitation observations (z = μ_q, or a draw from q with ``sample``)."""
        s, mu_q, ls_q, _, _ = self.distributions(obs)
        z = mu_q
        if sample:
            z = mu_q + torch.exp(ls_q) * torch.randn(mu_q.shape, device=mu_q.device, generator=generator)
        return self.decode(s, z)

    def export(self, training: dict | None = None) -> dict:
        """The self-contained prior file content (decoder, prior, proprioception normaliser; module
        :mod:`omnigrasp.motion_prior._decoder` documents the format)."""
        cfg = self.cfg

        def cpu_state(m: nn.Module) -> dict:
            return {k: v.detach().cpu().clone() for k, v in m.state_dict().items()}

        return {
            "format": PRIOR_FORMAT,
            "version": PRIOR_VERSION,
            "config": {
                "proprio_dim": self.proprio_dim,
                "action_dim": self.action_dim,
                "latent_dim": cfg.latent_dim,
                "prior_hidden_dims": [int(h) for h in cfg.prior_hidden_dims],
                "decoder_hidden_dims": [int(h) for h in cfg.decoder_hidden_dims],
                "activation": cfg.activation,
                "obs_clip": float(cfg.obs_clip),
                "norm_eps": float(cfg.norm_eps),
            },
            "proprio_mean": self.proprio_norm.mean.detach().cpu().clone(),
            "proprio_std": self.proprio_norm.std.detach().cpu().clone(),
            "prior": cpu_state(self.prior),
            "decoder": cpu_state(self.decoder),
            "training": dict(training or {}),
        }

    def config_dict(self) -> dict:
        """Sizes for rebuilding this model: ``{"proprio_dim", "goal_dim", "action_dim", "pulse": PulseXCfg fields}``."""
        return {
            "proprio_dim": self.proprio_dim,
            "goal_dim": self.goal_dim,
            "action_dim": self.action_dim,
            "pulse": {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self.cfg).items()},
        }
