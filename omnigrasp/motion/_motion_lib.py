"""Many motion clips as flat tensors on a device, sampled at arbitrary times for thousands of worlds at once."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import torch

from ..rotations import normalize, quat_conjugate, quat_mul, quat_to_axis_angle, slerp
from ..sim import HumanoidKinematics, HumanoidSpec, load_humanoid_spec
from ._clip import MotionClip

_FORMAT = "omnigrasp.motion_lib"
_VERSION = 1


@dataclass(frozen=True)
class MotionFrame:
    """Reference state of N worlds at their sampled times (world frame, z up, xyzw quaternions)."""

    root_pos: torch.Tensor
    """Pelvis positions [N, 3] [m]."""
    root_rot: torch.Tensor
    """Pelvis rotations [N, 4]."""
    root_vel: torch.Tensor
    """Pelvis linear velocities [N, 3] [m/s]."""
    root_ang_vel: torch.Tensor
    """Pelvis angular velocities [N, 3] [rad/s]."""
    dof_pos: torch.Tensor
    """Hinge angles [N, 153] [rad]."""
    dof_vel: torch.Tensor
    """Hinge velocities [N, 153] [rad/s]."""
    body_pos: torch.Tensor
    """Body origins [N, 52, 3] [m]."""
    body_rot: torch.Tensor
    """Body rotations [N, 52, 4]."""
    body_vel: torch.Tensor
    """Body origin linear velocities [N, 52, 3] [m/s]."""
    body_ang_vel: torch.Tensor
    """Body angular velocities [N, 52, 3] [rad/s]."""


class MotionLib:
    """A library of clips stored flat on ``device``: frame ``clip_start[c] + i`` is frame i of clip c.

    Per frame: ``root_pos`` [F, 3], ``root_rot`` [F, 4], ``dof_pos`` [F, 153] (the clip data) and, computed
    once here, ``body_pos`` [F, 52, 3] / ``body_rot`` [F, 52, 4] by forward kinematics and the velocities
    ``body_vel``, ``body_ang_vel`` [F, 52, 3], ``dof_vel`` [F, 153] by central differences within each clip
    (one-sided at its first and last frame). Per clip: ``clip_start``, ``clip_frames`` (long [C]),
    ``clip_fps``, ``clip_duration`` (float [C]); ``names`` and ``kinds`` as lists.

    Sampling is batched: :meth:`sample` draws (clip, time) pairs with clips weighted by duration and
    :meth:`sample_frame` interpolates every quantity between the two nearest frames (lerp, slerp).
    """

    def __init__(
        self,
        clips: Sequence[MotionClip],
        *,
        spec: HumanoidSpec | None = None,
        device: str | torch.device = "cpu",
    ):
        if len(clips) == 0:
            raise ValueError("MotionLib needs at least one clip; got an empty list")
        self.spec = spec or load_humanoid_spec()
        self.device = torch.device(device)
        dof = self.spec.dof_count
        for c in clips:
            if c.dof_pos.shape[1] != dof:
                raise ValueError(f"clip {c.name!r} has {c.dof_pos.shape[1]} hinge angles per frame, the humanoid has {dof}")
        self.names = [c.name for c in clips]
        self.kinds = [c.kind for c in clips]
        dev = self.device
        self.clip_frames = torch.tensor([c.frame_count for c in clips], dtype=torch.long, device=dev)
        self.clip_start = torch.cumsum(self.clip_frames, 0) - self.clip_frames
        self.clip_fps = torch.tensor([c.fps for c in clips], dtype=torch.float32, device=dev)
        self.clip_duration = (self.clip_frames - 1).float() / self.clip_fps
        self.root_pos = torch.cat([c.root_pos for c in clips]).to(dev, torch.float32)
        self.root_rot = normalize(torch.cat([c.root_rot for c in clips]).to(dev, torch.float32))
        self.dof_pos = torch.cat([c.dof_pos for c in clips]).to(dev, torch.float32)
        self._derive()

    # ---- derived quantities -------------------------------------------------------------------
    def _derive(self, chunk: int = 65536) -> None:
        fk = HumanoidKinematics(self.spec, self.device)
        pos, rot = [], []
        for s in range(0, self.frame_count, chunk):
            p, r = fk.forward(self.root_pos[s : s + chunk], self.root_rot[s : s + chunk], self.dof_pos[s : s + chunk])
            pos.append(p)
            rot.append(r)
        self.body_pos = torch.cat(pos)
        self.body_rot = torch.cat(rot)
        prev, nxt, dt = self._neighbours()
        self.body_vel = (self.body_pos[nxt] - self.body_pos[prev]) / dt[:, None, None]
        self.dof_vel = (self.dof_pos[nxt] - self.dof_pos[prev]) / dt[:, None]
        dq = quat_mul(self.body_rot[nxt], quat_conjugate(self.body_rot[prev]))
        self.body_ang_vel = quat_to_axis_angle(dq) / dt[:, None, None]

    def _neighbours(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Per frame the previous and next frame inside its clip and the time between them [s]."""
        clip_of = torch.repeat_interleave(torch.arange(self.clip_count, device=self.device), self.clip_frames)
        f = torch.arange(self.frame_count, device=self.device)
        first = self.clip_start[clip_of]
        last = first + self.clip_frames[clip_of] - 1
        prev = torch.maximum(f - 1, first)
        nxt = torch.minimum(f + 1, last)
        dt = (nxt - prev).float() / self.clip_fps[clip_of]
        return prev, nxt, dt

    # ---- sizes --------------------------------------------------------------------------------
    @property
    def clip_count(self) -> int:
        """Number of clips."""
        return len(self.names)

    @property
    def frame_count(self) -> int:
        """Number of frames of all clips together."""
        return int(self.root_pos.shape[0])

    @property
    def total_duration(self) -> float:
        """Sum of clip durations [s]."""
        return float(self.clip_duration.sum())

    # ---- sampling -----------------------------------------------------------------------------
    def sample_clips(self, n: int, *, generator: torch.Generator | None = None) -> torch.Tensor:
        """``n`` clip indices [n] drawn with probability proportional to clip duration."""
        w = self.clip_duration.clamp_min(1e-6)
        return torch.multinomial(w, n, replacement=True, generator=generator)

    def sample_times(
        self, clip_ids: torch.Tensor, *, truncate: float = 0.0, generator: torch.Generator | None = None
    ) -> torch.Tensor:
        """Uniform start times [n] in [0, duration − truncate] of each clip (0 where the clip is shorter) [s]."""
        u = torch.rand(clip_ids.shape, device=self.device, generator=generator)
        return u * (self.clip_duration[clip_ids] - truncate).clamp_min(0.0)

    def sample(
        self, n: int, *, truncate: float = 0.0, generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``n`` random (clip, time) pairs: clips weighted by duration, times uniform within each clip."""
        ids = self.sample_clips(n, generator=generator)
        return ids, self.sample_times(ids, truncate=truncate, generator=generator)

    def frame_blend(self, clip_ids: torch.Tensor, times: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Flat frame indices (f0, f1) around each time and the blend weight [n] (times clamped to the clip)."""
        frames = self.clip_frames[clip_ids]
        f = times.clamp_min(0.0) * self.clip_fps[clip_ids]
        i0 = torch.minimum(f.floor().long(), frames - 1)
        i1 = torch.minimum(i0 + 1, frames - 1)
        alpha = (f - i0.float()).clamp(0.0, 1.0)
        start = self.clip_start[clip_ids]
        return start + i0, start + i1, alpha

    def sample_frame(self, clip_ids: torch.Tensor, times: torch.Tensor) -> MotionFrame:
        """The reference state of every (clip, time) pair [n], interpolated between frames.

        Positions, angles and velocities are lerped, rotations slerped. Times outside [0, duration] are
        clamped to the clip's first / last frame.
        """
        f0, f1, a = self.frame_blend(clip_ids.to(self.device), times.to(self.device, torch.float32))
        a1 = a[:, None]
        a2 = a[:, None, None]
        body_rot = slerp(self.body_rot[f0], self.body_rot[f1], a2.expand(-1, self.body_rot.shape[1], 1))
        body_pos = torch.lerp(self.body_pos[f0], self.body_pos[f1], a2)
        body_vel = torch.lerp(self.body_vel[f0], self.body_vel[f1], a2)
        body_ang_vel = torch.lerp(self.body_ang_vel[f0], self.body_ang_vel[f1], a2)
        return MotionFrame(
            root_pos=body_pos[:, 0],
            root_rot=body_rot[:, 0],
            root_vel=body_vel[:, 0],
            root_ang_vel=body_ang_vel[:, 0],
            dof_pos=torch.lerp(self.dof_pos[f0], self.dof_pos[f1], a1),
            dof_vel=torch.lerp(self.dof_vel[f0], self.dof_vel[f1], a1),
            body_pos=body_pos,
            body_rot=body_rot,
            body_vel=body_vel,
            body_ang_vel=body_ang_vel,
        )

    def clip(self, index: int) -> MotionClip:
        """Clip ``index`` back as a :class:`MotionClip` (on the CPU)."""
        s, n = int(self.clip_start[index]), int(self.clip_frames[index])
        return MotionClip(
            name=self.names[index],
            fps=float(self.clip_fps[index]),
            root_pos=self.root_pos[s : s + n].cpu(),
            root_rot=self.root_rot[s : s + n].cpu(),
            dof_pos=self.dof_pos[s : s + n].cpu(),
            kind=self.kinds[index],
        )

    # ---- files --------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the library to one ``.pt`` file: the clip data only (root, hinge angles, frame rates, names).

        Body poses and velocities are a deterministic function of those and are recomputed by
        :meth:`load` on the target device (the file is ~8× smaller than with them).
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save(
            {
                "format": _FORMAT,
                "version": _VERSION,
                "humanoid": self.spec.name,
                "dof_count": self.spec.dof_count,
                "names": list(self.names),
                "kinds": list(self.kinds),
                "clip_frames": self.clip_frames.cpu(),
                "clip_fps": self.clip_fps.cpu(),
                "root_pos": self.root_pos.cpu(),
                "root_rot": self.root_rot.cpu(),
                "dof_pos": self.dof_pos.cpu(),
            },
            path,
        )
        return path

    @classmethod
    def load(cls, path: str | Path, *, spec: HumanoidSpec | None = None, device: str | torch.device = "cpu") -> MotionLib:
        """Read a library written by :meth:`save` onto ``device``."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such motion library; write one with MotionLib.save")
        data = torch.load(path, map_location="cpu", weights_only=True)
        if not isinstance(data, dict) or data.get("format") != _FORMAT:
            raise ValueError(f"{path}: not an omnigrasp motion library (no format tag {_FORMAT!r}); write one with MotionLib.save")
        if data["version"] != _VERSION:
            raise ValueError(f"{path}: motion library version {data['version']}, this omnigrasp reads version {_VERSION}; regenerate it")
        spec = spec or load_humanoid_spec()
        if data["dof_count"] != spec.dof_count:
            raise ValueError(
                f"{path}: made for a humanoid with {data['dof_count']} hinges ({data['humanoid']}), "
                f"this one has {spec.dof_count}; pass the matching spec or regenerate the library"
            )
        ends = torch.cumsum(data["clip_frames"], 0)
        clips = []
        for i, (name, kind) in enumerate(zip(data["names"], data["kinds"])):
            s, e = int(ends[i] - data["clip_frames"][i]), int(ends[i])
            clips.append(
                MotionClip(
                    name=name,
                    fps=float(data["clip_fps"][i]),
                    root_pos=data["root_pos"][s:e],
                    root_rot=data["root_rot"][s:e],
                    dof_pos=data["dof_pos"][s:e],
                    kind=kind,
                )
            )
        return cls(clips, spec=spec, device=device)

