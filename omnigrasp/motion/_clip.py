"""One motion clip on the humanoid's skeleton: root trajectory and hinge angles at a fixed frame rate."""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from ..rotations import normalize, slerp


@dataclass(frozen=True, kw_only=True)
class RetargetReport:
    """How an external motion (AMASS SMPL-X) was fitted onto the humanoid's hinges."""

    source: str
    """File the motion came from."""
    source_fps: float
    """Frame rate of the file [Hz]."""
    source_frames: int
    """Frame count of the file."""
    clamped_fraction: float
    """Fraction of (frame, hinge) values that lay outside the hinge limits by more than 1e-3 rad."""
    clamped_max: float
    """Largest amount any hinge value was clamped by [rad]."""
    clamped_rms: float
    """Root-mean-square clamp amount over all (frame, hinge) values [rad]."""
    worst_dof: str
    """The hinge with the largest clamp, as ``Body/axis``."""
    height_shift: float
    """Vertical shift applied so the lowest geom point over the clip touches the floor [m] (0 if off)."""


@dataclass(frozen=True, kw_only=True)
class MotionClip:
    """A motion of the humanoid at a fixed frame rate: the minimal state, positions come from kinematics.

    ``root_pos`` is the pelvis body origin in the world (z up) and ``root_rot`` its rotation (xyzw);
    ``dof_pos`` holds the 153 hinge angles, hinge ``3·(b−1)+k`` being axis ``k`` (x, y, z) of body ``b``.
    """

    name: str
    fps: float
    """Frame rate [Hz]."""
    root_pos: torch.Tensor
    """Pelvis positions [T, 3] [m]."""
    root_rot: torch.Tensor
    """Pelvis rotations [T, 4] (xyzw)."""
    dof_pos: torch.Tensor
    """Hinge angles [T, 153] [rad]."""
    kind: str = ""
    """What the clip shows (``"walk"``, ``"reach"``, ... for procedural clips, ``"amass"`` for files)."""
    report: RetargetReport | None = field(default=None, compare=False)
    """Retargeting report, for clips read from external files."""

    def __post_init__(self):
        t = self.root_pos.shape[0]
        if self.root_pos.shape != (t, 3) or self.root_rot.shape != (t, 4) or self.dof_pos.shape[0] != t:
            raise ValueError(
                f"clip {self.name!r}: root_pos [T,3], root_rot [T,4] and dof_pos [T,D] must share T; got "
                f"{tuple(self.root_pos.shape)}, {tuple(self.root_rot.shape)}, {tuple(self.dof_pos.shape)}"
            )
        if t < 2:
            raise ValueError(f"clip {self.name!r}: needs at least 2 frames, got {t}")
        if not self.fps > 0:
            raise ValueError(f"clip {self.name!r}: fps must be positive, got {self.fps}")

    @property
    def frame_count(self) -> int:
        """Number of frames T."""
        return int(self.root_pos.shape[0])

    @property
    def duration(self) -> float:
        """Time from the first to the last frame [s]."""
        return (self.frame_count - 1) / self.fps


def resample_indices(frame_count: int, fps: float, target_fps: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Source frame pairs and blend weights for sampling a ``frame_count``-frame motion at ``target_fps``.

    Returns (i0, i1, alpha): target frame k lies at time k / target_fps, between source frames i0 and
    i1 = i0 + 1 (clamped) at fraction alpha. The output spans the source duration (last frame included
    when it falls on the grid).
    """
    duration = (frame_count - 1) / fps
    n = int(duration * target_fps + 1e-6) + 1
    f = torch.arange(n, dtype=torch.float64) * (fps / target_fps)
    i0 = f.floor().long().clamp(0, frame_count - 1)
    i1 = (i0 + 1).clamp(max=frame_count - 1)
    alpha = (f - i0.double()).clamp(0.0, 1.0)
    return i0, i1, alpha


def resample_clip(clip: MotionClip, target_fps: float) -> MotionClip:
    """The clip at another frame rate: positions and hinge angles linearly, the root rotation by slerp."""
    if abs(clip.fps - target_fps) < 1e-9:
        return clip
    i0, i1, a = resample_indices(clip.frame_count, clip.fps, target_fps)
    af = a.to(clip.root_pos.dtype)[:, None]
    return MotionClip(
        name=clip.name,
        fps=target_fps,
        root_pos=torch.lerp(clip.root_pos[i0], clip.root_pos[i1], af),
        root_rot=normalize(slerp(clip.root_rot[i0], clip.root_rot[i1], af)),
        dof_pos=torch.lerp(clip.dof_pos[i0], clip.dof_pos[i1], af),
        kind=clip.kind,
        report=clip.report,
    )
