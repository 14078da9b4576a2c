"""The batched scene: PD tracking, standing, per-world isolation, resets and buffer overflow."""

import math

import numpy as np
import pytest
import torch

from omnigrasp.sim import ContactBufferOverflow, Scene, SceneCfg

POLICY_HZ = 30


@pytest.fixture(scope="module")
def scene2():
    return Scene(SceneCfg(num_worlds=2, health_check_interval=0))


def test_views_and_layout(scene2):
    s = scene2
    assert s.body_pos.shape == (2, 52, 3) and s.body_rot.shape == (2, 52, 4)
    assert s.body_lin_vel.shape == (2, 52, 3) and s.body_ang_vel.shape == (2, 52, 3)
    assert s.joint_q.shape == (2, 153) and s.joint_qd.shape == (2, 153)
    assert s.object_pose.shape == (2, 7) and s.object_vel.shape == (2, 6)
    # zero-copy: the views alias Newton's arrays
    assert s.joint_q_all.data_ptr() == s.state_0.joint_q.ptr
    assert s.body_pos[0, 0, 2].item() == pytest.approx(0.95, abs=1e-6)
    # the object rests on the table top (0.76 m) with its 3 cm half-height
    assert s.object_pose[0, 2].item() == pytest.approx(0.76 + 0.03, abs=1e-6)


def test_standing_isolation_and_reset(scene2):
    s = scene2
    s.reset_worlds(torch.ones(2, dtype=torch.bool))
    start_height = s.body_pos[:, 0, 2].clone()
    targets = torch.zeros(2, 153)
    # world 0 gets a different elbow target; world 1 stays at rest
    elbow = 3 * (s.spec.body_index("L_Elbow") - 1) + 2
    targets[0, elbow] = 1.0
    for _ in range(POLICY_HZ // 2):  # 0.5 s
        s.step(targets)
    assert torch.isfinite(s.joint_q_all).all()
    # standing under PD: pelvis within 0.2 m of its start height
    assert (s.body_pos[:, 0, 2] - start_height).abs().max().item() < 0.2
    assert s.joint_q[0, elbow].item() > 0.5  # world 0 bent its elbow
    assert abs(s.joint_q[1, elbow].item()) < 0.05  # world 1 did not

    # world 1 on its own, to compare against: reset world 1 only and check world 0 is untouched
    before_q = s.joint_q_all[0].clone()
    before_body = s.body_q[0].clone()
    before_qd = s.joint_qd_all[0].clone()
    s.reset_worlds([1])
    assert torch.equal(s.joint_q_all[0], before_q)
    assert torch.equal(s.joint_qd_all[0], before_qd)
    assert torch.equal(s.body_q[0], before_body)
    assert s.body_pos[1, 0, 2].item() == pytest.approx(0.95, abs=1e-6)  # world 1 back at its start


def test_reset_to_given_state(scene2):
    s = scene2
    q = s.default_joint_q.clone()
    q[1, 2] = 1.2  # world 1's pelvis 1.2 m up
    s.reset_worlds([1], joint_q=q)
    assert s.body_pos[1, 0, 2].item() == pytest.approx(1.2, abs=1e-6)


def test_pd_step_is_tracked_with_root_held():
    s = Scene(SceneCfg(num_worlds=1, fixed_root=True, health_check_interval=0))
    targets = torch.zeros(1, 153)
    dof = 3 * (s.spec.body_index("R_Elbow") - 1) + 1  # elbow flexion about y
    step = 0.6  # rad
    targets[0, dof] = step
    errors = []
    for _ in range(POLICY_HZ // 2):
        s.step(targets)
        errors.append(abs(s.joint_q[0, dof].item() - step))
    assert errors[0] > math.radians(5)  # it started far from the target ...
    assert errors[-1] < math.radians(3)  # ... and tracks it within a few degrees after 0.5 s


def test_undersized_buffer_is_reported():
    s = Scene(SceneCfg(num_worlds=1, njmax=24, health_check_interval=0))
    for _ in range(2):
        s.step(torch.zeros(1, 153))
    with pytest.raises(ContactBufferOverflow, match="njmax"):
        s.check_health()


def test_iteration_limit_is_counted_not_raised():
    """A solver stopped at its iteration limit is a less accurate step, not a lost contact: counted, no error
    (at 4096 GPU worlds 15 worlds hit the limit of 10 within 60 steps; treating it as an overflow stopped the
    env benchmark)."""
    s = Scene(SceneCfg(num_worlds=1, iterations=1, ls_iterations=1, health_check_interval=0))
    for _ in range(3):
        s.step(torch.zeros(1, 153))
    report = s.check_health()
    assert report["iteration_limit_worlds"] == 1
    assert report["overflow_worlds"] == 0


def test_nonfinite_world_is_reset_and_counted(scene2):
    s = scene2
    s.reset_worlds(torch.ones(2, dtype=torch.bool))
    s.check_health()
    q = s.joint_q_all.clone()
    q[0, 10] = float("nan")
    s.reset_worlds([0], joint_q=q)
    s.step(torch.zeros(2, 153))
    assert torch.isfinite(s.joint_q_all).all()
    report = s.check_health()
    assert report["nonfinite_resets"] == 1


def test_gather_factorisation_is_the_default_where_the_model_allows_it(monkeypatch):
    """The default scene factorises with the gather kernels; a sparse layout the gather cannot defer keeps
    MuJoCo-Warp's path, with a warning that names the switch."""
    from omnigrasp.sim import mjwarp_patch

    default = Scene(SceneCfg(num_worlds=1, health_check_interval=0))
    assert default.gather_factorisation and default.summary()["gather_factorisation"]
    monkeypatch.setattr(mjwarp_patch, "build_plan", lambda *a, **k: None)
    with pytest.warns(UserWarning, match="gather_factorisation=False"):
        refused = Scene(SceneCfg(num_worlds=1, health_check_interval=0))
    assert not refused.gather_factorisation and id(refused.solver.mjw_model) not in mjwarp_patch._PLANS


def test_gather_plan_refuses_a_layout_it_cannot_defer():
    """If a later level reads an entry that an earlier one scaled, deferring the scaling would change the factor:
    build_plan returns None and the model keeps MuJoCo-Warp's factorisation."""
    from omnigrasp.sim.mjwarp_patch import build_plan

    # a 3-DoF chain 0 <- 1 <- 2 in MuJoCo's layout: row r holds columns 0..r
    rowadr, rownnz = np.array([0, 1, 3]), np.array([1, 2, 3])
    good = [np.array([[0, 1, 1], [0, 2, 3]]), np.array([[1, 2, 4]])]  # levels by depth of i, as MuJoCo-Warp
    assert build_plan(good, rowadr, rownnz, "cpu") is not None
    # factorised deepest level first: (1, 2, 4) scales position 1 of row 2, then (1, 2, 3) reads positions 0-1
    bad = [np.array([[1, 2, 3]]), np.array([[1, 2, 4]])]
    assert build_plan(bad, rowadr, rownnz, "cpu") is None


def test_effort_limit_keeps_random_actions_from_throwing_the_humanoid(unlimited_humanoid_table):
    """Random joint actions (σ 0.36 through the PD action map; world 5 of the 8-world stability sweep, seed 1) at
    the default 120 Hz: with the table's 500 N·m torque limit the pelvis stays near its standing height; with
    unlimited torques the same targets throw it 2.5 m up (into the spin of the recorded state below)."""
    from omnigrasp.rl import PDActionMap

    top = {}
    for name, path in (("limited", None), ("unlimited", str(unlimited_humanoid_table))):
        s = Scene(SceneCfg(num_worlds=1, humanoid_path=path, health_check_interval=0))
        assert (s.spec.effort_limit is None) == (name == "unlimited")
        action_map = PDActionMap(s.spec.dof_limits(), "cpu")
        g = torch.Generator().manual_seed(1)
        top[name] = 0.0
        for _ in range(25):
            s.step(action_map(torch.randn(8, 153, generator=g)[5:6] * 0.36))
            top[name] = max(top[name], s.body_pos[0, 0, 2].item())
    assert top["limited"] < 1.2 and top["unlimited"] > 2.0, top


@pytest.mark.parametrize(
    ("integrator", "substeps", "stable"),
    [(None, None, False), ("implicit", 2, True), ("implicitfast", 4, True)],
    ids=["default-120Hz", "implicit-120Hz", "implicitfast-240Hz"],
)
def test_spun_up_humanoid_needs_240Hz_or_the_implicit_integrator(integrator, substeps, stable):
    """A recorded state of random joint actions with unlimited PD torques (σ 0.36): the humanoid airborne, its
    root spinning at ~40 rad/s, then 14 policy steps of the same PD targets. implicit at 120 Hz and implicitfast
    at 240 Hz keep every velocity physical; the default, implicitfast at 120 Hz, blows up from this state even
    with the table's torque limit. The limit keeps the humanoid out of it
    (test_effort_limit_keeps_random_actions_from_throwing_the_humanoid)."""
    from pathlib import Path

    import numpy as np

    from omnigrasp.objects import load_objects

    rec = np.load(Path(__file__).parent / "data" / "spin_up_replay.npz")
    obj = load_objects("procedural", "train", families=["sphere"], limit=1, workers=1)
    assert obj[0].name == "sphere_000"  # the object of the recorded world
    cfg = SceneCfg(num_worlds=1, health_check_interval=0)  # None: the default's integrator and step
    cfg.integrator = integrator or cfg.integrator
    cfg.substeps = substeps or cfg.substeps
    s = Scene(cfg, objects=obj)
    s.reset_worlds([0], joint_q=torch.from_numpy(rec["joint_q"])[None], joint_qd=torch.from_numpy(rec["joint_qd"])[None])
    peak = 0.0
    for targets in rec["targets"]:
        s.step(torch.from_numpy(targets)[None])
        peak = max(peak, s.joint_qd_all.abs().max().item())
    if stable:
        assert peak < 100.0 and s.check_health()["nonfinite_resets"] == 0
    else:
        assert peak > 1.0e3


def test_solver_probe_applies_its_limit_and_restores_the_scene():
    """``benchmarks/solver_iterations.py`` solves one step under other iteration limits: the limit takes effect, a
    repeated solve gives the same bits, and the scene then steps on exactly as an unprobed twin does."""
    from benchmarks.solver_iterations import OneStepProbe

    cfg = SceneCfg(num_worlds=1, health_check_interval=0)
    probed, twin = Scene(cfg), Scene(cfg)
    targets = torch.zeros(1, 153)
    targets[0, 3 * (probed.spec.body_index("L_Elbow") - 1) + 2] = 1.0
    for s in (probed, twin):
        s.step(targets)
    probe = OneStepProbe(probed)
    converged, iterations = probe(100, 50)
    again, _ = probe(100, 50)
    one, one_iterations = probe(1, 1)
    assert np.array_equal(converged, again)
    assert iterations[0] > 1 and one_iterations[0] == 1
    assert not np.allclose(one, converged)
    assert (probed.cfg.iterations, probed.cfg.ls_iterations) == (probe.opt.iterations, probe.opt.ls_iterations)
    for s in (probed, twin):
        s.step(targets)
    assert torch.equal(probed.joint_q_all, twin.joint_q_all)
    assert torch.equal(probed.joint_qd_all, twin.joint_qd_all)


def test_the_mujoco_warp_patch_checks_the_version_it_was_written_for(monkeypatch):
    """Under another mujoco-warp the gather factorisation patches nothing: the scene keeps MuJoCo-Warp's path and
    one warning says why and what to do."""
    from omnigrasp.sim import mjwarp_patch

    monkeypatch.setattr(mjwarp_patch, "mujoco_warp_version", lambda: "9.9.9")
    with pytest.warns(UserWarning, match=r"mujoco-warp 3\.17\.0, but 9\.9\.9 is installed") as seen:
        s = Scene(SceneCfg(num_worlds=1, health_check_interval=0))
    assert not s.gather_factorisation and id(s.solver.mjw_model) not in mjwarp_patch._PLANS
    assert len([w for w in seen if "gather" in str(w.message)]) == 1
