"""The humanoid table, its Newton build and its MJCF export."""

import math

import mujoco
import newton
import numpy as np
import pytest

from omnigrasp.sim import HumanoidSpecError, add_humanoid, load_humanoid_spec, write_humanoid_mjcf


@pytest.fixture(scope="module")
def spec():
    return load_humanoid_spec()


def test_counts_and_mass(spec):
    assert spec.body_count == 52
    assert spec.joint_count == 51
    assert spec.dof_count == 153
    # the table's reference masses sum to 73.568 kg; densities x volumes must reproduce it
    assert abs(spec.total_mass - 73.6) < 1.0
    for body in spec.bodies:
        assert body.mass == pytest.approx(body.ref_mass, rel=0.02, abs=1e-3), body.name


def test_groups(spec):
    g = spec.groups()
    assert len(g["body_joints"]["bodies"]) == 21  # SMPL-X: 21 body joints
    assert len(g["left_hand"]["bodies"]) == 15 and len(g["right_hand"]["bodies"]) == 15
    assert len(g["fingertips"]["bodies"]) == 10
    assert [spec.body_names[i] for i in g["wrists"]["bodies"]] == ["L_Wrist", "R_Wrist"]
    # DoF groups partition the 153 actuated DoF
    dofs = g["body_joints"]["dofs"] + g["left_hand"]["dofs"] + g["right_hand"]["dofs"]
    assert sorted(dofs) == list(range(153))
    assert all(spec.body_names[b].endswith("3") for b in g["fingertips"]["bodies"])


def test_newton_build(spec):
    builder = newton.ModelBuilder()
    add_humanoid(builder, spec)
    assert builder.body_count == 52
    assert builder.joint_dof_count == 6 + 153  # free root + hinges
    assert builder.joint_coord_count == 7 + 153
    assert abs(sum(builder.body_mass) - spec.total_mass) < 1e-3
    arm = np.asarray(builder.joint_armature)[6:]
    assert np.allclose(arm, 0.02)
    lower = np.asarray(builder.joint_limit_lower)[6:]
    upper = np.asarray(builder.joint_limit_upper)[6:]
    assert np.allclose(np.stack([lower, upper], 1), spec.dof_limits(), atol=1e-6)
    # the finger flexion range of L_Index1 is -90..20 degrees about x
    i = 3 * (spec.body_index("L_Index1") - 1)
    assert lower[i] == pytest.approx(math.radians(-90)) and upper[i] == pytest.approx(math.radians(20))


def test_mjcf_export_matches(spec, tmp_path):
    path = write_humanoid_mjcf(spec, tmp_path / "humanoid.xml")
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.nbody == 52 + 1  # + MuJoCo's world body
    assert m.nv == 6 + 153 and m.nq == 7 + 153 and m.nu == 153
    assert abs(m.body_mass.sum() - spec.total_mass) < 1e-3
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert d.ncon == 0  # rest pose: no self-contact, feet just above the floor


def test_effort_limit_clamps_the_pd_torque(spec, tmp_path, unlimited_humanoid_table):
    """The table's effort limit bounds each hinge's P + D torque, in the simulation's MuJoCo model and in the MJCF
    export (where a 1 rad PD error at kp 800 would ask for 800 N·m); null means unlimited, and a bad value is
    named."""
    assert spec.effort_limit is not None and spec.effort_limit < 800.0  # binds for the legs' gains
    m = mujoco.MjModel.from_xml_path(str(write_humanoid_mjcf(spec, tmp_path / "humanoid.xml")))
    hinges = slice(1, m.njnt)
    assert m.jnt_actfrclimited[hinges].all() and np.allclose(m.jnt_actfrcrange[hinges], [-spec.effort_limit, spec.effort_limit])
    d = mujoco.MjData(m)
    d.ctrl[:] = 1.0  # 1 rad targets on every hinge
    mujoco.mj_forward(m, d)
    hip = m.joint("L_Hip_x").dofadr[0]
    assert d.qfrc_actuator[hip] == pytest.approx(spec.effort_limit)

    from omnigrasp.sim import Scene, SceneCfg

    sim = Scene(SceneCfg(num_worlds=1, health_check_interval=0)).solver.mj_model
    assert np.allclose(sim.jnt_actfrcrange[1:154], [-spec.effort_limit, spec.effort_limit])

    assert load_humanoid_spec(unlimited_humanoid_table).effort_limit is None
    bad = tmp_path / "bad.yaml"
    bad.write_text(spec.source.read_text().replace(f"effort_limit: {spec.effort_limit}", "effort_limit: -5"))
    with pytest.raises(HumanoidSpecError, match="effort_limit"):
        load_humanoid_spec(bad)


def test_malformed_table(tmp_path, spec):
    bad = tmp_path / "bad.yaml"
    text = spec.source.read_text().replace("parent: Pelvis", "parent: Nobody", 1)
    bad.write_text(text)
    with pytest.raises(HumanoidSpecError, match="Nobody"):
        load_humanoid_spec(bad)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_humanoid_spec(tmp_path / "missing.yaml")


def test_excluded_pairs_are_inside_collision_groups(spec):
    # every pair the reference table excludes lies inside one self-collision group
    member = {b: k for k, g in enumerate(spec.self_collision_groups) for b in g}
    assert len(spec.self_collision_exclude) == 10
    for a, b in spec.self_collision_exclude:
        assert member[a] == member[b], (a, b)
