"""Episode metrics against values worked out by hand on 10-frame synthetic episodes."""

import math

import pytest
import torch

from omnigrasp.rl import METRIC_NAMES, EpisodeMetrics, MetricsAggregator, MetricsCfg, aggregate_by_object
from omnigrasp.rotations import quat_from_yaw

NAN = float("nan")
# following phase from step 2 (steps 0, 1 only feed the velocity / acceleration history); "held" = 3 steps
CFG = MetricsCfg(start_time_s=2 / 30, grasp_hold_s=3 / 30)

# world 0 moves along x away from a still reference at (0, 0, 1) [m]
X0 = [0.0, 0.01, 0.02, 0.05, 0.10, 0.13, 0.20, 0.10, 0.05, 0.0]
YAW0 = [0.0, 0.0, 0.1, 0.1, 0.2, 0.2, 0.0, 0.0, 0.4, 0.4]
C0 = [False, False, True, True, True, False, True, True, True, True]
# world 1: x error only (the reference rises with the object), strays 0.3 m at step 3
X1 = [0.0, 0.0, 0.1, 0.3, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0]
Z1 = [1.0, 1.0, 1.0, 1.01, 1.02, 1.04, 1.05, 1.05, 1.05, 1.05]
C1 = [True, True, False, True, False, True, True, False, True, False]


def frame(t: int):
    """Object and reference of the three worlds at step t (world 2 is never active)."""
    obj_pos = torch.tensor([[X0[t], 0.0, 1.0], [X1[t], 0.0, Z1[t]], [5.0, 5.0, 5.0]])
    ref_pos = torch.tensor([[0.0, 0.0, 1.0], [0.0, 0.0, Z1[t]], [0.0, 0.0, 0.0]])
    obj_rot = torch.stack(
        [quat_from_yaw(torch.tensor(YAW0[t])), quat_from_yaw(torch.tensor(0.0)), quat_from_yaw(torch.tensor(1.0))]
    )
    ref_rot = quat_from_yaw(torch.zeros(3))
    contact = torch.tensor([C0[t], C1[t], True])
    return {"obj_pos": obj_pos, "obj_rot": obj_rot, "ref_pos": ref_pos, "ref_rot": ref_rot, "contact": contact}


def run_episode(m: EpisodeMetrics, steps: int = 10) -> None:
    for t in range(steps):
        m.update(**frame(t), step=torch.full((3,), t), active=torch.tensor([True, True, False]))


def test_episode_metrics_by_hand():
    m = EpisodeMetrics(3, cfg=CFG)
    run_episode(m)
    out = m.finish(torch.tensor([True, True, True]))
    assert tuple(out) == METRIC_NAMES
    # world 0, following steps 2..9 (8 steps):
    #   errors |x| = .02 .05 .10 .13 .20 .10 .05 0 → E_pos = 0.65 / 8 = 81.25 mm; max 0.20 ≤ 0.25 → Succ_traj
    #   < 0.12 m at 6 of 8 steps → TTR 0.75
    #   E_rot = (.1 + .1 + .2 + .2 + 0 + 0 + .4 + .4) / 8 = 0.175 rad
    #   v_t = x_t − x_{t−1}: .01 .03 .05 .03 .07 −.10 −.05 −.05 → Σ|v| = 0.39 → 48.75 mm/frame
    #   a_t = x_t − 2x_{t−1} + x_{t−2}: 0 .02 .02 −.02 .04 −.17 .05 0 → Σ|a| = 0.32 → 40 mm/frame²
    #   contact at steps 2, 3, 4 → 3 consecutive steps → Succ_grasp ("held")
    # world 1: errors .1 .3 .1 0 0 0 0 0 → E_pos 0.5 / 8 = 62.5 mm; max 0.3 > 0.25 → no Succ_traj; TTR 7/8
    #   v: .1 .2 −.2 −.1 0 0 0 0 → 0.6 / 8 = 75 mm/frame; a: .1 .1 −.4 .1 .1 0 0 0 → 0.8 / 8 = 100 mm/frame²
    #   contact runs in 2..9: F T F T T F T F → longest 2 < 3 → no Succ_grasp; E_rot 0
    # world 2: never active → no following steps: no success, errors NaN
    expected = {
        "succ_grasp": [1.0, 0.0, 0.0],
        "succ_traj": [1.0, 0.0, 0.0],
        "ttr": [0.75, 0.875, NAN],
        "e_pos": [81.25, 62.5, NAN],
        "e_rot": [0.175, 0.0, NAN],
        "e_acc": [40.0, 100.0, NAN],
        "e_vel": [48.75, 75.0, NAN],
        "steps": [8.0, 8.0, 0.0],
    }
    for name, values in expected.items():
        assert out[name].tolist() == pytest.approx(values, rel=1e-5, abs=1e-4, nan_ok=True), name


def test_grasp_criterion_lifted():
    # ref impl: contact and > 3 cm above the start height (1.0 m, the first update's)
    # world 0 stays at 1.0 m → no; world 1 reaches 1.04 m at step 5 with contact → yes
    m = EpisodeMetrics(3, cfg=MetricsCfg(start_time_s=2 / 30, grasp_criterion="lifted"))
    run_episode(m)
    assert m.finish(torch.tensor([True, True, True]))["succ_grasp"].tolist() == [0.0, 1.0, 0.0]
    # world 1 is only 2 cm up with contact before step 5
    m = EpisodeMetrics(3, cfg=MetricsCfg(start_time_s=2 / 30, grasp_criterion="lifted"))
    run_episode(m, steps=5)
    assert m.finish(torch.tensor([True, True, True]))["succ_grasp"].tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="grasp_criterion"):
        EpisodeMetrics(1, cfg=MetricsCfg(grasp_criterion="maybe"))


def test_finish_reports_only_done_worlds_and_clears_them():
    m = EpisodeMetrics(3, cfg=CFG)
    run_episode(m)
    out = m.finish(torch.tensor([0]))  # indices work as well as masks
    assert out["e_pos"][0].item() == pytest.approx(81.25, rel=1e-5)
    assert all(math.isnan(out[name][1].item()) for name in METRIC_NAMES)  # world 1 not done: NaN row
    # world 1 kept its sums; world 0 starts afresh: a second episode of the first 5 steps
    for t in range(5):
        m.update(**frame(t), step=torch.full((3,), t), active=torch.tensor([True, False, False]))
    out = m.finish(torch.tensor([True, True, False]))
    # world 0: steps 2..4, errors .02 .05 .10 → 170/3 mm; v .01 .03 .05 → 30 mm/frame; a 0 .02 .02 → 40/3
    assert out["e_pos"][0].item() == pytest.approx(170 / 3, rel=1e-5)
    assert out["e_vel"][0].item() == pytest.approx(30.0, rel=1e-5)
    assert out["e_acc"][0].item() == pytest.approx(40 / 3, rel=1e-5)
    assert out["steps"][0].item() == 3.0
    assert out["e_pos"][1].item() == pytest.approx(62.5, rel=1e-5)
    # an early-terminated episode (completed False) fails Succ_traj even within 0.25 m
    m = EpisodeMetrics(3, cfg=CFG)
    run_episode(m)
    out = m.finish(torch.tensor([True, True, True]), completed=torch.tensor([False, True, True]))
    assert out["succ_traj"].tolist() == [0.0, 0.0, 0.0]


def test_default_phase_starts_at_lambda():
    cfg = MetricsCfg()
    assert cfg.start_frame == 45 and cfg.hold_frames == 15
    m = EpisodeMetrics(3, cfg=cfg)
    run_episode(m)  # steps 0..9 all before λ = 1.5 s: nothing scored
    assert m.finish(torch.tensor([True, True, True]))["steps"].tolist() == [0.0, 0.0, 0.0]


def test_aggregation_per_object():
    # five episodes of objects 0, 0, 1, 1, 1
    metrics = {
        "succ_grasp": torch.tensor([1.0, 1.0, 1.0, 0.0, 1.0]),
        "succ_traj": torch.tensor([1.0, 0.0, 1.0, 1.0, 0.0]),
        "ttr": torch.tensor([0.5, 0.9, 1.0, 0.8, 0.2]),
        "e_pos": torch.tensor([10.0, 50.0, 20.0, 40.0, 99.0]),
        "e_rot": torch.tensor([0.1, 0.2, 0.3, 0.5, 0.9]),
        "e_acc": torch.tensor([1.0, 2.0, NAN, 3.0, 4.0]),
        "e_vel": torch.tensor([2.0, 2.0, 2.0, 2.0, 2.0]),
        "steps": torch.tensor([855.0, 100.0, 855.0, 855.0, 300.0]),
    }
    ids = torch.tensor([0, 0, 1, 1, 1])
    s = aggregate_by_object(metrics, ids, 2)
    po = s.per_object
    # Succ_traj over all episodes: object 0: (1 + 0)/2 = 0.5 ± 0.5; object 1: 2/3 ± sqrt(2/9) = 0.4714
    assert po["succ_traj"].mean.tolist() == pytest.approx([0.5, 2 / 3])
    assert po["succ_traj"].std.tolist() == pytest.approx([0.5, math.sqrt(2 / 9)])
    assert po["succ_grasp"].mean.tolist() == pytest.approx([1.0, 2 / 3])
    # TTR and errors over Succ_traj episodes only: object 0 → episode 0; object 1 → episodes 2, 3
    assert po["ttr"].mean.tolist() == pytest.approx([0.5, 0.9]) and po["ttr"].std.tolist() == pytest.approx([0.0, 0.1])
    assert po["ttr"].count.tolist() == [1, 2]
    assert po["e_pos"].mean.tolist() == pytest.approx([10.0, 30.0]) and po["e_pos"].std.tolist() == pytest.approx(
        [0.0, 10.0]
    )
    # NaN skipped: object 1's successful episodes have e_acc NaN and 3 → 3
    assert po["e_acc"].mean.tolist() == pytest.approx([1.0, 3.0]) and po["e_acc"].count.tolist() == [1, 1]
    # overall: Succ_traj 3/5; TTR over the three successes (0.5 + 1.0 + 0.8)/3 = 0.7667
    assert s.overall["succ_traj"].mean.item() == pytest.approx(0.6)
    assert s.overall["ttr"].mean.item() == pytest.approx(2.3 / 3)
    # errors over all episodes: object 1 e_pos (20 + 40 + 99)/3 = 53
    s = aggregate_by_object(metrics, ids, 2, errors_over="all")
    assert s.per_object["e_pos"].mean.tolist() == pytest.approx([30.0, 53.0])
    assert s.per_object["ttr"].mean.tolist() == pytest.approx([0.5, 0.9])  # TTR still over successes


def test_aggregator_takes_finish_output_with_done_mask():
    m = EpisodeMetrics(3, cfg=CFG)
    agg = MetricsAggregator(4)
    run_episode(m)
    done = torch.tensor([True, True, False])
    agg.add(m.finish(done), done, torch.tensor([3, 3, 0]))
    s = agg.summary()
    # object 3: worlds 0 (Succ_traj) and 1 (not) → 0.5; E_pos only world 0 → 81.25 mm; object 0: nothing yet
    assert s.per_object["succ_traj"].mean[3].item() == pytest.approx(0.5)
    assert s.per_object["e_pos"].mean[3].item() == pytest.approx(81.25, rel=1e-5)
    assert s.per_object["succ_traj"].count.tolist() == [0, 0, 0, 2]
    assert math.isnan(s.per_object["succ_traj"].mean[0].item())
