"""USD export of recordings: rigid-body Xforms, UsdSkel skeleton, curve, metadata; the .npz format and its errors."""

from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest
import torch
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, UsdValidation

from omnigrasp.export import (
    Recording,
    RecordingError,
    TableBox,
    capsule_mesh,
    geom_mesh,
    joint_paths,
    signed_volume,
    write_usd,
)
from omnigrasp.objects import box_asset
from omnigrasp.rotations import quat_to_matrix
from omnigrasp.sim import GeomSpec, HumanoidKinematics, load_humanoid_spec

T = 12
FPS = 30.0


@pytest.fixture(scope="module")
def spec():
    return load_humanoid_spec()


def make_motion(spec, frames: int = T, seed: int = 0) -> dict:
    """Root walking along +x while turning, every hinge swinging within its limits, object lifted off the table."""
    g = torch.Generator().manual_seed(seed)
    lim = torch.as_tensor(spec.dof_limits(), dtype=torch.float64)
    s = torch.linspace(0.0, 1.0, frames, dtype=torch.float64)[:, None]
    phase = torch.rand(spec.dof_count, generator=g, dtype=torch.float64) * 2 * math.pi
    mid, amp = lim.mean(dim=1), 0.4 * (lim[:, 1] - lim[:, 0]) / 2
    dof_q = mid + amp * torch.sin(2 * math.pi * s + phase)
    yaw = 0.8 * s[:, 0]
    zero = torch.zeros_like(yaw)
    root_pos = torch.stack((0.3 * s[:, 0], 0.1 * s[:, 0], 0.95 + 0.02 * torch.sin(6 * s[:, 0])), dim=-1)
    root_rot = torch.stack((zero, zero, torch.sin(yaw / 2), torch.cos(yaw / 2)), dim=-1)
    obj = torch.cat((torch.stack((0.4 + 0.1 * s[:, 0], zero, 0.82 + 0.2 * s[:, 0]), -1), root_rot), dim=-1)
    ref = obj.clone()
    ref[:, 2] += 0.05
    return {
        "fps": FPS,
        "root_pos": root_pos.numpy(),
        "root_rot": root_rot.numpy(),
        "dof_q": dof_q.numpy(),
        "object_pose": obj.numpy(),
        "reference": ref.numpy(),
    }


@pytest.fixture(scope="module")
def recording(spec):
    m = make_motion(spec)
    return Recording.from_joint_angles(
        spec,
        asset=box_asset((0.05, 0.04, 0.06), name="test box"),
        table=TableBox(center=(0.55, 0.0, 0.38), half_extents=(0.3, 0.4, 0.38)),
        meta={"checkpoint": "none", "success": True},
        **m,
    )


@pytest.fixture(scope="module", params=[".usda", ".usdc"])
def stage_path(request, recording, tmp_path_factory):
    path = tmp_path_factory.mktemp("usd") / f"episode{request.param}"
    assert write_usd(recording, path) == path
    return path


def _pose_matrix(pos, quat_xyzw) -> np.ndarray:
    """USD row-vector matrix (p' = p·M) of a pose: rotation transposed in the top-left, translation in row 3."""
    m = np.eye(4)
    m[:3, :3] = quat_to_matrix(torch.as_tensor(np.asarray(quat_xyzw, np.float64))).numpy().T
    m[3, :3] = pos
    return m


# ---- rigid bodies, object, table, reference ------------------------------------------------------
def test_stage_metadata(stage_path, recording):
    stage = Usd.Stage.Open(str(stage_path))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetTimeCodesPerSecond() == FPS
    assert stage.GetFramesPerSecond() == FPS
    assert stage.GetStartTimeCode() == 0.0
    assert stage.GetEndTimeCode() == T - 1
    assert stage.GetDefaultPrim().GetPath() == Sdf.Path("/Episode")
    assert stage_path.suffix == ".usda" or Sdf.FileFormat.FindByExtension("usdc").CanRead(str(stage_path))
    # USD's own validators (stage metadata, UsdGeom, UsdSkel binding rules, ...) find nothing to report
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    errors = UsdValidation.ValidationContext(validators).Validate(stage)
    assert not errors, [e.GetMessage() for e in errors[:5]]


def test_body_transforms_equal_recorded_poses(stage_path, recording):
    stage = Usd.Stage.Open(str(stage_path))
    hum = stage.GetPrimAtPath("/Episode/Humanoid")
    assert [c.GetName() for c in hum.GetChildren()] == list(recording.body_names)
    worst = 0.0
    for t in range(T):
        cache = UsdGeom.XformCache(Usd.TimeCode(t))
        for i, name in enumerate(recording.body_names):
            prim = hum.GetChild(name)
            xf = UsdGeom.Xformable(prim)
            assert [op.GetOpName() for op in xf.GetOrderedXformOps()] == ["xformOp:translate", "xformOp:orient"]
            assert prim.GetAttribute("xformOp:translate").GetTypeName() == Sdf.ValueTypeNames.Float3
            assert prim.GetAttribute("xformOp:orient").GetTypeName() == Sdf.ValueTypeNames.Quatf
            got = np.array(cache.GetLocalToWorldTransform(prim))
            want = _pose_matrix(recording.body_pos[t, i], recording.body_rot[t, i])
            worst = max(worst, float(np.abs(got - want).max()))
    assert worst < 1e-6, worst


def test_meshes_are_untransformed_children_named_after_bodies(stage_path, recording, spec):
    stage = Usd.Stage.Open(str(stage_path))
    for i, name in enumerate(recording.body_names):
        mesh_prim = stage.GetPrimAtPath(f"/Episode/Humanoid/{name}/{name}")
        assert mesh_prim.IsA(UsdGeom.Mesh), name
        mesh = UsdGeom.Mesh(mesh_prim)
        assert mesh.GetOrderedXformOps() == []
        assert mesh.GetSubdivisionSchemeAttr().Get() == UsdGeom.Tokens.none
        pts = np.array(mesh.GetPointsAttr().Get())
        ext = np.array(mesh.GetExtentAttr().Get())
        np.testing.assert_allclose(ext, [pts.min(0), pts.max(0)], atol=1e-7)
        counts = np.array(mesh.GetFaceVertexCountsAttr().Get())
        assert counts.sum() == len(mesh.GetFaceVertexIndicesAttr().Get())
        g = spec.bodies[i].geom
        if g.type == "capsule":  # every point on the capsule surface, in the body frame
            a, b = np.array(g.fromto[:3]), np.array(g.fromto[3:])
            s = np.clip((pts - a) @ (b - a) / np.dot(b - a, b - a), 0.0, 1.0)
            dist = np.linalg.norm(pts - (a + s[:, None] * (b - a)), axis=-1)
            np.testing.assert_allclose(dist, g.radius, atol=1e-6)
        else:
            np.testing.assert_allclose(np.abs(pts - g.at).max(0), g.half, atol=1e-6)


def test_object_table_and_reference(stage_path, recording):
    stage = Usd.Stage.Open(str(stage_path))
    obj = stage.GetPrimAtPath("/Episode/Object")
    target = stage.GetPrimAtPath("/Episode/Reference/Target")
    mesh = stage.GetPrimAtPath("/Episode/Object/test_box")
    assert mesh.IsA(UsdGeom.Mesh)
    np.testing.assert_allclose(np.array(UsdGeom.Mesh(mesh).GetPointsAttr().Get()), recording.asset.vertices)
    for t in (0, T // 2, T - 1):
        cache = UsdGeom.XformCache(Usd.TimeCode(t))
        p = recording.object_pose[t]
        np.testing.assert_allclose(np.array(cache.GetLocalToWorldTransform(obj)), _pose_matrix(p[:3], p[3:]), atol=1e-6)
        r = recording.reference[t]
        np.testing.assert_allclose(
            np.array(cache.GetLocalToWorldTransform(target)), _pose_matrix(r[:3], r[3:]), atol=1e-6
        )
    curve = UsdGeom.BasisCurves(stage.GetPrimAtPath("/Episode/Reference/Path"))
    assert curve.GetTypeAttr().Get() == UsdGeom.Tokens.linear
    assert list(curve.GetCurveVertexCountsAttr().Get()) == [T]
    np.testing.assert_allclose(np.array(curve.GetPointsAttr().Get()), recording.reference[:, :3])
    table = stage.GetPrimAtPath("/Episode/Table")
    assert not UsdGeom.Xformable(table).TransformMightBeTimeVarying()
    world = np.array(UsdGeom.XformCache(Usd.TimeCode(0)).GetLocalToWorldTransform(table))
    np.testing.assert_allclose(world[3, :3], recording.table.center)
    pts = np.array(UsdGeom.Mesh(stage.GetPrimAtPath("/Episode/Table/Table")).GetPointsAttr().Get())
    np.testing.assert_allclose(pts.max(0), recording.table.half_extents, atol=1e-7)


# ---- UsdSkel ---------------------------------------------------------------------------------------
def test_skeleton_layout(stage_path, recording, spec):
    stage = Usd.Stage.Open(str(stage_path))
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/Episode/HumanoidSkel/Skeleton"))
    joints = list(skel.GetJointsAttr().Get())
    assert joints == joint_paths(recording)
    assert len(set(joints)) == len(joints) == spec.body_count
    for i, j in enumerate(joints):  # parents first, valid paths
        assert Sdf.Path(j).IsPrimPath()
        p = int(spec.parent_indices()[i])
        assert (p < 0 and "/" not in j) or (p < i and j.rsplit("/", 1)[0] == joints[p])
    rest = np.array(skel.GetRestTransformsAttr().Get())
    bind = np.array(skel.GetBindTransformsAttr().Get())
    assert rest.shape == bind.shape == (spec.body_count, 4, 4)
    np.testing.assert_allclose(bind[:, 3, :3], spec.rest_body_positions(), atol=1e-12)
    anim = UsdSkel.Animation(stage.GetPrimAtPath("/Episode/HumanoidSkel/Animation"))
    assert anim.GetRotationsAttr().GetTypeName() == Sdf.ValueTypeNames.QuatfArray
    assert anim.GetTranslationsAttr().GetTypeName() == Sdf.ValueTypeNames.Float3Array
    assert anim.GetScalesAttr().GetTypeName() == Sdf.ValueTypeNames.Half3Array
    assert len(anim.GetRotationsAttr().GetTimeSamples()) == T


def test_skeleton_round_trip_matches_forward_kinematics(stage_path, recording, spec):
    """UsdSkel.Cache's joint transforms equal the FK body poses (float32 local transforms, chains of 10 joints)."""
    stage = Usd.Stage.Open(str(stage_path))
    root = UsdSkel.Root(stage.GetPrimAtPath("/Episode/HumanoidSkel"))
    cache = UsdSkel.Cache()
    cache.Populate(root, Usd.PrimDefaultPredicate)
    query = cache.GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath("/Episode/HumanoidSkel/Skeleton")))
    assert query and query.HasBindPose() and query.HasRestPose() and query.GetAnimQuery()
    m = make_motion(spec)
    kin = HumanoidKinematics(spec)
    kin.offsets = kin.offsets.double()
    fk_pos, fk_rot = kin.forward(*(torch.as_tensor(m[k]) for k in ("root_pos", "root_rot", "dof_q")))  # float64
    worst_p = worst_r = 0.0
    for t in range(T):
        xf = np.array(query.ComputeJointSkelTransforms(Usd.TimeCode(t)))  # skel space = world (identity root)
        worst_p = max(worst_p, float(np.abs(xf[:, 3, :3] - fk_pos[t].numpy()).max()))
        rot = quat_to_matrix(fk_rot[t]).numpy().transpose(0, 2, 1)
        worst_r = max(worst_r, float(np.abs(xf[:, :3, :3] - rot).max()))
    assert worst_p < 1e-6 and worst_r < 1e-6, (worst_p, worst_r)  # seen: 1.9e-7 m, 3.2e-7
    # at rest (bind) the skinning transforms are the identity, so bound points sit where the meshes were authored
    bindings = cache.ComputeSkelBindings(root, Usd.PrimDefaultPredicate)
    assert len(bindings) == 1 and len(bindings[0].GetSkinningTargets()) == spec.body_count
    skin = query.ComputeSkinningTransforms(Usd.TimeCode(5))
    rigid_cache = UsdGeom.XformCache(Usd.TimeCode(5))
    for target in bindings[0].GetSkinningTargets():
        prim = target.GetPrim()
        name = prim.GetName()
        i = recording.body_names.index(name)
        assert target.IsRigidlyDeformed()
        indices, weights = target.ComputeJointInfluences()
        assert list(indices) == [i] and list(weights) == [1.0]
        pts = UsdGeom.Mesh(prim).GetPointsAttr().Get()
        assert target.ComputeSkinnedPoints(skin, pts, Usd.TimeCode(5))
        rigid = stage.GetPrimAtPath(f"/Episode/Humanoid/{name}/{name}")
        to_world = rigid_cache.GetLocalToWorldTransform(rigid)
        expect = [to_world.Transform(Gf.Vec3d(p)) for p in UsdGeom.Mesh(rigid).GetPointsAttr().Get()]
        np.testing.assert_allclose(np.array(pts), np.array(expect), atol=2e-5)


def test_forms_can_be_switched_off(recording, tmp_path):
    only_rigid = write_usd(recording, tmp_path / "rigid.usda", skeleton=False)
    stage = Usd.Stage.Open(str(only_rigid))
    assert stage.GetPrimAtPath("/Episode/Humanoid") and not stage.GetPrimAtPath("/Episode/HumanoidSkel")
    only_skel = write_usd(recording, tmp_path / "skel.usd", rigid_bodies=False)
    stage = Usd.Stage.Open(str(only_skel))
    assert stage.GetPrimAtPath("/Episode/HumanoidSkel") and not stage.GetPrimAtPath("/Episode/Humanoid")
    with pytest.raises(ValueError, match="at least one"):
        write_usd(recording, tmp_path / "none.usda", skeleton=False, rigid_bodies=False)
    with pytest.raises(ValueError, match=r"\.usdc"):
        write_usd(recording, tmp_path / "episode.abc")


def test_recording_without_reference_or_table(recording, tmp_path):
    bare = Recording(**{**_fields(recording), "reference": None, "table": None})
    stage = Usd.Stage.Open(str(write_usd(bare, tmp_path / "bare.usda")))
    assert not stage.GetPrimAtPath("/Episode/Reference") and not stage.GetPrimAtPath("/Episode/Table")
    assert stage.GetPrimAtPath("/Episode/Object")


# ---- meshes ---------------------------------------------------------------------------------------
def test_capsule_mesh_is_closed_and_outward():
    g = GeomSpec(type="capsule", radius=0.05, fromto=(0.0, 0.0, 0.0, 0.1, 0.2, -0.3))
    m = capsule_mesh(g, segments=24, rings=6)
    exact = g.volume()
    # an inscribed polyhedron: a little smaller than the capsule, and positive (faces wind outward)
    assert 0.95 * exact < signed_volume(m) < exact
    box = geom_mesh(GeomSpec(type="box", half=(0.1, 0.2, 0.3), at=(1.0, 0.0, 0.0)))
    assert signed_volume(box) == pytest.approx(8 * 0.1 * 0.2 * 0.3, rel=1e-6)


# ---- the .npz format ------------------------------------------------------------------------------
def _fields(rec: Recording) -> dict:
    return {
        k: getattr(rec, k)
        for k in (
            "fps", "body_names", "body_parents", "body_pos", "body_rot", "object_pose",
            "spec", "asset", "reference", "table", "meta",
        )
    }  # fmt: skip


def test_save_load_round_trip(recording, tmp_path):
    path = recording.save(tmp_path / "rec.npz")
    back = Recording.load(path)
    for k in ("body_pos", "body_rot", "object_pose", "reference", "body_parents"):
        np.testing.assert_array_equal(getattr(back, k), getattr(recording, k))
    assert back.fps == recording.fps and back.body_names == recording.body_names
    assert back.spec == recording.spec  # every field of the frozen spec, bodies and geoms included
    assert back.table == recording.table and back.meta == recording.meta
    np.testing.assert_array_equal(back.asset.vertices, recording.asset.vertices)
    np.testing.assert_array_equal(back.asset.faces, recording.asset.faces)
    assert [h.shape for h in back.asset.hulls] == [h.shape for h in recording.asset.hulls]
    assert back.asset.name == "test box"


def test_malformed_files_name_the_file(recording, tmp_path):
    with pytest.raises(FileNotFoundError, match=r"missing\.npz"):
        Recording.load(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip file")
    with pytest.raises(RecordingError, match=r"junk\.npz"):
        Recording.load(junk)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(RecordingError, match=r"other\.npz.*not an omnigrasp recording"):
        Recording.load(other)
    good = recording.save(tmp_path / "good.npz")
    with np.load(good) as npz:
        entries = {k: npz[k] for k in npz.files}
    truncated = tmp_path / "truncated.npz"
    np.savez(truncated, **{k: v for k, v in entries.items() if k != "body_rot"})
    with pytest.raises(RecordingError, match=r"truncated.npz: missing entries \['body_rot'\]"):
        Recording.load(truncated)
    bad_shape = tmp_path / "bad_shape.npz"
    np.savez(bad_shape, **{**entries, "object_pose": entries["object_pose"][:-1]})
    with pytest.raises(RecordingError, match=r"bad_shape.npz: object_pose has shape \(11, 7\), expected \(12, 7\)"):
        Recording.load(bad_shape)
    bad_quat = tmp_path / "bad_quat.npz"
    np.savez(bad_quat, **{**entries, "body_rot": 2.0 * entries["body_rot"]})
    with pytest.raises(RecordingError, match=r"bad_quat\.npz: body_rot quaternions are not unit"):
        Recording.load(bad_quat)
    nan = tmp_path / "nan.npz"
    pos = entries["body_pos"].copy()
    pos[3, 7, 1] = np.nan
    np.savez(nan, **{**entries, "body_pos": pos})
    with pytest.raises(RecordingError, match=r"nan.npz: body_pos holds non-finite values in frames \[3\]"):
        Recording.load(nan)
    old = tmp_path / "old.npz"
    np.savez(old, **{**entries, "version": np.array(0)})
    with pytest.raises(RecordingError, match=r"old\.npz: recording format version 0"):
        Recording.load(old)
    assert zipfile.is_zipfile(good)
    with pytest.raises(RecordingError, match=r"\.npz"):
        recording.save(tmp_path / "rec.pkl")


def test_in_memory_validation(recording):
    f = _fields(recording)
    with pytest.raises(RecordingError, match=r"body_rot has shape \(12, 51, 4\)"):
        Recording(**{**f, "body_rot": f["body_rot"][:, 1:]})
    with pytest.raises(RecordingError, match="body_parents"):
        Recording(**{**f, "body_parents": np.roll(f["body_parents"], 1)})
    with pytest.raises(RecordingError, match="fps"):
        Recording(**{**f, "fps": 0.0})


# ---- CLI --------------------------------------------------------------------------------------------
def test_cli_export_usd(recording, tmp_path, capsys):
    from omnigrasp.cli import main

    npz = recording.save(tmp_path / "ep.npz")
    assert main(["export-usd", str(npz), "-o", str(tmp_path / "ep.usda"), "--no-skeleton"]) == 0
    stage = Usd.Stage.Open(str(tmp_path / "ep.usda"))
    assert stage.GetPrimAtPath("/Episode/Humanoid/Pelvis") and not stage.GetPrimAtPath("/Episode/HumanoidSkel")
    assert main(["export-usd", str(npz)]) == 0  # default output next to the input
    assert (tmp_path / "ep.usdc").is_file()
    assert main(["export-usd", str(tmp_path / "nope.npz")]) == 2
    assert "nope.npz" in capsys.readouterr().err


# ---- recording a real scene -------------------------------------------------------------------------
@pytest.mark.slow
def test_episode_recorder_from_scene(tmp_path):
    """Builds a 2-world CPU scene (~15 s), records world 1 for 3 policy steps and exports it."""
    from omnigrasp.export import EpisodeRecorder
    from omnigrasp.sim import Scene, SceneCfg

    scene = Scene(SceneCfg(num_worlds=2, device="cpu"))
    rec = EpisodeRecorder(scene, world=1)
    rec.record(reference_pose=torch.tensor([0.4, 0.0, 0.9, 0.0, 0.0, 0.0, 1.0]))
    frames = [scene.body_q[1].clone()]
    for _ in range(2):
        scene.step(scene.pd_targets.clone())
        rec.record(reference_pose=torch.tensor([0.4, 0.0, 0.9, 0.0, 0.0, 0.0, 1.0]))
        frames.append(scene.body_q[1].clone())
    out = rec.recording(meta={"note": "test"})
    assert out.frame_count == 3 and out.fps == pytest.approx(30.0)
    q = torch.stack(frames).numpy()
    np.testing.assert_allclose(out.body_pos, q[:, :52, :3])
    np.testing.assert_allclose(out.object_pose[:, :3], q[:, scene.object_body, :3])
    assert out.table is not None and out.table.half_extents == scene.cfg.table_half_extents
    np.testing.assert_allclose(out.table.center, (*scene.cfg.table_xy, scene.cfg.table_half_extents[2]), atol=1e-6)
    assert out.meta["world"] == 1 and out.meta["note"] == "test"
    path = write_usd(Recording.load(out.save(tmp_path / "scene.npz")), tmp_path / "scene.usdc")
    stage = Usd.Stage.Open(str(path))
    assert stage.GetEndTimeCode() == 2.0
    with pytest.raises(RecordingError, match="every frame or never"):
        rec.record()
        rec.recording()
