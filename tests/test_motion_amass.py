"""AMASS-format SMPL-X files onto the humanoid: known poses, round trips, resampling and every bad file."""

import math

import numpy as np
import pytest
import torch

from omnigrasp.motion import (
    AmassFormatError,
    AmassReadCfg,
    MotionClip,
    read_amass_folder,
    read_amass_npz,
    write_amass_npz,
)
from omnigrasp.sim import HumanoidKinematics, load_humanoid_spec

# SMPL-X's canonical frame (y up, facing +z) turned into the humanoid's (z up, facing +x) is C: x→y, y→z,
# z→x, a 120° turn about (1, 1, 1)/√3. A root orientation of C makes the humanoid stand upright facing +x.
C_AXIS_ANGLE = np.full(3, 2.0 * math.pi / 3.0 / math.sqrt(3.0))
J0 = np.array([0.0031, -0.3514, 0.012])  # mean-shape pelvis joint, canonical frame (the table's root pos)
RAW = AmassReadCfg(fix_height=False)


@pytest.fixture(scope="module")
def spec():
    return load_humanoid_spec()


@pytest.fixture(scope="module")
def fk(spec):
    return HumanoidKinematics(spec)


def smplx_file(path, frames=20, fps=60.0, *, pose=None, trans=None, rate_key="mocap_frame_rate", **extra):
    """A standing SMPL-X motion (pelvis at (0, 0, 0.95), facing +x), with optional joint rotations."""
    poses = np.zeros((frames, 165)) if pose is None else np.array(pose, dtype=np.float64)
    poses[:, :3] = C_AXIS_ANGLE
    if trans is None:
        trans = np.tile(np.array([0.0, 0.0, 0.95]) - J0, (frames, 1))
    np.savez(path, poses=poses, trans=trans, **{rate_key: np.float64(fps)}, **extra)
    return path


def test_zero_pose_gives_rest_positions(tmp_path, spec, fk):
    clip = read_amass_npz(smplx_file(tmp_path / "stand.npz"), cfg=RAW)
    # 20 frames at 60 Hz span 19/60 s; at 30 Hz that is frames 0..9
    assert clip.fps == 30.0 and clip.frame_count == 10
    assert torch.allclose(clip.dof_pos, torch.zeros_like(clip.dof_pos), atol=1e-6)
    assert torch.allclose(clip.root_rot.abs(), torch.tensor([0.0, 0.0, 0.0, 1.0]).expand(10, 4), atol=1e-6)
    pos, _ = fk.forward(clip.root_pos, clip.root_rot, clip.dof_pos)
    rest = torch.as_tensor(spec.rest_body_positions(), dtype=torch.float32)
    assert torch.allclose(pos, rest.expand_as(pos), atol=1e-5)
    assert clip.report.clamped_max == 0.0 and clip.report.height_shift == 0.0


def test_pelvis_is_trans_plus_mean_shape_offset(tmp_path):
    trans = np.tile(np.array([1.0, -2.0, 0.5]), (20, 1))
    clip = read_amass_npz(smplx_file(tmp_path / "t.npz", trans=trans), cfg=RAW)
    # pelvis = trans + J0, unrotated: (1.0031, −2.3514, 0.512)
    assert torch.allclose(clip.root_pos[0], torch.tensor([1.0031, -2.3514, 0.512]), atol=1e-6)


def test_elbow_bend_moves_the_wrist(tmp_path, spec, fk):
    # 90° flexion of the left elbow: in the humanoid's frame a turn by −90° about z (the forearm, along
    # +y, swings forward to +x); in SMPL-X's canonical frame the same axis is −y (C maps y_c to z).
    pose = np.zeros((20, 165))
    elbow = 18  # left_elbow in SMPL-X order
    pose[:, 3 * elbow : 3 * elbow + 3] = [0.0, -math.pi / 2, 0.0]
    clip = read_amass_npz(smplx_file(tmp_path / "elbow.npz", pose=pose), cfg=RAW)
    j = spec.body_index("L_Elbow") - 1
    assert clip.dof_pos[0, 3 * j : 3 * j + 3].tolist() == pytest.approx([0.0, 0.0, -math.pi / 2], abs=1e-5)
    pos, _ = fk.forward(clip.root_pos, clip.root_rot, clip.dof_pos)
    rest = spec.rest_body_positions()
    # forearm offset (−0.0025, 0.252, 0.0232) turned by −90° about z: (x, y, z) → (y, −x, z) = (0.252, 0.0025, 0.0232)
    expected = rest[spec.body_index("L_Elbow")] + np.array([0.252, 0.0025, 0.0232])
    assert pos[0, spec.body_index("L_Wrist")].numpy() == pytest.approx(expected, abs=1e-5)
    # the elbow itself has not moved
    assert pos[0, spec.body_index("L_Elbow")].numpy() == pytest.approx(rest[spec.body_index("L_Elbow")], abs=1e-5)


def test_hip_flexion_past_90_degrees_stays_continuous(tmp_path, spec):
    # left hip flexion (thigh forward) is −y on the humanoid, −x_c in SMPL-X's frame; sweep 0 → 120°
    frames = 61
    angle = np.linspace(0.0, math.radians(120), frames)
    pose = np.zeros((frames, 165))
    pose[:, 3:6] = np.stack([-angle, 0 * angle, 0 * angle], -1)  # left_hip
    clip = read_amass_npz(smplx_file(tmp_path / "hip.npz", frames=frames, fps=30.0, pose=pose), cfg=RAW)
    hip = clip.dof_pos[:, 0:3].numpy()
    assert hip[:, 1] == pytest.approx(-angle, abs=1e-4)  # past the Euler lock at 90° the hinge keeps going
    assert np.abs(hip[:, [0, 2]]).max() < 1e-4


def test_round_trip_through_the_file(tmp_path, spec):
    t = torch.linspace(0.0, 1.0, 16)[:, None]
    gen = torch.Generator().manual_seed(0)
    lim = torch.as_tensor(spec.dof_limits(), dtype=torch.float32)
    amp = torch.rand(1, 153, generator=gen)
    dof = torch.clamp(0.4 * amp * torch.sin(3.0 * t + amp), lim[:, 0], lim[:, 1])
    yaw = 0.7 * t[:, 0]
    root_rot = torch.stack([0 * yaw, 0 * yaw, torch.sin(yaw / 2), torch.cos(yaw / 2)], -1)
    root_pos = torch.cat([0.3 * t, -0.1 * t, 0.9 + 0.0 * t], -1)
    clip = MotionClip(name="rt", fps=30.0, root_pos=root_pos, root_rot=root_rot, dof_pos=dof)
    back = read_amass_npz(write_amass_npz(tmp_path / "rt.npz", clip), cfg=RAW)
    assert back.frame_count == 16
    assert torch.allclose(back.dof_pos, dof, atol=1e-4)
    assert torch.allclose(back.root_pos, root_pos, atol=1e-5)
    assert torch.allclose((back.root_rot * root_rot).sum(-1).abs(), torch.ones(16), atol=1e-6)


def test_resampling_120_to_30_hz(tmp_path):
    frames = 121  # 1 s at 120 Hz
    trans = np.zeros((frames, 3))
    trans[:, 0] = np.linspace(0.0, 1.2, frames)  # 1.2 m/s along x
    pose = np.zeros((frames, 165))
    pose[:, 3 * 15 + 1] = np.linspace(0.0, 0.8, frames)  # head: 0.8 rad about y_c (= the humanoid's z)
    clip = read_amass_npz(smplx_file(tmp_path / "r.npz", frames=frames, fps=120.0, pose=pose, trans=trans), cfg=RAW)
    assert clip.frame_count == 31
    # frame k at k/30 s: x = 1.2·k/30 + J0_x; the head's z hinge 0.8·k/30
    assert clip.root_pos[:, 0].numpy() == pytest.approx(1.2 * np.arange(31) / 30 + 0.0031, abs=1e-6)
    head = 3 * (load_humanoid_spec().body_index("Head") - 1) + 2
    assert clip.dof_pos[:, head].numpy() == pytest.approx(0.8 * np.arange(31) / 30, abs=1e-5)
    assert clip.report.source_fps == 120.0 and clip.report.source_frames == 121


def test_height_fix_puts_the_feet_on_the_floor(tmp_path):
    trans = np.tile(np.array([0.0, 0.0, 1.2]) - J0, (20, 1))  # pelvis 25 cm too high
    clip = read_amass_npz(smplx_file(tmp_path / "h.npz", trans=trans))
    assert clip.report.height_shift == pytest.approx(-0.25, abs=1e-3)
    assert float(clip.root_pos[0, 2]) == pytest.approx(0.95, abs=1e-3)


def test_clamping_is_reported(tmp_path, spec):
    pose = np.zeros((20, 165))
    index2 = 25 + 1  # left_index2: flexion range −100..0° about the humanoid's x (canonical z_c)
    pose[:, 3 * index2 + 2] = math.radians(-130)
    clip = read_amass_npz(smplx_file(tmp_path / "c.npz", pose=pose), cfg=RAW)
    j = spec.body_index("L_Index2") - 1
    assert float(clip.dof_pos[0, 3 * j]) == pytest.approx(math.radians(-100), abs=1e-5)
    assert clip.report.clamped_max == pytest.approx(math.radians(30), abs=1e-4)
    assert clip.report.worst_dof == "L_Index2/x"
    assert clip.report.clamped_fraction == pytest.approx(1 / 153, abs=1e-6)


BAD_FILES = {
    "missing_poses": (dict(trans=np.zeros((20, 3)), mocap_frame_rate=30.0), "missing key 'poses'"),
    "shape_only": (dict(betas=np.zeros(16), gender="male"), "body-shape file"),
    "missing_trans": (dict(poses=np.zeros((20, 165)), mocap_frame_rate=30.0), "missing key 'trans'"),
    "missing_rate": (dict(poses=np.zeros((20, 165)), trans=np.zeros((20, 3))), "mocap_frame_rate"),
    "smplh": (dict(poses=np.zeros((20, 156)), trans=np.zeros((20, 3)), mocap_framerate=120.0), "SMPL+H"),
    "smpl_body": (dict(poses=np.zeros((20, 66)), trans=np.zeros((20, 3)), mocap_framerate=120.0), "SMPL body-only"),
    "odd_width": (dict(poses=np.zeros((20, 100)), trans=np.zeros((20, 3)), mocap_frame_rate=30.0), "width 100"),
    "poses_1d": (dict(poses=np.zeros(165), trans=np.zeros((1, 3)), mocap_frame_rate=30.0), "must be 2-D"),
    "trans_width": (dict(poses=np.zeros((20, 165)), trans=np.zeros((20, 2)), mocap_frame_rate=30.0), "'trans' must have shape"),
    "frame_mismatch": (dict(poses=np.zeros((20, 165)), trans=np.zeros((19, 3)), mocap_frame_rate=30.0), "one row per frame"),
    "nan_poses": (dict(poses=np.where(np.arange(165) == 7, np.nan, 0.0)[None].repeat(20, 0), trans=np.zeros((20, 3)), mocap_frame_rate=30.0), "NaN/Inf"),
    "inf_trans": (dict(poses=np.zeros((20, 165)), trans=np.full((20, 3), np.inf), mocap_frame_rate=30.0), "'trans' holds"),
    "zero_rate": (dict(poses=np.zeros((20, 165)), trans=np.zeros((20, 3)), mocap_frame_rate=0.0), "positive number"),
    "negative_rate": (dict(poses=np.zeros((20, 165)), trans=np.zeros((20, 3)), mocap_framerate=-30.0), "positive number"),
    "one_frame": (dict(poses=np.zeros((1, 165)), trans=np.zeros((1, 3)), mocap_frame_rate=30.0), "at least 2"),
    "too_short": (dict(poses=np.zeros((5, 165)), trans=np.zeros((5, 3)), mocap_frame_rate=120.0), "min_frames"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_malformed_files_raise(tmp_path, case):
    arrays, needle = BAD_FILES[case]
    path = tmp_path / f"{case}.npz"
    np.savez(path, **arrays)
    with pytest.raises(AmassFormatError) as err:
        read_amass_npz(path)
    msg = str(err.value)
    assert str(path) in msg and needle in msg, msg


def test_not_an_npz(tmp_path):
    path = tmp_path / "junk.npz"
    path.write_bytes(b"not a zip archive")
    with pytest.raises(AmassFormatError, match=r"not a readable \.npz"):
        read_amass_npz(path)
    with pytest.raises(FileNotFoundError, match="no such file"):
        read_amass_npz(tmp_path / "absent.npz")


def test_folder_skips_and_reports_bad_files(tmp_path):
    (tmp_path / "subject1").mkdir()
    smplx_file(tmp_path / "a.npz")
    smplx_file(tmp_path / "subject1" / "b.npz", rate_key="mocap_framerate")
    np.savez(tmp_path / "subject1" / "shape.npz", betas=np.zeros(16))
    np.savez(tmp_path / "c.npz", poses=np.zeros((20, 156)), trans=np.zeros((20, 3)), mocap_framerate=60.0)
    res = read_amass_folder(tmp_path, progress=False)
    assert sorted(c.name.split("/")[-1] for c in res.clips) == ["a.npz", "b.npz"]
    assert sorted(p.name for p, _ in res.failures) == ["c.npz", "shape.npz"]
    assert all(str(p) in msg for p, msg in res.failures)
    with pytest.raises(FileNotFoundError, match="not a folder"):
        read_amass_folder(tmp_path / "nope")
