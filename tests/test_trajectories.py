"""Reference trajectories: random generator bounds, seeding, per-world regeneration, the lift protocol,
future-frame sampling and user-given .npz trajectories."""

import math

import numpy as np
import pytest
import torch

from omnigrasp.rl import (
    TrajectoryCfg,
    TrajectoryFileError,
    TrajectoryGenerator,
    appendix_trajectory_cfg,
    load_trajectory_npz,
    ref_impl_trajectory_cfg,
    save_trajectory_npz,
)
from omnigrasp.rotations import quat_angle, quat_conjugate, quat_from_yaw, quat_mul, quat_to_axis_angle

DEVICE = "cpu"
FPS = 30


def start_poses(k: int) -> torch.Tensor:
    """Objects on a table top at 0.79 m, each with its own yaw and xy."""
    poses = torch.zeros((k, 7))
    poses[:, 0] = 0.4 + 0.05 * torch.arange(k)
    poses[:, 1] = -0.1 * torch.arange(k)
    poses[:, 2] = 0.79
    poses[:, 3:] = quat_from_yaw(0.3 * torch.arange(k, dtype=torch.float32))
    return poses


def generator(k: int = 6, cfg: TrajectoryCfg | None = None, seed=0) -> TrajectoryGenerator:
    g = TrajectoryGenerator(k, cfg=cfg, seed=seed, device=DEVICE)
    g.reset_random(start_poses(k))
    return g


def xy_speed(p: torch.Tensor) -> torch.Tensor:
    """Finite-difference xy speed [m/s] between consecutive frames."""
    return (p[:, 1:, :2] - p[:, :-1, :2]).norm(dim=-1) * FPS


@pytest.mark.parametrize(
    "cfg",
    [TrajectoryCfg(), appendix_trajectory_cfg(), ref_impl_trajectory_cfg()],
    ids=["paper", "appendix", "ref_impl"],
)
def test_random_trajectory_bounds(cfg):
    g = generator(8, cfg)
    p, q = g.positions, g.quaternions
    start = start_poses(8)
    assert p.shape == (8, cfg.num_frames, 3) and q.shape == (8, cfg.num_frames, 4)
    assert cfg.num_frames == 30 * 30 + 40
    # xy: piecewise linear between vertices, so the frame-to-frame speed is within the segment speeds
    # (1e-3 m/s allows the float32 rounding of positions tens of metres from the origin)
    assert xy_speed(p).max() <= cfg.speed_max + 1e-3
    assert xy_speed(p).max() > 0.5 * cfg.speed_max  # it does move
    # frames before 1.25 s (t ≤ 37) hold the start pose exactly
    still = math.ceil(cfg.still_time_s * FPS) - 1  # τ < 1.25 s: frames 0..37
    assert torch.equal(p[:, : still + 1], start[:, None, :3].expand(8, still + 1, 3))
    assert torch.allclose(q[:, : still + 1], start[:, None, 3:].expand(8, still + 1, 4), atol=1e-7)  # normalised
    # the raise (1.25 s ≤ τ < 1.5 s, frames 38..44) is straight up
    move = round((cfg.still_time_s + cfg.raise_time_s) * FPS)  # frame 45
    assert torch.equal(p[:, still + 1 : move + 1, :2], start[:, None, :2].expand(8, move - still, 2))
    rise = p[:, move, 2] - start[:, 2]
    assert ((rise >= cfg.raise_height_min - 1e-6) & (rise <= cfg.raise_height_max + 1e-6)).all()
    # heights bounded once the object left the table
    z = p[:, still + 1 :, 2]
    assert z.min() >= cfg.height_min - 1e-6 and z.max() <= cfg.height_max + 1e-6
    # unit quaternions; the orientation reaches its final rotation at 30 s and holds it
    assert torch.allclose(q.norm(dim=-1), torch.ones(8, cfg.num_frames), atol=1e-5)
    end = round(cfg.episode_length_s * FPS)
    assert quat_angle(q[:, end:], q[:, end : end + 1]).max() < 1e-3
    assert (quat_angle(q[:, end], q[:, 0]) > 1e-3).all()
    assert torch.equal(g.episode_counter, torch.ones(8, dtype=torch.int32))


def test_velocities_are_central_differences():
    g = generator(3)
    p, q = g.positions.double(), g.quaternions.double()
    # interior frames: (p[t+1] − p[t−1]) / (2/30); ends one-sided
    v = (p[:, 2:] - p[:, :-2]) * (FPS / 2)
    assert torch.allclose(g.lin_vel[:, 1:-1].double(), v, atol=1e-3)
    assert torch.allclose(g.lin_vel[:, 0].double(), (p[:, 1] - p[:, 0]) * FPS, atol=1e-3)
    # angular velocity (world frame): axis-angle of q[t+1] ⊗ q[t−1]⁻¹ over 2/30 s
    w = quat_to_axis_angle(quat_mul(q[:, 2:], quat_conjugate(q[:, :-2]))) * (FPS / 2)
    assert torch.allclose(g.ang_vel[:, 1:-1].double(), w, atol=1e-4)
    assert (w[:, 100].norm(dim=-1) > 1e-3).all()


def test_ref_impl_speed_is_a_bounded_random_walk():
    cfg = ref_impl_trajectory_cfg(sharp_turn_prob=0.0)
    g = generator(6, cfg)
    move = 45  # vertex v sits at frame 45 + 2v (vertex_dt = 2 frames)
    verts = g.positions[:, move::2, :2].double()
    seg = verts[:, 1:] - verts[:, :-1]
    speed = seg.norm(dim=-1) / cfg.vertex_dt
    # speed changes by at most accel_max·vertex_dt = 0.5·(2/30) = 0.0333 m/s per vertex
    assert (speed[:, 1:] - speed[:, :-1]).abs().max() <= cfg.accel_max * cfg.vertex_dt + 1e-3
    # without sharp turns the heading changes by at most 1 rad/s · vertex_dt per vertex
    moving = (speed[:, 1:] > 0.05) & (speed[:, :-1] > 0.05)
    cos = (seg[:, 1:] * seg[:, :-1]).sum(-1) / (seg[:, 1:].norm(dim=-1) * seg[:, :-1].norm(dim=-1)).clamp_min(1e-12)
    turn = torch.acos(cos.clamp(-1, 1))[moving]
    assert turn.max() <= cfg.heading_change_max + 1e-3


def test_paper_heading_changes_without_sharp_turns():
    cfg = TrajectoryCfg(sharp_turn_prob=0.0)
    g = generator(6, cfg)
    verts = g.positions[:, 45::2, :2].double()
    seg = verts[:, 1:] - verts[:, :-1]
    n = seg.norm(dim=-1)
    moving = (n[:, 1:] > 1e-3) & (n[:, :-1] > 1e-3)
    cos = (seg[:, 1:] * seg[:, :-1]).sum(-1) / (n[:, 1:] * n[:, :-1]).clamp_min(1e-12)
    turn = torch.acos(cos.clamp(-1, 1))[moving]
    assert turn.max() <= 1.0 + 1e-3  # heading_change_max = 1 rad per vertex
    assert turn.max() > 0.8  # and it uses the range


def test_same_seed_same_trajectory_other_seed_differs():
    a, b, c = generator(4, seed=7), generator(4, seed=7), generator(4, seed=8)
    for name in ("positions", "quaternions", "lin_vel", "ang_vel"):
        assert torch.equal(getattr(a, name), getattr(b, name))
    assert not torch.allclose(a.positions[:, 100:], c.positions[:, 100:])
    # worlds of one generator differ from each other
    rel = a.positions - a.positions[:, :1]
    assert not torch.allclose(rel[0], rel[1])
    # per-world seeds: equal seeds and equal start poses give equal trajectories
    d = TrajectoryGenerator(2, seed=torch.tensor([5, 5]), device=DEVICE)
    d.reset_random(start_poses(1).expand(2, 7))
    assert torch.equal(d.positions[0], d.positions[1])


def test_regenerating_a_subset_leaves_the_others_bit_identical():
    g = generator(5, seed=3)
    before = {n: getattr(g, n).clone() for n in ("positions", "quaternions", "lin_vel", "ang_vel")}
    new_start = start_poses(5) + torch.tensor([1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    g.reset_random(new_start, worlds=torch.tensor([1, 3]))
    for name, old in before.items():
        now = getattr(g, name)
        assert torch.equal(now[[0, 2, 4]], old[[0, 2, 4]]), name
    assert not torch.allclose(g.positions[[1, 3]], before["positions"][[1, 3]])
    assert torch.equal(g.positions[[1, 3], 0], new_start[[1, 3], :3])
    assert g.episode_counter.tolist() == [1, 2, 1, 2, 1]
    # a world's second trajectory does not depend on what the other worlds did
    h = generator(5, seed=3)
    h.reset_random(new_start, worlds=torch.tensor([True, True, False, False, False]))
    assert torch.equal(h.positions[1], g.positions[1])


def test_lift_protocol_heights_exact():
    cfg = TrajectoryCfg()
    g = generator(3, cfg)
    start = start_poses(3)
    g.reset_lift(start, worlds=torch.tensor([0, 2]))
    assert cfg.lift_episode_length_s == pytest.approx(1.25 + 1.0 + 3.0)
    z0 = start[:, 2]
    tau = torch.arange(cfg.num_frames, dtype=torch.float32) / FPS
    for w in (0, 2):
        p = g.positions[w]
        # still until 1.25 s, then 0.3 m/s for 1 s, then 30 cm above the start to the end
        expected = z0[w] + 0.3 * ((tau - 1.25) / 1.0).clamp(0.0, 1.0)
        assert torch.allclose(p[:, 2], expected, atol=1e-6)
        hold = tau >= 2.25
        assert torch.equal(p[hold, 2], torch.full_like(p[hold, 2], z0[w].item() + 0.3))  # float32 z0 + 0.3
        assert torch.equal(p[:, :2], start[w, :2].expand_as(p[:, :2]))
        assert torch.allclose(g.quaternions[w], start[w, 3:].expand_as(g.quaternions[w]), atol=1e-7)
        # interior rise frames move at 0.3 m/s
        rising = (tau > 1.25 + 1 / FPS) & (tau < 2.25 - 1 / FPS)
        assert torch.allclose(g.lin_vel[w, rising, 2], torch.full((int(rising.sum()),), 0.3), atol=1e-4)
    # world 1 keeps its random trajectory
    assert g.positions[1, 400, 2] != z0[1] + 0.3


def test_future_frames_every_second_frame():
    g = generator(3)
    step = torch.tensor([0, 100, 899])
    fut = g.future(step)
    assert fut.positions.shape == (3, 20, 3) and fut.quaternions.shape == (3, 20, 4)
    assert fut.lin_vel.shape == (3, 20, 3) and fut.ang_vel.shape == (3, 20, 3)
    for w, t in enumerate(step.tolist()):
        idx = [min(t + 2 * (i + 1), g.num_frames - 1) for i in range(20)]  # t+2, t+4, …, t+40
        assert torch.equal(fut.positions[w], g.positions[w, idx])
        assert torch.equal(fut.quaternions[w], g.quaternions[w, idx])
        assert torch.equal(fut.lin_vel[w], g.lin_vel[w, idx])
        assert torch.equal(fut.ang_vel[w], g.ang_vel[w, idx])
    cur = g.current(step)
    assert torch.equal(cur.positions, g.positions[[0, 1, 2], step])
    # past the end: clamped to the last frame
    late = g.future(torch.tensor([935, 935, 935]))
    assert torch.equal(late.positions[:, -1], g.positions[:, -1])


def rotating_trajectory(n: int, fps: float):
    """Moves at (0.6, −0.3, 0.15) m/s and turns about z at 0.5 rad/s."""
    t = np.arange(n) / fps
    pos = np.stack([0.6 * t, -0.3 * t, 1.0 + 0.15 * t], axis=1)
    quat = np.stack([np.zeros(n), np.zeros(n), np.sin(0.25 * t), np.cos(0.25 * t)], axis=1)
    return pos, quat


def test_npz_round_trip_resampled_and_written(tmp_path):
    pos, quat = rotating_trajectory(121, 60.0)  # 2 s at 60 Hz
    path = tmp_path / "clip.npz"
    save_trajectory_npz(path, pos, quat, fps=60.0)
    traj = load_trajectory_npz(path)
    assert traj.fps == 30.0
    assert traj.positions.shape == (61, 3) and traj.quaternions.shape == (61, 4)  # floor(2·30) + 1
    exp_pos, exp_quat = rotating_trajectory(61, 30.0)
    assert torch.allclose(traj.positions, torch.from_numpy(exp_pos).float(), atol=1e-6)
    assert torch.allclose(traj.quaternions, torch.from_numpy(exp_quat).float(), atol=1e-6)
    # at 25 Hz: frames fall between source frames (lerp / slerp are exact on this motion)
    traj25 = load_trajectory_npz(path, fps=25.0)
    exp_pos, exp_quat = rotating_trajectory(51, 25.0)
    assert torch.allclose(traj25.positions, torch.from_numpy(exp_pos).float(), atol=1e-5)
    assert torch.allclose(traj25.quaternions, torch.from_numpy(exp_quat).float(), atol=1e-5)
    # written into two of three worlds; frames past the clip hold its last frame
    g = generator(3, TrajectoryCfg(episode_length_s=3.0, lookahead_frames=10))
    before = g.positions[1].clone()
    g.reset_given(traj.positions, traj.quaternions, worlds=torch.tensor([0, 2]))
    for w in (0, 2):
        assert torch.equal(g.positions[w, :61], traj.positions)
        assert torch.equal(g.positions[w, 61:], traj.positions[-1].expand(g.num_frames - 61, 3))
        assert torch.allclose(g.lin_vel[w, 1:60], torch.tensor([0.6, -0.3, 0.15]).expand(59, 3), atol=1e-4)
        assert torch.allclose(g.ang_vel[w, 1:60], torch.tensor([0.0, 0.0, 0.5]).expand(59, 3), atol=1e-4)
    assert torch.equal(g.positions[1], before)


def write(path, **arrays):
    np.savez(path, **arrays)
    return path


def good_arrays(n: int = 5):
    pos, quat = rotating_trajectory(n, 30.0)
    return {"positions": pos, "quaternions": quat, "fps": np.float64(30.0)}


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"positions": None}, r"missing key\(s\) \['positions'\]"),
        ({"fps": None}, r"missing key\(s\) \['fps'\]"),
        ({"positions": np.zeros((5, 2))}, r"'positions' has shape \(5, 2\)"),
        ({"positions": np.zeros(5)}, r"'positions' has shape \(5,\)"),
        ({"quaternions": np.tile([0, 0, 0, 1.0], (4, 1))}, r"'quaternions' has shape \(4, 4\), expected \(5, 4\)"),
        ({"quaternions": np.tile([0, 0, 1.0], (5, 1))}, r"'quaternions' has shape \(5, 3\)"),
        (
            {"positions": np.where(np.arange(15).reshape(5, 3) == 7, np.nan, 0.0)},
            r"'positions' holds NaN or Inf at frame\(s\) \[2\]",
        ),
        ({"quaternions": np.tile([0, 0, 0, np.inf], (5, 1))}, r"'quaternions' holds NaN or Inf"),
        ({"fps": np.float64(0.0)}, r"'fps' is 0.0, expected a positive frame rate"),
        ({"fps": np.float64(-30.0)}, r"'fps' is -30.0"),
        ({"fps": np.array([30.0, 60.0])}, r"'fps' is .*expected one number"),
        ({"quaternions": np.tile([0, 0, 0, 1.5], (5, 1))}, r"not unit quaternions \(norms 1.5..1.5"),
        ({"quaternions": np.zeros((5, 4))}, r"not unit quaternions"),
    ],
)
def test_npz_errors_name_the_file(tmp_path, change, match):
    arrays = good_arrays()
    for key, value in change.items():
        if value is None:
            del arrays[key]
        else:
            arrays[key] = value
    path = write(tmp_path / "bad_clip.npz", **arrays)
    with pytest.raises(TrajectoryFileError, match=match) as err:
        load_trajectory_npz(path)
    assert "bad_clip.npz" in str(err.value)


def test_npz_unreadable_and_missing_files(tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip archive")
    with pytest.raises(TrajectoryFileError, match=r"junk\.npz.*cannot be read as \.npz"):
        load_trajectory_npz(junk)
    with pytest.raises(TrajectoryFileError, match=r"nowhere\.npz.*no such file"):
        load_trajectory_npz(tmp_path / "nowhere.npz")


def test_npz_nearly_unit_quaternions_are_normalised_with_a_warning(tmp_path):
    arrays = good_arrays()
    arrays["quaternions"] = arrays["quaternions"] * 1.001
    path = write(tmp_path / "almost.npz", **arrays)
    with pytest.warns(UserWarning, match=r"almost\.npz.*normalising"):
        traj = load_trajectory_npz(path)
    assert torch.allclose(traj.quaternions.norm(dim=-1), torch.ones(5), atol=1e-6)


def test_config_validation_names_the_field():
    with pytest.raises(ValueError, match=r"TrajectoryCfg.height_min"):
        TrajectoryGenerator(1, cfg=TrajectoryCfg(height_min=2.5), device=DEVICE)
    with pytest.raises(ValueError, match=r"TrajectoryCfg.sharp_turn_prob"):
        TrajectoryCfg(sharp_turn_prob=1.5).validate()
    with pytest.raises(ValueError, match=r"start_poses has shape \(2, 7\), expected \(3, 7\)"):
        TrajectoryGenerator(3, device=DEVICE).reset_random(start_poses(2))
    assert ref_impl_trajectory_cfg().heading_change_max == pytest.approx(1.0 * 2 / 30)
    assert math.isclose(appendix_trajectory_cfg().height_max, 2.0)


def test_pace_slows_the_same_paths(capsys):
    """at_pace(0.25): the generator's paths at a quarter of the speed (speeds, raise and the random walk's
    acceleration scaled together), the heights and still phase unchanged; the named generators are the presets."""
    from omnigrasp.rl.grasp import TRAJECTORY_GENERATORS, generator_trajectory_cfg, ref_impl_trajectory_cfg

    cfg = ref_impl_trajectory_cfg()
    slow = cfg.at_pace(0.25)
    assert (slow.speed_max, slow.vertex_dt, slow.raise_time_s) == pytest.approx(
        (cfg.speed_max / 4, cfg.vertex_dt * 4, cfg.raise_time_s * 4))
    assert slow.accel_max == pytest.approx(cfg.accel_max / 16)
    assert (slow.height_min, slow.height_max, slow.still_time_s) == (cfg.height_min, cfg.height_max, cfg.still_time_s)
    assert generator_trajectory_cfg("ref-impl") == cfg and generator_trajectory_cfg("paper") == TrajectoryCfg()
    assert set(TRAJECTORY_GENERATORS) == {"paper", "ref-impl", "appendix"}
    with pytest.raises(ValueError, match="pace must be > 0"):
        cfg.at_pace(0.0)
    with pytest.raises(ValueError, match="unknown trajectory generator 'fast'"):
        generator_trajectory_cfg("fast")
    n = 16
    start = torch.zeros(n, 7)
    start[:, 0], start[:, 2], start[:, 6] = 0.4, 0.78, 1.0
    top_speed = {}
    for pace in (1.0, 0.25):
        gen = TrajectoryGenerator(n, cfg=generator_trajectory_cfg("paper", pace), seed=3, device="cpu")
        gen.reset_random(start, torch.ones(n, dtype=torch.bool))
        p = gen.positions[:, :900]
        top_speed[pace] = float(((p[:, 1:] - p[:, :-1]).norm(dim=-1) * 30).max())
    assert top_speed[0.25] == pytest.approx(top_speed[1.0] / 4, rel=0.05)
    from omnigrasp.cli import main

    assert main(["eval", "--help"]) == 0  # the CLI's choices name the same presets, in the same order
    assert "{" + ",".join(TRAJECTORY_GENERATORS) + "}" in capsys.readouterr().out


def test_slower_paths_stay_within_standing_reach_longer():
    from benchmarks.trajectory_reach import reach_times

    kw = {"worlds": 64, "start": (0.40, 0.0, 0.80), "reach": 0.65, "heights": (0.5, 1.5)}
    slow, fast = reach_times("paper", 0.25, **kw), reach_times("paper", 1.0, **kw)
    # the still phase (1.25 s) is inside the reach; the paper's paths leave it soon after at full pace
    assert 1.25 < fast["leaves_reach_s_median"] < slow["leaves_reach_s_median"] <= 30.0
    assert fast["leaves_reach_s_median"] <= fast["leaves_horizontally_s_median"]
    assert slow["farthest_horizontal_m_median"] < fast["farthest_horizontal_m_median"]
