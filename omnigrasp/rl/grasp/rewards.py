"""The stepwise grasp-and-carry reward (docs/task.md), as thin torch wrappers over Warp kernels.

All inputs are explicit tensors (K worlds, H hand bodies), float32 unless noted; every function
returns per-world tensors [K]. Quaternions are xyzw.

Two forms of the error terms (``RewardCfg.form``):

* ``"reference"`` (the default): what the authors' code computes (ZhengyiLuo/Omnigrasp,
  ``compute_pregrasp_reward_time`` and ``compute_grab_reward`` of ``humanoid_omnigrasp.py``) and what
  produced the paper's results: every position error as e^{−k·mean₃(Δ²)}, the squared error averaged over
  x, y, z (and over the used hand bodies), every angle as e^{−k·θ²}, with k 100 / 10 / 0.1 / 0.1 for
  position, rotation, linear and angular velocity. 5 cm off the pre-grasp pays 0.9·e^{−0.083} = 0.83.
* ``"paper"`` (:func:`paper_reward_cfg`): the paper's text, e^{−k·‖Δ‖} and e^{−k·θ} with k 100 / 100 / 5 / 5,
  which pays 0.9·e^{−5} = 0.006 at 5 cm: zero unless the hand is within about a centimetre.

Definitions (documented choices where the paper leaves room):

* Hand–pre-grasp distance d_t = mean over the *used* hand bodies b of ‖p̂_pre,b − p_b,t‖ (the ref impl
  averages over the pre-grasp's hand bodies too). A body the grasp does not use (the paper's indicator
  1{‖p̂_pre − p̂_obj‖ ≤ 0.2}, see :func:`pregrasp_used_mask`) is left out of every hand term; a world
  with no used body gets no pre-grasp guidance (approach and pre-grasp terms 0, phase "approach").
* Approach: r = the mean over used bodies of the per-body progress ‖p̂_pre − p_{t−1}‖ − ‖p̂_pre − p_t‖,
  each clamped to [0, 0.1] m first (ref impl; the paper's text: unclamped, ``approach_clamp=None``).
* Pre-grasp: 0.9·e^{−k_hp·ē_pos} + 0.1·e^{−k_hr·ē_rot}, ē the mean error over the used bodies (mean₃(Δ²)
  and θ² in the reference form, ‖Δ‖ and θ in the paper's).
* Rotation distance: the angle of the relative rotation q̂ ⊗ q⁻¹, in [0, π] rad.
* Switch: step < λ·fps and d_t > 0.2 m → approach; step < λ·fps and d_t ≤ 0.2 m → pre-grasp; else
  object following (w_op·r_pos + w_or·r_rot + w_ov·r_vel + w_oav·r_ang_vel)·1{C} + w_contact·1{C},
  C = the hands touch the object; weights 0.5 / 0.3 / 0.05 / 0.05 and 0.1.
* λ = 1.0 s (ref impl: grasp start frame 30 at 30 Hz), before the reference starts moving (1.25 s) and the
  table leaves (1.5 s); the paper's text says 1.5 s.
* Power penalty (ref impl, off by default): clamp(−0.0005·Σ|τ·q̇|, −1, 1) of the applied torques, in every phase.

The fused kernels compute these as gated, unweighted *signals* (:data:`REWARD_TERMS`); the reward is a table of
weighted terms (``RewardCfg.terms``, :class:`omnigrasp.rl.managers.RewardTerm`) whose defaults weigh each signal with
the paper's weight (:data:`DEFAULT_WEIGHTS`). A term of one's own is a function of :class:`GraspRewardState`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import torch
import warp as wp

from ...kernels.rewards import (
    RewardGates,
    compute_grasp_signals_kernel,
    compute_hand_terms_kernel,
    compute_object_terms_kernel,
    compute_power_penalty_kernel,
)
from ...sim import SceneCfg
from ..managers import RewardManager, RewardTerm
from .trajectories import warp_device

DEFAULT_POLICY_DT = SceneCfg.policy_dt
"""The default policy step [s] of the pure functions below (``SceneCfg.policy_dt``; envs pass their scene's)."""

__all__ = [
    "DEFAULT_WEIGHTS",
    "REWARD_FORMS",
    "REWARD_TERMS",
    "GraspReward",
    "GraspRewardState",
    "RewardCfg",
    "approach_reward",
    "grasp_reward",
    "grasp_reward_state",
    "grasp_reward_terms",
    "grasp_signal",
    "object_following_reward",
    "paper_reward_cfg",
    "power_penalty",
    "pregrasp_distance",
    "pregrasp_reward",
    "pregrasp_used_mask",
    "ref_impl_reward_cfg",
]

REWARD_TERMS = (
    "approach",
    "pregrasp_pos",
    "pregrasp_rot",
    "object_pos",
    "object_rot",
    "object_vel",
    "object_ang_vel",
    "contact",
    "power",
)
"""The stepwise signals the fused kernels compute (gated by phase and contact, not weighted), in column order; the
default reward table weighs each of them as a term of the same name."""

PHASE_NAMES = ("approach", "pregrasp", "follow")
"""Meaning of :attr:`GraspReward.phase` values 0, 1, 2."""


REWARD_FORMS = ("reference", "paper")
"""Values of :attr:`RewardCfg.form`."""


def grasp_signal(state: GraspRewardState, *, name: str) -> torch.Tensor:
    """Reward term: one of the stepwise signals of :data:`REWARD_TERMS` (gated, unweighted) [K]."""
    return state.signals[name]


DEFAULT_WEIGHTS = {
    "approach": 1.0, "pregrasp_pos": 0.9, "pregrasp_rot": 0.1, "object_pos": 0.5, "object_rot": 0.3,
    "object_vel": 0.05, "object_ang_vel": 0.05, "contact": 0.1, "power": 1.0,
}  # fmt: skip
"""The paper's weights of the stepwise signals (the power penalty carries its coefficient itself)."""


def grasp_reward_terms(**weights: float) -> dict[str, RewardTerm]:
    """The default reward table: each stepwise signal as a term with the paper's weight (``weights`` overrides,
    e.g. ``object_pos=0.25``)."""
    unknown = set(weights) - set(DEFAULT_WEIGHTS)
    if unknown:
        raise ValueError(f"no stepwise signal named {sorted(unknown)}; the signals are {list(DEFAULT_WEIGHTS)}")
    w = {**DEFAULT_WEIGHTS, **weights}
    return {name: RewardTerm(func=grasp_signal, weight=w[name], params={"name": name}) for name in REWARD_TERMS}


@dataclass(kw_only=True)
class RewardCfg:
    """The stepwise reward: the signals' settings (form, gates, scales) and the table of weighted terms; the defaults
    are the authors' code (docs/task.md), the paper's text is :func:`paper_reward_cfg`."""

    form: str = "reference"
    """"reference": squared errors averaged over the axes (and hand bodies), squared angles (the authors' code);
    "paper": e^{−k·‖Δ‖} and e^{−k·θ} (the paper's text)."""
    grasp_time_s: float = 1.0
    """λ [s]: before it, approach / pre-grasp rewards; from it on, object following (paper's text: 1.5)."""
    close_distance: float = 0.2
    """Hand–pre-grasp distance [m] under which the pre-grasp reward replaces the approach reward."""
    k_hp: float = 100.0
    """Scale of the pre-grasp position exp [1/m²] (paper form: [1/m])."""
    k_hr: float = 10.0
    """Scale of the pre-grasp rotation exp [1/rad²] (paper form: [1/rad])."""
    approach_clamp: tuple[float, float] | None = (0.0, 0.1)
    """(lo, hi) [m]: each body's approach progress per step is clamped to it (ref impl); None: raw progress."""
    k_op: float = 100.0
    """Scale of the object position exp [1/m²] (paper form: [1/m])."""
    k_or: float = 10.0
    """Scale of the object rotation exp [1/rad²] (paper form: [1/rad])."""
    k_ov: float = 0.1
    """Scale of the object linear velocity exp [s²/m²] (paper form: [s/m])."""
    k_oav: float = 0.1
    """Scale of the object angular velocity exp [s²/rad²] (paper form: [s/rad])."""
    power_coef: float = 0.0
    """Power penalty coefficient [1/W] on the applied torques; 0 turns it off, ref impl 0.0005."""
    power_limit: float = 1.0
    """The power penalty is clamped to [−power_limit, power_limit]."""
    terms: dict[str, RewardTerm] = field(default_factory=grasp_reward_terms)
    """The reward's terms, name → :class:`RewardTerm` (``func(state, **params)`` of a :class:`GraspRewardState`,
    weight); each is logged as ``/reward/<name>``. Adding a term: one function and one entry here."""

    def __post_init__(self):
        if self.form not in REWARD_FORMS:
            raise ValueError(f"RewardCfg.form must be one of {REWARD_FORMS}, got {self.form!r}")
        if self.approach_clamp is not None:
            lo, hi = self.approach_clamp
            if not lo <= hi:
                raise ValueError(f"RewardCfg.approach_clamp must be (lo, hi) with lo <= hi [m], got {self.approach_clamp!r}")
            self.approach_clamp = (float(lo), float(hi))  # a YAML list reads back as a tuple

    def grasp_step(self, policy_dt: float) -> int:
        """λ as a policy step index at the policy rate ``policy_dt`` [s] (``SceneCfg.policy_dt``)."""
        return round(self.grasp_time_s / policy_dt)

    @property
    def squared(self) -> bool:
        """Whether errors enter the exps squared (the reference form)."""
        return self.form == "reference"

    def weight(self, name: str) -> float:
        """The weight of term ``name`` (0 where the table has no such term)."""
        term = self.terms.get(name)
        return term.weight if term is not None else 0.0

    def gates(self, policy_dt: float) -> RewardGates:
        """The kernel's struct of the stepwise switch."""
        g = RewardGates()
        g.grasp_step = self.grasp_step(policy_dt)
        g.close_distance = self.close_distance
        return g


def paper_reward_cfg(**overrides) -> RewardCfg:
    """The paper's text: e^{−k·‖Δ‖} with k 100 / 100 / 5 / 5, λ = 1.5 s, unclamped approach progress."""
    return RewardCfg(**{
        "form": "paper", "grasp_time_s": 1.5, "k_hp": 100.0, "k_hr": 100.0, "approach_clamp": None,
        "k_op": 100.0, "k_or": 100.0, "k_ov": 5.0, "k_oav": 5.0, **overrides,
    })  # fmt: skip


def ref_impl_reward_cfg(**overrides) -> RewardCfg:
    """The authors' settings with their extra term: the default reward plus the power penalty (0.0005)."""
    return RewardCfg(**{"power_coef": 0.0005, **overrides})


@dataclass(kw_only=True)
class GraspRewardState:
    """What the grasp reward's terms read in one step (K worlds, H hand bodies): the stepwise ``signals``
    {name: [K]} and ``phase`` [K] (0 approach, 1 pre-grasp, 2 follow) the fused kernels computed, and the step's
    inputs, for terms of one's own."""

    signals: dict[str, torch.Tensor]
    phase: torch.Tensor
    step: torch.Tensor
    """[K] the episode step."""
    contact: torch.Tensor
    """[K] bool: the hands touch the object."""
    hand_pos: torch.Tensor
    """[K, H, 3] hand body positions [m]."""
    hand_rot: torch.Tensor
    """[K, H, 4] hand body rotations (xyzw)."""
    obj_pos: torch.Tensor
    """[K, 3] object position [m]."""
    obj_rot: torch.Tensor
    """[K, 4] object rotation (xyzw)."""
    ref_pos: torch.Tensor
    """[K, 3] the object's reference position [m]."""
    ref_rot: torch.Tensor
    """[K, 4] the object's reference rotation (xyzw)."""
    torques: torch.Tensor | None = None
    """[K, D] the applied hinge torques [N·m] (None where not given)."""
    joint_vel: torch.Tensor | None = None
    """[K, D] hinge velocities [rad/s]."""

    @property
    def device(self) -> torch.device:
        return self.phase.device


@dataclass
class GraspReward:
    """The stepwise reward of one step: ``total`` [K], each weighted term [K] (they sum to ``total``; the table's
    names, :data:`REWARD_TERMS` by default), and the phase [K] int32 (0 approach, 1 pre-grasp, 2 follow)."""

    total: torch.Tensor
    terms: dict[str, torch.Tensor]
    phase: torch.Tensor


def _f32(name: str, t: torch.Tensor, shape: tuple, device) -> torch.Tensor:
    t = t.to(device=device, dtype=torch.float32).contiguous()
    if tuple(t.shape) != shape:
        raise ValueError(f"{name} has shape {tuple(t.shape)}, expected {shape}")
    return t


def _bool(name: str, t: torch.Tensor, shape: tuple, device) -> torch.Tensor:
    t = t.to(device=device, dtype=torch.bool).contiguous()
    if tuple(t.shape) != shape:
        raise ValueError(f"{name} has shape {tuple(t.shape)}, expected {shape}")
    return t


def _hand_terms(
    hand_pos, hand_pos_prev, hand_rot, pregrasp_pos, pregrasp_rot, used, *, k_hp, k_hr, squared, clamp
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """(d_t, approach progress, e^{−k_hp·ē_pos}, e^{−k_hr·ē_rot}), each [K] (ē as :func:`pregrasp_reward`)."""
    device = hand_pos.device
    k, h = hand_pos.shape[:2]
    v3, q4 = (k, h, 3), (k, h, 4)
    hand_pos = _f32("hand_pos", hand_pos, v3, device)
    hand_pos_prev = _f32("hand_pos_prev", hand_pos_prev if hand_pos_prev is not None else hand_pos, v3, device)
    hand_rot = _f32("hand_rot", hand_rot if hand_rot is not None else _identity(k, h, device), q4, device)
    pregrasp_pos = _f32("pregrasp_pos", pregrasp_pos, v3, device)
    pregrasp_rot = _f32(
        "pregrasp_rot", pregrasp_rot if pregrasp_rot is not None else _identity(k, h, device), q4, device
    )
    used = _bool("pregrasp_used", used, (k, h), device)
    out = [torch.empty(k, dtype=torch.float32, device=device) for _ in range(4)]
    if k == 0:
        return tuple(out)
    lo, hi = clamp if clamp is not None else (0.0, 0.0)
    wd = warp_device(device)
    wp.launch(
        compute_hand_terms_kernel,
        dim=k,
        inputs=[
            wp.from_torch(hand_pos, dtype=wp.vec3),
            wp.from_torch(hand_pos_prev, dtype=wp.vec3),
            wp.from_torch(hand_rot, dtype=wp.quat),
            wp.from_torch(pregrasp_pos, dtype=wp.vec3),
            wp.from_torch(pregrasp_rot, dtype=wp.quat),
            wp.from_torch(used),
            float(k_hp),
            float(k_hr),
            int(squared),
            int(clamp is not None),
            float(lo),
            float(hi),
        ],
        outputs=[wp.from_torch(o) for o in out],
        device=wd,
    )
    return tuple(out)


def _identity(k: int, h: int, device) -> torch.Tensor:
    q = torch.zeros((k, h, 4), dtype=torch.float32, device=device)
    q[..., 3] = 1.0
    return q


def pregrasp_used_mask(
    pregrasp_pos: torch.Tensor,
    ref_obj_pos: torch.Tensor,
    *,
    radius: float = 0.2,
    hand_of_body: Sequence[int] | torch.Tensor | None = None,
) -> torch.Tensor:
    """The paper's indicator 1{‖p̂_pre − p̂_obj‖ ≤ radius}: which pre-grasp hand bodies the grasp uses.

    Args:
        pregrasp_pos: [K, H, 3] pre-grasp hand body positions.
        ref_obj_pos: [K, 3] the object's reference position the pre-grasp belongs to.
        radius: [m].
        hand_of_body: None: decide per body (ref impl). A hand index per body (e.g. 0 left, 1 right):
            every body of a hand is used when any of that hand's bodies is within ``radius``. Pass a long
            tensor on the device in a step loop: a list is uploaded on every call (a host sync on CUDA).

    Returns:
        [K, H] bool.
    """
    close = (pregrasp_pos - ref_obj_pos.unsqueeze(1)).norm(dim=-1) <= radius
    if hand_of_body is None:
        return close
    h = pregrasp_pos.shape[1]
    if isinstance(hand_of_body, torch.Tensor):
        index = hand_of_body.to(device=close.device, dtype=torch.long)  # values are not read back to be checked
    else:
        groups = list(hand_of_body)
        if any(not 0 <= g < h for g in groups):
            raise ValueError(f"hand_of_body holds hand indices outside [0, {h}): {groups}")
        index = torch.tensor(groups, dtype=torch.long, device=close.device)
    if index.shape != (h,):
        raise ValueError(f"hand_of_body has {index.numel()} entries, expected one per hand body ({h})")
    per_hand = torch.zeros((close.shape[0], h), dtype=torch.float32, device=close.device)
    per_hand.scatter_reduce_(1, index.expand_as(close), close.float(), reduce="amax")
    return per_hand.gather(1, index.expand_as(close)) > 0.5


def pregrasp_distance(hand_pos: torch.Tensor, pregrasp_pos: torch.Tensor, pregrasp_used: torch.Tensor) -> torch.Tensor:
    """d_t [K]: mean distance [m] of the used hand bodies [K, H, 3] to their pre-grasp positions
    (1e30 for a world with no used body)."""
    return _hand_terms(
        hand_pos, None, None, pregrasp_pos, None, pregrasp_used, k_hp=0.0, k_hr=0.0, squared=False, clamp=None
    )[0]


def approach_reward(
    hand_pos: torch.Tensor,
    hand_pos_prev: torch.Tensor,
    pregrasp_pos: torch.Tensor,
    pregrasp_used: torch.Tensor,
    *,
    clamp: tuple[float, float] | None = None,
) -> torch.Tensor:
    """Approach reward [K]: progress d_{t−1} − d_t [m] of the used hand bodies toward the pre-grasp.

    Args:
        hand_pos, hand_pos_prev: [K, H, 3] hand body positions now and one policy step ago.
        pregrasp_pos: [K, H, 3]. pregrasp_used: [K, H] bool.
        clamp: None (paper) or (lo, hi) applied to each body's progress (ref impl (0, 0.1)).
    """
    return _hand_terms(
        hand_pos, hand_pos_prev, None, pregrasp_pos, None, pregrasp_used, k_hp=0.0, k_hr=0.0, squared=False, clamp=clamp
    )[1]


def pregrasp_reward(
    hand_pos: torch.Tensor,
    hand_rot: torch.Tensor,
    pregrasp_pos: torch.Tensor,
    pregrasp_rot: torch.Tensor,
    pregrasp_used: torch.Tensor,
    *,
    cfg: RewardCfg | None = None,
) -> torch.Tensor:
    """Pre-grasp reward [K]: w_hp·e^{−k_hp·ē_pos} + w_hr·e^{−k_hr·ē_rot}, ē the mean error over the used hand
    bodies: mean₃(Δ²) [m²] and θ² [rad²] in the reference form, ‖Δ‖ [m] and θ [rad] in the paper's.

    Args:
        hand_pos: [K, H, 3]; hand_rot: [K, H, 4] xyzw. pregrasp_pos / pregrasp_rot: the same shapes.
        pregrasp_used: [K, H] bool.
        cfg: weights, scales and form (the default :class:`RewardCfg` when None).
    """
    cfg = cfg if cfg is not None else RewardCfg()
    _, _, r_hp, r_hr = _hand_terms(
        hand_pos, None, hand_rot, pregrasp_pos, pregrasp_rot, pregrasp_used,
        k_hp=cfg.k_hp, k_hr=cfg.k_hr, squared=cfg.squared, clamp=None,
    )  # fmt: skip
    return cfg.weight("pregrasp_pos") * r_hp + cfg.weight("pregrasp_rot") * r_hr


def _object_terms(
    obj_pos, obj_rot, obj_lin_vel, obj_ang_vel, ref_pos, ref_rot, ref_lin_vel, ref_ang_vel, cfg: RewardCfg
):
    device = obj_pos.device
    k = obj_pos.shape[0]
    args = [
        _f32("obj_pos", obj_pos, (k, 3), device),
        _f32("obj_rot", obj_rot, (k, 4), device),
        _f32("obj_lin_vel", obj_lin_vel, (k, 3), device),
        _f32("obj_ang_vel", obj_ang_vel, (k, 3), device),
        _f32("ref_pos", ref_pos, (k, 3), device),
        _f32("ref_rot", ref_rot, (k, 4), device),
        _f32("ref_lin_vel", ref_lin_vel, (k, 3), device),
        _f32("ref_ang_vel", ref_ang_vel, (k, 3), device),
    ]
    out = [torch.empty(k, dtype=torch.float32, device=device) for _ in range(4)]
    if k == 0:
        return tuple(out)
    dtypes = [wp.vec3, wp.quat, wp.vec3, wp.vec3] * 2
    wd = warp_device(device)
    wp.launch(
        compute_object_terms_kernel,
        dim=k,
        inputs=[
            *(wp.from_torch(a, dtype=d) for a, d in zip(args, dtypes)),
            cfg.k_op, cfg.k_or, cfg.k_ov, cfg.k_oav, int(cfg.squared),
        ],
        outputs=[wp.from_torch(o) for o in out],
        device=wd,
    )
    return tuple(out)


def object_following_reward(
    obj_pos: torch.Tensor,
    obj_rot: torch.Tensor,
    obj_lin_vel: torch.Tensor,
    obj_ang_vel: torch.Tensor,
    ref_pos: torch.Tensor,
    ref_rot: torch.Tensor,
    ref_lin_vel: torch.Tensor,
    ref_ang_vel: torch.Tensor,
    contact: torch.Tensor,
    *,
    cfg: RewardCfg | None = None,
) -> torch.Tensor:
    """Object-following reward [K]: (w_op·r_pos + w_or·r_rot + w_ov·r_vel + w_oav·r_ang_vel)·1{C} + w_contact·1{C},
    r = e^{−k·mean₃(Δ²)} (e^{−k·θ²} for the rotation) in the reference form, e^{−k·‖Δ‖} in the paper's.

    Args:
        obj_*: the object's position [K, 3], xyzw rotation [K, 4], linear [K, 3] and angular [K, 3]
            velocity (world frame); ref_*: the reference at this step, same shapes.
        contact: [K] bool, the hands touch the object.
    """
    cfg = cfg if cfg is not None else RewardCfg()
    r_op, r_or, r_ov, r_oav = _object_terms(
        obj_pos, obj_rot, obj_lin_vel, obj_ang_vel, ref_pos, ref_rot, ref_lin_vel, ref_ang_vel, cfg
    )
    c = _bool("contact", contact, (obj_pos.shape[0],), obj_pos.device).float()
    w = cfg.weight
    return (w("object_pos") * r_op + w("object_rot") * r_or + w("object_vel") * r_ov + w("object_ang_vel") * r_oav
            + w("contact")) * c


def power_penalty(
    torques: torch.Tensor, joint_vel: torch.Tensor, *, coef: float = 0.0005, limit: float = 1.0
) -> torch.Tensor:
    """Power penalty [K]: clamp(−coef·Σ_j |τ_j·q̇_j|, −limit, limit) over the DoF of torques / joint
    velocities [K, D] (N·m, rad/s)."""
    device = torques.device
    k, d = torques.shape
    tau = _f32("torques", torques, (k, d), device)
    qd = _f32("joint_vel", joint_vel, (k, d), device)
    out = torch.empty(k, dtype=torch.float32, device=device)
    if k:
        wd = warp_device(device)
        wp.launch(
            compute_power_penalty_kernel,
            dim=k,
            inputs=[wp.from_torch(tau), wp.from_torch(qd), float(coef), float(limit)],
            outputs=[wp.from_torch(out)],
            device=wd,
        )
    return out


def grasp_reward_state(
    *,
    step: torch.Tensor,
    hand_pos: torch.Tensor,
    hand_pos_prev: torch.Tensor,
    hand_rot: torch.Tensor,
    pregrasp_pos: torch.Tensor,
    pregrasp_rot: torch.Tensor,
    pregrasp_used: torch.Tensor,
    obj_pos: torch.Tensor,
    obj_rot: torch.Tensor,
    obj_lin_vel: torch.Tensor,
    obj_ang_vel: torch.Tensor,
    ref_pos: torch.Tensor,
    ref_rot: torch.Tensor,
    ref_lin_vel: torch.Tensor,
    ref_ang_vel: torch.Tensor,
    contact: torch.Tensor,
    torques: torch.Tensor | None = None,
    joint_vel: torch.Tensor | None = None,
    cfg: RewardCfg | None = None,
    policy_dt: float = DEFAULT_POLICY_DT,
) -> GraspRewardState:
    """The stepwise signals of one step (three fused kernels) and the inputs, as the reward's terms read them.

    Args:
        step: [K] int, the episode step index of the current state (0 after a reset); the grasp phase ends at
            step round(λ / policy_dt).
        hand_pos, hand_pos_prev: [K, H, 3] hand body positions now and one step ago.
        hand_rot: [K, H, 4] xyzw. pregrasp_pos [K, H, 3], pregrasp_rot [K, H, 4], pregrasp_used [K, H] bool.
        obj_*, ref_*: the object's state and its reference at this step (see :func:`object_following_reward`).
        contact: [K] bool, the hands touch the object.
        torques, joint_vel: [K, D] applied hinge torques and velocities, needed when ``cfg.power_coef`` is nonzero.
        cfg: the signals' settings (the authors' defaults when None).
        policy_dt: the policy step [s] (``SceneCfg.policy_dt``; the env passes its scene's).
    """
    cfg = cfg if cfg is not None else RewardCfg()
    device = obj_pos.device
    k = obj_pos.shape[0]
    hand = _hand_terms(
        hand_pos, hand_pos_prev, hand_rot, pregrasp_pos, pregrasp_rot, pregrasp_used,
        k_hp=cfg.k_hp, k_hr=cfg.k_hr, squared=cfg.squared, clamp=cfg.approach_clamp,
    )  # fmt: skip
    obj = _object_terms(obj_pos, obj_rot, obj_lin_vel, obj_ang_vel, ref_pos, ref_rot, ref_lin_vel, ref_ang_vel, cfg)
    if cfg.power_coef != 0.0:
        if torques is None or joint_vel is None:
            raise ValueError("RewardCfg.power_coef is nonzero: pass torques and joint_vel [K, D]")
        power = power_penalty(torques, joint_vel, coef=cfg.power_coef, limit=cfg.power_limit)
    else:
        power = torch.zeros(k, dtype=torch.float32, device=device)
    step32 = step.to(device=device, dtype=torch.int32).contiguous()
    if tuple(step32.shape) != (k,):
        raise ValueError(f"step has shape {tuple(step.shape)}, expected ({k},)")
    contact_b = _bool("contact", contact, (k,), device)
    signals = torch.empty((k, len(REWARD_TERMS)), dtype=torch.float32, device=device)
    phase = torch.empty(k, dtype=torch.int32, device=device)
    if k:
        wd = warp_device(device)
        wp.launch(
            compute_grasp_signals_kernel,
            dim=k,
            inputs=[
                wp.from_torch(step32),
                wp.from_torch(contact_b),
                *(wp.from_torch(x) for x in hand),
                *(wp.from_torch(x) for x in obj),
                wp.from_torch(power),
                cfg.gates(policy_dt),
            ],
            outputs=[wp.from_torch(signals), wp.from_torch(phase)],
            device=wd,
        )
    return GraspRewardState(
        signals=dict(zip(REWARD_TERMS, signals.unbind(1))), phase=phase, step=step, contact=contact_b,
        hand_pos=hand_pos, hand_rot=hand_rot, obj_pos=obj_pos, obj_rot=obj_rot, ref_pos=ref_pos, ref_rot=ref_rot,
        torques=torques, joint_vel=joint_vel,
    )  # fmt: skip


def grasp_reward(*, cfg: RewardCfg | None = None, policy_dt: float = DEFAULT_POLICY_DT, **inputs) -> GraspReward:
    """The whole stepwise reward of one step: the signals (:func:`grasp_reward_state`, same keyword inputs), weighed
    and summed by ``cfg.terms``; every weighted term separately and the total."""
    cfg = cfg if cfg is not None else RewardCfg()
    state = grasp_reward_state(cfg=cfg, policy_dt=policy_dt, **inputs)
    manager = RewardManager(cfg.terms, state.phase.shape[0])
    total = manager.compute(state)
    return GraspReward(total=total, terms=manager.values, phase=state.phase)
