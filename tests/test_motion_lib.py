"""The motion library: flat storage, interpolation, finite-difference velocities, sampling, files."""

import math

import pytest
import torch

from omnigrasp.motion import MotionClip, MotionLib, resample_clip
from omnigrasp.rotations import quat_from_yaw
from omnigrasp.sim import HumanoidKinematics, load_humanoid_spec


@pytest.fixture(scope="module")
def spec():
    return load_humanoid_spec()


def linear_clip(name: str, frames: int, fps: float = 30.0, *, yaw_rate: float = 0.6, speed: float = 0.5):
    """Pelvis moving along x at ``speed`` [m/s], turning about z at ``yaw_rate`` [rad/s], hinge k at 0.01·k·t."""
    t = torch.arange(frames, dtype=torch.float32) / fps
    root_pos = torch.stack([speed * t, 0 * t, 0.9 + 0 * t], -1)
    root_rot = quat_from_yaw(yaw_rate * t)
    dof = 0.01 * torch.arange(153, dtype=torch.float32)[None] * t[:, None]
    return MotionClip(name=name, fps=fps, root_pos=root_pos, root_rot=root_rot, dof_pos=dof, kind="test")


@pytest.fixture(scope="module")
def lib(spec):
    return MotionLib([linear_clip("a", 31), linear_clip("b", 61, fps=60.0, yaw_rate=-0.3, speed=1.0)], spec=spec)


def test_layout(lib):
    assert lib.clip_count == 2 and lib.frame_count == 92
    assert lib.clip_start.tolist() == [0, 31] and lib.clip_frames.tolist() == [31, 61]
    assert lib.clip_duration.tolist() == pytest.approx([1.0, 1.0])
    assert lib.body_pos.shape == (92, 52, 3) and lib.body_rot.shape == (92, 52, 4)
    assert lib.body_vel.shape == (92, 52, 3) and lib.body_ang_vel.shape == (92, 52, 3)
    assert lib.dof_vel.shape == (92, 153)
    assert lib.total_duration == pytest.approx(2.0)


def test_midpoint_interpolation(lib, spec):
    # halfway between frames 3 and 4 of clip a (t = 3.5/30 s)
    t = 3.5 / 30.0
    f = lib.sample_frame(torch.tensor([0]), torch.tensor([t]))
    # position lerp: x = 0.5·t; hinge k: 0.01·k·t; yaw slerp: 0.6·t about z
    assert f.root_pos[0].tolist() == pytest.approx([0.5 * t, 0.0, 0.9], abs=1e-6)
    assert f.dof_pos[0].tolist() == pytest.approx((0.01 * torch.arange(153) * t).tolist(), abs=1e-6)
    yaw = 0.6 * t
    assert f.root_rot[0].tolist() == pytest.approx([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)], abs=1e-6)
    # body positions: the mean of frames 3 and 4, which are the FK of those frames
    assert torch.allclose(f.body_pos[0], 0.5 * (lib.body_pos[3] + lib.body_pos[4]), atol=1e-6)
    pos, _ = HumanoidKinematics(spec).forward(lib.root_pos[3], lib.root_rot[3], lib.dof_pos[3])
    assert torch.allclose(lib.body_pos[3], pos, atol=1e-5)


def test_velocities_are_finite_differences(lib):
    # clip a: v = 0.5 m/s along x, ω = 0.6 rad/s about z, hinge k at 0.01·k rad/s, everywhere (first and
    # last frame by one-sided differences, the rest central)
    f = lib.sample_frame(torch.tensor([0, 0, 0]), torch.tensor([0.0, 0.5, 1.0]))
    assert torch.allclose(f.root_vel, torch.tensor([0.5, 0.0, 0.0]).expand(3, 3), atol=1e-4)
    assert torch.allclose(f.root_ang_vel, torch.tensor([0.0, 0.0, 0.6]).expand(3, 3), atol=1e-4)
    assert f.dof_vel[1].tolist() == pytest.approx((0.01 * torch.arange(153)).tolist(), abs=1e-4)
    # clip b at 60 Hz: 1 m/s, −0.3 rad/s
    g = lib.sample_frame(torch.tensor([1]), torch.tensor([0.4]))
    assert g.root_vel[0].tolist() == pytest.approx([1.0, 0.0, 0.0], abs=1e-4)
    assert g.root_ang_vel[0].tolist() == pytest.approx([0.0, 0.0, -0.3], abs=1e-4)
    # body velocities are the central differences of the FK positions
    s = int(lib.clip_start[1])
    fd = (lib.body_pos[s + 11] - lib.body_pos[s + 9]) * 30.0
    assert torch.allclose(lib.body_vel[s + 10], fd, atol=1e-5)
    # the first frame uses the forward difference
    assert torch.allclose(lib.body_vel[s], (lib.body_pos[s + 1] - lib.body_pos[s]) * 60.0, atol=1e-4)


def test_times_are_clamped_to_the_clip(lib):
    f = lib.sample_frame(torch.tensor([0, 0]), torch.tensor([-1.0, 5.0]))
    assert torch.allclose(f.root_pos[0], lib.root_pos[0])
    assert torch.allclose(f.root_pos[1], lib.root_pos[30])


def test_batched_sampling(lib):
    gen = torch.Generator().manual_seed(0)
    ids, times = lib.sample(4096, truncate=0.25, generator=gen)
    assert ids.shape == times.shape == (4096,)
    assert bool(((times >= 0) & (times <= lib.clip_duration[ids] - 0.25 + 1e-6)).all())
    f = lib.sample_frame(ids, times)
    assert f.body_pos.shape == (4096, 52, 3) and f.body_ang_vel.shape == (4096, 52, 3)
    # clips are drawn by duration: a 1 s and a 3 s clip → 1 : 3
    lib2 = MotionLib([linear_clip("s", 31), linear_clip("l", 91)], spec=lib.spec)
    draws = lib2.sample_clips(20000, generator=gen)
    assert float((draws == 1).float().mean()) == pytest.approx(0.75, abs=0.015)


def test_save_and_load(tmp_path, lib, spec):
    path = lib.save(tmp_path / "lib.pt")
    back = MotionLib.load(path, spec=spec)
    assert back.names == lib.names and back.kinds == lib.kinds
    for key in ("root_pos", "root_rot", "dof_pos", "body_pos", "body_rot", "body_vel", "body_ang_vel", "dof_vel"):
        assert torch.allclose(getattr(back, key), getattr(lib, key), atol=1e-6), key
    assert back.clip(1).frame_count == 61 and back.clip(1).fps == 60.0


def test_errors(tmp_path, spec):
    with pytest.raises(ValueError, match="at least one clip"):
        MotionLib([], spec=spec)
    bad = linear_clip("bad", 5)
    bad = MotionClip(name="bad", fps=30.0, root_pos=bad.root_pos, root_rot=bad.root_rot, dof_pos=bad.dof_pos[:, :10])
    with pytest.raises(ValueError, match="10 hinge angles"):
        MotionLib([bad], spec=spec)
    torch.save({"something": 1}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not an omnigrasp motion library"):
        MotionLib.load(tmp_path / "other.pt")
    with pytest.raises(FileNotFoundError):
        MotionLib.load(tmp_path / "missing.pt")
    with pytest.raises(ValueError, match="share T"):
        MotionClip(name="x", fps=30.0, root_pos=torch.zeros(4, 3), root_rot=torch.zeros(5, 4), dof_pos=torch.zeros(4, 153))


def test_resample_clip():
    clip = linear_clip("r", 61, fps=60.0)  # 1 s at 60 Hz
    out = resample_clip(clip, 30.0)
    assert out.fps == 30.0 and out.frame_count == 31
    # frame k of the output is frame 2k of the input (x = 0.5·t, yaw = 0.6·t)
    assert torch.allclose(out.root_pos, clip.root_pos[::2], atol=1e-6)
    assert torch.allclose(out.root_rot, clip.root_rot[::2], atol=1e-6)
    half = resample_clip(clip, 40.0)  # 40 Hz: frame 1 at 1/40 s = 1.5 input frames
    assert float(half.root_pos[1, 0]) == pytest.approx(0.5 / 40.0, abs=1e-6)
    yaw = 0.6 / 40.0
    assert half.root_rot[1].tolist() == pytest.approx([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)], abs=1e-6)
