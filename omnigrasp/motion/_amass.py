"""AMASS-format SMPL-X motions (``.npz``) onto the humanoid's hinges, and back.

Conventions (checked by ``tests/test_motion_amass.py``):

* ``poses`` [T, 165] holds 55 axis-angle joint rotations in SMPL-X order (the reference table's), each
  relative to the parent in SMPL-X's canonical frame (y up, facing +z, left +x). The humanoid's frames
  are that frame turned by C: x→y, y→z, z→x (z up, facing +x, left +y), so a local rotation L becomes
  C·L·C⁻¹ on the humanoid and the root rotation R becomes R·C⁻¹. Jaw and eyes are dropped.
* ``trans`` is the translation SMPL-X adds after rotating the body about its pelvis joint, so the pelvis
  joint of the mean shape lies at ``trans + J0`` in the world, with J0 the mean-shape pelvis location in
  the canonical frame (the table's root ``pos``, (0.0031, −0.3514, 0.012) m) added *unrotated*.
* Hand poses are taken relative to the flat hand (``flat_hand_mean=True``, as AMASS and GRAB store
  them); pass ``hand_mean`` for files relative to the SMPL-X mean hand.
"""

from __future__ import annotations

import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from ..rotations import (
    axis_angle_to_quat,
    euler_xyz_to_quat,
    normalize,
    quat_conjugate,
    quat_mul,
    quat_to_axis_angle,
    quat_to_euler_xyz,
    slerp,
)
from ..sim import HumanoidKinematics, HumanoidSpec, load_humanoid_spec
from ._clip import MotionClip, RetargetReport, resample_indices
from ._geometry import BodyGeometry

SMPLX_JOINT_NAMES: tuple[str, ...] = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle",
    "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "jaw",
    "left_eye", "right_eye",
    *(f"{side}_{f}{k}" for side in ("left", "right") for f in ("index", "middle", "pinky", "ring", "thumb") for k in (1, 2, 3)),
)  # fmt: skip
"""The 55 SMPL-X joints in ``poses`` order."""

_BODY_OF = {
    "pelvis": "Pelvis", "spine1": "Torso", "spine2": "Spine", "spine3": "Chest", "neck": "Neck", "head": "Head",
    **{f"{s}_{j}": f"{s[0].upper()}_{j.capitalize()}" for s in ("left", "right") for j in ("hip", "knee", "ankle", "shoulder", "elbow", "wrist")},
    "left_foot": "L_Toe", "right_foot": "R_Toe", "left_collar": "L_Thorax", "right_collar": "R_Thorax",
    **{f"{s}_{f}{k}": f"{s[0].upper()}_{f.capitalize()}{k}" for s in ("left", "right") for f in ("index", "middle", "pinky", "ring", "thumb") for k in (1, 2, 3)},
}  # fmt: skip

_C = (0.5, 0.5, 0.5, 0.5)
"""xyzw of C, the rotation from SMPL-X's canonical frame to the humanoid's: x→y, y→z, z→x (120° about (1,1,1))."""

_KNOWN_WIDTHS = {
    156: "SMPL+H (52 joints: body + hands, no jaw/eyes)",
    66: "SMPL body-only (22 joints)",
    72: "SMPL (24 joints)",
    63: "SMPL-X body pose without the root orientation (21 joints)",
}


_LAYOUT = "An AMASS-format SMPL-X file holds poses (T, 165), trans (T, 3) and mocap_frame_rate (one number)"


class AmassFormatError(ValueError):
    """An AMASS-format file that cannot be read; the message names the file, the key and the fix."""


@dataclass(frozen=True, kw_only=True)
class AmassReadCfg:
    """How AMASS-format SMPL-X files are read onto the humanoid."""

    fps: float = 30.0
    """Output frame rate (the policy rate) [Hz]."""
    min_frames: int = 10
    """Fewest output frames a usable clip has."""
    fix_height: bool = True
    """Shift each clip vertically so its lowest geom point over all frames touches the floor."""
    hand_mean: tuple[float, ...] | None = None
    """SMPL-X ``hands_meanl`` then ``hands_meanr`` (90 axis-angle values [rad]) to add to the hand poses,
    for files stored relative to the mean hand (``flat_hand_mean=False``); ``None`` for flat-hand files."""


@dataclass(frozen=True)
class AmassFolderResult:
    """What :func:`read_amass_folder` found: the good clips and, per bad file, why it was skipped."""

    clips: list[MotionClip]
    """The clips read, in file order."""
    failures: list[tuple[Path, str]] = field(default_factory=list)
    """Each skipped file and the reason (the :class:`AmassFormatError` message)."""


def _fail(path: Path, msg: str) -> AmassFormatError:
    return AmassFormatError(f"{path}: {msg}")


def _load_arrays(path: Path) -> tuple[np.ndarray, np.ndarray, float]:
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file; pass the path of an AMASS-format SMPL-X .npz")
    try:
        data = np.load(path, allow_pickle=False)
        keys = set(data.files)
    except (OSError, ValueError, zipfile.BadZipFile) as err:
        raise _fail(path, f"not a readable .npz archive ({err}); export the motion with numpy.savez") from err
    with data:
        if "poses" not in keys:
            hint = " (this looks like a body-shape file: it holds 'betas' but no motion; skip it)" if "betas" in keys else ""
            raise _fail(
                path,
                f"missing key 'poses' (T×165 SMPL-X axis-angle){hint}; keys found: {sorted(keys)}. "
                f"{_LAYOUT}",
            )
        if "trans" not in keys:
            raise _fail(path, f"missing key 'trans' (T×3 root translation [m]); keys found: {sorted(keys)}. {_LAYOUT}")
        rate_key = next((k for k in ("mocap_frame_rate", "mocap_framerate") if k in keys), None)
        if rate_key is None:
            raise _fail(
                path,
                f"missing key 'mocap_frame_rate' (or 'mocap_framerate'): the frame rate [Hz]; keys found: "
                f"{sorted(keys)}. Add it, e.g. numpy.savez(..., mocap_frame_rate=120.0)",
            )
        try:
            poses = np.asarray(data["poses"], dtype=np.float64)
            trans = np.asarray(data["trans"], dtype=np.float64)
            rate_arr = np.asarray(data[rate_key], dtype=np.float64)
        except (ValueError, TypeError) as err:
            raise _fail(path, f"'poses', 'trans' and '{rate_key}' must be numeric arrays ({err})") from err
    if rate_arr.size != 1:
        raise _fail(path, f"'{rate_key}' must be one number (frames per second), got shape {rate_arr.shape}; store a scalar")
    fps = float(rate_arr.reshape(()))
    if not math.isfinite(fps) or fps <= 0:
        raise _fail(path, f"'{rate_key}' is {fps}; the frame rate must be a positive number of frames per second")
    if poses.ndim != 2:
        raise _fail(path, f"'poses' must be 2-D (T, 165), got shape {poses.shape}; store one row of 55×3 axis-angle values per frame")
    width = poses.shape[1]
    if width != 165:
        what = _KNOWN_WIDTHS.get(width)
        if what is not None:
            raise _fail(
                path,
                f"'poses' has width {width}, the {what} layout; this reader needs SMPL-X (T, 165 = 55 joints × 3). "
                "Use the SMPL-X release of the data set (AMASS offers SMPL-X N/G downloads) or convert it to SMPL-X first.",
            )
        raise _fail(path, f"'poses' has width {width}; SMPL-X needs 165 (55 joints × 3 axis-angle values): {_LAYOUT}")
    if trans.ndim != 2 or trans.shape[1] != 3:
        raise _fail(path, f"'trans' must have shape (T, 3), got {trans.shape}; store one (x, y, z) row per frame [m]")
    if trans.shape[0] != poses.shape[0]:
        raise _fail(path, f"'poses' has {poses.shape[0]} frames but 'trans' has {trans.shape[0]}; both need one row per frame")
    for key, arr in (("poses", poses), ("trans", trans)):
        bad = ~np.isfinite(arr)
        if bad.any():
            frame = int(np.argwhere(bad)[0, 0])
            raise _fail(
                path,
                f"'{key}' holds {int(bad.sum())} NaN/Inf values (first at frame {frame}); "
                "repair or trim those frames (or drop the file)",
            )
    if poses.shape[0] < 2:
        raise _fail(path, f"has {poses.shape[0]} frame(s); a motion needs at least 2")
    return poses, trans, fps


def _euler_candidates(q: torch.Tensor) -> torch.Tensor:
    """Both XYZ Euler solutions [..., 2, 3] of rotations q: (a, b, c) and (a+π, π−b, c+π), wrapped to (−π, π]."""
    e = quat_to_euler_xyz(q)
    alt = torch.stack((e[..., 0] + math.pi, math.pi - e[..., 1], e[..., 2] + math.pi), dim=-1)
    alt = torch.remainder(alt + math.pi, 2 * math.pi) - math.pi
    return torch.stack((e, alt), dim=-2)


def _continuous_euler(cands: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Pick per frame and joint the Euler solution (and 2π shift) nearest the previous frame's, within limits.

    ``cands`` [T, J, 2, 3]; ``lo``/``hi`` [J, 3]. Frame 0 starts from the zero pose. Limit violation costs
    ten times more than distance, so a solution inside the limits wins over a nearer one outside them;
    following the nearest solution keeps angles continuous through ±π and past the gimbal lock at
    b = ±π/2 (e.g. a hip flexed beyond 90°).
    """
    out = np.empty((cands.shape[0], cands.shape[1], 3))
    prev = np.zeros((cands.shape[1], 3))
    rows = np.arange(cands.shape[1])
    two_pi = 2 * math.pi
    lo_, hi_ = lo[:, None], hi[:, None]
    for t in range(cands.shape[0]):
        c = cands[t]
        c = c + two_pi * np.round((prev[:, None, :] - c) / two_pi)  # nearest 2π shift of each angle
        viol = np.maximum(lo_ - c, 0.0) + np.maximum(c - hi_, 0.0)
        cost = 10.0 * viol.sum(-1) + np.abs(c - prev[:, None]).sum(-1)  # [J, 2]
        prev = c[rows, cost.argmin(-1)]
        out[t] = prev
    return out


def smplx_to_humanoid(
    poses: np.ndarray,
    trans: np.ndarray,
    fps: float,
    *,
    spec: HumanoidSpec | None = None,
    cfg: AmassReadCfg | None = None,
    name: str = "smplx",
) -> MotionClip:
    """Map SMPL-X parameters (``poses`` [T, 165], ``trans`` [T, 3] at ``fps``) onto the humanoid's hinges.

    Resamples to ``cfg.fps`` (slerp of joint rotations, lerp of translation), converts each joint's local
    rotation to the humanoid's frame, decomposes it into the x-y-z hinge angles (continuous in time),
    clamps to the hinge limits (reported in ``clip.report``) and places the pelvis at ``trans + J0``
    (module docstring). With ``cfg.fix_height`` the clip is then shifted to touch the floor.
    """
    spec = spec or load_humanoid_spec()
    cfg = cfg or AmassReadCfg()
    t_src = poses.shape[0]
    aa = torch.as_tensor(poses, dtype=torch.float64).reshape(t_src, 55, 3)
    if cfg.hand_mean is not None:
        mean = torch.as_tensor(cfg.hand_mean, dtype=torch.float64)
        if mean.numel() != 90:
            raise ValueError(f"AmassReadCfg.hand_mean must hold 90 values (left then right hand), got {mean.numel()}")
        aa = aa.clone()
        aa[:, 25:] += mean.reshape(30, 3)
    q = axis_angle_to_quat(aa)
    tr = torch.as_tensor(trans, dtype=torch.float64)
    i0, i1, a = resample_indices(t_src, fps, cfg.fps)
    q = normalize(slerp(q[i0], q[i1], a[:, None, None]))
    tr = torch.lerp(tr[i0], tr[i1], a[:, None])

    c = torch.tensor(_C, dtype=torch.float64)
    c_inv = quat_conjugate(c)
    root_rot = normalize(quat_mul(q[:, 0], c_inv.expand_as(q[:, 0])))
    j0 = torch.tensor(spec.bodies[0].pos, dtype=torch.float64)
    root_pos = tr + j0

    names = spec.body_names
    smplx_of_body = {b: s for s, b in _BODY_OF.items()}
    order = [SMPLX_JOINT_NAMES.index(smplx_of_body[b.name]) for b in spec.bodies[1:]]
    local = q[:, order]  # [T, 51, 4] in the canonical frame
    local = quat_mul(quat_mul(c.expand_as(local), local), c_inv.expand_as(local))
    limits = torch.as_tensor(spec.dof_limits(), dtype=torch.float64).reshape(-1, 3, 2)
    euler = torch.from_numpy(
        _continuous_euler(_euler_candidates(local).numpy(), limits[..., 0].numpy(), limits[..., 1].numpy())
    )  # [T, 51, 3]
    dof = euler.reshape(euler.shape[0], -1)
    lo, hi = limits[..., 0].reshape(-1), limits[..., 1].reshape(-1)
    clamped = torch.minimum(torch.maximum(dof, lo), hi)
    excess = (dof - clamped).abs()
    worst = int(excess.amax(0).argmax())
    axis = "xyz"[worst % 3]

    shift = 0.0
    if cfg.fix_height:
        fk = HumanoidKinematics(spec)
        geo = BodyGeometry.from_spec(spec)
        pos, rot = fk.forward(root_pos.float(), root_rot.float(), clamped.float())
        shift = -float(geo.lowest_points(pos, rot).min())
        root_pos = root_pos + torch.tensor([0.0, 0.0, shift], dtype=torch.float64)

    frames = root_pos.shape[0]
    if frames < cfg.min_frames:
        raise AmassFormatError(
            f"{name}: {t_src} frames at {fps:g} Hz give {frames} frames at {cfg.fps:g} Hz, fewer than "
            f"min_frames={cfg.min_frames}; use a longer motion or lower AmassReadCfg.min_frames"
        )
    report = RetargetReport(
        source=name,
        source_fps=float(fps),
        source_frames=int(t_src),
        clamped_fraction=float((excess > 1e-3).double().mean()),
        clamped_max=float(excess.max()),
        clamped_rms=float(excess.square().mean().sqrt()),
        worst_dof=f"{names[worst // 3 + 1]}/{axis}",
        height_shift=shift,
    )
    return MotionClip(
        name=name,
        fps=cfg.fps,
        root_pos=root_pos.float(),
        root_rot=root_rot.float(),
        dof_pos=clamped.float(),
        kind="amass",
        report=report,
    )


def read_amass_npz(path: str | Path, *, spec: HumanoidSpec | None = None, cfg: AmassReadCfg | None = None) -> MotionClip:
    """Read one AMASS-format SMPL-X ``.npz`` (keys ``poses``, ``trans``, ``mocap_frame_rate``) as a clip.

    Raises :class:`AmassFormatError` naming the file, the key and the fix for missing keys, wrong widths
    (SMPL+H 156 and SMPL 66/72 get their own message), NaN/Inf values, a bad frame rate or too few frames.
    """
    path = Path(path)
    poses, trans, fps = _load_arrays(path)
    try:
        return smplx_to_humanoid(poses, trans, fps, spec=spec, cfg=cfg, name=str(path))
    except AmassFormatError as err:
        raise AmassFormatError(str(err)) from None


def read_amass_folder(
    folder: str | Path,
    *,
    spec: HumanoidSpec | None = None,
    cfg: AmassReadCfg | None = None,
    pattern: str = "**/*.npz",
    progress: bool = True,
) -> AmassFolderResult:
    """Read every ``.npz`` under ``folder`` (recursively), skipping and reporting the files that fail.

    A tqdm bar shows progress and the count of skipped files; ``result.failures`` lists (path, reason).
    """
    from tqdm import tqdm

    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: not a folder; pass the folder that holds the AMASS .npz files")
    spec = spec or load_humanoid_spec()
    files = sorted(folder.glob(pattern))
    clips: list[MotionClip] = []
    failures: list[tuple[Path, str]] = []
    bar = tqdm(files, desc=f"AMASS {folder.name}", unit="file", disable=not progress)
    for f in bar:
        try:
            clips.append(read_amass_npz(f, spec=spec, cfg=cfg))
        except (AmassFormatError, OSError) as err:
            failures.append((f, str(err)))
            bar.set_postfix(skipped=len(failures))
    return AmassFolderResult(clips=clips, failures=failures)


def humanoid_to_smplx(clip: MotionClip, *, spec: HumanoidSpec | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The inverse mapping: SMPL-X ``poses`` [T, 165] and ``trans`` [T, 3] of a humanoid clip (jaw, eyes zero)."""
    spec = spec or load_humanoid_spec()
    t = clip.frame_count
    c = torch.tensor(_C, dtype=torch.float64)
    c_inv = quat_conjugate(c)
    local = euler_xyz_to_quat(clip.dof_pos.double().reshape(t, -1, 3))
    local = quat_mul(quat_mul(c_inv.expand_as(local), local), c.expand_as(local))
    root = quat_mul(clip.root_rot.double(), c.expand(t, 4))
    q = torch.zeros(t, 55, 4, dtype=torch.float64)
    q[..., 3] = 1.0
    q[:, 0] = root
    smplx_of_body = {b: s for s, b in _BODY_OF.items()}
    for j, body in enumerate(spec.bodies[1:]):
        q[:, SMPLX_JOINT_NAMES.index(smplx_of_body[body.name])] = local[:, j]
    poses = quat_to_axis_angle(q).reshape(t, 165).numpy()
    trans = (clip.root_pos.double() - torch.tensor(spec.bodies[0].pos, dtype=torch.float64)).numpy()
    return poses, trans


def write_amass_npz(path: str | Path, clip: MotionClip, *, spec: HumanoidSpec | None = None) -> Path:
    """Write a humanoid clip as an AMASS-format SMPL-X ``.npz`` (poses, trans, mocap_frame_rate, gender)."""
    path = Path(path)
    poses, trans = humanoid_to_smplx(clip, spec=spec)
    np.savez(path, poses=poses, trans=trans, mocap_frame_rate=np.float64(clip.fps), gender=np.str_("neutral"))
    return path
