"""Object reference trajectories of the grasp-and-carry task, dense at the policy rate, on the device.

Conventions: positions [K, T, 3] in metres (world frame, z up), quaternions [K, T, 4] xyzw, linear
velocities [K, T, 3] in m/s and angular velocities [K, T, 3] in rad/s (world frame), frame t at time
t / fps. The buffers are allocated once and rewritten in place, per world, by kernels: regenerating
some worlds (on auto-reset) touches no other world and needs no host synchronisation.

The random generator (docs/task.md, the paper's appendix "Trajectory Generator", extended from PACER):

* the object rests at its start pose until ``still_time_s`` (0.25 s before the table goes at 1.5 s),
  then rises straight up by a random 0.05–0.3 m over ``raise_time_s`` (0.25 s);
* then it follows a path of vertices ``vertex_dt`` apart (2/30 s, the ref impl's 15 Hz): each segment
  has a speed in [speed_min, speed_max] (paper: drawn afresh per vertex; ref impl: a random walk of
  acceleration ≤ ``accel_max``) and a heading change in [−heading_change_max, heading_change_max]
  (paper: 1 rad per vertex), replaced with probability ``sharp_turn_prob`` by a sharp turn in [0, 2π);
  the xy path is the piecewise-linear integral of these segments, so its speed never exceeds
  ``speed_max``;
* its height is the start height + raise + a smooth monotone cubic (PCHIP) through random knots
  ±``height_knot_amplitude`` every ``height_knot_every`` vertices (ref impl), clamped to
  [height_min, height_max] (paper 0.03–1.8 m; appendix 0.1–2.0 m; ref impl 0.3–1.8 m); the vertical
  speed is bounded only by the knots' slopes (the ref impl does the same);
* its orientation slerps from the start orientation (at ``still_time_s``) to a uniformly random final
  rotation (at ``episode_length_s``).
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
import torch
import warp as wp

from ...kernels.trajectories import (
    TrajectoryParams,
    compute_reference_velocities_kernel,
    generate_lift_reference_kernel,
    generate_random_reference_kernel,
    sample_reference_frames_kernel,
    write_given_reference_kernel,
)
from ...rotations import normalize, slerp

__all__ = [
    "TRAJECTORY_GENERATORS",
    "GivenTrajectory",
    "ReferenceFrames",
    "TrajectoryCfg",
    "TrajectoryFileError",
    "TrajectoryGenerator",
    "appendix_trajectory_cfg",
    "generator_trajectory_cfg",
    "load_trajectory_npz",
    "ref_impl_trajectory_cfg",
    "resample_trajectory",
    "sample_reference_frames",
    "save_trajectory_npz",
    "world_mask",
]

QUAT_NORM_ERROR = 1.0e-2
"""A quaternion whose norm differs from 1 by more than this is rejected."""
QUAT_NORM_WARN = 1.0e-5
"""A quaternion whose norm differs from 1 by more than this (and less than QUAT_NORM_ERROR) is
normalised with a warning."""


@dataclass(kw_only=True)
class TrajectoryCfg:
    """Settings of the reference trajectories; the defaults are the paper's (docs/task.md)."""

    fps: float = 30.0
    """Frame rate of the dense reference [Hz] (the policy rate)."""
    episode_length_s: float = 30.0
    """Episode length [s] (ref impl: 900 policy steps)."""
    lookahead_frames: int = 40
    """Frames kept past the episode's end, for the future goal frames (20 frames at 15 Hz = 40)."""
    vertex_dt: float = 2.0 / 30.0
    """Time between path vertices [s] (ref impl: half the episode's step count of vertices)."""
    speed_min: float = 0.0
    """Lowest path speed [m/s]."""
    speed_max: float = 2.0
    """Highest path speed [m/s]."""
    accel_max: float | None = None
    """None: each vertex draws its speed afresh (paper). A number: the speed is a random walk whose
    change per vertex is at most accel_max·vertex_dt [m/s²] (ref impl: 0.5)."""
    heading_change_max: float = 1.0
    """Largest heading change between consecutive path segments [rad] (paper: 1; ref impl: 1 rad/s ×
    vertex_dt)."""
    sharp_turn_prob: float = 0.2
    """Probability that a vertex makes a sharp turn, uniform in [0, 2π) [rad]."""
    height_min: float = 0.03
    """Lowest reference height [m] once the object leaves its start pose (paper 0.03; appendix 0.1;
    ref impl 0.3)."""
    height_max: float = 1.8
    """Highest reference height [m] (paper 1.8; appendix 2.0; ref impl 1.8)."""
    height_knot_every: int = 10
    """Vertices between two random height knots (ref impl: 10)."""
    height_knot_amplitude: float = 0.7
    """Height knots are uniform in ±this [m] (ref impl: 0.7)."""
    still_time_s: float = 1.25
    """The reference holds the start pose until this time [s] (ref impl: 0.25 s before the table is
    removed at 1.5 s)."""
    raise_time_s: float = 0.25
    """Duration of the initial straight-up raise [s] (ref impl: 0.25)."""
    raise_height_min: float = 0.05
    """Smallest initial raise [m] (ref impl: 0.05)."""
    raise_height_max: float = 0.3
    """Largest initial raise [m] (ref impl: 0.3)."""
    random_final_rotation: bool = True
    """Slerp to a uniformly random final rotation; False keeps the start orientation (the ref impl's
    big-object mode)."""
    lift_height: float = 0.3
    """Lift protocol (OakInk/OMOMO evaluation): rise [m]."""
    lift_speed: float = 0.3
    """Lift protocol: constant rise speed [m/s] (0.3 m in 1 s, as the ref impl's evaluation)."""
    lift_hold_s: float = 3.0
    """Lift protocol: hold at the top for this long [s]."""

    @property
    def num_frames(self) -> int:
        """Frames T of the dense reference: the episode's steps plus the lookahead margin."""
        return round(self.episode_length_s * self.fps) + self.lookahead_frames

    @property
    def lift_episode_length_s(self) -> float:
        """Length [s] of a lift-protocol episode: still, rise, hold."""
        return self.still_time_s + self.lift_height / self.lift_speed + self.lift_hold_s

    def validate(self) -> None:
        """Raise ValueError naming the first inconsistent field."""
        checks = [
            ("fps", self.fps > 0, "a positive frame rate"),
            ("episode_length_s", self.episode_length_s > self.still_time_s, "longer than still_time_s"),
            ("lookahead_frames", self.lookahead_frames >= 0, "≥ 0"),
            ("vertex_dt", self.vertex_dt > 0, "> 0"),
            ("speed_min", 0 <= self.speed_min <= self.speed_max, "in [0, speed_max]"),
            ("accel_max", self.accel_max is None or self.accel_max >= 0, "None or ≥ 0"),
            ("heading_change_max", self.heading_change_max >= 0, "≥ 0"),
            ("sharp_turn_prob", 0 <= self.sharp_turn_prob <= 1, "in [0, 1]"),
            ("height_min", self.height_min <= self.height_max, "≤ height_max"),
            ("height_knot_every", self.height_knot_every >= 1, "≥ 1"),
            ("height_knot_amplitude", self.height_knot_amplitude >= 0, "≥ 0"),
            ("still_time_s", self.still_time_s >= 0, "≥ 0"),
            ("raise_time_s", self.raise_time_s > 0, "> 0"),
            ("raise_height_min", 0 <= self.raise_height_min <= self.raise_height_max, "in [0, raise_height_max]"),
            ("lift_speed", self.lift_speed > 0, "> 0"),
            ("lift_height", self.lift_height >= 0, "≥ 0"),
            ("lift_hold_s", self.lift_hold_s >= 0, "≥ 0"),
        ]
        for name, ok, expected in checks:
            if not ok:
                raise ValueError(f"TrajectoryCfg.{name} = {getattr(self, name)!r}: expected {expected}")

    def at_pace(self, pace: float) -> TrajectoryCfg:
        """The same random paths traversed ``pace`` times as fast (a pace below 1 slows them): path speeds × pace,
        the vertex and raise durations ÷ pace, the speed random walk's acceleration × pace²; the heading change per
        vertex, the heights, the still phase and the lift protocol unchanged. The easy end of a curriculum: at pace 1
        the reference rises up to 0.3 m in 0.25 s, faster than a lift-trained policy lifts."""
        if not pace > 0:
            raise ValueError(f"pace must be > 0 (1: the generator's own speeds), got {pace!r}")
        return replace(
            self,
            speed_min=self.speed_min * pace,
            speed_max=self.speed_max * pace,
            vertex_dt=self.vertex_dt / pace,
            raise_time_s=self.raise_time_s / pace,
            accel_max=None if self.accel_max is None else self.accel_max * pace**2,
        )

    def kernel_params(self) -> TrajectoryParams:
        """The generator's settings as the kernel's struct."""
        p = TrajectoryParams()
        p.fps = self.fps
        p.vertex_dt = self.vertex_dt
        p.speed_min = self.speed_min
        p.speed_max = self.speed_max
        p.accel_max = -1.0 if self.accel_max is None else self.accel_max
        p.heading_change_max = self.heading_change_max
        p.sharp_turn_prob = self.sharp_turn_prob
        p.height_min = self.height_min
        p.height_max = self.height_max
        p.knot_dt = self.height_knot_every * self.vertex_dt
        p.knot_amplitude = self.height_knot_amplitude
        p.still_time = self.still_time_s
        p.raise_time = self.raise_time_s
        p.raise_height_min = self.raise_height_min
        p.raise_height_max = self.raise_height_max
        p.rotation_end_time = self.episode_length_s
        p.random_rotation = int(self.random_final_rotation)
        return p


def appendix_trajectory_cfg(**overrides) -> TrajectoryCfg:
    """The paper appendix's height bounds (0.1–2.0 m); otherwise the paper's defaults."""
    return TrajectoryCfg(**{"height_min": 0.1, "height_max": 2.0, **overrides})


def ref_impl_trajectory_cfg(**overrides) -> TrajectoryCfg:
    """The authors' Isaac Gym generator: z in 0.3–1.8 m, speed random walk (≤ 0.5 m/s²), heading rate ≤ 1 rad/s."""
    vertex_dt = overrides.get("vertex_dt", 2.0 / 30.0)
    base = {"height_min": 0.3, "height_max": 1.8, "accel_max": 0.5, "heading_change_max": 1.0 * vertex_dt}
    return TrajectoryCfg(**{**base, **overrides})


TRAJECTORY_GENERATORS = {"paper": TrajectoryCfg, "ref-impl": ref_impl_trajectory_cfg, "appendix": appendix_trajectory_cfg}
"""The random generator's settings by name: the paper's text, the authors' code, the paper appendix's heights."""


def generator_trajectory_cfg(generator: str = "paper", pace: float = 1.0, **overrides) -> TrajectoryCfg:
    """The trajectory settings of a named generator (:data:`TRAJECTORY_GENERATORS`) at ``pace`` (:meth:`TrajectoryCfg.at_pace`)."""
    if generator not in TRAJECTORY_GENERATORS:
        raise ValueError(f"unknown trajectory generator {generator!r}: one of {', '.join(TRAJECTORY_GENERATORS)}")
    cfg = TRAJECTORY_GENERATORS[generator](**overrides)
    return cfg if pace == 1.0 else cfg.at_pace(pace)


class ReferenceFrames(NamedTuple):
    """Reference frames gathered per world: positions [K, F, 3], xyzw quaternions [K, F, 4], linear and
    angular velocities [K, F, 3]."""

    positions: torch.Tensor
    quaternions: torch.Tensor
    lin_vel: torch.Tensor
    ang_vel: torch.Tensor


class GivenTrajectory(NamedTuple):
    """One user-given trajectory resampled to ``fps``: positions [T, 3], xyzw quaternions [T, 4]."""

    positions: torch.Tensor
    quaternions: torch.Tensor
    fps: float


class TrajectoryFileError(ValueError):
    """A trajectory file is missing, unreadable or malformed; the message names the file and the fix."""


def _pcg(x: np.ndarray) -> np.ndarray:
    """Warp's ``rand_pcg`` hash on uint32 arrays."""
    b = x * np.uint32(747796405) + np.uint32(2891336453)
    c = ((b >> ((b >> np.uint32(28)) + np.uint32(4))) ^ b) * np.uint32(277803737)
    return (c >> np.uint32(22)) ^ c


def _world_seeds(seed: int, num_worlds: int) -> np.ndarray:
    """Per-world seeds hash(seed, world), as Warp's ``rand_init(seed, world)``, viewed as int32."""
    worlds = np.arange(num_worlds, dtype=np.uint32)
    with np.errstate(over="ignore"):
        return _pcg(np.uint32(seed & 0xFFFFFFFF) + _pcg(worlds)).view(np.int32)


def world_mask(worlds, num_worlds: int, device) -> torch.Tensor:
    """A bool mask [K] on ``device`` from None (all worlds), a bool mask [K] or world indices.

    Index tensors become a mask on the device (no host synchronisation).
    """
    if worlds is None:
        return torch.ones(num_worlds, dtype=torch.bool, device=device)
    if not isinstance(worlds, torch.Tensor):
        worlds = torch.as_tensor(np.asarray(worlds, dtype=np.int64).reshape(-1), device=device)
    worlds = worlds.to(device)
    if worlds.dtype == torch.bool:
        if worlds.shape != (num_worlds,):
            raise ValueError(f"world mask has shape {tuple(worlds.shape)}, expected ({num_worlds},)")
        return worlds.contiguous()
    mask = torch.zeros(num_worlds, dtype=torch.bool, device=device)
    return mask.index_fill_(0, worlds.reshape(-1).long(), True)


def warp_device(device) -> wp.context.Device:
    """The Warp device of a torch device (initialising Warp on first use)."""
    wp.init()
    return wp.device_from_torch(torch.device(device))


def _check_shape(name: str, t: torch.Tensor, shape: tuple) -> None:
    if tuple(t.shape) != shape:
        raise ValueError(f"{name} has shape {tuple(t.shape)}, expected {shape}")


def sample_reference_frames(
    positions: torch.Tensor,
    quaternions: torch.Tensor,
    lin_vel: torch.Tensor,
    ang_vel: torch.Tensor,
    step: torch.Tensor,
    *,
    count: int,
    stride: int = 1,
    offset: int = 0,
) -> ReferenceFrames:
    """Frames step + offset + stride·i, i < count, of dense references [K, T, ·] → [K, count, ·].

    Frame indices past the end are clamped to the last frame. ``step`` is [K] (any integer dtype).
    """
    k = positions.shape[0]
    device = positions.device
    step32 = step.to(device=device, dtype=torch.int32).contiguous()
    _check_shape("step", step32, (k,))
    out = ReferenceFrames(
        torch.empty((k, count, 3), dtype=torch.float32, device=device),
        torch.empty((k, count, 4), dtype=torch.float32, device=device),
        torch.empty((k, count, 3), dtype=torch.float32, device=device),
        torch.empty((k, count, 3), dtype=torch.float32, device=device),
    )
    if k == 0 or count == 0:
        return out
    wd = warp_device(device)
    wp.launch(
        sample_reference_frames_kernel,
        dim=(k, count),
        inputs=[
            wp.from_torch(positions, dtype=wp.vec3),
            wp.from_torch(quaternions, dtype=wp.quat),
            wp.from_torch(lin_vel, dtype=wp.vec3),
            wp.from_torch(ang_vel, dtype=wp.vec3),
            wp.from_torch(step32),
            int(offset),
            int(stride),
        ],
        outputs=[
            wp.from_torch(out.positions, dtype=wp.vec3),
            wp.from_torch(out.quaternions, dtype=wp.quat),
            wp.from_torch(out.lin_vel, dtype=wp.vec3),
            wp.from_torch(out.ang_vel, dtype=wp.vec3),
        ],
        device=wd,
    )
    return out


class TrajectoryGenerator:
    """Dense object reference trajectories of K worlds, generated and kept on the device.

    Buffers (allocated once, rewritten in place): ``positions`` [K, T, 3], ``quaternions`` [K, T, 4],
    ``lin_vel`` [K, T, 3], ``ang_vel`` [K, T, 3], with T = ``cfg.num_frames`` frames at ``cfg.fps``.

    Randomness: world w's n-th trajectory is a pure function of (its world seed, n): ``seed`` is either
    one int (world seeds are hashed from it and the world index) or a per-world int tensor [K]. The
    episode counter ``episode_counter`` [K] counts the random trajectories each world has had.

    Args:
        num_worlds: K.
        cfg: generator settings (paper defaults when None).
        seed: an int, or per-world seeds [K].
        device: "cpu", "cuda:0", ...
    """

    def __init__(
        self, num_worlds: int, *, cfg: TrajectoryCfg | None = None, seed: int | torch.Tensor = 0, device="cpu"
    ):
        self.cfg = cfg if cfg is not None else TrajectoryCfg()
        self.cfg.validate()
        self.num_worlds = num_worlds
        self.device = torch.device(device)
        self._wp_device = warp_device(self.device)
        k, t = num_worlds, self.cfg.num_frames
        f32 = {"dtype": torch.float32, "device": self.device}
        self.positions = torch.zeros((k, t, 3), **f32)
        self.quaternions = torch.zeros((k, t, 4), **f32)
        self.quaternions[..., 3] = 1.0
        self.lin_vel = torch.zeros((k, t, 3), **f32)
        self.ang_vel = torch.zeros((k, t, 3), **f32)
        self.episode_counter = torch.zeros(k, dtype=torch.int32, device=self.device)
        if isinstance(seed, torch.Tensor):
            _check_shape("seed", seed, (k,))
            self.world_seeds = seed.to(device=self.device, dtype=torch.int32).contiguous()
        else:
            self.world_seeds = torch.from_numpy(_world_seeds(int(seed), k).copy()).to(self.device)
        self._params = self.cfg.kernel_params()
        self._wp_pos = wp.from_torch(self.positions, dtype=wp.vec3)
        self._wp_quat = wp.from_torch(self.quaternions, dtype=wp.quat)
        self._wp_lin = wp.from_torch(self.lin_vel, dtype=wp.vec3)
        self._wp_ang = wp.from_torch(self.ang_vel, dtype=wp.vec3)
        self._wp_counter = wp.from_torch(self.episode_counter)
        self._wp_seeds = wp.from_torch(self.world_seeds)

    @property
    def num_frames(self) -> int:
        """T, the frames of each world's reference."""
        return self.positions.shape[1]

    def _start_poses(self, start_poses: torch.Tensor) -> wp.array:
        poses = start_poses.to(device=self.device, dtype=torch.float32).contiguous()
        _check_shape("start_poses", poses, (self.num_worlds, 7))
        return wp.from_torch(poses, dtype=wp.transform)

    def _finish(self, mask: torch.Tensor) -> None:
        wp.launch(
            compute_reference_velocities_kernel,
            dim=(self.num_worlds, self.num_frames),
            inputs=[wp.from_torch(mask), self._wp_pos, self._wp_quat, float(self.cfg.fps)],
            outputs=[self._wp_lin, self._wp_ang],
            device=self._wp_device,
        )

    def reset_random(self, start_poses: torch.Tensor, worlds=None) -> None:
        """Draw a new random trajectory for the selected worlds, starting at their start poses.

        Args:
            start_poses: [K, 7] object poses (position, xyzw quaternion); rows of unselected worlds
                are ignored.
            worlds: None (all), a bool mask [K] or world indices.
        """
        mask = world_mask(worlds, self.num_worlds, self.device)
        if self.num_worlds == 0:
            return
        wp.launch(
            generate_random_reference_kernel,
            dim=self.num_worlds,
            inputs=[wp.from_torch(mask), self._start_poses(start_poses), self._wp_seeds, self._params],
            outputs=[self._wp_counter, self._wp_pos, self._wp_quat],
            device=self._wp_device,
        )
        self._finish(mask)

    def reset_lift(self, start_poses: torch.Tensor, worlds=None) -> None:
        """Write the lift protocol for the selected worlds: hold still until ``still_time_s``, rise
        ``lift_height`` straight up at ``lift_speed``, then hold (for ``lift_hold_s`` and beyond, to the
        buffer's end). The orientation stays the start orientation."""
        mask = world_mask(worlds, self.num_worlds, self.device)
        if self.num_worlds == 0:
            return
        c = self.cfg
        wp.launch(
            generate_lift_reference_kernel,
            dim=(self.num_worlds, self.num_frames),
            inputs=[
                wp.from_torch(mask),
                self._start_poses(start_poses),
                float(c.fps),
                float(c.still_time_s),
                float(c.lift_height / c.lift_speed),
                float(c.lift_height),
            ],
            outputs=[self._wp_pos, self._wp_quat],
            device=self._wp_device,
        )
        self._finish(mask)

    def reset_given(self, positions: torch.Tensor, quaternions: torch.Tensor, worlds=None) -> None:
        """Write given trajectories, already at ``cfg.fps``, into the selected worlds.

        Args:
            positions: [T', 3] (shared by all selected worlds) or [K, T', 3] (one per world).
            quaternions: xyzw, [T', 4] or [K, T', 4], matching ``positions``.
            worlds: None (all), a bool mask [K] or world indices.

        Frames past T' hold the last given frame; frames past T are dropped (with a warning).
        """
        pos = positions.to(device=self.device, dtype=torch.float32)
        quat = quaternions.to(device=self.device, dtype=torch.float32)
        if pos.dim() == 2:
            pos, quat = pos.unsqueeze(0), quat.unsqueeze(0)
        if pos.dim() != 3 or pos.shape[-1] != 3 or pos.shape[0] not in (1, self.num_worlds) or pos.shape[1] < 1:
            raise ValueError(
                f"positions has shape {tuple(positions.shape)}, expected (T, 3) or ({self.num_worlds}, T, 3)"
            )
        _check_shape("quaternions", quat, (*pos.shape[:2], 4))
        if pos.shape[1] > self.num_frames:
            warnings.warn(
                f"given trajectory has {pos.shape[1]} frames, the reference buffer {self.num_frames}: "
                "the tail is dropped (raise TrajectoryCfg.episode_length_s to keep it)",
                stacklevel=2,
            )
        mask = world_mask(worlds, self.num_worlds, self.device)
        if self.num_worlds == 0:
            return
        wp.launch(
            write_given_reference_kernel,
            dim=(self.num_worlds, self.num_frames),
            inputs=[
                wp.from_torch(mask),
                wp.from_torch(pos.contiguous(), dtype=wp.vec3),
                wp.from_torch(normalize(quat).contiguous(), dtype=wp.quat),
            ],
            outputs=[self._wp_pos, self._wp_quat],
            device=self._wp_device,
        )
        self._finish(mask)

    def frames(self, step: torch.Tensor, *, count: int = 1, stride: int = 1, offset: int = 0) -> ReferenceFrames:
        """Frames step + offset + stride·i (i < count) of every world → [K, count, ·] (clamped at the end)."""
        return sample_reference_frames(
            self.positions,
            self.quaternions,
            self.lin_vel,
            self.ang_vel,
            step,
            count=count,
            stride=stride,
            offset=offset,
        )

    def current(self, step: torch.Tensor) -> ReferenceFrames:
        """The reference frame at ``step`` [K] of every world → [K, ·]."""
        f = self.frames(step, count=1)
        return ReferenceFrames(*(x[:, 0] for x in f))

    def future(self, step: torch.Tensor, *, num_frames: int = 20, stride: int = 2) -> ReferenceFrames:
        """The goal's future frames: φ = ``num_frames`` frames every ``stride`` frames after ``step``
        (default 20 frames at 15 Hz: step + 2, step + 4, ..., step + 40) → [K, φ, ·]."""
        return self.frames(step, count=num_frames, stride=stride, offset=stride)


def _file_error(path, problem: str, fix: str) -> TrajectoryFileError:
    return TrajectoryFileError(f"trajectory file '{os.fspath(path)}': {problem}; {fix}")


def resample_trajectory(
    positions: torch.Tensor, quaternions: torch.Tensor, src_fps: float, fps: float = 30.0
) -> tuple[torch.Tensor, torch.Tensor]:
    """Resample a trajectory [T, 3] / [T, 4] (xyzw) from ``src_fps`` to ``fps``: positions by linear
    interpolation, orientations by slerp. The result covers the source's duration: floor((T−1)·fps /
    src_fps) + 1 frames, frame j at time j / fps."""
    if src_fps <= 0 or fps <= 0:
        raise ValueError(f"frame rates must be positive, got src_fps={src_fps}, fps={fps}")
    n_src = positions.shape[0]
    pos = positions.to(torch.float64)
    quat = quaternions.to(torch.float64)
    if n_src == 1:
        return pos.float().clone(), normalize(quat).float()
    duration = (n_src - 1) / src_fps
    n = math.floor(duration * fps + 1e-6) + 1
    s = torch.arange(n, dtype=torch.float64) * (src_fps / fps)
    i0 = s.floor().long().clamp(0, n_src - 2)
    f = (s - i0).clamp(0.0, 1.0).unsqueeze(-1)
    out_pos = pos[i0] * (1.0 - f) + pos[i0 + 1] * f
    out_quat = slerp(quat[i0], quat[i0 + 1], f)
    return out_pos.float(), out_quat.float()


def load_trajectory_npz(path, *, fps: float = 30.0) -> GivenTrajectory:
    """Read a user-given trajectory and resample it to ``fps``.

    The ``.npz`` holds ``positions`` [T, 3] (m, world frame), ``quaternions`` [T, 4] (xyzw) and ``fps``
    (a positive scalar, the file's frame rate). Quaternions within 1e-2 of unit norm are normalised
    (with a warning beyond 1e-5); others, NaN/Inf values, wrong shapes, missing keys and a non-positive
    frame rate raise :class:`TrajectoryFileError` naming the file.
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files}
    except FileNotFoundError as e:
        raise _file_error(path, "no such file", "check the path") from e
    except Exception as e:  # zip or format errors from numpy
        raise _file_error(
            path, f"cannot be read as .npz ({e})", "write it with numpy.savez or save_trajectory_npz"
        ) from e
    missing = [k for k in ("positions", "quaternions", "fps") if k not in arrays]
    if missing:
        raise _file_error(
            path,
            f"missing key(s) {missing} (found {sorted(arrays)})",
            "save positions [T,3], quaternions [T,4] (xyzw) and fps",
        )
    pos, quat, src_fps = arrays["positions"], arrays["quaternions"], arrays["fps"]
    if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] < 1:
        raise _file_error(
            path, f"'positions' has shape {pos.shape}, expected (T, 3) with T ≥ 1", "store one xyz row per frame"
        )
    if quat.shape != (pos.shape[0], 4):
        raise _file_error(
            path,
            f"'quaternions' has shape {quat.shape}, expected ({pos.shape[0]}, 4)",
            "store one xyzw row per position frame",
        )
    if src_fps.size != 1 or not np.issubdtype(src_fps.dtype, np.number):
        raise _file_error(path, f"'fps' is {src_fps!r}, expected one number", "store the frame rate as a scalar")
    src_fps = float(src_fps.reshape(()))
    if not math.isfinite(src_fps) or src_fps <= 0:
        raise _file_error(path, f"'fps' is {src_fps}, expected a positive frame rate", "store the frame rate in Hz")
    for name, arr in (("positions", pos), ("quaternions", quat)):
        if not np.issubdtype(arr.dtype, np.number):
            raise _file_error(path, f"'{name}' has dtype {arr.dtype}, expected numbers", "store float arrays")
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            raise _file_error(
                path,
                f"'{name}' holds NaN or Inf at frame(s) {np.flatnonzero(bad)[:10].tolist()}",
                "repair or drop those frames",
            )
    norms = np.linalg.norm(quat.astype(np.float64), axis=1)
    dev = np.abs(norms - 1.0)
    if (dev > QUAT_NORM_ERROR).any():
        frames = np.flatnonzero(dev > QUAT_NORM_ERROR)[:10].tolist()
        raise _file_error(
            path,
            f"'quaternions' are not unit quaternions (norms {norms.min():.4g}..{norms.max():.4g}; frames {frames})",
            "store unit xyzw quaternions",
        )
    if (dev > QUAT_NORM_WARN).any():
        warnings.warn(
            f"trajectory file '{os.fspath(path)}': quaternion norms {norms.min():.6g}..{norms.max():.6g} are not "
            "exactly 1; normalising them",
            stacklevel=2,
        )
    pos_t, quat_t = resample_trajectory(
        torch.from_numpy(pos.astype(np.float64)), torch.from_numpy(quat.astype(np.float64)), src_fps, fps
    )
    return GivenTrajectory(pos_t, quat_t, float(fps))


def save_trajectory_npz(path, positions, quaternions, fps: float) -> None:
    """Write a trajectory in the format :func:`load_trajectory_npz` reads."""
    pos = positions.detach().cpu().numpy() if isinstance(positions, torch.Tensor) else np.asarray(positions)
    quat = quaternions.detach().cpu().numpy() if isinstance(quaternions, torch.Tensor) else np.asarray(quaternions)
    np.savez(path, positions=pos.astype(np.float32), quaternions=quat.astype(np.float32), fps=np.float64(fps))
