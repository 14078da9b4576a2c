"""The frozen PULSE-X decoder and prior as a latent action space (docs/motion_prior.md), read from a self-contained file.

This module needs torch only: a prior file is plain tensors, numbers and strings (``torch.load`` with
``weights_only=True``), so it loads without omnigrasp's training code, the simulator or rsl-rl.

Prior file (``format`` ``"omnigrasp.pulsex_prior"``, ``version`` 1), a dict:

* ``config``: ``proprio_dim`` (778), ``action_dim`` (153), ``latent_dim`` (48), ``prior_hidden_dims`` and
  ``decoder_hidden_dims`` (lists of ints), ``activation`` (``"silu"``, ``"elu"``, ``"relu"`` or ``"tanh"``),
  ``obs_clip`` and ``norm_eps`` (floats);
* ``proprio_mean``, ``proprio_std``: float32 [proprio_dim], the observation normaliser:
  s_n = clamp((s_p − mean) / (std + norm_eps), −obs_clip, obs_clip);
* ``prior``: state dict of an MLP s_n → (μ_p, log σ_p) [2·latent_dim] (Linear layers at ``layers.<2i>``,
  activations between them, none after the last);
* ``decoder``: state dict of an MLP (s_n, z) → a [action_dim], same layout, input s_n then z;
* ``training``: what produced the file (free-form JSON-like record).

The action a is in the normalised space that :class:`~omnigrasp.rl.actions.PDActionMap` maps to PD targets.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from pathlib import Path

import torch
from torch import nn

from .._paths import shipped_prior_path

PRIOR_FORMAT = "omnigrasp.pulsex_prior"
"""The ``format`` tag of a prior file."""
PRIOR_VERSION = 1
"""The prior file version this code reads and writes."""

LOG_STD_MIN = -5.0
"""Default lower clamp of log σ of PULSE-X's encoder and prior."""
LOG_STD_MAX = 0.5 * math.log(2.0)
"""Default upper clamp of log σ (variance ≤ 2, the PULSE family's ``vae_var_clamp_max``)."""

_ACTIVATIONS = {"silu": nn.SiLU, "elu": nn.ELU, "relu": nn.ReLU, "tanh": nn.Tanh}


class MLP(nn.Module):
    """Linear layers with an activation between them (none after the last); parameters under ``layers``."""

    def __init__(self, in_dim: int, hidden_dims: Sequence[int], out_dim: int, activation: str = "silu"):
        super().__init__()
        if activation not in _ACTIVATIONS:
            raise ValueError(f"activation {activation!r} is not one of {sorted(_ACTIVATIONS)}")
        dims = [int(in_dim), *[int(h) for h in hidden_dims], int(out_dim)]
        mods: list[nn.Module] = []
        for i in range(len(dims) - 1):
            mods.append(nn.Linear(dims[i], dims[i + 1]))
            if i < len(dims) - 2:
                mods.append(_ACTIVATIONS[activation]())
        self.layers = nn.Sequential(*mods)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layers(x)


def default_prior_path() -> Path:
    """The prior shipped with the package: ``assets/priors/pulsex_small.pt`` (a 4-minute GPU prior; see its
    ``pulsex_small.md`` record)."""
    return shipped_prior_path()


def read_prior_file(path: str | Path) -> dict:
    """The validated content of a prior file (tensors on the CPU); raises with the fix on a bad file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such motion prior; train one with `omnigrasp train distill --teacher CKPT`")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # an unreadable or pickled-object file
        raise ValueError(f"{path}: not a readable motion prior file ({err}); write one with omnigrasp train distill") from None
    if not isinstance(data, dict) or data.get("format") != PRIOR_FORMAT:
        raise ValueError(f"{path}: not an omnigrasp motion prior (no format tag {PRIOR_FORMAT!r})")
    if data.get("version") != PRIOR_VERSION:
        raise ValueError(f"{path}: prior file version {data.get('version')}, this omnigrasp reads {PRIOR_VERSION}; re-export it")
    missing = [k for k in ("config", "proprio_mean", "proprio_std", "prior", "decoder") if k not in data]
    if missing:
        raise ValueError(f"{path}: prior file lacks {missing}")
    return data


class LatentActionDecoder(nn.Module):
    """PULSE-X's frozen decoder D and prior P as an action map for a downstream policy:
    ``decoder(policy_obs, z_task)`` = D(s_p, z_task + μ_P(s_p)), s_p the first ``proprio_dim`` observation
    values. Batched, on one device, without gradients or host synchronisation.
    """

    def __init__(self, data: dict, device: str | torch.device = "cpu"):
        super().__init__()
        c = data["config"]
        self.config = dict(c)
        self.proprio_dim = int(c["proprio_dim"])
        self.action_dim = int(c["action_dim"])
        self.latent_dim = int(c["latent_dim"])
        """Size of the latent action the downstream policy outputs (48)."""
        self.log_std_min = float(c.get("log_std_min", LOG_STD_MIN))
        self.log_std_max = float(c.get("log_std_max", LOG_STD_MAX))
        """Bounds of the prior's log σ (the distillation's clamp; files without them: the defaults)."""
        self.obs_clip = float(c["obs_clip"])
        self.norm_eps = float(c["norm_eps"])
        self.prior = MLP(self.proprio_dim, c["prior_hidden_dims"], 2 * self.latent_dim, c["activation"])
        self.decoder = MLP(self.proprio_dim + self.latent_dim, c["decoder_hidden_dims"], self.action_dim, c["activation"])
        self.prior.load_state_dict(data["prior"])
        self.decoder.load_state_dict(data["decoder"])
        self.register_buffer("proprio_mean", data["proprio_mean"].float().reshape(-1).clone())
        self.register_buffer("proprio_std", data["proprio_std"].float().reshape(-1).clone())
        if self.proprio_mean.numel() != self.proprio_dim or self.proprio_std.numel() != self.proprio_dim:
            raise ValueError(f"prior normaliser has {self.proprio_mean.numel()} values, config proprio_dim {self.proprio_dim}")
        self.training_record = data.get("training", {})
        self.source: str | None = None
        """The prior file this decoder was read from (None when built from data in memory)."""
        self.fingerprint: str | None = None
        """SHA-256 of that file's bytes (None when built from data in memory): grasp checkpoints record it, so a
        policy is never run through another prior than the one it was trained with."""
        self.requires_grad_(False)
        self.eval()
        self.to(device)

    @classmethod
    def load(cls, path: str | Path, device: str | torch.device = "cpu") -> LatentActionDecoder:
        """Read a prior file (see the module doc) onto ``device``; ``source`` remembers the file."""
        decoder = cls(read_prior_file(path), device=device)
        decoder.source = str(path)
        decoder.fingerprint = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        return decoder

    def normalize(self, proprio: torch.Tensor) -> torch.Tensor:
        """The normalised proprioception s_n [B, proprio_dim]."""
        return ((proprio - self.proprio_mean) / (self.proprio_std + self.norm_eps)).clamp(-self.obs_clip, self.obs_clip)

    def prior_mean(self, proprio: torch.Tensor) -> torch.Tensor:
        """μ_P(s_p) [B, latent_dim] of raw proprioception [B, proprio_dim]."""
        with torch.no_grad():
            return self.prior(self.normalize(proprio))[..., : self.latent_dim]

    def prior_sample(
        self, policy_obs: torch.Tensor, *, temperature: float = 1.0, generator: torch.Generator | None = None
    ) -> torch.Tensor:
        """A latent action drawn from the learned prior at these states, [B, latent_dim]: σ_P(s_p)·ε·temperature with
        ε ~ N(0, I) (the decoder adds μ_P itself). Feeding it back every step is PULSE's random sampling from the
        prior, which for a prior that learned human motion moves the body like one; temperature 0 is the prior's mean."""
        with torch.no_grad():
            out = self.prior(self.normalize(policy_obs[..., : self.proprio_dim]))
            log_std = out[..., self.latent_dim :].clamp(self.log_std_min, self.log_std_max)
            eps = torch.randn(log_std.shape, device=log_std.device, generator=generator)
            return temperature * log_std.exp() * eps

    def latent_sensitivity(self, proprio: torch.Tensor, scale: float = 0.36, generator: torch.Generator | None = None) -> float:
        """Mean |Δa| over states and hinges when the latent action moves from 0 by a draw of N(0, scale²) per
        dimension (0.36: the grasp policy's σ): how strongly the latent steers the body; ≈ 0 means the
        decoder ignores z (a latent collapsed onto the prior). ``proprio``: [B, proprio_dim] raw states."""
        z = scale * torch.randn(proprio.shape[0], self.latent_dim, device=proprio.device, generator=generator)
        base = self(proprio, torch.zeros_like(z))
        return float((self(proprio, z) - base).abs().mean())

    def latent_authority(
        self,
        proprio: torch.Tensor,
        action_map,
        *,
        sigma: float = 0.36,
        jacobian_states: int = 32,
        generator: torch.Generator | None = None,
    ) -> dict[str, float]:
        """How far the latent action moves the body, at raw states ``proprio`` [B, proprio_dim]; ``action_map`` maps
        normalised actions to PD targets [rad] and has a per-hinge ``scale`` (:class:`~omnigrasp.rl.actions.PDActionMap`).

        Returns:
            ``pd_step_rad``: mean over states and hinges of |Δ PD target| [rad] when the latent action moves from 0 by
            a draw of N(0, σ²) per dimension (σ 0.36: the grasp policy's); ``pd_step_rms_rad``: its root mean square;
            ``jacobian_top_sv`` / ``jacobian_top_sv_rad``: the median over the first ``jacobian_states`` states of
            the largest singular value of ∂a/∂z at z = 0, in normalised action units and in PD-target radians
            (∂(scale·a)/∂z) per unit z; ``jacobian_top_sv_rad_max``: its largest; ``states``: B.
        """
        z = sigma * torch.randn(proprio.shape[0], self.latent_dim, device=proprio.device, generator=generator)
        with torch.no_grad():
            zero = torch.zeros_like(z)
            step = action_map(self(proprio, z)) - action_map(self(proprio, zero))
            s_n = self.normalize(proprio[:jacobian_states])
            mu = self.prior(s_n)[..., : self.latent_dim]
        scale = action_map.scale.to(proprio.device)

        def decode(s: torch.Tensor, m: torch.Tensor, dz: torch.Tensor) -> torch.Tensor:
            return self.decoder(torch.cat([s, m + dz], dim=-1))

        jac = torch.func.vmap(torch.func.jacfwd(decode, argnums=2))(s_n, mu, torch.zeros_like(mu))  # [K, A, latent]
        top = torch.linalg.svdvals(jac)[:, 0]
        top_rad = torch.linalg.svdvals(scale[:, None] * jac)[:, 0]
        return {
            "states": int(proprio.shape[0]),
            "sigma": float(sigma),
            "pd_step_rad": float(step.abs().mean()),
            "pd_step_rms_rad": float(step.square().mean().sqrt()),
            "jacobian_top_sv": float(top.median()),
            "jacobian_top_sv_rad": float(top_rad.median()),
            "jacobian_top_sv_rad_max": float(top_rad.max()),
        }

    def forward(self, policy_obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Normalised actions [B, action_dim] for latent residual actions [B, latent_dim]."""
        with torch.no_grad():
            s = self.normalize(policy_obs[..., : self.proprio_dim])
            z = actions + self.prior(s)[..., : self.latent_dim]
            return self.decoder(torch.cat([s, z], dim=-1))


def latent_action_decoder(path: str | Path | None = None, device: str | torch.device = "cpu") -> LatentActionDecoder:
    """The frozen decoder + prior of a prior file, for ``GraspEnv(cfg, action_decoder=...)``.

    ``path`` None uses the shipped prior (:func:`default_prior_path`).
    """
    return LatentActionDecoder.load(default_prior_path() if path is None else path, device=device)

