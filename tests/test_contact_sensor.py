"""Exact hand–object contact from the solver's contact pairs."""

import pytest
import torch

from omnigrasp.rl.grasp import ContactCfg, HandContactSensor
from omnigrasp.sim import Scene, SceneCfg


@pytest.fixture(scope="module")
def scene():
    # two worlds, root held so the arms stay in the rest pose (palms down, T-pose)
    return Scene(SceneCfg(num_worlds=2, fixed_root=True, contact_sensing=True, health_check_interval=0))


def _object_over_right_hand(scene, gap: float) -> torch.Tensor:
    """Joint coordinates placing the 3 cm-half box with its bottom ``gap`` above the back of the right wrist."""
    w = scene.spec.body_index("R_Wrist")
    wrist = scene.body_pos[0, w]
    # wrist box: centre (-0.0029, -0.0537, -0.0044), half-height 0.0159 -> top at +0.0115 above the origin
    centre = wrist + torch.tensor([-0.0029, -0.0537, 0.0115 + 0.03 + gap])
    q = scene.joint_q_all.clone()
    q[:, scene.object_q_slice] = torch.cat([centre, torch.tensor([0.0, 0.0, 0.0, 1.0])])
    return q


def test_pressed_hand_registers_and_distant_hand_does_not(scene):
    sensor = HandContactSensor(scene)
    scene.set_table(torch.ones(2, dtype=torch.bool), present=False)
    q = _object_over_right_hand(scene, gap=-0.002)  # world 0: resting on the hand, 2 mm overlap
    q[1] = _object_over_right_hand(scene, gap=0.05)[1]  # world 1: 5 cm above the hand
    scene.reset_worlds(torch.ones(2, dtype=torch.bool), joint_q=q)
    scene.step(torch.zeros(2, 153))
    sensor.update()
    touch = sensor.hand_touches_object()
    assert touch[0].tolist() == [False, True]  # world 0: the right hand (only) touches
    assert touch[1].tolist() == [False, False]  # world 1: a hand 5 cm away does not
    assert sensor.in_contact().tolist() == [True, False]
    # the object presses down on the right wrist (slot 31): force on the hand points down (-z)
    f = sensor.hand_object_force[0, 31]
    assert f[2].item() < -0.05
    assert sensor.hand_object_force[1].abs().max().item() == 0.0


def test_heuristic_mode(scene):
    sensor = HandContactSensor(scene, ContactCfg(mode="heuristic"))
    q = _object_over_right_hand(scene, gap=-0.002)
    q[1] = _object_over_right_hand(scene, gap=0.5)[1]  # far above: not within 0.2 m of a hand
    scene.reset_worlds(torch.ones(2, dtype=torch.bool), joint_q=q)
    scene.step(torch.zeros(2, 153))
    sensor.update()
    c = sensor.in_contact()
    assert bool(c[1]) is False
    with pytest.raises(ValueError, match="contact mode"):
        HandContactSensor(scene, ContactCfg(mode="magic"))
