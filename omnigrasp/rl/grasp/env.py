"""The grasp-and-carry task as an rsl-rl vectorized env on the batched Newton scene.

One ``step(actions)``: actions → PD targets → physics (a CUDA graph on GPU) → hand–object contact →
reward, termination and metrics → auto-reset of finished worlds → fresh observations. All of it is
device work without host synchronisation; only the periodic log emission reads device sums lazily.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import torch
import warp as wp
from tensordict import TensorDict

from ...grasps import (
    PreGrasp,
    PreGraspBank,
    attach_pregrasps,
    geometric_pregrasps,
    hand_slot_bodies,
    pregrasp_cache_path,
)
from ...objects import ObjectAsset
from ...rotations import quat_from_yaw
from ...sim import Scene, SceneCfg
from ..actions import DeltaActionMap, JointActionCfg, PDActionMap
from ..managers import RewardManager, TerminationManager, TerminationTerm
from ..observations import ObsLayout, compute_policy_obs, heading_frame_vectors
from ..task_env import TaskEnv
from ..terminations import episode_time_out, object_strayed
from .contact_sensor import ContactCfg, HandContactSensor
from .metrics import METRIC_NAMES, EpisodeMetrics, MetricsAggregator, MetricsCfg
from .rewards import GraspRewardState, RewardCfg, grasp_reward_state, pregrasp_used_mask
from .start_states import StartCfg, StartStateBank, build_start_bank, plain_start_pose
from .trajectories import TrajectoryCfg, TrajectoryGenerator

__all__ = ["GraspEnv", "GraspEnvCfg", "PDActionMap", "eval_grasp_env_cfg", "train_grasp_env_cfg"]


@dataclass(kw_only=True)
class GraspEnvCfg:
    """The grasp-and-carry task; defaults are the paper's training setting."""

    num_envs: int = 4
    """Parallel worlds."""
    device: str = "cpu"
    """Torch / Warp device."""
    seed: int = 0
    """Seed of start states, trajectories and pre-grasp choices."""
    scene: SceneCfg = field(default_factory=lambda: SceneCfg(on_overflow="warn", cone="elliptic", impratio=10.0))
    """Physics settings (its num_worlds / device are overridden by the two fields above). Buffer overflows
    are logged (and counted in ``extras["log"]["/health/overflow_worlds"]``) rather than raised, so a rare
    tangled humanoid does not end a long training run. Contacts: elliptic friction cones with impedance ratio
    10, the lift test's (``LiftTestCfg``), under which its grasps were found to hold (docs/grasping.md)."""
    action: JointActionCfg = field(default_factory=JointActionCfg)
    """Joint-space actions (used when no latent ``action_decoder`` is given)."""
    start: StartCfg = field(default_factory=StartCfg)
    """How episodes start (plain standing start, share of pre-grasp starts)."""
    objects: str = "procedural"
    """Object set name (see ``omnigrasp objects list``)."""
    split: str = "train"
    """Split of the object set."""
    max_objects: int | None = None
    """Use only the first objects of the split (a handful for quick runs)."""
    protocol: str = "generated"
    """Reference trajectories: "generated" (random, docs/task.md), "lift" (30 cm, hold 3 s) or "given"."""
    given_trajectory: str | None = None
    """The .npz of the "given" protocol."""
    trajectory: TrajectoryCfg = field(default_factory=TrajectoryCfg)
    reward: RewardCfg = field(default_factory=RewardCfg)
    metrics: MetricsCfg = field(default_factory=MetricsCfg)
    contact: ContactCfg = field(default_factory=ContactCfg)
    table_remove_time_s: float | None = 1.5
    """The table leaves the scene at this time [s] (None keeps it)."""
    terminate_distance: float = 0.12
    """Early termination when the object is farther than this from its reference [m] (evaluation: 0.25)."""
    terminations: dict[str, TerminationTerm] | None = None
    """The termination table, name → :class:`TerminationTerm` of a :class:`GraspRewardState`; None: the object
    strayed ``terminate_distance`` from its reference, or the episode's time is up."""
    object_xy_range: float = 0.05
    """Start position noise of the object, uniform ±range in x and y [m] (ref impl)."""
    object_z_range: tuple[float, float] = (-0.075, 0.025)
    """Start height noise of table and object together [m] (ref impl)."""
    random_yaw: bool = True
    """Random start yaw of the object."""
    obs_noise: float = 0.0
    """Uniform noise ±obs_noise on every observation (robustness evaluation: 0.01)."""
    log_interval: int = 32
    """Policy steps between emissions of episode metrics into ``extras["log"]`` (one rollout)."""

    @property
    def episode_length_s(self) -> float:
        if self.protocol == "lift":
            return self.trajectory.lift_episode_length_s
        return self.trajectory.episode_length_s

    def check_timeline(self) -> None:
        """Raise unless the episode's clock is consistent: one policy rate (``SceneCfg.policy_dt``; the reference
        and the metrics count frames at it), and the grasp phase ends (λ) no later than the reference starts
        moving, which is no later than the table leaves."""
        dt = self.scene.policy_dt
        for name, fps in (("TrajectoryCfg.fps", self.trajectory.fps), ("MetricsCfg.fps", self.metrics.fps)):
            if abs(1.0 / fps - dt) > 1e-9:
                raise ValueError(f"{name} = {fps} Hz differs from the policy rate 1 / SceneCfg.policy_dt = {1.0 / dt:.6g} "
                                 f"Hz: set {name} = {1.0 / dt:.6g}")
        lam, still = self.reward.grasp_time_s, self.trajectory.still_time_s
        if lam > still + 1e-9:
            raise ValueError(f"RewardCfg.grasp_time_s (λ = {lam} s) is after the reference starts moving "
                             f"(TrajectoryCfg.still_time_s = {still} s): the object would be asked to move before the "
                             "grasp is rewarded. Set λ <= still_time_s (the authors' code: λ 1.0 s, still 1.25 s)")
        table = self.table_remove_time_s
        if table is not None and still > table + 1e-9:
            raise ValueError(f"TrajectoryCfg.still_time_s = {still} s is after the table leaves "
                             f"(GraspEnvCfg.table_remove_time_s = {table} s): set still_time_s <= table_remove_time_s")


def train_grasp_env_cfg(**overrides) -> GraspEnvCfg:
    """The training setting that first lifted objects (docs/grasping.md): 80 % of the episodes start along the reach
    to a pre-grasp (``StartCfg(pregrasp_share=0.8, reach_progress=(0, 1))``), the rest standing, and an episode ends
    once the object is 0.25 m from its reference (evaluation's; the authors' code trains with 0.12 m)."""
    return GraspEnvCfg(**{
        "terminate_distance": 0.25,
        "start": StartCfg(pregrasp_share=0.8, reach_progress=(0.0, 1.0)),
        **overrides,
    })  # fmt: skip


def eval_grasp_env_cfg(**overrides) -> GraspEnvCfg:
    """Evaluation setting: the object may stray 0.25 m before the episode ends (docs/evaluation.md)."""
    return GraspEnvCfg(**{"terminate_distance": 0.25, **overrides})


class GraspEnv(TaskEnv):
    """rsl-rl ``VecEnv`` of the grasp-and-carry task (duck-typed: rsl-rl checks attributes, not the base).

    Observation groups: ``policy`` (what the paper's policy sees, ``ObsLayout.policy`` values) and
    ``critic`` (policy + privileged: phase, table flag, contact flag, hand-to-pre-grasp vectors).
    ``pregrasps`` and ``start_bank`` are per object, not per world: a rebuild with another world → object
    assignment (hard-negative mining) passes the previous env's instead of loading and solving them again.
    """

    def __init__(
        self,
        cfg: GraspEnvCfg | None = None,
        *,
        objects: Sequence[ObjectAsset] | None = None,
        object_ids: Sequence[int] | None = None,
        pregrasps: Sequence[list[PreGrasp]] | None = None,
        start_bank: StartStateBank | None = None,
        action_decoder=None,
    ):
        self.cfg = cfg = cfg or GraspEnvCfg()
        if cfg.protocol not in ("generated", "lift", "given"):
            raise ValueError(f"protocol must be 'generated', 'lift' or 'given', got {cfg.protocol!r}")
        cfg.check_timeline()
        self.num_envs = n = cfg.num_envs
        self.device = torch.device(cfg.device)
        self.objects = list(objects) if objects is not None else _load_objects(cfg)
        if object_ids is None:
            object_ids = sorted(i % len(self.objects) for i in range(n))
        scene_cfg = SceneCfg(**{**cfg.scene.__dict__, "num_worlds": n, "device": cfg.device, "contact_sensing": True})
        self.scene = Scene(scene_cfg, objects=self.objects, object_ids=object_ids)
        self.spec = self.scene.spec
        self.sensor = HandContactSensor(self.scene, cfg.contact)
        self.action_decoder = action_decoder
        self.delta_actions = action_decoder is None and cfg.action.mode == "delta"
        """Whether actions move the PD targets (``JointActionCfg.mode="delta"``); then the policy observes the
        targets' offsets from the joint angles."""
        self.layout = ObsLayout(pd_offsets=self.spec.dof_count if self.delta_actions else 0)
        if self.delta_actions:
            self.action_map = DeltaActionMap(self.spec, cfg.action, self.device)
        else:
            self.action_map = PDActionMap(self.spec.dof_limits(), self.device)
        if action_decoder is not None:
            self.num_actions = action_decoder.latent_dim
        else:
            self.num_actions = self.action_map.num_actions if self.delta_actions else self.spec.dof_count
        self.max_episode_length = round(cfg.episode_length_s / scene_cfg.policy_dt)
        self.rewards = RewardManager(cfg.reward.terms, n)
        self.terminations = TerminationManager(cfg.terminations or {
            "object_strayed": TerminationTerm(func=object_strayed, params={"distance": cfg.terminate_distance}),
            "time_out": TerminationTerm(func=episode_time_out, time_out=True, params={"max_steps": self.max_episode_length}),
        }, n)  # fmt: skip
        self._rng = torch.Generator(device=self.device)
        self._rng.manual_seed(cfg.seed)

        dev = self.device
        self.world_object = torch.as_tensor(self.scene.world_object_ids, dtype=torch.long, device=dev)
        self._slot_bodies = torch.tensor(hand_slot_bodies(self.spec), device=dev)
        fingertips = self.spec.groups()["fingertips"]["bodies"]
        self._fingertips = wp.array(np.asarray(fingertips, np.int32), dtype=wp.int32, device=self.scene.device)
        self._priv_bodies = torch.tensor([*fingertips, *self.spec.groups()["wrists"]["bodies"]], device=dev)
        self._priv_slots = torch.tensor([self._slot_index(b) for b in self._priv_bodies.tolist()], device=dev)
        self.synthesized_pregrasps = 0
        """How many objects use synthesised (cached) pre-grasps rather than the geometric ones."""
        self.bps = _bps_codes(self.objects, dev)[self.world_object]
        self._rest_height = torch.tensor([o.rest_height for o in self.objects], device=dev)[self.world_object]
        self._hand_of_slot = torch.tensor([0] * 15 + [1] * 15 + [0, 1], device=dev)
        """Which hand (0 left, 1 right) each of the 32 hand slots belongs to."""
        if pregrasps is None:
            # synthesised, lift-validated pre-grasps from the cache (omnigrasp objects pregrasp SET) where they
            # exist, the geometric palm-above-top generator elsewhere, said loudly
            self.synthesized_pregrasps = attach_pregrasps(self.objects, spec=self.spec)
            missing = [a for a in self.objects if not a.meta.get("pregrasps")]
            unbuilt = [a.name for a in missing if not pregrasp_cache_path(a, self.spec).is_file()]
            unheld = [a.name for a in missing if a.name not in unbuilt]
            if missing:
                why = []
                if unbuilt:
                    why.append(f"{len(unbuilt)} never synthesised (e.g. {', '.join(unbuilt[:4])}): build them first "
                               f"with `omnigrasp objects pregrasp {cfg.objects}` (or omnigrasp.grasps.build_pregrasps)")
                if unheld:
                    why.append(f"{len(unheld)} with none that held its lift test (e.g. {', '.join(unheld[:4])}): "
                               "leave them out of the set, or accept the fallback")
                warnings.warn(
                    f"{len(missing)} of {len(self.objects)} objects have no synthesised pre-grasp, so their reward aims "
                    f"at untested geometric ones (palm above the top): {'; '.join(why)}",
                    stacklevel=2,
                )
            pregrasps = [a.meta.get("pregrasps") or geometric_pregrasps(a, self.spec) for a in self.objects]
        self.pregrasps = [list(g) for g in pregrasps]
        """Each object's pre-grasps (canonical frame), as the reward draws them."""
        self.pregrasp_bank = PreGraspBank(self.pregrasps, dev)
        sc = scene_cfg
        table_x = (sc.table_xy[0] - sc.table_half_extents[0], sc.table_xy[0] + sc.table_half_extents[0])
        self._plain_q = plain_start_pose(self.spec, cfg.start.pose).to(dev)
        self.start_bank = start_bank if start_bank is not None else build_start_bank(
            self.pregrasps, spec=self.spec, cfg=cfg.start, root_pos=self.scene.default_joint_q[0, :3].cpu(),
            object_xy=sc.object_xy, object_rest_height=torch.tensor([o.rest_height for o in self.objects]),
            table_top=sc.table_top, table_x_range=table_x, xy_range=cfg.object_xy_range, z_range=cfg.object_z_range,
            random_yaw=cfg.random_yaw, seed=cfg.seed, device=dev, hand_slot_bodies=hand_slot_bodies(self.spec),
            plain_q=self._plain_q,
        )  # fmt: skip
        """Start candidates per object: object poses with a pre-grasp the humanoid reaches (:mod:`.start_states`)."""
        self.schedule_steps = 0
        """Policy steps per world taken so far (also across resumes: the trainer restores it); it drives the
        annealed share of pre-grasp starts (``StartCfg.share_at``)."""
        self.pregrasp_start = torch.zeros(n, dtype=torch.bool, device=dev)
        """Which worlds' running episodes started at their pre-grasp [N]."""
        self.start_candidate = torch.zeros(n, dtype=torch.long, device=dev)
        """Each world's start candidate of the running episode (index into ``start_bank``'s entries of its object)."""
        traj_cfg = cfg.trajectory
        if cfg.protocol == "lift":
            traj_cfg = TrajectoryCfg(**{**traj_cfg.__dict__, "episode_length_s": cfg.episode_length_s})
        self.trajectories = TrajectoryGenerator(n, cfg=traj_cfg, seed=cfg.seed, device=dev)
        self._given = None
        if cfg.protocol == "given":
            from .trajectories import load_trajectory_npz

            if not cfg.given_trajectory:
                raise ValueError(
                    "protocol 'given' needs GraspEnvCfg.given_trajectory (an .npz of positions, quaternions, fps)"
                )
            self._given = load_trajectory_npz(cfg.given_trajectory, fps=traj_cfg.fps)
        self.metrics = EpisodeMetrics(n, cfg=cfg.metrics, device=dev)
        self.per_object = MetricsAggregator(len(self.objects), device=dev)
        self._log_window = MetricsAggregator(2, device=dev)
        """Episodes finished since the last log emission, by start (0 plain, 1 at the pre-grasp)."""

        # per-world buffers (allocated once)
        self._episode_length = torch.zeros(n, dtype=torch.long, device=dev)
        self._frame = torch.zeros(n, dtype=torch.int32, device=dev)
        self.pregrasp_pos = torch.zeros(n, 32, 3, device=dev)
        self.pregrasp_rot = torch.zeros(n, 32, 4, device=dev)
        self.pregrasp_hands = torch.zeros(n, 2, dtype=torch.bool, device=dev)
        self.pregrasp_used = torch.zeros(n, 32, dtype=torch.bool, device=dev)
        """Hand slots the current pre-grasps use [N, 32] (set at reset: its inputs change only there)."""
        self._hand_pos_prev = torch.zeros(n, 32, 3, device=dev)
        self.table_present = torch.ones(n, dtype=torch.bool, device=dev)
        self._table_pose = torch.zeros(n, 7, device=dev)
        self._start_object_pose = torch.zeros(n, 7, device=dev)
        self._steps_since_log = 0
        self.episodes_finished = torch.zeros((), dtype=torch.long, device=dev)
        self._table_remove_step = (
            None if cfg.table_remove_time_s is None else round(cfg.table_remove_time_s / scene_cfg.policy_dt)
        )
        self.reset_worlds(torch.ones(n, dtype=torch.bool, device=dev))
        self._obs = self.compute_observations()

    # ------------------------------------------------------------------------------------------
    # the step's hooks (TaskEnv.step: targets → Scene.step → after_physics → terminations → rewards → end_step
    # → resets → observations)
    def pd_targets(self, actions: torch.Tensor) -> torch.Tensor:
        if self.action_decoder is not None:
            return self.action_map(self.action_decoder(self._obs["policy"], actions))
        if self.delta_actions:
            return self.action_map(actions, self.scene.pd_targets)
        return self.action_map(actions)

    def after_physics(self) -> GraspRewardState:
        """Sensors, the episode clock and the table, then the step's state with its stepwise reward signals."""
        scene = self.scene
        self.schedule_steps += 1
        self.sensor.update()
        self._episode_length += 1
        step = self._episode_length
        # a staggered episode counts up from below 0 (stagger_episodes): frame 0 until it reaches 0
        self._frame.copy_(torch.clamp(step, 0, self.trajectories.num_frames - 1).to(torch.int32))
        if self._table_remove_step is not None:
            leave = (step == self._table_remove_step) & self.table_present
            self.table_present &= ~leave
            scene.set_table(leave, present=False)
        ref = self.trajectories.current(self._frame)
        self._ref = ref
        power = self.cfg.reward.power_coef != 0.0
        return grasp_reward_state(
            step=step,
            hand_pos=scene.body_pos[:, self._slot_bodies],
            hand_pos_prev=self._hand_pos_prev,
            hand_rot=scene.body_rot[:, self._slot_bodies],
            pregrasp_pos=self.pregrasp_pos,
            pregrasp_rot=self.pregrasp_rot,
            pregrasp_used=self.pregrasp_used,
            obj_pos=scene.object_pose[:, :3],
            obj_rot=scene.object_pose[:, 3:],
            obj_lin_vel=scene.object_vel[:, :3],
            obj_ang_vel=scene.object_vel[:, 3:],
            ref_pos=ref.positions,
            ref_rot=ref.quaternions,
            ref_lin_vel=ref.lin_vel,
            ref_ang_vel=ref.ang_vel,
            contact=self.sensor.in_contact(),
            torques=scene.actuator_torques if power else None,
            joint_vel=scene.joint_qd if power else None,
            cfg=self.cfg.reward,
            policy_dt=scene.cfg.policy_dt,
        )

    def end_step(self, state: GraspRewardState, reward: torch.Tensor, done: torch.Tensor, terminated: torch.Tensor,
                 time_out: torch.Tensor) -> dict:
        """The episodes' metrics (per world, per object, per start kind) and the task's log entries."""
        scene = self.scene
        self._hand_pos_prev.copy_(state.hand_pos)
        self.metrics.update(obj_pos=state.obj_pos, obj_rot=state.obj_rot, ref_pos=state.ref_pos,
                            ref_rot=state.ref_rot, contact=state.contact, step=state.step)
        finished = self.metrics.finish(done, completed=time_out)
        self.last_done = done
        """Which worlds' episodes ended in the last step [N]."""
        self.last_episode_metrics = finished
        """Metrics of the episodes that ended in the last step ({name: [N]}, NaN elsewhere)."""
        self.per_object.add(finished, done, self.world_object)
        self._log_window.add(finished, done, self.pregrasp_start.long())
        self.episodes_finished += done.sum()

        log = {
            "/task/contact_rate": state.contact.float().mean(),
            "/task/pregrasp_start_share": self.pregrasp_start.float().mean(),
            "/task/object_error_m": (state.obj_pos - state.ref_pos).norm(dim=-1).mean(),
            # outliers a mean hides: a world whose physics blew up while staying finite, a reward term without bound
            "/health/max_body_speed": scene.body_qd[..., :3].norm(dim=-1).amax(),
            "/health/max_abs_reward": reward.abs().amax(),
        }
        self._steps_since_log += 1
        if self._steps_since_log >= self.cfg.log_interval:
            window = self._log_window.summary()
            overall = window.overall
            for name in METRIC_NAMES:
                log[f"/metrics/{name}"] = torch.nan_to_num(overall[name].mean, nan=0.0)
            log["/metrics/episodes"] = overall["succ_traj"].count.float()
            for start, suffix in ((0, "plain_start"), (1, "pregrasp_start")):
                for name in ("succ_grasp", "succ_traj"):
                    log[f"/metrics/{name}_{suffix}"] = torch.nan_to_num(window.per_object[name].mean[start], nan=0.0)
                log[f"/metrics/episodes_{suffix}"] = window.per_object["succ_traj"].count[start].float()
            self._log_window.clear()
            self._steps_since_log = 0
        return log

    # ------------------------------------------------------------------------------------------
    # episodes
    def reset_worlds(self, mask: torch.Tensor) -> None:
        """Start new episodes in the masked worlds (device work only): one start candidate of the world's object
        (object pose on the table, the reachable pre-grasp the reward aims at), the humanoid standing in the plain
        start pose or, for ``StartCfg.share_at`` of the episodes, reaching its pre-grasp; a new reference."""
        cfg, scene, dev, n = self.cfg, self.scene, self.device, self.num_envs
        m = mask[:, None]
        bank, o = self.start_bank, self.world_object
        cand = bank.draw(o, generator=self._rng)
        self.start_candidate.copy_(torch.where(mask, cand, self.start_candidate))
        offset, yaw = bank.offset[o, cand], bank.yaw[o, cand]
        sc = scene.cfg
        table = torch.zeros(n, 7, device=dev)
        table[:, 0], table[:, 1] = sc.table_xy
        table[:, 2] = sc.table_half_extents[2] + offset[:, 2]
        table[:, 6] = 1.0
        self._table_pose.copy_(torch.where(m, table, self._table_pose))
        obj = torch.zeros(n, 7, device=dev)
        obj[:, 0] = sc.object_xy[0] + offset[:, 0]
        obj[:, 1] = sc.object_xy[1] + offset[:, 1]
        obj[:, 2] = sc.table_top + offset[:, 2] + self._rest_height
        obj[:, 3:] = quat_from_yaw(yaw)
        self._start_object_pose.copy_(torch.where(m, obj, self._start_object_pose))
        share = cfg.start.share_at(self.schedule_steps)
        reach = (torch.rand(n, generator=self._rng, device=dev) < share) & bank.valid[o, cand]
        self.pregrasp_start.copy_(torch.where(mask, reach, self.pregrasp_start))
        lo, hi = cfg.start.reach_progress
        if hi > lo:
            progress = bank.draw_progress(o, cand, (lo, hi), generator=self._rng)
        else:
            progress = torch.full((n,), lo, device=dev)
        progress = torch.where(reach, progress, torch.zeros_like(progress))  # 0: the plain start, 1: the reaching pose
        plain = self._plain_q.expand(n, -1)
        dof_q = plain + progress[:, None] * (bank.reach_q[o, cand] - plain)
        q = scene.default_joint_q.clone()
        q[:, scene.dof_q_slice] = dof_q
        q[:, scene.object_q_slice] = obj
        scene.reset_worlds(mask, joint_q=q)
        scene.pd_targets.copy_(torch.where(m, dof_q, scene.pd_targets))
        scene.set_table_poses(mask, self._table_pose)
        self.table_present |= mask

        if cfg.protocol == "generated":
            self.trajectories.reset_random(obj, mask)
        elif cfg.protocol == "lift":
            self.trajectories.reset_lift(obj, mask)
        else:
            self._reset_given(obj, mask)
        pos, rot, hands = self.pregrasp_bank.place(o, bank.grasp[o, cand], obj[:, :3], obj[:, 3:])
        self.pregrasp_pos.copy_(torch.where(m[..., None], pos, self.pregrasp_pos))
        self.pregrasp_rot.copy_(torch.where(m[..., None], rot, self.pregrasp_rot))
        self.pregrasp_hands.copy_(torch.where(m, hands, self.pregrasp_hands))
        self.pregrasp_used.copy_(self._pregrasp_used())  # unchanged in the worlds that keep their episode
        hand_pos = scene.body_pos[:, self._slot_bodies]
        self._hand_pos_prev.copy_(torch.where(m[..., None], hand_pos, self._hand_pos_prev))
        lead = cfg.start.pregrasp_lead_s
        first_step = torch.zeros(n, dtype=torch.long, device=dev)
        if lead is not None:  # a pre-grasp start begins shortly before the grasp phase ends
            grasp_step = cfg.reward.grasp_step(sc.policy_dt)
            first_step = torch.round(progress * max(0, grasp_step - round(lead / sc.policy_dt))).long()
        self._episode_length.copy_(torch.where(mask, first_step, self._episode_length))
        frame = first_step.clamp(max=self.trajectories.num_frames - 1).to(torch.int32)
        self._frame.copy_(torch.where(mask, frame, self._frame))
        self.sensor.hand_force.masked_fill_(m[..., None], 0.0)
        self.sensor.hand_object_force.masked_fill_(m[..., None], 0.0)

    def stagger_episodes(self, max_delay_steps: int | None = None) -> None:
        """Delay every world's running episode by a random 0 … ``max_delay_steps`` − 1 policy steps (None: the
        steps before the table leaves, or the episode length without a table): the reference holds its start
        pose, and the table stays, that much longer in this episode only. Device work only.

        Worlds built (or reset) together run their episodes in lockstep, and a policy that cannot grasp yet
        ends every one at the same step, when the reference rises without the object: every rollout then sees
        the same part of the episode, and the reward cycles with the restarts. rsl-rl's random episode lengths
        (``init_at_random_ep_len``) would start worlds past the table's removal, where they fail at once and
        restart together again; a delay keeps every episode whole. ``train_grasp`` calls this on every env it
        trains (``TrainCfg.stagger_episodes``).
        """
        k = max_delay_steps if max_delay_steps is not None else (self._table_remove_step or self.max_episode_length)
        if k < 1:
            raise ValueError(f"max_delay_steps must be ≥ 1, got {k}")
        delay = torch.randint(0, k, (self.num_envs,), generator=self._rng, device=self.device)
        self._episode_length.sub_(delay)

    def _reset_given(self, start: torch.Tensor, mask: torch.Tensor) -> None:
        """The given trajectory, moved so it starts at each world's object start position."""
        g = self._given
        pos = torch.as_tensor(g.positions, dtype=torch.float32, device=self.device)
        quat = torch.as_tensor(g.quaternions, dtype=torch.float32, device=self.device)
        shifted = pos[None] - pos[None, :1] + start[:, None, :3]
        self.trajectories.reset_given(shifted, quat[None].expand(self.num_envs, -1, -1), mask)

    def _pregrasp_used(self) -> torch.Tensor:
        """Hand slots the current pre-grasps use [N, 32]: the grasp's hands, and only bodies near the object."""
        by_hand = self.pregrasp_hands[:, self._hand_of_slot]
        near = pregrasp_used_mask(
            self.pregrasp_pos,
            self._start_object_pose[:, :3],
            radius=self.cfg.reward.close_distance,
            hand_of_body=self._hand_of_slot,
        )
        return by_hand & near


    def _slot_index(self, body: int) -> int:
        return hand_slot_bodies(self.spec).index(body)

    # ------------------------------------------------------------------------------------------
    # observations
    def compute_observations(self) -> TensorDict:
        scene, n = self.scene, self.num_envs
        bpw = scene.bodies_per_world
        body_q = scene.state_0.body_q.reshape((n, bpw))
        body_qd = scene.state_0.body_qd.reshape((n, bpw))
        t = self.trajectories
        policy = compute_policy_obs(
            layout=self.layout,
            body_q=body_q,
            body_qd=body_qd,
            object_body=scene.object_body,
            finger_force=self.sensor.finger_force,
            ref_pos=t.positions,
            ref_rot=t.quaternions,
            ref_vel=t.lin_vel,
            ref_ang_vel=t.ang_vel,
            frame=self._frame,
            fingertips=self._fingertips,
            bps=self.bps,
            pd_offsets=scene.pd_targets - scene.joint_q if self.delta_actions else None,
            device=scene.device,
        )
        if self.cfg.obs_noise > 0:
            policy = (
                policy
                + (2 * torch.rand(policy.shape, generator=self._rng, device=self.device) - 1) * self.cfg.obs_noise
            )
        root_rot = scene.body_rot[:, 0]
        tips = scene.body_pos[:, self._priv_bodies]
        to_pre = heading_frame_vectors(root_rot, self.pregrasp_pos[:, self._priv_slots] - tips).reshape(n, -1)
        phase = (self._episode_length.float() / max(self.cfg.reward.grasp_step(self.scene.cfg.policy_dt), 1)).clamp(0.0, 2.0)[:, None]
        critic = torch.cat(
            [policy, phase, self.table_present.float()[:, None], self.sensor.in_contact().float()[:, None], to_pre],
            dim=-1,
        )
        return TensorDict({"policy": policy, "critic": critic}, batch_size=[n], device=self.device)

    # ------------------------------------------------------------------------------------------
    # reports
    def object_metrics(self) -> dict:
        """Mean ± std of every metric per object over the episodes finished so far (one host sync)."""
        summary = self.per_object.summary()
        out = {}
        for i, asset in enumerate(self.objects):
            out[asset.name] = {
                name: {"mean": float(s.mean[i]), "std": float(s.std[i]), "count": int(s.count[i])}
                for name, s in summary.per_object.items()
            }
        return out

    def close(self) -> None:
        """Nothing to release explicitly (buffers are freed with the env)."""


def _load_objects(cfg: GraspEnvCfg) -> list[ObjectAsset]:
    """The configured object set's split (the procedural set by default), processed once and cached."""
    from ...objects import load_objects

    return load_objects(cfg.objects, cfg.split, limit=cfg.max_objects, device=cfg.device)


def _bps_codes(objects: Sequence[ObjectAsset], device) -> torch.Tensor:
    """Shape codes [O, 512] of the objects (the object pipeline computes and stores missing ones)."""
    from ...objects import bps_codes

    return bps_codes(objects, device=str(device)).to(device)
