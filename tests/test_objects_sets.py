"""The object cache, user sets from folders, the loader and the ``objects`` CLI."""

import json

import numpy as np
import pytest
import trimesh
from PIL import Image

from omnigrasp.cli import main
from omnigrasp.objects import (
    ObjectSetError,
    ObjectSource,
    ProcessCfg,
    add_object_set,
    build_objects,
    describe_object_set,
    load_objects,
    object_set_names,
    object_sources,
    objects_cache_dir,
    remove_object_set,
    shapes,
)


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    root = tmp_path / "cache"
    monkeypatch.setenv("OMNIGRASP_CACHE", str(root))
    return root


def _assert_same(a, b):
    assert a.name == b.name and a.family == b.family and a.meta == b.meta
    assert len(a.hulls) == len(b.hulls) and all(np.array_equal(x, y) for x, y in zip(a.hulls, b.hulls))
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_array_equal(a.bps, b.bps)


def test_second_build_reads_the_cache_and_is_identical():
    by_name = {s.name: s for s in object_sources("procedural")}
    sources = [by_name["box_000"], by_name["mug_000"], by_name["star_000"]]  # 1, 19 and CoACD's parts
    first = build_objects(sources, workers=1)
    assert (first.built, first.cached, first.failures) == (3, 0, {})
    second = build_objects(sources, workers=1)
    assert (second.built, second.cached) == (0, 3)
    assert second.seconds < first.seconds
    for a, b in zip(first.assets, second.assets):
        _assert_same(a, b)
        assert b.bps.shape == (512,)
    assert len(list(objects_cache_dir().glob("*.npz"))) == 3


def test_cache_key_follows_content_and_settings(tmp_path):
    path = tmp_path / "a.obj"
    trimesh.creation.box(extents=(0.05, 0.05, 0.05)).export(path)
    src = ObjectSource(name="a", family="custom", path=str(path))
    k0 = src.key("basis")
    assert ObjectSource(name="a", family="custom", path=str(path), cfg=ProcessCfg(threshold=0.1)).key("basis") != k0
    assert src.key("other-basis") != k0
    trimesh.creation.box(extents=(0.05, 0.05, 0.06)).export(path)  # the file changed: a new entry
    assert src.key("basis") != k0


def test_parallel_build_equals_serial():
    sources = [s for s in object_sources("procedural") if s.family in ("box", "cylinder")][:4]
    serial = build_objects(sources, workers=1, use_cache=False)
    parallel = build_objects(sources, workers=2, use_cache=False, progress=False)
    assert parallel.built == 4
    for a, b in zip(serial.assets, parallel.assets):
        _assert_same(a, b)


def _mesh_folder(root):
    (root / "cups").mkdir(parents=True)
    (root / "toys").mkdir()
    for k in range(10):  # 10 boxes from 3 to 7.5 cm: per family round(0.1·10) = 1 val and 1 test
        trimesh.creation.box(extents=(0.03 + 0.005 * k, 0.04, 0.05)).export(root / "cups" / f"cup{k}.stl")
    v, f = shapes.star_prism(5, 0.05, 0.025, 0.02)
    trimesh.Trimesh(v, f).export(root / "toys" / "star.obj")  # non-convex: through CoACD
    trimesh.creation.icosphere(subdivisions=1, radius=0.03).export(root / "toys" / "ball.glb")
    (root / "broken.obj").write_text("v 0 0 0\n")  # no triangles
    trimesh.creation.box(extents=(40.0, 50.0, 60.0)).export(root / "millimetres.ply")  # 60 m without --scale
    (root / "notes.txt").write_text("ignored: not a mesh")


def test_folder_becomes_a_named_set_with_fixed_splits(tmp_path):
    _mesh_folder(tmp_path / "meshes")
    d = add_object_set("mine", tmp_path / "meshes", workers=1)
    assert d["count"] == 12 and set(d["families"]) == {"cups", "toys"}
    assert d["families"]["cups"]["count"] == 10 and d["splits"] == {"train": 10, "val": 1, "test": 1}
    assert sorted(d["failed"]) == ["broken.obj", "millimetres.ply"]
    assert "holds no triangles" in d["failed"]["broken.obj"] and "scale=0.001" in d["failed"]["millimetres.ply"]
    # smallest: the 3 x 4 x 5 cm box (5 cm); largest: the star, tips at 5 cm and angles 90° + k·72°, so it
    # spans 2·0.05·cos 18° = 0.0951 m in x
    assert d["size_min_m"] == pytest.approx(0.05) and d["size_max_m"] == pytest.approx(0.1 * np.cos(np.pi / 10), abs=1e-4)
    assert d["cached"] == 12 and d["families"]["toys"]["hulls_min"] == 1  # the ball: one part
    assert "mine" in object_set_names()
    test = load_objects("mine", "test")
    assert len(test) == 1 and test[0].family == "cups"
    # the split is stored, not recomputed: the same answer after a fresh read of the registry
    assert [o.name for o in load_objects("mine", "test")] == [test[0].name]
    assert describe_object_set("mine", "train")["count"] == 10
    # the folder may go away: registered objects are found in the cache by the content hash taken at `add`
    (tmp_path / "meshes").rename(tmp_path / "moved")
    assert [o.name for o in load_objects("mine", "all")] == [o.name for o in object_sources("mine")]
    with pytest.raises(ObjectSetError, match="exists"):
        add_object_set("mine", tmp_path / "meshes")
    with pytest.raises(ObjectSetError, match="shipped set"):
        add_object_set("procedural", tmp_path / "meshes")
    remove_object_set("mine")
    assert object_set_names() == ["procedural"]
    with pytest.raises(ObjectSetError, match="unknown object set 'mine'"):
        load_objects("mine")


def test_loader_limit_and_families():
    objs = load_objects("procedural", "train", families=["box", "sphere"], limit=3, workers=1)
    # round-robin over the two families: box, sphere, box
    assert [o.family for o in objs] == ["box", "sphere", "box"]
    with pytest.raises(ObjectSetError, match="no families"):
        load_objects("procedural", families=["teapot"])


def test_cli_list_processes_nothing(capsys, cache):
    assert main(["objects", "list", "--json"]) == 0
    sets = json.loads(capsys.readouterr().out)
    proc = sets[0]
    assert proc["name"] == "procedural" and proc["count"] == 312 and proc["cached"] == 0
    assert len(proc["families"]) == 14 and proc["splits"] == {"train": 260, "val": 26, "test": 26}
    assert not list(cache.rglob("*.npz"))  # described from recipes alone
    assert main(["objects", "list"]) == 0
    assert "procedural" in capsys.readouterr().out


def test_cli_add_show_png_and_errors(tmp_path, capsys):
    _mesh_folder(tmp_path / "meshes")
    assert main(["objects", "add", "mine", str(tmp_path / "meshes"), "--workers", "1"]) == 0
    out = capsys.readouterr()
    assert "added set 'mine': 12 objects (train 10, val 1, test 1) in 2 families" in out.out
    assert "skipped broken.obj" in out.err
    png = tmp_path / "sheet.png"
    assert main(["objects", "show", "mine", "--png", str(png), "--limit", "4"]) == 0
    out = capsys.readouterr().out
    assert "mine: 12 objects" in out and "cups" in out and f"wrote {png} (4 objects)" in out
    with Image.open(png) as im:
        assert im.size[0] > 200 and im.size[1] > 100
    assert main(["objects", "show", "nope"]) == 2
    assert "unknown object set 'nope'" in capsys.readouterr().err


@pytest.mark.parametrize("guarded", [False, True])
def test_a_script_that_loads_objects_at_its_top_level_runs(tmp_path, guarded):
    """A README snippet saved as a script, with or without ``if __name__ == "__main__":``: spawned build workers
    would re-run an unguarded top level (Python stops that with a bootstrapping error), so the build runs in the
    calling process there and in workers otherwise; both build the same objects."""
    import os
    import subprocess
    import sys
    import textwrap

    call = 'print(len(load_objects("procedural", "train", families=["box"], limit=4)), "objects")'
    body = f'if __name__ == "__main__":\n    {call}\n' if guarded else call + "\n"
    script = tmp_path / "snippet.py"
    script.write_text(textwrap.dedent("from omnigrasp.objects import load_objects\n") + body)
    env = {**os.environ, "OMNIGRASP_CACHE": str(tmp_path / "cache")}
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip().endswith("4 objects") and "bootstrapping" not in run.stderr
