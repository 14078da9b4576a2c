"""Reward terms against values worked out by hand for crafted states."""

import math

import pytest
import torch

from omnigrasp.rl.grasp import (
    REWARD_TERMS,
    RewardCfg,
    approach_reward,
    grasp_reward,
    object_following_reward,
    paper_reward_cfg,
    power_penalty,
    pregrasp_distance,
    pregrasp_reward,
    pregrasp_used_mask,
    ref_impl_reward_cfg,
)
from omnigrasp.rotations import quat_from_yaw

T = torch.tensor
ID = [0.0, 0.0, 0.0, 1.0]


def yaw(a: float) -> list[float]:
    return quat_from_yaw(T(a)).tolist()


# Two hand bodies (H = 2). Pre-grasp at (0,0,1) and (0.1,0,1).
PRE_POS = T([[[0.0, 0.0, 1.0], [0.1, 0.0, 1.0]]])
PRE_ROT = T([[yaw(0.02), yaw(0.02)]])
# Far hands: distances 0.3 and 0.4 now, 0.5 and 0.45 one step ago.
FAR_NOW = T([[[0.3, 0.0, 1.0], [0.1, 0.4, 1.0]]])
FAR_PREV = T([[[0.5, 0.0, 1.0], [0.1, 0.45, 1.0]]])
# Close hands: 0.01 and 0.02 m off the pre-grasp, rotations identity (0.02 rad off).
CLOSE_NOW = T([[[0.01, 0.0, 1.0], [0.1, 0.02, 1.0]]])
BOTH = T([[True, True]])


def test_pregrasp_distance_and_approach():
    # d_t = (0.3 + 0.4) / 2 = 0.35
    assert pregrasp_distance(FAR_NOW, PRE_POS, BOTH).item() == pytest.approx(0.35, abs=1e-6)
    # progress per body: 0.5 − 0.3 = 0.2 and 0.45 − 0.4 = 0.05 → mean 0.125 (= d_{t−1} − d_t = 0.475 − 0.35)
    assert approach_reward(FAR_NOW, FAR_PREV, PRE_POS, BOTH).item() == pytest.approx(0.125, abs=1e-6)
    # ref impl: each body's progress clamped to [0, 0.1] first → (0.1 + 0.05) / 2 = 0.075
    assert approach_reward(FAR_NOW, FAR_PREV, PRE_POS, BOTH, clamp=(0.0, 0.1)).item() == pytest.approx(0.075, abs=1e-6)
    # moving away: progress −0.125; clamped → 0
    assert approach_reward(FAR_PREV, FAR_NOW, PRE_POS, BOTH).item() == pytest.approx(-0.125, abs=1e-6)
    assert approach_reward(FAR_PREV, FAR_NOW, PRE_POS, BOTH, clamp=(0.0, 0.1)).item() == pytest.approx(0.0, abs=1e-7)
    # only body 0 used: d = 0.3, progress 0.2
    only0 = T([[True, False]])
    assert pregrasp_distance(FAR_NOW, PRE_POS, only0).item() == pytest.approx(0.3, abs=1e-6)
    assert approach_reward(FAR_NOW, FAR_PREV, PRE_POS, only0).item() == pytest.approx(0.2, abs=1e-6)


def test_pregrasp_reward():
    rot = T([[ID, ID]])
    # reference form (the authors' code): mean over bodies of mean₃(Δ²) = (1e-4/3 + 4e-4/3) / 2 = 8.3333e-5
    # → e^{−100·8.3333e-5} = 0.99170129; θ² = 4e-4 → e^{−10·4e-4} = 0.99600799
    # 0.9·0.99170129 + 0.1·0.99600799 = 0.89253116 + 0.09960080 = 0.99213196
    r = pregrasp_reward(CLOSE_NOW, rot, PRE_POS, PRE_ROT, BOTH)
    assert r.item() == pytest.approx(0.99213196, abs=1e-6)
    # body 1 unused: mean₃(Δ²) = 1e-4/3 → e^{−0.0033333} = 0.99667222 → 0.89700500 + 0.09960080 = 0.99660579
    r = pregrasp_reward(CLOSE_NOW, rot, PRE_POS, PRE_ROT, T([[True, False]]))
    assert r.item() == pytest.approx(0.99660579, abs=1e-6)
    # 5 cm off along x on both bodies: 0.9·e^{−100·0.0025/3} = 0.9·0.92004441 = 0.82803997 (paper form: 0.9·e^{−5} = 0.00606415)
    off5 = PRE_POS + T([0.05, 0.0, 0.0])
    assert pregrasp_reward(off5, PRE_ROT, PRE_POS, PRE_ROT, BOTH).item() == pytest.approx(0.82803997 + 0.1, abs=1e-6)
    paper = paper_reward_cfg()
    assert pregrasp_reward(off5, PRE_ROT, PRE_POS, PRE_ROT, BOTH, cfg=paper).item() == pytest.approx(0.00606415 + 0.1, abs=1e-6)
    # paper form on the close hands: d = (0.01 + 0.02) / 2 = 0.015 → e^{−1.5} = 0.22313016; θ̄ = 0.02 rad → e^{−2} = 0.13533528
    # 0.9·0.22313016 + 0.1·0.13533528 = 0.20081715 + 0.01353353 = 0.21435068
    assert pregrasp_reward(CLOSE_NOW, rot, PRE_POS, PRE_ROT, BOTH, cfg=paper).item() == pytest.approx(0.21435068, abs=1e-6)
    # body 1 unused: d = 0.01 → e^{−1} = 0.36787944 → 0.33109150 + 0.01353353 = 0.34462503
    r = pregrasp_reward(CLOSE_NOW, rot, PRE_POS, PRE_ROT, T([[True, False]]), cfg=paper)
    assert r.item() == pytest.approx(0.34462503, abs=1e-6)
    # exact pre-grasp: 0.9 + 0.1 = 1; no used body: no guidance (0)
    for cfg in (None, paper):
        assert pregrasp_reward(PRE_POS, PRE_ROT, PRE_POS, PRE_ROT, BOTH, cfg=cfg).item() == pytest.approx(1.0, abs=1e-6)
        assert pregrasp_reward(PRE_POS, PRE_ROT, PRE_POS, PRE_ROT, T([[False, False]]), cfg=cfg).item() == 0.0
        # q and −q are the same rotation: distance 0
        assert pregrasp_reward(PRE_POS, -PRE_ROT, PRE_POS, PRE_ROT, BOTH, cfg=cfg).item() == pytest.approx(1.0, abs=1e-6)


def test_pregrasp_used_mask():
    # object reference at the origin-ish: body 0 at 0.05 m (used), body 1 at 0.25 m (not), body 2 at 0.5 m
    pre = T([[[0.05, 0.0, 0.0], [0.25, 0.0, 0.0], [0.5, 0.0, 0.0]]])
    obj = T([[0.0, 0.0, 0.0]])
    assert pregrasp_used_mask(pre, obj).tolist() == [[True, False, False]]
    # per hand: bodies 0, 1 are the left hand (one of them close → both used), body 2 the right hand
    assert pregrasp_used_mask(pre, obj, hand_of_body=[0, 0, 1]).tolist() == [[True, True, False]]
    index = torch.tensor([0, 0, 1])  # the device-side form a step loop passes
    assert pregrasp_used_mask(pre, obj, hand_of_body=index).tolist() == [[True, True, False]]
    with pytest.raises(ValueError, match="expected one per hand body"):
        pregrasp_used_mask(pre, obj, hand_of_body=torch.tensor([0, 1]))
    with pytest.raises(ValueError, match="outside"):
        pregrasp_used_mask(pre, obj, hand_of_body=[0, 0, 3])
    assert pregrasp_used_mask(pre, obj, radius=0.6).tolist() == [[True, True, True]]


def object_state():
    """Object 1 cm off the reference, 0.01 rad off in yaw, 0.1 m/s and 0.2 rad/s off."""
    ref_pos, ref_rot = T([[0.5, 0.0, 1.0]]), T([ID])
    ref_v, ref_w = T([[0.3, 0.0, 0.0]]), T([[0.0, 0.0, 0.1]])
    obj_pos, obj_rot = T([[0.51, 0.0, 1.0]]), T([yaw(0.01)])
    obj_v, obj_w = T([[0.4, 0.0, 0.0]]), T([[0.0, 0.2, 0.1]])
    return obj_pos, obj_rot, obj_v, obj_w, ref_pos, ref_rot, ref_v, ref_w


def far_object_state():
    """Object 7.5 cm off the reference, 0.5 rad off in yaw, 1 m/s and 2 rad/s off."""
    ref_pos, ref_rot = T([[0.5, 0.0, 1.0]]), T([ID])
    ref_v, ref_w = T([[0.0, 0.0, 0.0]]), T([[0.0, 0.0, 0.0]])
    obj_pos, obj_rot = T([[0.575, 0.0, 1.0]]), T([yaw(0.5)])
    obj_v, obj_w = T([[0.0, 1.0, 0.0]]), T([[0.0, 0.0, 2.0]])
    return obj_pos, obj_rot, obj_v, obj_w, ref_pos, ref_rot, ref_v, ref_w


def test_object_following_reward():
    s = object_state()
    # reference form: e^{−100·1e-4/3} = 0.99667222, e^{−10·0.01²} = 0.99900050, e^{−0.1·0.01/3} = 0.99966672,
    # e^{−0.1·0.04/3} = 0.99866756: 0.49833611 + 0.29970015 + 0.04998334 + 0.04993338 + 0.1 = 0.99795297
    assert object_following_reward(*s, T([True])).item() == pytest.approx(0.99795297, abs=1e-6)
    # 7.5 cm / 0.5 rad / 1 m/s / 2 rad/s off: e^{−100·0.005625/3} = 0.82902912, e^{−10·0.25} = 0.08208500,
    # e^{−0.1/3} = 0.96721610, e^{−0.4/3} = 0.87517332: 0.41451456 + 0.02462550 + 0.04836081 + 0.04375867 + 0.1 = 0.63125953
    assert object_following_reward(*far_object_state(), T([True])).item() == pytest.approx(0.63125953, abs=1e-6)
    # paper form: e^{−100·0.01} = 0.36787944, e^{−100·0.01} = 0.36787944, e^{−5·0.1} = 0.60653066, e^{−5·0.2} = 0.36787944
    # 0.5·0.36787944 + 0.3·0.36787944 + 0.05·0.60653066 + 0.05·0.36787944 + 0.1
    # = 0.18393972 + 0.11036383 + 0.03032653 + 0.01839397 + 0.1 = 0.44302405
    paper = paper_reward_cfg()
    assert object_following_reward(*s, T([True]), cfg=paper).item() == pytest.approx(0.44302405, abs=1e-6)
    for cfg in (None, paper):
        # no hand contact: 0
        assert object_following_reward(*s, T([False]), cfg=cfg).item() == 0.0
        # perfect tracking with contact: 0.5 + 0.3 + 0.05 + 0.05 + 0.1 = 1.0
        ref = s[4:]
        assert object_following_reward(*ref, *ref, T([True]), cfg=cfg).item() == pytest.approx(1.0, abs=1e-6)


def test_power_penalty():
    # |1·2| + |−2·1| + |3·−1| = 7 → −0.0005·7 = −0.0035; second world −0.0005·(1000·10) = −5 → clamped to −1
    tau = T([[1.0, -2.0, 3.0], [1000.0, 0.0, 0.0]])
    qd = T([[2.0, 1.0, -1.0], [10.0, 5.0, 5.0]])
    assert power_penalty(tau, qd).tolist() == pytest.approx([-0.0035, -1.0], abs=1e-7)
    assert power_penalty(tau, qd, coef=0.001, limit=2.0).tolist() == pytest.approx([-0.007, -2.0], abs=1e-7)


def batch(*rows):
    return torch.cat(rows, dim=0)


def test_grasp_reward_stepwise_switch():
    """Four worlds: approach (step 10, far), pre-grasp (step 10, close), following at step 45 = λ with
    contact, following at step 60 without contact."""
    s = object_state()
    obj = [batch(x, x, x, x) for x in s]
    rot = T([[ID, ID]])
    tau = T([[1.0, -2.0, 3.0]]).expand(4, 3)
    qd = T([[2.0, 1.0, -1.0]]).expand(4, 3)
    args = {
        "step": T([10, 10, 45, 60]),
        "hand_pos": batch(FAR_NOW, CLOSE_NOW, CLOSE_NOW, FAR_NOW),
        "hand_pos_prev": batch(FAR_PREV, CLOSE_NOW, CLOSE_NOW, FAR_PREV),
        "hand_rot": batch(rot, rot, rot, rot),
        "pregrasp_pos": PRE_POS.expand(4, 2, 3),
        "pregrasp_rot": PRE_ROT.expand(4, 2, 4),
        "pregrasp_used": BOTH.expand(4, 2),
        "obj_pos": obj[0],
        "obj_rot": obj[1],
        "obj_lin_vel": obj[2],
        "obj_ang_vel": obj[3],
        "ref_pos": obj[4],
        "ref_rot": obj[5],
        "ref_lin_vel": obj[6],
        "ref_ang_vel": obj[7],
        "contact": T([True, True, True, False]),
        "torques": tau,
        "joint_vel": qd,
    }
    r = grasp_reward(**args, cfg=paper_reward_cfg())  # paper: λ = 1.5 s = step 45, no power penalty
    assert tuple(r.terms) == REWARD_TERMS
    assert r.phase.tolist() == [0, 1, 2, 2]
    expected = {
        # world 0: approach progress 0.125 (see test_pregrasp_distance_and_approach)
        "approach": [0.125, 0.0, 0.0, 0.0],
        # world 1: 0.9·e^{−1.5} = 0.20081715, 0.1·e^{−2} = 0.01353353
        "pregrasp_pos": [0.0, 0.20081715, 0.0, 0.0],
        "pregrasp_rot": [0.0, 0.01353353, 0.0, 0.0],
        # world 2: the terms of test_object_following_reward; world 3 has no contact → 0
        "object_pos": [0.0, 0.0, 0.18393972, 0.0],
        "object_rot": [0.0, 0.0, 0.11036383, 0.0],
        "object_vel": [0.0, 0.0, 0.03032653, 0.0],
        "object_ang_vel": [0.0, 0.0, 0.01839397, 0.0],
        "contact": [0.0, 0.0, 0.1, 0.0],
        "power": [0.0, 0.0, 0.0, 0.0],
    }
    for name, values in expected.items():
        assert r.terms[name].tolist() == pytest.approx(values, abs=1e-6), name
    assert r.total.tolist() == pytest.approx([0.125, 0.21435068, 0.44302405, 0.0], abs=1e-6)

    # the default (the authors' code): λ = 1 s (step 30), progress clamped to [0, 0.1] → (0.1 + 0.05) / 2 = 0.075,
    # squared errors (the values of test_pregrasp_reward and test_object_following_reward)
    r = grasp_reward(**args)
    assert r.phase.tolist() == [0, 1, 2, 2]
    assert r.total.tolist() == pytest.approx([0.075, 0.99213196, 0.99795297, 0.0], abs=1e-6)
    # with the authors' power penalty, −0.0035 in every phase
    r = grasp_reward(**args, cfg=ref_impl_reward_cfg())
    assert r.terms["power"].tolist() == pytest.approx([-0.0035] * 4, abs=1e-7)
    assert r.total.tolist() == pytest.approx([0.0715, 0.98863196, 0.99445297, -0.0035], abs=1e-6)
    # step 29 is still before the default λ; step 30 is not
    r = grasp_reward(**{**args, "step": T([29, 29, 30, 30])})
    assert r.phase.tolist() == [0, 1, 2, 2]
    # the paper's λ: step 44 is still grasping
    r = grasp_reward(**{**args, "step": T([44, 44, 44, 44])}, cfg=paper_reward_cfg())
    assert r.phase.tolist() == [0, 1, 1, 0]


def test_grasp_reward_checks_inputs():
    s = object_state()
    common = {
        "step": T([0]),
        "hand_pos": FAR_NOW,
        "hand_pos_prev": FAR_PREV,
        "hand_rot": T([[ID, ID]]),
        "pregrasp_pos": PRE_POS,
        "pregrasp_rot": PRE_ROT,
        "pregrasp_used": BOTH,
        **dict(
            zip(
                [
                    "obj_pos",
                    "obj_rot",
                    "obj_lin_vel",
                    "obj_ang_vel",
                    "ref_pos",
                    "ref_rot",
                    "ref_lin_vel",
                    "ref_ang_vel",
                ],
                s,
            )
        ),
        "contact": T([True]),
    }
    with pytest.raises(ValueError, match=r"power_coef is nonzero"):
        grasp_reward(**common, cfg=RewardCfg(power_coef=0.001))
    with pytest.raises(ValueError, match=r"pregrasp_used has shape \(1, 3\), expected \(1, 2\)"):
        grasp_reward(**{**common, "pregrasp_used": T([[True, True, True]])})
    assert RewardCfg().grasp_step(1 / 30) == 30 and paper_reward_cfg().grasp_step(1 / 30) == 45
    assert math.isclose(RewardCfg().weight("pregrasp_pos") + RewardCfg().weight("pregrasp_rot"), 1.0)
    with pytest.raises(ValueError, match=r"RewardCfg\.form must be one of"):
        RewardCfg(form="l2")
    with pytest.raises(ValueError, match="approach_clamp"):
        RewardCfg(approach_clamp=(0.1, 0.0))
