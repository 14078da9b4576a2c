"""Start states of the grasp task: the reach solver, the start bank, delta actions and the episode timeline."""

import math

import pytest
import torch

from omnigrasp.motion import MatrixKinematics, ReachSolver, relaxed_standing_pose
from omnigrasp.objects import box_asset
from omnigrasp.rl import DeltaActionMap, JointActionCfg
from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg, RewardCfg, StartCfg, TrajectoryCfg
from omnigrasp.sim import load_humanoid_spec

SPEC = load_humanoid_spec()


def test_relaxed_pose_hangs_both_arms_below_the_shoulders():
    q = relaxed_standing_pose(SPEC)
    pos, _ = MatrixKinematics(SPEC).forward(torch.tensor([[0.0, 0.0, 0.95]]), torch.eye(3)[None], q[None])
    for side in "LR":
        shoulder = pos[0, SPEC.body_index(f"{side}_Shoulder")]
        wrist = pos[0, SPEC.body_index(f"{side}_Wrist")]
        # a 0.52 m arm hanging 70° down from the T-pose: the wrist ~0.45 m below the shoulder, beside the body
        assert shoulder[2] - wrist[2] > 0.4
        assert abs(wrist[1]) < abs(shoulder[1]) + 0.2


def test_reach_solver_recovers_poses_it_can_reach():
    """Wrist poses made by forward kinematics from random in-range trunk and arm angles are met to 1 mm / 0.01 rad
    (most of them: a damped least-squares solve from the same start can stop in a local minimum)."""
    solver = ReachSolver(SPEC)
    g = torch.Generator().manual_seed(0)
    b = 32
    x = solver.lower + (solver.upper - solver.lower) * (0.2 + 0.6 * torch.rand(b, 33, generator=g))
    root_pos, root_mat = torch.tensor([[0.0, 0.0, 0.95]]).expand(b, 3), torch.eye(3).expand(b, 3, 3)
    end, rot, _, _ = solver.wrist_poses(root_pos, root_mat, x)
    q, pos_err, rot_err = solver.solve(root_pos, root_mat, end, rot, torch.ones(b, 2, dtype=torch.bool), iters=150)
    ok = (pos_err < 1e-3) & (rot_err < 1e-2)
    assert ok.all(-1).float().mean() > 0.85
    # the returned hinges put the wrists where the solver says (whole-body FK agrees with its chains)
    pos, _ = MatrixKinematics(SPEC).forward(root_pos, root_mat, q)
    wrists = pos[:, [SPEC.body_index("L_Wrist"), SPEC.body_index("R_Wrist")]]
    assert ((wrists - end).norm(dim=-1) - pos_err).abs().max() < 1e-4
    # a wrist without a target keeps the relaxed arm
    q1, pe, _ = solver.solve(root_pos[:1], root_mat[:1], end[:1], rot[:1], torch.tensor([[True, False]]))
    arm = [3 * (SPEC.body_index(f"R_{n}") - 1) + k for n in ("Shoulder", "Elbow", "Wrist") for k in range(3)]
    assert torch.equal(q1[0, arm], relaxed_standing_pose(SPEC)[arm]) and pe[0, 1] == 0.0


def test_delta_actions_move_targets_by_their_group_step_and_stay_in_limits():
    m = DeltaActionMap(SPEC, JointActionCfg(step_body=0.02, step_arm=0.05, step_finger=0.1, hand_synergy=False), "cpu")
    assert m.num_actions == SPEC.dof_count
    targets = torch.zeros(1, SPEC.dof_count)
    out = m(torch.ones(1, SPEC.dof_count), targets)
    knee = 3 * (SPEC.body_index("L_Knee") - 1)
    elbow = 3 * (SPEC.body_index("R_Elbow") - 1)
    finger = SPEC.groups()["hands"]["dofs"][0]
    assert out[0, knee].item() == pytest.approx(0.02)
    assert out[0, elbow].item() == pytest.approx(0.05)
    assert out[0, finger].item() == pytest.approx(min(0.1, m.upper[finger].item()))
    assert torch.equal(m(torch.zeros(1, SPEC.dof_count), out), out)  # a zero action holds the targets
    far = m(torch.full((1, SPEC.dof_count), 1e4), targets)
    assert torch.equal(far, m.upper[None])  # clipped to the hinge limits
    with pytest.raises(ValueError, match=r"JointActionCfg\.mode"):
        JointActionCfg(mode="velocity")


def test_hand_synergy_actions_close_each_hand_along_open_to_power():
    from omnigrasp.motion import GRASP_SYNERGIES, hand_dof_indices, mirror_angles, synergy_templates

    m = DeltaActionMap(SPEC, JointActionCfg(synergy_step=0.1), "cpu")
    assert m.num_actions == SPEC.dof_count + 2
    t = synergy_templates()
    closing = t[GRASP_SYNERGIES.index("power")] - t[GRASP_SYNERGIES.index("open")]
    a = torch.zeros(1, m.num_actions)
    a[0, SPEC.dof_count + 1] = 1.0  # the right hand's synergy alone
    out = m(a, torch.zeros(1, SPEC.dof_count))
    right, left = hand_dof_indices(SPEC, "R"), hand_dof_indices(SPEC, "L")
    expected = torch.clamp(0.1 * mirror_angles(closing), m.lower[right], m.upper[right])
    torch.testing.assert_close(out[0, right], expected)
    assert out[0, left].abs().max() == 0.0 and out[0, : right[0]].abs().max() == 0.0


def test_start_share_anneals_linearly():
    cfg = StartCfg(pregrasp_share=0.5, pregrasp_share_end=0.0, anneal_steps=100)
    assert [cfg.share_at(s) for s in (0, 50, 100, 500)] == pytest.approx([0.5, 0.25, 0.0, 0.0])
    assert StartCfg(pregrasp_share=0.3).share_at(10**6) == 0.3
    with pytest.raises(ValueError, match="pregrasp_share"):
        StartCfg(pregrasp_share=1.5)


@pytest.fixture(scope="module")
def reach_env():
    objects = [box_asset((0.06, 0.06, 0.06), name="cube")]
    return GraspEnv(GraspEnvCfg(num_envs=2, protocol="lift", start=StartCfg(pregrasp_share=1.0, retract_max=0.0)),
                    objects=objects)


def test_pregrasp_starts_put_the_hands_at_their_pregrasp_and_hold_it(reach_env):
    """Every drawn candidate is reachable; a pre-grasp start has the used hand bodies within 1 cm of the pre-grasp,
    and with zero (delta) actions the standing humanoid holds them there through the grasp phase."""
    env = reach_env
    env.reset_worlds(torch.ones(2, dtype=torch.bool))
    assert env.start_bank.valid.any() and bool(env.pregrasp_start.all())
    hands = env.scene.body_pos[:, env._slot_bodies]
    used = env.pregrasp_used

    def mean_distance():
        d = (env.scene.body_pos[:, env._slot_bodies] - env.pregrasp_pos).norm(dim=-1)
        return (d * used).sum(-1) / used.sum(-1)

    assert (mean_distance() < 0.01).all(), (hands - env.pregrasp_pos).norm(dim=-1)
    for _ in range(20):
        env.step(torch.zeros(2, env.num_actions))
    assert (mean_distance() < 0.04).all()
    assert (env.scene.body_pos[:, 0, 2] > 0.85).all()  # still standing


def test_the_timeline_is_checked_when_the_env_is_built():
    with pytest.raises(ValueError, match=r"after the reference starts moving"):
        GraspEnvCfg(reward=RewardCfg(grasp_time_s=1.5)).check_timeline()
    with pytest.raises(ValueError, match=r"after the table leaves"):
        GraspEnvCfg(trajectory=TrajectoryCfg(still_time_s=1.6)).check_timeline()
    with pytest.raises(ValueError, match=r"TrajectoryCfg\.fps = 60.0 Hz differs from the policy rate"):
        GraspEnvCfg(trajectory=TrajectoryCfg(fps=60.0)).check_timeline()
    GraspEnvCfg().check_timeline()  # λ 1.0 s < still 1.25 s < table 1.5 s
    assert math.isclose(GraspEnvCfg().reward.grasp_time_s, 1.0)


def test_pregrasp_starts_begin_half_a_second_before_the_grasp_phase_ends(reach_env):
    """StartCfg.pregrasp_lead_s (0.5 s, the authors' code's at most 0.5 s before contact): a pre-grasp start's clock
    begins at step 30 − 15 = 15, a plain start's at 0; the reference still holds the start pose there."""
    env = reach_env
    env.reset_worlds(torch.ones(2, dtype=torch.bool))
    assert env.pregrasp_start.all() and env.episode_length_buf.tolist() == [15, 15]
    plain = GraspEnv(GraspEnvCfg(num_envs=1, protocol="lift"), objects=[box_asset((0.06, 0.06, 0.06))])
    assert not plain.pregrasp_start.any() and plain.episode_length_buf.tolist() == [0]
    with pytest.raises(ValueError, match="pregrasp_lead_s"):
        StartCfg(pregrasp_lead_s=-1.0)


def test_reach_progress_starts_along_the_path_from_standing_to_the_pregrasp():
    """StartCfg.reach_progress (0, 1): each pre-grasp start is a grid point of the straight joint-space path from the
    relaxed pose to its reaching pose whose arms clear the table, the clock advanced in proportion (0 → step 0, 1 →
    step 15); the targets hold that pose."""
    cfg = GraspEnvCfg(num_envs=4, protocol="lift",
                      start=StartCfg(pregrasp_share=1.0, retract_max=0.0, reach_progress=(0.0, 1.0)))
    env = GraspEnv(cfg, objects=[box_asset((0.06, 0.06, 0.06), name="cube")])
    bank, plain = env.start_bank, env._plain_q
    assert bank.path_clear.shape[-1] == 21 and bank.path_clear[..., 0].all() and bank.path_clear[..., -1].all()
    seen = set()
    for _ in range(6):
        env.reset_worlds(torch.ones(4, dtype=torch.bool))
        o, cand = env.world_object, env.start_candidate
        reach = bank.reach_q[o, cand]
        q = env.scene.pd_targets
        # the start lies on the path: q = plain + f·(reach − plain) with one f per world
        d = reach - plain
        f = (q - plain).mul(d).sum(-1) / d.square().sum(-1)
        assert torch.allclose(q, plain + f[:, None] * d, atol=1e-5)
        assert ((f >= -1e-6) & (f <= 1 + 1e-6)).all()
        k = torch.round(f * 20).long()
        assert torch.allclose(f, k / 20.0, atol=1e-5) and bank.path_clear[o, cand, k].all()
        assert ((env.episode_length_buf - f * 15).abs() <= 0.5 + 1e-4).all()  # the clock: f of the 15 steps
        seen.update(k.tolist())
    assert len(seen) > 5  # spread over the path, not one point
    with pytest.raises(ValueError, match="reach_progress"):
        StartCfg(reach_progress=(0.8, 0.2))
