"""Motion imitation (PHC-X, docs/motion_prior.md) as an rsl-rl vectorized env on the batched Newton scene.

Each world tracks a reference clip of a :class:`~omnigrasp.motion.MotionLib`. Episodes start by
reference state initialisation (the humanoid is put exactly into the pose and velocities of a random
clip at a random time) and end when any body drifts more than 0.25 m from its reference (terminated)
or the clip has no next frame / the episode limit is reached (time-out). The table is parked below
the ground and the object rests far away, so the humanoid meets neither.

One ``step(actions)``: actions in [−1, 1] → PD targets (:class:`PDActionMap`) → physics → reward
against the reference frame the goal aimed at → termination → auto-reset → the next frame's goal.
Device work only: no host synchronisation, no Python loops over worlds.

Observation (``policy`` and ``critic`` alike): the 778 proprioception values s_p exactly as the grasp
env computes them (``ObsLayout.proprio``), then the goal for the next reference frame, 24 values per body
(layout in :mod:`omnigrasp.kernels.imitation`): 778 + 1248 = 2026 values.

Reward (PHC's definition, :func:`imitation_reward`):
r = 0.5·e^{−100·Δp²} + 0.3·e^{−10·Δθ²} + 0.1·e^{−0.1·Δv²} + 0.1·e^{−0.1·Δω²}, where
Δp² = mean over the 52 bodies and the 3 axes of (p̂ − p)² [m²] (so mean_b ‖p̂_b − p_b‖² / 3),
Δθ² = mean over bodies of the squared angle of q̂_b·q_b⁻¹ [rad²], Δv² and Δω² like Δp² for body-origin
linear velocities [m²/s²] and angular velocities [rad²/s²]; all in the world frame.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
import warp as wp
from tensordict import TensorDict

from ..._paths import cache_dir
from ...kernels.imitation import GOAL_VALUES_PER_BODY, compute_imitation_goal_kernel
from ...kernels.observations import compute_proprioception_kernel
from ...rotations import quat_apply, quat_conjugate, quat_mul, quat_to_axis_angle
from ...sim import Scene, SceneCfg
from ..actions import PDActionMap
from ..managers import RewardManager, RewardTerm, TerminationManager, TerminationTerm
from ..observations import ObsLayout
from ..task_env import TaskEnv
from ..terminations import body_drift, clip_end

__all__ = [
    "IMITATION_ERROR_NAMES",
    "ImitationEnv",
    "ImitationEnvCfg",
    "ImitationReward",
    "ImitationRewardCfg",
    "ImitationState",
    "eval_imitation_env_cfg",
    "imitation_reward",
    "imitation_reward_terms",
    "load_motion_lib",
    "tracking_errors",
    "tracking_exp",
]

IMITATION_ERROR_NAMES = ("e_g_mpjpe", "e_mpjpe", "e_acc", "e_vel")
"""Per-frame tracking errors, all means over the 52 bodies [mm, mm, mm/frame², mm/frame]:
global body position error ‖p − p̂‖, root-relative ‖(p − p_root) − (p̂ − p̂_root)‖, and the errors of the
finite differences a_t = p_t − 2p_{t−1} + p_{t−2} and v_t = p_t − p_{t−1} of simulation minus reference."""


def tracking_exp(state: ImitationState, *, error: str, scale: float) -> torch.Tensor:
    """Reward term: e^{−scale·ē} of one of the step's mean squared tracking errors ``error`` ("pos" [m²], "rot"
    [rad²], "vel" [m²/s²], "ang_vel" [rad²/s²], :class:`ImitationState`) [N]."""
    return torch.exp(-scale * state.squared_errors[error])


def imitation_reward_terms(*, w_pos: float = 0.5, w_rot: float = 0.3, w_vel: float = 0.1, w_ang_vel: float = 0.1,
                           k_pos: float = 100.0, k_rot: float = 10.0, k_vel: float = 0.1,
                           k_ang_vel: float = 0.1) -> dict[str, RewardTerm]:
    """PHC's reward table: weights w and sharpness k [1/m², 1/rad², s²/m², s²/rad²] of the four tracking terms."""
    return {
        "pos": RewardTerm(func=tracking_exp, weight=w_pos, params={"error": "pos", "scale": k_pos}),
        "rot": RewardTerm(func=tracking_exp, weight=w_rot, params={"error": "rot", "scale": k_rot}),
        "vel": RewardTerm(func=tracking_exp, weight=w_vel, params={"error": "vel", "scale": k_vel}),
        "ang_vel": RewardTerm(func=tracking_exp, weight=w_ang_vel, params={"error": "ang_vel", "scale": k_ang_vel}),
    }


@dataclass(kw_only=True)
class ImitationRewardCfg:
    """The imitation reward as a table of weighted terms (PHC / PULSE ref impl values)."""

    terms: dict[str, RewardTerm] = field(default_factory=imitation_reward_terms)
    """name → :class:`RewardTerm` of an :class:`ImitationState`; each logged as ``/reward/<name>``."""


@dataclass(kw_only=True)
class ImitationEnvCfg:
    """The imitation task; defaults are PHC's training setting."""

    num_envs: int = 4
    """Parallel worlds."""
    device: str = "cpu"
    """Torch / Warp device."""
    seed: int = 0
    """Seed of the (clip, time) draws."""
    scene: SceneCfg = field(default_factory=SceneCfg)
    """Physics settings (its num_worlds / device are overridden by the two fields above)."""
    motions: str = "procedural"
    """Reference motions: "procedural" (the generated dexterous set), a folder of AMASS-format SMPL-X
    ``.npz`` files, or a ``.pt`` written by ``MotionLib.save``."""
    procedural_clips: int = 400
    """Clips of the procedural set (400 clips of 5–15 s ≈ 1.1 h)."""
    motion_seed: int = 0
    """Seed of the procedural set."""
    max_clips: int | None = None
    """Use only the first clips of the motion data (a handful for quick runs)."""
    reward: ImitationRewardCfg = field(default_factory=ImitationRewardCfg)
    terminate_distance: float | None = 0.25
    """Episode ends when a body is farther than this from its reference [m] (None: never)."""
    terminate_on: str = "max"
    """"max": the farthest body decides (training, PHC); "mean": the mean body distance (evaluation)."""
    terminations: dict[str, TerminationTerm] | None = None
    """The termination table, name → :class:`TerminationTerm` of an :class:`ImitationState`; None: a body drifted
    ``terminate_distance`` (``terminate_on``), or the clip or the episode's time is up."""
    max_episode_length_s: float = 10.0
    """Longest episode [s] (PHC: 300 steps at 30 Hz); a clip's end ends its episode sooner."""
    start_margin_s: float = 2.0 / 30.0
    """Start times are drawn from [0, duration − margin] so that at least this much clip is left [s]."""
    object_park_xy: tuple[float, float] = (50.0, 0.0)
    """Where the unused object rests on the ground, out of every clip's reach [m]."""
    log_interval: int = 32
    """Policy steps between emissions of episode statistics into ``extras["log"]``."""


def eval_imitation_env_cfg(**overrides) -> ImitationEnvCfg:
    """Evaluation setting (PHC / PULSE): a clip fails when the *mean* body distance exceeds 0.5 m; clips
    play to their end (no episode limit)."""
    base = {"terminate_distance": 0.5, "terminate_on": "mean", "max_episode_length_s": 1.0e6, "start_margin_s": 0.0}
    return ImitationEnvCfg(**{**base, **overrides})


@dataclass(frozen=True)
class ImitationReward:
    """Total reward [N] and its weighted terms {name: [N]}."""

    total: torch.Tensor
    terms: dict[str, torch.Tensor]


@dataclass(kw_only=True)
class ImitationState:
    """What the imitation task's terms read in one step (N worlds, B bodies)."""

    squared_errors: dict[str, torch.Tensor]
    """Mean squared tracking errors [N]: "pos" (over bodies and axes [m²]), "rot" (squared angles [rad²]), "vel",
    "ang_vel" (like "pos", [m²/s²], [rad²/s²]); world frame."""
    body_error: torch.Tensor
    """[N, B] each body's distance from its reference [m]."""
    step: torch.Tensor
    """[N] the episode step."""
    clip_ended: torch.Tensor
    """[N] bool: the reference clip has no frame after the next step."""

    @property
    def device(self) -> torch.device:
        return self.body_error.device


def tracking_errors(
    *, body_pos, body_rot, body_vel, body_ang_vel, ref_pos, ref_rot, ref_vel, ref_ang_vel
) -> dict[str, torch.Tensor]:
    """The mean squared tracking errors of :attr:`ImitationState.squared_errors` from body states [N, B, 3|4] and
    their references."""
    angle = quat_to_axis_angle(quat_mul(ref_rot, quat_conjugate(body_rot))).norm(dim=-1)
    return {
        "pos": (ref_pos - body_pos).square().mean(dim=(-1, -2)),
        "rot": angle.square().mean(dim=-1),
        "vel": (ref_vel - body_vel).square().mean(dim=(-1, -2)),
        "ang_vel": (ref_ang_vel - body_ang_vel).square().mean(dim=(-1, -2)),
    }


def imitation_reward(*, cfg: ImitationRewardCfg | None = None, **states: torch.Tensor) -> ImitationReward:
    """PHC's imitation reward of N worlds from body states [N, B, 3|4] and their references (module doc; keyword
    inputs as :func:`tracking_errors`), weighed by ``cfg.terms``.

    Velocities are body-origin linear velocities [m/s] and angular velocities [rad/s], world frame.
    """
    cfg = cfg or ImitationRewardCfg()
    errors = tracking_errors(**states)
    n = errors["pos"].shape[0]
    state = ImitationState(squared_errors=errors, body_error=torch.zeros(n, 1, device=errors["pos"].device),
                           step=torch.zeros(n, dtype=torch.long), clip_ended=torch.zeros(n, dtype=torch.bool))
    manager = RewardManager(cfg.terms, n)
    total = manager.compute(state)
    return ImitationReward(total=total, terms=manager.values)


def load_motion_lib(
    source: str = "procedural",
    *,
    device: str = "cpu",
    procedural_clips: int = 400,
    seed: int = 0,
    max_clips: int | None = None,
):
    """A :class:`~omnigrasp.motion.MotionLib` from "procedural", a folder of AMASS ``.npz`` or a ``.pt`` file.

    The procedural set is generated once per (settings, generator code) and cached (``MotionLib.save``)
    under the omnigrasp cache folder; ``max_clips`` keeps the first clips only.
    """
    from ...motion import (
        MotionLib,
        ProceduralMotionCfg,
        generate_procedural_motions,
        generator_fingerprint,
        read_amass_folder,
    )

    if source == "procedural":
        pcfg = ProceduralMotionCfg(seed=seed, clip_count=procedural_clips)
        recipe = json.dumps({"cfg": asdict(pcfg), "generator": generator_fingerprint()}, sort_keys=True, default=str)
        key = hashlib.sha1(recipe.encode()).hexdigest()[:12]
        path = cache_dir() / "motions" / f"procedural_{seed}_{procedural_clips}_{key}.pt"
        if path.is_file():
            lib = MotionLib.load(path, device="cpu")
        else:
            lib = MotionLib(generate_procedural_motions(pcfg), device="cpu")
            tmp = lib.save(path.with_suffix(".tmp"))
            tmp.replace(path)
        clips = [lib.clip(i) for i in range(lib.clip_count)]
    else:
        p = Path(source)
        if p.is_file() and p.suffix == ".pt":
            lib = MotionLib.load(p, device="cpu")
            clips = [lib.clip(i) for i in range(lib.clip_count)]
        elif p.is_dir():
            result = read_amass_folder(p, progress=False)
            if not result.clips:
                reasons = "; ".join(f"{f.name}: {r}" for f, r in result.failures[:3])
                raise ValueError(f"{p}: no readable AMASS .npz motion in the folder ({reasons or 'no .npz files'})")
            clips = result.clips
        else:
            raise FileNotFoundError(
                f"motions {source!r}: expected 'procedural', a folder of AMASS .npz files or a MotionLib .pt file"
            )
    if max_clips is not None:
        clips = clips[:max_clips]
    return MotionLib(clips, device=device)


class ImitationEnv(TaskEnv):
    """rsl-rl ``VecEnv`` of motion imitation (duck-typed like :class:`~omnigrasp.rl.grasp.env.GraspEnv`).

    Attributes read by tools: ``motion_lib``, ``clip_ids`` / ``clip_start_time`` [N] (the clip each world
    plays and the time its episode started at), ``last_errors`` ({name: [N]} the tracking errors of the
    last step, :data:`IMITATION_ERROR_NAMES`, before any reset), ``last_done`` / ``last_terminated`` [N]
    and ``last_episode`` ({"success", "frames", *error names*, *error name*_frames: [N]}, NaN where no episode
    ended; ``<error>_frames`` is how many frames the episode's mean error is over).
    """

    def __init__(self, cfg: ImitationEnvCfg | None = None, *, motion_lib=None):
        self.cfg = cfg = cfg or ImitationEnvCfg()
        if cfg.terminate_on not in ("max", "mean"):
            raise ValueError(f"terminate_on must be 'max' or 'mean', got {cfg.terminate_on!r}")
        self.num_envs = n = cfg.num_envs
        self.device = dev = torch.device(cfg.device)
        if motion_lib is None:
            motion_lib = load_motion_lib(
                cfg.motions, device=cfg.device, procedural_clips=cfg.procedural_clips, seed=cfg.motion_seed,
                max_clips=cfg.max_clips,
            )
        if motion_lib.device != dev:
            raise ValueError(f"motion_lib is on {motion_lib.device}, the env on {dev}; load it with device={cfg.device!r}")
        self.motion_lib = motion_lib
        scene_cfg = SceneCfg(**{**cfg.scene.__dict__, "num_worlds": n, "device": cfg.device, "contact_sensing": False})
        if scene_cfg.fixed_root:
            raise ValueError("ImitationEnv needs a free root (SceneCfg.fixed_root=False): the reference moves the pelvis")
        self.scene = scene = Scene(scene_cfg)
        self.spec = scene.spec
        self.layout = ObsLayout()
        nb = self.num_bodies = scene.HUMANOID_BODIES
        self.goal_dim = GOAL_VALUES_PER_BODY * nb
        self.num_obs = self.layout.proprio + self.goal_dim
        self.action_map = PDActionMap(self.spec.dof_limits(), dev)
        self.num_actions = self.spec.dof_count
        self.dt = scene_cfg.policy_dt
        self.max_episode_length = max(1, round(cfg.max_episode_length_s / self.dt))
        self.rewards = RewardManager(cfg.reward.terms, n)
        self.terminations = TerminationManager(cfg.terminations or {
            "body_drift": TerminationTerm(func=body_drift, params={"distance": cfg.terminate_distance,
                                                                   "reduce": cfg.terminate_on}),
            "clip_end": TerminationTerm(func=clip_end, time_out=True, params={"max_steps": self.max_episode_length}),
        }, n)  # fmt: skip
        self._rng = torch.Generator(device=dev)
        self._rng.manual_seed(cfg.seed)

        com = scene.model.body_com.numpy()[:nb].copy()
        self._body_com_wp = wp.array(com, dtype=wp.vec3, device=scene.device)
        self._body_com = torch.as_tensor(com, dtype=torch.float32, device=dev)
        lib = motion_lib
        self._clip_count = lib.clip_count
        self.clip_episodes = torch.zeros(lib.clip_count, device=dev)
        """Episodes ended per clip since the last :meth:`take_clip_counts` (what clip mining reads)."""
        self.clip_failures = torch.zeros(lib.clip_count, device=dev)
        """Of those, the ones that ended by drifting off the reference (a termination, not the clip's end)."""
        self.set_clip_probabilities(None)
        every = torch.ones(n, dtype=torch.bool, device=dev)
        scene.set_table(every, present=False)
        park = torch.zeros(7, device=dev)
        park[0], park[1] = cfg.object_park_xy
        park[2] = scene.objects[0].rest_height
        park[6] = 1.0
        self._object_park = park

        # per-world buffers (allocated once)
        self.clip_ids = torch.zeros(n, dtype=torch.long, device=dev)
        self.clip_start_time = torch.zeros(n, device=dev)
        self._episode_length = torch.zeros(n, dtype=torch.long, device=dev)
        self._ref_pos = torch.zeros(n, nb, 3, device=dev)
        self._ref_rot = torch.zeros(n, nb, 4, device=dev)
        self._ref_vel = torch.zeros(n, nb, 3, device=dev)
        self._ref_ang_vel = torch.zeros(n, nb, 3, device=dev)
        self._ref_dof = torch.zeros(n, self.spec.dof_count, device=dev)
        self._prev_pos = torch.zeros(n, 2, nb, 3, device=dev)
        """Simulated body positions one and two steps ago."""
        self._prev_ref = torch.zeros(n, 2, nb, 3, device=dev)
        """Reference body positions one and two steps ago."""
        self._err_sum = torch.zeros(n, len(IMITATION_ERROR_NAMES), device=dev)
        self._err_count = torch.zeros(n, len(IMITATION_ERROR_NAMES), device=dev)
        self._log_sums = torch.zeros(4, device=dev)
        """Episodes, successes, and the sums of their E_g-mpjpe and E_mpjpe [mm] since the last log emission."""
        self._steps_since_log = 0
        self.episodes_finished = torch.zeros((), dtype=torch.long, device=dev)
        self.reset_worlds(every)
        self._obs = self.compute_observations()

    # ------------------------------------------------------------------------------------------
    # the step's hooks (TaskEnv.step)
    def pd_targets(self, actions: torch.Tensor) -> torch.Tensor:
        return self.action_map(actions)

    def after_physics(self) -> ImitationState:
        """The episode clock, then the tracking errors against the reference frame the goal aimed at."""
        scene = self.scene
        self._episode_length += 1
        steps = self._episode_length
        pos = scene.body_pos
        errors = tracking_errors(
            body_pos=pos, body_rot=scene.body_rot, body_vel=self.body_origin_velocity(), body_ang_vel=scene.body_ang_vel,
            ref_pos=self._ref_pos, ref_rot=self._ref_rot, ref_vel=self._ref_vel, ref_ang_vel=self._ref_ang_vel,
        )  # fmt: skip
        t_now = self.clip_start_time + steps.float() * self.dt
        clip_end = t_now + self.dt > self.motion_lib.clip_duration[self.clip_ids] + 1e-4
        return ImitationState(squared_errors=errors, body_error=(pos - self._ref_pos).norm(dim=-1), step=steps,
                              clip_ended=clip_end)

    def end_step(self, state: ImitationState, reward: torch.Tensor, done: torch.Tensor, terminated: torch.Tensor,
                 time_out: torch.Tensor) -> dict:
        """Per-episode tracking errors and success, the motion history the next errors need, the task's logs."""
        pos, dist = self.scene.body_pos, state.body_error
        errors = self._frame_errors(pos, dist)
        self.last_errors = errors
        self._finish_episodes(done, terminated)
        # the last two frames of every running episode (a reset world restarts its history)
        self._prev_pos[:, 1].copy_(torch.where(done[:, None, None], self._prev_pos[:, 1], self._prev_pos[:, 0]))
        self._prev_pos[:, 0].copy_(torch.where(done[:, None, None], self._prev_pos[:, 0], pos))
        self._prev_ref[:, 1].copy_(torch.where(done[:, None, None], self._prev_ref[:, 1], self._prev_ref[:, 0]))
        self._prev_ref[:, 0].copy_(torch.where(done[:, None, None], self._prev_ref[:, 0], self._ref_pos))
        log = {
            "/imitation/e_g_mpjpe_mm": errors["e_g_mpjpe"].mean(),
            "/imitation/e_mpjpe_mm": errors["e_mpjpe"].mean(),
            "/imitation/max_body_error_m": dist.amax(dim=-1).mean(),
            "/imitation/terminated_rate": terminated.float().mean(),
        }
        self._steps_since_log += 1
        if self._steps_since_log >= self.cfg.log_interval:
            s = self._log_sums
            episodes = s[0].clamp_min(1.0)
            log["/imitation/episodes"] = s[0].clone()
            log["/imitation/successes"] = s[1].clone()
            log["/imitation/success_rate"] = s[1] / episodes
            log["/imitation/episode_e_g_mpjpe_mm"] = s[2] / episodes
            log["/imitation/episode_e_mpjpe_mm"] = s[3] / episodes
            s.zero_()
            self._steps_since_log = 0
        return log

    # ------------------------------------------------------------------------------------------
    # episodes
    def duration_probabilities(self) -> torch.Tensor:
        """P(clip) ∝ its duration [C]: the default draw, every frame of the data equally likely."""
        w = self.motion_lib.clip_duration.clamp_min(1e-6)
        return w / w.sum()

    def set_clip_probabilities(self, p: torch.Tensor | None) -> None:
        """The probability [C] of each clip for the starts drawn from now on (None: :meth:`duration_probabilities`)."""
        p = self.duration_probabilities() if p is None else torch.as_tensor(p, dtype=torch.float32, device=self.device)
        if p.shape != (self._clip_count,) or not bool(torch.isfinite(p).all()) or bool((p < 0).any()) or p.sum() <= 0:
            raise ValueError(f"clip probabilities must be {self._clip_count} finite values >= 0 with a positive sum, "
                             f"got shape {tuple(p.shape)}")
        self.clip_probabilities = p / p.sum()
        self._clip_cdf = torch.cumsum(self.clip_probabilities, 0)

    def take_clip_counts(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(failures, episodes) per clip [C] since the last call (then zeroed): the counts clip mining adds."""
        counts = self.clip_failures.clone(), self.clip_episodes.clone()
        self.clip_failures.zero_()
        self.clip_episodes.zero_()
        return counts

    def sample_starts(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Random (clip, start time) for every world [N]: clips drawn from :attr:`clip_probabilities` (by duration
        unless clip mining set them; inverse-CDF draw, no host sync), times uniform in [0, duration − start_margin_s]."""
        n, dev = self.num_envs, self.device
        u = torch.rand(n, generator=self._rng, device=dev)
        ids = torch.searchsorted(self._clip_cdf, u, right=True).clamp_(max=self._clip_count - 1)
        span = (self.motion_lib.clip_duration[ids] - self.cfg.start_margin_s).clamp_min(0.0)
        return ids, torch.rand(n, generator=self._rng, device=dev) * span

    def reset_worlds(
        self, mask: torch.Tensor, clip_ids: torch.Tensor | None = None, times: torch.Tensor | None = None
    ) -> None:
        """Start new episodes in the masked worlds by reference state initialisation (device work only).

        Args:
            mask: bool [N].
            clip_ids, times: the clip [N] and start time [N] [s] of each world (rows of unmasked worlds are
                ignored); None draws them (:meth:`sample_starts`).
        """
        scene = self.scene
        if clip_ids is None or times is None:
            clip_ids, times = self.sample_starts()
        m = mask[:, None]
        self.clip_ids.copy_(torch.where(mask, clip_ids.to(self.clip_ids), self.clip_ids))
        self.clip_start_time.copy_(torch.where(mask, times.to(self.clip_start_time), self.clip_start_time))
        f = self.motion_lib.sample_frame(self.clip_ids, self.clip_start_time)
        q = scene.default_joint_q.clone()
        q[:, 0:3] = f.root_pos
        q[:, 3:7] = f.root_rot
        q[:, scene.dof_q_slice] = f.dof_pos
        q[:, scene.object_q_slice] = self._object_park
        qd = torch.zeros_like(scene.default_joint_qd)
        # Newton's free joint: linear velocity of the root's centre of mass, angular velocity, world axes
        com = quat_apply(f.root_rot, self._body_com[0].expand_as(f.root_pos))
        qd[:, 0:3] = f.root_vel + torch.cross(f.root_ang_vel, com, dim=-1)
        qd[:, 3:6] = f.root_ang_vel
        qd[:, scene.dof_qd_slice] = f.dof_vel
        scene.reset_worlds(mask, joint_q=q, joint_qd=qd)
        scene.pd_targets.copy_(torch.where(m, f.dof_pos, scene.pd_targets))
        self._episode_length.masked_fill_(mask, 0)
        m4 = mask[:, None, None, None]
        self._prev_pos.copy_(torch.where(m4, f.body_pos[:, None].expand_as(self._prev_pos), self._prev_pos))
        self._prev_ref.copy_(torch.where(m4, f.body_pos[:, None].expand_as(self._prev_ref), self._prev_ref))
        self._err_sum.masked_fill_(m, 0.0)
        self._err_count.masked_fill_(m, 0.0)

    def start_clips(self, clip_ids: torch.Tensor, times: torch.Tensor | None = None) -> None:
        """Restart every world at the given clips [N] (from ``times`` [N] [s], default their first frame)."""
        every = torch.ones(self.num_envs, dtype=torch.bool, device=self.device)
        clip_ids = torch.as_tensor(clip_ids, dtype=torch.long, device=self.device)
        times = torch.zeros(self.num_envs, device=self.device) if times is None else times.to(self.device)
        self.reset_worlds(every, clip_ids, times)
        self._obs = self.compute_observations()

    def _load_reference(self, times: torch.Tensor) -> None:
        """The reference frame every world's goal aims at (the state one policy step ahead)."""
        f = self.motion_lib.sample_frame(self.clip_ids, times)
        self._ref_pos.copy_(f.body_pos)
        self._ref_rot.copy_(f.body_rot)
        self._ref_vel.copy_(f.body_vel)
        self._ref_ang_vel.copy_(f.body_ang_vel)
        self._ref_dof.copy_(f.dof_pos)

    def _frame_errors(self, pos: torch.Tensor, dist: torch.Tensor) -> dict[str, torch.Tensor]:
        """This step's tracking errors [N] (:data:`IMITATION_ERROR_NAMES`), accumulated per episode."""
        ref = self._ref_pos
        local = ((pos - pos[:, :1]) - (ref - ref[:, :1])).norm(dim=-1)
        p1, p2 = self._prev_pos[:, 0], self._prev_pos[:, 1]
        r1, r2 = self._prev_ref[:, 0], self._prev_ref[:, 1]
        vel = ((pos - p1) - (ref - r1)).norm(dim=-1)
        acc = ((pos - 2.0 * p1 + p2) - (ref - 2.0 * r1 + r2)).norm(dim=-1)
        errors = {
            "e_g_mpjpe": 1000.0 * dist.mean(dim=-1),
            "e_mpjpe": 1000.0 * local.mean(dim=-1),
            "e_acc": 1000.0 * acc.mean(dim=-1),
            "e_vel": 1000.0 * vel.mean(dim=-1),
        }
        steps = self._episode_length
        valid = torch.stack([torch.ones_like(steps, dtype=torch.bool)] * 2 + [steps >= 2, steps >= 1], dim=-1)
        values = torch.stack([errors[k] for k in IMITATION_ERROR_NAMES], dim=-1)
        self._err_sum += torch.where(valid, values, 0.0)
        self._err_count += valid.float()
        return errors

    def _finish_episodes(self, done: torch.Tensor, terminated: torch.Tensor) -> None:
        """Per-episode means of the errors and success (= reached its end without drifting) of ended episodes."""
        nan = torch.full_like(self.clip_start_time, float("nan"))
        means = self._err_sum / self._err_count.clamp_min(1.0)
        episode = {k: torch.where(done, means[:, i], nan) for i, k in enumerate(IMITATION_ERROR_NAMES)}
        success = (done & ~terminated).float()
        episode["success"] = torch.where(done, success, nan)
        episode["frames"] = torch.where(done, self._episode_length.float(), nan)
        for i, k in enumerate(IMITATION_ERROR_NAMES):  # the frames each mean is over (E_acc: one fewer)
            episode[f"{k}_frames"] = torch.where(done, self._err_count[:, i], nan)
        self.last_episode = episode
        self.last_done = done
        self.last_terminated = terminated
        d = done.float()
        sums = torch.stack(
            [d.sum(), (success * d).sum(), (means[:, 0] * d).sum(), (means[:, 1] * d).sum()]
        )
        self._log_sums += sums
        self.episodes_finished += done.sum()
        self.clip_episodes.index_add_(0, self.clip_ids, d)
        self.clip_failures.index_add_(0, self.clip_ids, (done & terminated).float())

    # ------------------------------------------------------------------------------------------
    # state and observations
    def body_origin_velocity(self) -> torch.Tensor:
        """Linear velocities of the body origins [N, 52, 3] [m/s] from the solver's centre-of-mass velocities."""
        scene = self.scene
        r = quat_apply(scene.body_rot, self._body_com.expand_as(scene.body_pos))
        return scene.body_lin_vel - torch.cross(scene.body_ang_vel, r, dim=-1)

    def reference_frame(self) -> dict[str, torch.Tensor]:
        """The reference frame the current goal aims at: body ``pos``, ``rot``, ``vel``, ``ang_vel`` [N, 52, ·]
        and the hinge angles ``dof_pos`` [N, 153]."""
        return {
            "pos": self._ref_pos, "rot": self._ref_rot, "vel": self._ref_vel, "ang_vel": self._ref_ang_vel,
            "dof_pos": self._ref_dof,
        }

    def reference_actions(self) -> torch.Tensor:
        """Actions [N, 153] whose PD targets are the hinge angles of the frame the goal aims at (a kinematic
        tracker: the target of a behaviour-cloning warm start, not a balancing controller)."""
        return self.action_map.inverse(self._ref_dof)

    def compute_observations(self) -> TensorDict:
        """The reference frame one step ahead (the goal), then the observation groups."""
        self._load_reference(self.clip_start_time + (self._episode_length.float() + 1.0) * self.dt)
        return self._observations()

    def _observations(self) -> TensorDict:
        scene, n = self.scene, self.num_envs
        bpw = scene.bodies_per_world
        body_q = scene.state_0.body_q.reshape((n, bpw))
        body_qd = scene.state_0.body_qd.reshape((n, bpw))
        proprio = torch.empty((n, self.layout.proprio), dtype=torch.float32, device=self.device)
        goal = torch.empty((n, self.goal_dim), dtype=torch.float32, device=self.device)
        wp.launch(
            compute_proprioception_kernel,
            dim=(n, self.num_bodies),
            inputs=[body_q, body_qd, self.num_bodies],
            outputs=[wp.from_torch(proprio)],
            device=scene.device,
        )
        wp.launch(
            compute_imitation_goal_kernel,
            dim=(n, self.num_bodies),
            inputs=[
                body_q,
                body_qd,
                self._body_com_wp,
                wp.from_torch(self._ref_pos),
                wp.from_torch(self._ref_rot),
                wp.from_torch(self._ref_vel),
                wp.from_torch(self._ref_ang_vel),
            ],
            outputs=[wp.from_torch(goal)],
            device=scene.device,
        )
        policy = torch.cat([proprio, goal], dim=-1)
        return TensorDict({"policy": policy, "critic": policy}, batch_size=[n], device=self.device)

    def close(self) -> None:
        """Nothing to release explicitly (buffers are freed with the env)."""
