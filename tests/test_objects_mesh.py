"""Mesh ingestion: readers, checks with clear errors, decimation, the canonical frame of a file."""

import sys
import warnings

import numpy as np
import pytest
import trimesh

from omnigrasp.objects import (
    MeshError,
    MeshWarning,
    ProcessCfg,
    asset_from_file,
    check_mesh,
    cluster_decimate,
    decimate_mesh,
    read_mesh,
)


def _box(extents=(0.04, 0.06, 0.1)) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents)


@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply", ".glb", ".off"])
def test_every_format_reads_back_the_same_box(tmp_path, suffix):
    path = tmp_path / f"box{suffix}"
    _box().export(path)
    mesh = check_mesh(read_mesh(path), str(path))
    # a 4 x 6 x 10 cm box: 8 corners, 12 triangles, volume 0.04·0.06·0.1 = 2.4e-4 m³
    assert len(mesh.vertices) == 8 and len(mesh.faces) == 12
    np.testing.assert_allclose(mesh.extents, [0.04, 0.06, 0.1], atol=1e-7)
    assert mesh.volume == pytest.approx(2.4e-4, rel=1e-5)


def test_gltf_is_y_up_and_lands_z_up(tmp_path):
    path = tmp_path / "tall_in_y.glb"
    _box((0.04, 0.2, 0.06)).export(path)  # glTF convention: +y is up, so this box is 20 cm tall
    asset = asset_from_file(path)
    np.testing.assert_allclose(np.sort(asset.extents), [0.04, 0.06, 0.2], atol=1e-6)
    assert asset.extents[2] == pytest.approx(0.2, abs=1e-6)
    # origin at the centre of mass: a box rests with its centre half its height above the table
    assert asset.rest_height == pytest.approx(0.1, abs=1e-6)
    assert asset.meta["mass"] == pytest.approx(1000 * 0.04 * 0.2 * 0.06, rel=1e-5)  # 0.48 kg


def test_missing_unsupported_and_unreadable_files_name_the_file(tmp_path):
    with pytest.raises(MeshError, match=r"nothere\.obj: no such file"):
        read_mesh(tmp_path / "nothere.obj")
    (tmp_path / "model.fbx").write_bytes(b"x")
    with pytest.raises(MeshError, match=r"model\.fbx: unsupported mesh type '\.fbx'.*obj"):
        read_mesh(tmp_path / "model.fbx")
    (tmp_path / "junk.glb").write_bytes(b"this is not a binary glTF file")
    with pytest.raises(MeshError, match=r"junk\.glb: cannot read it as GLB.*re-export"):
        read_mesh(tmp_path / "junk.glb")
    (tmp_path / "empty.obj").write_text("# nothing here\n")
    with pytest.raises(MeshError, match=r"empty\.obj: holds no triangles"):
        read_mesh(tmp_path / "empty.obj")


def test_nonfinite_flat_and_absurd_sizes_fail_with_the_fix(tmp_path):
    path = tmp_path / "nan.obj"
    path.write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 nan\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    with pytest.raises(MeshError, match=r"nan\.obj: 1 vertex\(es\) with NaN"):
        check_mesh(read_mesh(path), str(path))
    flat = trimesh.Trimesh([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0.1, 0.1, 0]], [[0, 1, 2], [1, 3, 2]])
    with pytest.raises(MeshError, match="zero volume: the mesh is flat"):
        check_mesh(flat, "flat.obj")
    # 40 x 60 x 100 "metres" is a box in millimetres: the error says so and names the scale
    big = _box((40.0, 60.0, 100.0))
    with pytest.raises(MeshError, match=r"big\.stl: longest side 100 m .*millimetres: pass scale=0\.001"):
        check_mesh(big, "big.stl")
    with pytest.raises(MeshError, match=r"longest side 0\.001 m .*scale=100"):
        check_mesh(_box((0.0004, 0.0006, 0.001)), "tiny.stl")
    scaled = check_mesh(big, "big.stl", scale=0.001)
    np.testing.assert_allclose(scaled.extents, [0.04, 0.06, 0.1], atol=1e-9)


def test_open_mesh_is_accepted_with_a_warning_and_capped():
    box = _box()
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-1])  # one triangle missing: 3 open edges
    with pytest.warns(MeshWarning, match=r"open\.obj: mesh is not watertight \(3 open edges\); accepted: its holes were capped"):
        mesh = check_mesh(open_box, "open.obj")
    # the cap is flat, so the solid is the whole box again: 0.04·0.06·0.1 = 2.4e-4 m³
    assert mesh.is_watertight and mesh.volume == pytest.approx(2.4e-4, rel=1e-6)
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=16)
    cup = trimesh.Trimesh(cyl.vertices, cyl.faces[cyl.face_normals[:, 2] < 0.99])  # its top removed: a 16-edge hole
    with pytest.warns(MeshWarning, match=r"16 open edges"):
        mesh = check_mesh(cup, "cup.obj")
    assert mesh.is_watertight and mesh.volume == pytest.approx(cyl.volume, rel=1e-9)


@pytest.mark.parametrize("method", ["quadric", "cluster", "auto"])
def test_decimation_caps_vertices(method):
    if method == "quadric":
        pytest.importorskip("fast_simplification")  # trimesh's quadric decimation needs it
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.05)  # 2562 vertices
    m = decimate_mesh(sphere, 500, method=method)
    assert 100 < len(m.vertices) <= 500
    # still a 10 cm ball: every vertex within 3 mm of the sphere of radius 5 cm
    assert np.abs(np.linalg.norm(m.vertices, axis=1) - 0.05).max() < 3e-3
    assert decimate_mesh(sphere, 5000, method=method) is sphere  # under the cap: untouched


def test_cluster_decimation_keeps_planes_exact():
    # a finely tessellated box: every cell's quadric sees only the box's planes, so corners stay exact
    box = _box((0.1, 0.1, 0.1)).subdivide().subdivide().subdivide()
    v, f = cluster_decimate(box.vertices, box.faces, 60)
    assert len(v) <= 60 and len(f) > 0
    assert np.abs(v).max() == pytest.approx(0.05, abs=1e-9)


def test_large_mesh_file_is_decimated_before_decomposition(tmp_path):
    path = tmp_path / "ball.ply"
    trimesh.creation.icosphere(subdivisions=4, radius=0.04).export(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        asset = asset_from_file(path, cfg=ProcessCfg(max_vertices=400))
    assert any("decimated from 2562" in str(w.message) for w in caught)
    assert len(asset.vertices) <= 400 and asset.meta["decimated_from_vertices"] == 2562
    assert asset.hull_count == 1 and len(asset.hulls[0]) <= 72  # convex: its own hull, capped at 72 vertices


def test_stable_up_axis_lays_a_tall_plank_flat(tmp_path):
    path = tmp_path / "plank.obj"
    _box((0.02, 0.1, 0.2)).export(path)  # standing on its 2 x 10 cm end
    asset = asset_from_file(path, cfg=ProcessCfg(up_axis="stable"))
    assert asset.extents[2] == pytest.approx(0.02, abs=1e-6)  # lies on its largest face


def test_without_fast_simplification_auto_falls_back_to_clustering(monkeypatch):
    monkeypatch.setitem(sys.modules, "fast_simplification", None)  # as if not installed
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.05)
    assert len(decimate_mesh(sphere, 500, method="auto").vertices) <= 500
    with pytest.raises(ImportError):
        decimate_mesh(sphere, 500, method="quadric")
