"""Per-world objects in the Newton scene: each world's object rests on its own geometry."""

import numpy as np
import pytest
import torch

from omnigrasp.objects import bps_codes, load_objects
from omnigrasp.sim import Scene, SceneCfg


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("OMNIGRASP_CACHE", str(tmp_path / "cache"))


def test_objects_of_different_heights_settle_at_their_own_heights():
    # a 3.7 cm tall box (1 part), a 9.1 cm mug (19 parts) and a 19.6 cm bottle (3 parts): if worlds reused
    # world 0's mesh, the mug and bottle would sink to the box's rest height (1.9 cm above the table)
    objs = load_objects("procedural", "all", families=["box", "mug", "bottle"], limit=3, workers=1)
    assert [o.name for o in objs] == ["box_000", "mug_000", "bottle_000"]
    assert [o.hull_count for o in objs] == [1, 19, 3]
    rest = np.array([o.rest_height for o in objs])
    assert rest.max() - rest.min() > 0.05
    scene = Scene(SceneCfg(num_worlds=3, device="cpu"), objects=objs, object_ids=[0, 1, 2])
    q = scene.default_joint_q.clone()
    q[:, scene.object_q_slice.start + 2] += 0.01  # drop each object from 1 cm above its resting height
    scene.reset_worlds(torch.ones(3, dtype=torch.bool), joint_q=q)
    for _ in range(15):  # 0.5 s at 30 Hz, PD targets at the rest pose
        scene.step(torch.zeros(3, 153))
    assert scene.check_health()["nonfinite_resets"] == 0
    z = scene.object_pose[:, 2].numpy()
    # settled on the table top at its own rest height (seen: within 0.2 mm; ±1 mm allows contact softness)
    np.testing.assert_allclose(z, scene.cfg.table_top + rest, atol=1e-3)
    # still upright: the quaternion's xyz part stays near zero (< 0.02 ≈ 2.3° of tilt)
    assert np.abs(scene.object_pose[:, 3:6].numpy()).max() < 0.02
    codes = bps_codes(scene.objects, scene.world_object_ids)
    assert codes.shape == (3, 512) and torch.isfinite(codes).all()
    assert (codes[0] - codes[1]).abs().max() > 0.05  # box and mug read differently
