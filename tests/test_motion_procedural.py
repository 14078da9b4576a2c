"""The procedural dexterous motion set and its plausibility checks, its coverage of the grasp task, grasp synergies,
geometry helpers."""

import dataclasses
import math

import pytest
import torch

from omnigrasp.motion import (
    GRASP_SYNERGIES,
    MOTION_KINDS,
    BodyGeometry,
    MatrixKinematics,
    MotionLib,
    ProceduralMotionCfg,
    check_motion_lib,
    fit_synergy,
    generate_procedural_motions,
    grasp_coverage,
    hand_dof_indices,
    mirror_angles,
    segment_distance,
    synergy_templates,
)
from omnigrasp.rotations import quat_apply, quat_to_matrix
from omnigrasp.sim import HumanoidKinematics, load_humanoid_spec

SUBSET = ProceduralMotionCfg(seed=3, clip_count=len(MOTION_KINDS), duration_range=(7.0, 8.0), kinds=MOTION_KINDS)
"""One clip of each kind (walking and pick-and-carry clips last 8 s)."""


@pytest.fixture(scope="module")
def spec():
    return load_humanoid_spec()


@pytest.fixture(scope="module")
def clips(spec):
    return generate_procedural_motions(SUBSET, spec=spec)


@pytest.fixture(scope="module")
def report(clips, spec):
    return check_motion_lib(MotionLib(clips, spec=spec), penetration_stride=2)


def test_subset_layout(clips):
    assert [c.kind for c in clips] == list(MOTION_KINDS)
    for c in clips:
        assert c.fps == 30.0 and c.dof_pos.shape == (c.frame_count, 153)
        assert 7.0 <= c.duration <= 8.05
        assert c.name.startswith("proc_3_") and c.name.endswith(c.kind)
        assert torch.isfinite(c.dof_pos).all() and torch.isfinite(c.root_pos).all()


def test_plausibility(report):
    print("\n".join(report.lines()))
    assert report.foot_lowest_min > -0.01  # no foot below −1 cm
    assert report.ground_lowest_min > -0.01
    assert report.support_height_max < 0.01  # a foot on the floor in every frame
    assert report.standing_foot_height_max < 0.02  # standing: the feet lie on the floor
    assert report.limit_violation_max == 0.0
    assert report.self_penetration_max < 0.03 and report.self_penetration_frac_1cm < 0.01
    assert 0.45 < report.root_height_min and report.root_height_max < 1.0
    assert report.root_speed_max < 1.5
    assert report.body_speed_max < 6.0
    assert report.body_accel_max < 100.0  # no teleports
    assert report.root_accel_max < 10.0  # no kinks in the pelvis path (33 m/s² in walks before the low-pass)
    assert report.dof_speed_max_body < 20.0 and report.dof_speed_max_hand < 10.0
    assert report.foot_slide_max < 0.3  # feet on the floor do not skate
    # dynamically balanced: the zero-moment point stays on the feet (it left them by up to 25 cm in 18-22 % of the
    # step and walk frames before the centre of mass followed the inverted pendulum); a slow centre of mass may lean
    # a few centimetres past the feet while it accelerates
    assert report.zmp_outside_support_p99 < 0.02 and report.zmp_outside_support_frac_3cm < 0.01
    assert report.com_outside_support_static_max < 0.06


def test_deterministic_and_independent_of_the_set_size(clips, spec):
    fewer = generate_procedural_motions(dataclasses.replace(SUBSET, clip_count=2), spec=spec)
    for a, b in zip(fewer, clips[:2]):
        assert a.name == b.name
        assert torch.allclose(a.dof_pos, b.dof_pos, atol=1e-6) and torch.allclose(a.root_pos, b.root_pos, atol=1e-6)


def test_bad_config():
    with pytest.raises(ValueError, match="unknown kinds"):
        generate_procedural_motions(ProceduralMotionCfg(clip_count=1, kinds=("dance",)))
    with pytest.raises(ValueError, match="kind_weights"):
        generate_procedural_motions(ProceduralMotionCfg(clip_count=1, kind_weights=(1.0,)))


# ---- synergies -------------------------------------------------------------------------------------
def test_synergies_within_limits(spec):
    lim = torch.as_tensor(spec.dof_limits(), dtype=torch.float32)
    left, right = hand_dof_indices(spec, "L"), hand_dof_indices(spec, "R")
    tmpl = synergy_templates()
    assert tmpl.shape == (len(GRASP_SYNERGIES), 45)
    assert bool(((tmpl >= lim[left, 0] - 1e-6) & (tmpl <= lim[left, 1] + 1e-6)).all())
    mirrored = mirror_angles(tmpl)
    assert bool(((mirrored >= lim[right, 0] - 1e-6) & (mirrored <= lim[right, 1] + 1e-6)).all())
    assert torch.allclose(mirror_angles(mirrored), tmpl)


def test_pinch_brings_thumb_to_index(spec):
    fk = HumanoidKinematics(spec)
    names = spec.body_names
    q = torch.zeros(153)
    q[hand_dof_indices(spec, "L")] = synergy_templates()[GRASP_SYNERGIES.index("pinch")]
    pos, rot = fk.forward(torch.tensor([0.0, 0.0, 0.95]), torch.tensor([0.0, 0.0, 0.0, 1.0]), q)

    def tip(body):
        i = names.index(body)
        g = spec.bodies[i].geom
        return pos[i] + quat_apply(rot[i], torch.tensor(g.fromto[3:])), g.radius

    (t, rt), (x, rx) = tip("L_Thumb3"), tip("L_Index3")
    gap = float((t - x).norm()) - rt - rx  # surface gap between the fingertip spheres
    assert abs(gap) < 0.003


# ---- geometry and kinematics ------------------------------------------------------------------------
def test_segment_distance_by_hand():
    p = torch.tensor
    # crossing segments 1 m apart along z: distance 1
    assert float(segment_distance(p([-1.0, 0, 0]), p([1.0, 0, 0]), p([0, -1.0, 1]), p([0, 1.0, 1]))) == pytest.approx(1.0)
    # parallel, offset by (0, 2, 0) and overlapping in x: distance 2
    assert float(segment_distance(p([0.0, 0, 0]), p([1.0, 0, 0]), p([0.5, 2, 0]), p([3.0, 2, 0]))) == pytest.approx(2.0)
    # end to end along a line: gap 0.5
    assert float(segment_distance(p([0.0, 0, 0]), p([1.0, 0, 0]), p([1.5, 0, 0]), p([2.0, 0, 0]))) == pytest.approx(0.5)
    # a point (degenerate segment) above the middle of a segment: distance 3
    assert float(segment_distance(p([0.0, 0, 3]), p([0.0, 0, 3]), p([-1.0, 0, 0]), p([1.0, 0, 0]))) == pytest.approx(3.0)


def test_rest_pose_geometry(spec):
    geo = BodyGeometry.from_spec(spec)
    pos, rot = HumanoidKinematics(spec).forward(torch.tensor([0.0, 0.0, 0.95]), torch.tensor([0.0, 0.0, 0.0, 1.0]), torch.zeros(153))
    assert float(geo.lowest_points(pos, rot).min()) == pytest.approx(0.0, abs=1e-3)  # feet touch the floor
    assert float(geo.pair_distances(pos, rot).min()) > 0.0  # no checked pair touches in the rest pose
    assert float(geo.mass.sum()) == pytest.approx(spec.total_mass, rel=1e-5)
    com = geo.center_of_mass(pos, rot)
    assert 0.9 < float(com[2]) < 1.0 and abs(float(com[1])) < 0.01


def test_matrix_kinematics_matches_the_simulator_kinematics(spec):
    gen = torch.Generator().manual_seed(1)
    q = 0.6 * (torch.rand(8, 153, generator=gen) - 0.5)
    yaw = torch.rand(8, generator=gen) * 2 * math.pi
    root_rot = torch.stack([0 * yaw, 0 * yaw, torch.sin(yaw / 2), torch.cos(yaw / 2)], -1)
    root_pos = torch.rand(8, 3, generator=gen)
    pos, rot = HumanoidKinematics(spec).forward(root_pos, root_rot, q)
    pos_m, mat = MatrixKinematics(spec).forward(root_pos, quat_to_matrix(root_rot), q)
    assert torch.allclose(pos, pos_m, atol=1e-5)
    assert torch.allclose(quat_to_matrix(rot), mat, atol=1e-5)


def test_synergy_fit_by_hand():
    t = synergy_templates()
    k, g = fit_synergy(t, t)
    assert k[1:].tolist() == [1, 2, 3, 4] and torch.allclose(g, torch.tensor([0.0, 1.0, 1.0, 1.0, 1.0]), atol=1e-5)
    # halfway from open to pinch: closure 0.5 along pinch's line, which passes through it
    k, g = fit_synergy((0.5 * (t[0] + t[2]))[None], t)
    assert k.item() == 2 and g.item() == pytest.approx(0.5, abs=1e-5)


def test_pick_clips_cover_the_grasp_task(spec):
    picks = generate_procedural_motions(
        ProceduralMotionCfg(seed=4, clip_count=4, duration_range=(9.0, 10.0), kinds=("pick", "pick_carry")), spec=spec
    )
    c = grasp_coverage(MotionLib(picks, spec=spec))
    assert {k: v["clips"] for k, v in c["kinds"].items()} == {"pick": 2, "pick_carry": 2}
    # every clip reaches the table top from rest and lifts what it closed a hand on there
    assert c["at_table_share"]["either"] > 0.1
    assert sum(c["reaches_from_rest"][s] for s in ("left", "right")) >= 4
    assert c["lifts_after_table_grasp"] >= 4
    assert sum(c["closed_at_table_share"].values()) > 0.02
    # standing still: nothing at the table, no lift, no reach
    still = grasp_coverage(MotionLib(generate_procedural_motions(
        ProceduralMotionCfg(seed=4, clip_count=1, duration_range=(5.0, 5.0), kinds=("stand",)), spec=spec), spec=spec))
    assert still["at_table_share"]["either"] == 0.0 and still["lifts_after_table_grasp"] == 0
    assert still["reaches_from_rest"] == {"left": 0, "right": 0, "both": 0}
    assert still["moving_share"]["walking"] == 0.0


def test_root_path_low_pass_keeps_ends_and_lines_and_rounds_kinks():
    from omnigrasp.motion import smooth_root_path

    t = torch.arange(40, dtype=torch.float32)
    line = torch.stack([0.01 * t, -0.02 * t, 0.9 + 0.0 * t], -1)
    kinked = line.clone()
    kinked[20:, 0] += 0.02  # a 2 cm jump in one frame
    paths = torch.stack([line, kinked, line])
    lengths = torch.tensor([40, 40, 3])  # the third clip is shorter than the kernel
    out = smooth_root_path(paths, lengths, sigma_frames=2.0)
    assert torch.allclose(out[0], line, atol=1e-5)  # a steady path is kept, up to its ends
    assert torch.allclose(out[1, [0, -1]], kinked[[0, -1]], atol=1e-6)
    jump = (out[1, 1:, 0] - out[1, :-1, 0] - 0.01).abs().max()
    assert 0.002 < jump < 0.006  # the 2 cm jump spread over several frames
    assert torch.allclose(out[2, :3], line[:3], atol=1e-5)
    assert torch.equal(smooth_root_path(paths, lengths, 0.0), paths)
