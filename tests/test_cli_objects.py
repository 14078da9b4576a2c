"""``omnigrasp objects add`` as a user runs it: convex meshes skip CoACD, the bar names each file, and warnings
are one line without the package's source line."""

import json

import numpy as np
import pytest
import trimesh

from omnigrasp.cli import main
from omnigrasp.objects import ProcessCfg, convex_excess, decompose_mesh


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    root = tmp_path / "cache"
    monkeypatch.setenv("OMNIGRASP_CACHE", str(root))
    return root


def _dented_sphere() -> trimesh.Trimesh:
    """A 642-vertex sphere with one vertex pushed 3 % inward: not convex for trimesh's face test, yet its hull is
    only 7e-5 larger in volume, as a decimated scan of a ball is."""
    s = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    v = s.vertices.copy()
    v[0] *= 0.97
    return trimesh.Trimesh(v, s.faces)


@pytest.fixture
def coacd_calls(monkeypatch):
    """Record CoACD's inputs; stand in for it with four quadrant hulls (CoACD itself takes seconds per mesh)."""
    import coacd

    calls = []

    def run_coacd(mesh, **kwargs):
        points = np.asarray(mesh.vertices)
        calls.append(len(points))
        quadrants = [((points[:, 0] >= 0) == sx) & ((points[:, 1] >= 0) == sy) for sx in (False, True) for sy in (False, True)]
        return [(points[q], None) for q in quadrants]

    monkeypatch.setattr(coacd, "run_coacd", run_coacd)
    return calls


def test_convex_excess_tells_convex_from_not():
    assert convex_excess(trimesh.creation.box((0.1, 0.05, 0.02))) == pytest.approx(0.0, abs=1e-9)
    dented = _dented_sphere()
    assert not dented.is_convex and convex_excess(dented) < 1e-3  # the case trimesh's test missed
    ring = trimesh.creation.annulus(0.02, 0.04, 0.03)
    assert convex_excess(ring) == pytest.approx(1 / 3, rel=1e-6)  # hull: the full cylinder, r²/(R² − r²) = 1/3
    box = trimesh.creation.box((0.1, 0.1, 0.1))
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2])
    assert convex_excess(open_box) is None  # no volume to compare
    assert len(decompose_mesh(dented, ProcessCfg())) == 1


def test_add_skips_coacd_for_convex_meshes_and_names_files(tmp_path, capsys, coacd_calls):
    folder = tmp_path / "meshes"
    folder.mkdir()
    _dented_sphere().export(folder / "ball.obj")
    trimesh.creation.annulus(0.02, 0.04, 0.03).export(folder / "ring.obj")
    assert main(["objects", "add", "mine", str(folder), "--workers", "1", "--device", "cpu"]) == 0
    assert len(coacd_calls) == 1  # the ring only
    out = capsys.readouterr()
    assert "ball.obj" in out.err and "ring.obj" in out.err and "2/2" in out.err  # the bar, file by file
    assert main(["objects", "show", "mine", "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["count"] == 2 and shown["hulls_min"] == 1 and shown["hulls_max"] == 4
    # with no tolerance, the dented ball is not convex: CoACD decomposes it too
    assert main(["objects", "add", "strict", str(folder), "--workers", "1", "--device", "cpu",
                 "--convex-tolerance", "0"]) == 0
    assert len(coacd_calls) == 3


def test_add_warnings_are_one_line_without_source(tmp_path, capsys, coacd_calls):
    folder = tmp_path / "meshes"
    folder.mkdir()
    box = trimesh.creation.box((0.1, 0.08, 0.05))
    trimesh.Trimesh(box.vertices, box.faces[:-2]).export(folder / "open_box.obj")  # one side missing: capped
    assert main(["objects", "add", "boxes", str(folder), "--workers", "1", "--device", "cpu"]) == 0
    err = capsys.readouterr().err
    warning = [line for line in err.splitlines() if "not watertight" in line]
    assert len(warning) == 1 and warning[0].startswith("omnigrasp: warning: ")
    assert "open_box.obj" in warning[0] and "holes were capped" in warning[0]
    assert "warnings.warn" not in err and ".py:" not in err and "MeshWarning" not in err
    assert not coacd_calls  # capped, the box is convex


def test_bad_processing_settings_are_one_line(tmp_path, capsys):
    (tmp_path / "meshes").mkdir()
    assert main(["objects", "add", "x", str(tmp_path / "meshes"), "--max-hull-vertices", "3"]) == 2
    assert "max_hull_vertices" in capsys.readouterr().err
    assert main(["objects", "add", "x", str(tmp_path / "meshes"), "--convex-tolerance", "-1"]) == 2
    assert "--convex-tolerance" in capsys.readouterr().err


def test_a_bad_folder_or_name_is_refused_before_anything_is_printed(tmp_path, capsys):
    """One line on stderr and nothing else (no device note first), the set left unregistered."""
    for argv, words in (
        (["objects", "add", "x", str(tmp_path / "nowhere")], "not a folder; pass a folder of mesh files"),
        (["objects", "add", "x", str(tmp_path)], "no mesh files"),
        (["objects", "add", "procedural", str(tmp_path)], "is the shipped set"),
        (["objects", "add", "x", str(tmp_path), "--val", "0.6", "--test", "0.6"], "with a sum under 1"),
    ):
        assert main(argv) == 2
        out = capsys.readouterr()
        lines = out.err.strip().splitlines()
        assert len(lines) == 1 and words in lines[0] and not out.out, (argv, out.err)
    assert main(["objects", "list", "--json"]) == 0
    assert '"x"' not in capsys.readouterr().out
