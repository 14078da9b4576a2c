"""The exported table follows the simulation: its per-episode pose (the reset moved it) and its removal as
visibility, read back from the USD stage; the plots of an episode label every curve and say when they are flat."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from pxr import Usd, UsdGeom

from omnigrasp.export import Recording, TableBox, trajectory_figure, write_usd
from omnigrasp.objects import box_asset
from omnigrasp.sim import load_humanoid_spec

REMOVE_STEP = 3


@pytest.fixture(scope="module")
def episode(tmp_path_factory):
    """A 1-world CPU grasp env (~10 s) whose table leaves after 0.1 s (step 3), rolled out 8 steps with zero
    actions; returns the recording, the pose the reset gave the table, and the stage read back."""
    from omnigrasp.objects import load_objects
    from omnigrasp.rl.grasp import GraspEnv, eval_grasp_env_cfg, record_episode

    base = eval_grasp_env_cfg(num_envs=1, device="cpu", protocol="lift", seed=3)
    early = REMOVE_STEP / 30  # the whole timeline early (λ <= the reference's start <= the table's removal)
    cfg = dataclasses.replace(base, table_remove_time_s=early,
                              trajectory=dataclasses.replace(base.trajectory, still_time_s=early),
                              reward=dataclasses.replace(base.reward, grasp_time_s=early))
    env = GraspEnv(cfg, objects=load_objects("procedural", "train", limit=1), object_ids=[0])
    assert env._table_remove_step == REMOVE_STEP
    placed = env.scene.table_pose[0].clone().numpy()  # where the reset put it (lowered or raised per episode)
    home = env.scene.cfg.table_half_extents[2]
    assert abs(placed[2] - home) > 1e-3  # this seed moves it: a recording at the default height would be wrong
    zeros = torch.zeros(1, env.num_actions)
    recording, _ = record_episode(env, lambda obs: zeros, world=0, max_steps=8)
    path = write_usd(recording, tmp_path_factory.mktemp("usd") / "episode.usda")
    return recording, placed, Usd.Stage.Open(str(path))


def test_recorded_table_starts_where_the_reset_put_it(episode):
    recording, placed, _ = episode
    np.testing.assert_allclose(recording.table_pose[0], placed, atol=1e-6)
    np.testing.assert_allclose(recording.table.center, placed[:3], atol=1e-6)
    # the object starts resting on the table top, not 2.5 cm inside it
    half = np.asarray(recording.table.half_extents)
    top = placed[2] + half[2]
    from omnigrasp.rotations import quat_apply

    pose = torch.as_tensor(recording.object_pose[0], dtype=torch.float64)
    verts = torch.as_tensor(recording.asset.vertices, dtype=torch.float64)
    lowest = float((quat_apply(pose[3:].expand(len(verts), 4), verts) + pose[:3])[:, 2].min())
    assert lowest == pytest.approx(top, abs=2e-3)


def test_usd_table_follows_pose_and_removal(episode):
    recording, placed, stage = episode
    table = stage.GetPrimAtPath("/Episode/Table")
    assert UsdGeom.Xformable(table).TransformMightBeTimeVarying()
    imageable = UsdGeom.Imageable(table)
    for t in range(recording.frame_count):
        world = np.array(UsdGeom.XformCache(Usd.TimeCode(t)).GetLocalToWorldTransform(table))
        np.testing.assert_allclose(world[3, :3], recording.table_pose[t, :3], atol=1e-5)
        # frame t is the state after step t: the table leaves at step 3, so step 4 is the first without it
        want = "inherited" if t <= REMOVE_STEP else "invisible"
        assert imageable.ComputeVisibility(Usd.TimeCode(t)) == want, t
    np.testing.assert_allclose(
        np.array(UsdGeom.XformCache(Usd.TimeCode(0)).GetLocalToWorldTransform(table))[3, :3], placed[:3], atol=1e-5
    )
    assert recording.table_visible.tolist() == [t <= REMOVE_STEP for t in range(recording.frame_count)]


def test_table_pose_survives_the_npz(episode, tmp_path):
    recording, _, _ = episode
    back = Recording.load(recording.save(tmp_path / "ep.npz"))
    np.testing.assert_array_equal(back.table_pose, recording.table_pose)
    assert back.table == recording.table


# ---- plots ---------------------------------------------------------------------------------------
def _recording(object_z, object_xy=None, reference=True, frames=20) -> Recording:
    spec = load_humanoid_spec()
    obj = np.zeros((frames, 7))
    obj[:, 6] = 1.0
    obj[:, 0], obj[:, 2] = 0.5, object_z
    if object_xy is not None:
        obj[:, :2] = object_xy
    ref = obj.copy()
    ref[:, 2] = np.linspace(0.8, 1.1, frames)
    return Recording.from_joint_angles(
        spec, fps=30.0, root_pos=np.tile([0.0, 0.0, 0.95], (frames, 1)), root_rot=np.tile([0, 0, 0, 1.0], (frames, 1)),
        dof_q=np.zeros((frames, spec.dof_count)), object_pose=obj, asset=box_asset(),
        reference=ref if reference else None, table=TableBox(center=(0.55, 0, 0.38), half_extents=(0.3, 0.4, 0.38)),
    )


def _notes(ax) -> list[str]:
    return [t.get_text() for t in ax.texts]


def test_plot_labels_every_curve_and_notes_flat_panels():
    import matplotlib.pyplot as plt

    rec = _recording(object_z=0.8)  # the object never moves: sideways (x-y) flat; the reference still rises
    fig = trajectory_figure(rec)
    height, top_view = fig.axes[0], fig.axes[1]
    error_axis = fig.axes[2]
    for ax in (height, top_view, error_axis):
        for line in ax.get_lines():
            assert not line.get_label().startswith("_"), f"an unlabelled curve in {ax.get_ylabel()}"
    legend = [t.get_text() for t in height.get_legend().get_texts()]
    assert legend == ["object", "reference", "position error |object − reference|"]
    assert any("no sideways motion" in n for n in _notes(top_view))
    assert not _notes(height)  # the reference rises: not flat
    plt.close(fig)
    still = _recording(object_z=0.8, reference=False)
    fig = trajectory_figure(still)
    assert any("flat: the height\nstays at 0.800 m" in n for n in _notes(fig.axes[0]))
    plt.close(fig)
    moving = _recording(object_z=np.linspace(0.8, 1.0, 20), object_xy=np.linspace([0.5, 0.0], [0.6, 0.1], 20))
    fig = trajectory_figure(moving)
    assert not _notes(fig.axes[0]) and not _notes(fig.axes[1])
    plt.close(fig)
