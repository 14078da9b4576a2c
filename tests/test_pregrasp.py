"""Pre-grasp synthesis, the floating-hand lift test and the pre-grasp cache (CPU, small)."""

import sys

import numpy as np
import pytest
import torch
import trimesh

from omnigrasp.grasps import (
    ConvexPartsSDF,
    LiftTestCfg,
    PreGraspBank,
    PreGraspSynthesisCfg,
    attach_pregrasps,
    build_pregrasps,
    ensure_pregrasps,
    hand_slot_bodies,
    lift_test,
    load_pregrasps,
    pregrasp_cache_path,
    save_pregrasps,
    synthesize_pregrasps,
)
from omnigrasp.objects import asset_from_parts, box_asset
from omnigrasp.rotations import quat_apply
from omnigrasp.sim import HumanoidKinematics, load_humanoid_spec

# fewer approaches than the default (8 yaws × 3 elevations) keep each synthesis around a second on CPU
FAST = PreGraspSynthesisCfg(yaws=6, refine_rounds=1, refine_keep=8, max_grasps=6)


def _cylinder(radius: float, height: float, name: str):
    ang = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
    ring = np.stack([radius * np.cos(ang), radius * np.sin(ang), np.zeros_like(ang)], 1)
    pts = np.concatenate([ring, ring + np.array([0.0, 0.0, height])])
    return asset_from_parts([pts], name=name, family="cylinder")


def _sphere(radius: float, name: str):
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=radius)
    return asset_from_parts([np.asarray(mesh.vertices)], name=name, family="sphere")


@pytest.fixture(scope="module")
def spec():
    return load_humanoid_spec()


@pytest.fixture(scope="module")
def shapes(spec):
    objs = {
        "box": box_asset((0.03, 0.03, 0.03), name="box6"),
        "cylinder": _cylinder(0.03, 0.12, "cyl"),
        "sphere": _sphere(0.04, "ball"),
    }
    return {k: (o, synthesize_pregrasps(o, spec, FAST)) for k, o in objs.items()}


def _signed_distance(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Independent exact signed distance to a convex mesh: brute-force closest points on every triangle,
    negative where the point is behind every face plane."""
    tris = mesh.triangles
    p = np.repeat(points, len(tris), axis=0)
    t = np.tile(tris, (len(points), 1, 1))
    closest = trimesh.triangles.closest_point(t, p)
    dist = np.linalg.norm(closest - p, axis=1).reshape(len(points), len(tris)).min(1)
    planes = (points @ mesh.face_normals.T - np.einsum("ij,ij->i", mesh.face_normals, mesh.triangles_center)).max(1)
    return np.where(planes < 0.0, planes, dist)


def _hand_geoms(spec, grasp, side: str):
    """Capsule segments sampled at 9 points (with radii), palm-box surface points, and fingertip ends."""
    h = 0 if side == "L" else 1
    slots = hand_slot_bodies(spec)
    bodies = [spec.body_index(f"{side}_Wrist"), *spec.hand_bodies(side)]
    points, radii, tips = [], [], []
    for b in bodies:
        pos, rot = grasp.body_pos[slots.index(b)], grasp.body_rot[slots.index(b)]
        q = torch.tensor(rot)
        g = spec.bodies[b].geom
        if g.type == "capsule":
            a, e = np.asarray(g.fromto[:3]), np.asarray(g.fromto[3:])
            local = np.stack([a + t * (e - a) for t in np.linspace(0.0, 1.0, 9)])
            world = pos + quat_apply(q.expand(9, 4), torch.tensor(local, dtype=torch.float32)).numpy()
            points.append(world)
            radii.append(np.full(9, g.radius))
            if spec.body_names[b].endswith("3"):
                tips.append((spec.body_names[b], world[-1], g.radius))
        else:
            s = np.linspace(-1.0, 1.0, 7)
            grid = np.array([[x, y, z] for x in s for y in s for z in (-1.0, 1.0)]) * np.asarray(g.half) + np.asarray(g.at)
            world = pos + quat_apply(q.expand(len(grid), 4), torch.tensor(grid, dtype=torch.float32)).numpy()
            points.append(world)
            radii.append(np.zeros(len(grid)))
    return np.concatenate(points), np.concatenate(radii), tips, h


def test_sdf_values_by_hand():
    sdf = ConvexPartsSDF(box_asset((0.05, 0.03, 0.02)))
    pts = torch.tensor([[0.08, 0.0, 0.0], [0.07, 0.045, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.015], [0.12, 0.1, 0.0]])
    # (0.08, 0, 0): 3 cm off the +x face; (0.07, 0.045, 0): nearest the edge at (0.05, 0.03),
    # √(0.02² + 0.015²) = 2.5 cm; the centre: 2 cm inside (the z faces are nearest); (0, 0, 0.015): 5 mm under
    # the top face; (0.12, 0.1, 0): from the edge √(0.07² + 0.07²) = 9.90 cm
    exact = [0.03, 0.025, -0.02, -0.005, 0.0989949]
    np.testing.assert_allclose(sdf.exact_sdf(pts).numpy(), exact, atol=1e-6)
    # the plane test is exact inside and in face regions, a lower bound off edges: max(0.02, 0.015), max(0.07, 0.07)
    np.testing.assert_allclose(sdf.plane_sdf(pts)[0].numpy(), [0.03, 0.02, -0.02, -0.005, 0.07], atol=1e-6)
    # the grid (3 mm cells) is within 1 mm of exact within its 4 cm band; beyond the band and the grid's 7 cm
    # margin it reads the plane test at the border: (0.12, 0.1, 0) clamps to (0.12, 0.1, 0), inside the grid
    # box (x up to 0.05 + 0.07, y up to 0.03 + 0.07), where only the lower bound 0.07 is kept
    np.testing.assert_allclose(sdf.sample(pts).numpy(), [0.03, 0.025, -0.02, -0.005, 0.07], atol=1e-3)
    n = sdf.normal(torch.tensor([[0.07, 0.0, 0.0]]))[0].numpy()
    np.testing.assert_allclose(n, [1.0, 0.0, 0.0], atol=1e-3)


@pytest.mark.parametrize("shape", ["box", "cylinder", "sphere"])
def test_pregrasp_distance_and_penetration_bounds(spec, shapes, shape):
    asset, grasps = shapes[shape]
    assert grasps, f"no pre-grasp for the {shape}"
    mesh = trimesh.convex.convex_hull(np.asarray(asset.hulls[0], np.float64))
    table_z = -asset.rest_height
    kin = HumanoidKinematics(spec)
    slots = hand_slot_bodies(spec)
    for g in grasps:
        assert g.source == "synthesized" and np.isfinite(g.score)
        for side in ("L", "R"):
            pts, radii, tips, h = _hand_geoms(spec, g, side)
            if not g.hands[h]:
                continue
            # the stored body poses are the FK of the stored wrist pose and finger angles
            wrist = torch.tensor(g.wrist_pose[h])
            bodies, pos, _ = kin.subtree_forward(spec.body_index(f"{side}_Wrist"), wrist[:3], wrist[3:], torch.tensor(g.finger_q[h]))
            np.testing.assert_allclose(pos.numpy(), g.body_pos[[slots.index(b) for b in bodies]], atol=1e-5)
            gaps = _signed_distance(mesh, pts) - radii
            assert gaps.min() >= -0.002, f"{shape}: a {side} hand geom penetrates {-gaps.min() * 1000:.1f} mm"
            assert (pts[:, 2] - radii).min() >= table_z - 1e-4, f"{shape}: the {side} hand goes below the table"
            touching = g.meta[f"{side}_touching"]
            for name, tip, r in tips:
                finger = ("Index", "Middle", "Pinky", "Ring", "Thumb").index(name[2:-1])
                gap = float(_signed_distance(mesh, tip[None])[0]) - r
                if touching[finger] and not all(g.hands):  # two-hand grasps hold by the palms
                    assert 0.005 - 2e-4 <= gap <= 0.03 + 2e-4, f"{shape}: touching {name} tip {gap * 100:.2f} cm from the surface"
            # the palm faces the surface: its centre within 6 cm (cfg.palm_max_gap), its normal within 60° of
            # the way into the object (cosine ≥ 0.5)
            palm = g.meta[f"{side}_palm_gap_m"]
            assert palm <= FAST.palm_max_gap + 1e-6 and g.meta[f"{side}_palm_facing"] >= 0.5
        if not all(g.hands):
            assert g.meta["opposition"] >= 0.5  # the thumb's force opposes the fingers'


def test_box_gets_one_hand_grasp_and_wide_object_a_bimanual_one(spec, shapes):
    _, grasps = shapes["box"]
    assert any(sum(g.hands) == 1 for g in grasps)
    wide = box_asset((0.175, 0.1, 0.075), name="wide35")  # 35 cm across x
    wg = synthesize_pregrasps(wide, spec, FAST)
    both = [g for g in wg if all(g.hands)]
    assert both, "a 35 cm wide box needs a two-hand grasp"
    for g in both:
        # palms face each other: their normals (wrist −z) point in opposite directions
        nl = quat_apply(torch.tensor(g.wrist_pose[0, 3:]), torch.tensor([0.0, 0.0, -1.0]))
        nr = quat_apply(torch.tensor(g.wrist_pose[1, 3:]), torch.tensor([0.0, 0.0, -1.0]))
        assert float(nl @ nr) < -0.8
        # the palm-to-palm axis lies along a direction where the box is at least 15 cm wide
        axis = (g.wrist_pose[0, :3] - g.wrist_pose[1, :3])[:2]
        width = np.abs(axis / np.linalg.norm(axis)) @ np.array([0.35, 0.2])
        assert width >= 0.15
    assert max(wg, key=lambda g: g.score) in both  # too wide for one hand: a two-hand grasp ranks first


def test_synthesis_is_seeded(spec, shapes):
    asset, grasps = shapes["box"]
    again = synthesize_pregrasps(asset, spec, FAST)
    assert len(again) == len(grasps)
    for a, b in zip(grasps, again):
        np.testing.assert_array_equal(a.wrist_pose, b.wrist_pose)
        np.testing.assert_array_equal(a.finger_q, b.finger_q)
        assert a.score == b.score
    other = synthesize_pregrasps(asset, spec, PreGraspSynthesisCfg(**{**FAST.__dict__, "seed": 1}))
    assert not np.array_equal(other[0].wrist_pose, grasps[0].wrist_pose)


def test_lift_test_reports_held_and_dropped(spec, shapes):
    asset, grasps = shapes["cylinder"]
    good = grasps[0]
    # the same grasp with the hand 15 cm above: it closes on air and the object stays on the table
    away = type(good)(**{**good.__dict__, "wrist_pose": good.wrist_pose.copy(), "meta": dict(good.meta)})
    away.wrist_pose[:, 2] += 0.15
    cfg = LiftTestCfg(settle_s=0.02, close_s=0.2, squeeze_s=0.1, lift_s=0.25, hold_s=0.1, lift_m=0.08)
    res = lift_test([asset], [[good, away]], spec, cfg, device="cpu")
    assert [(r.object_index, r.grasp_index) for r in res] == [(0, 0), (0, 1)]
    assert all(r.finite for r in res)
    assert not res[1].held and abs(res[1].lift_m) < 0.01  # never lifted
    r = res[0]
    assert r.held == (r.lift_m >= cfg.held_fraction * 0.08 and r.slip_m <= cfg.max_slip and r.hold_slip_m <= cfg.max_hold_slip)
    # the best grasp of a 6 cm wide, 12 cm tall cylinder holds (seen: rose 7.8 cm for the wrists' 8 cm, slid
    # 1.3 cm in hand, 0.25 cm of it during the hold)
    assert r.held
    # more worlds than max_worlds: batches of whole objects, indices as if run at once
    split = lift_test([asset, asset], [[good], [away]], spec, LiftTestCfg(**{**cfg.__dict__, "max_worlds": 1}), device="cpu")
    assert [(s.object_index, s.grasp_index, s.held) for s in split] == [(0, 0, True), (1, 0, False)]


def test_lift_test_two_hands_hold_a_heavy_box_without_pumping_energy(spec):
    """A 17 × 19 × 16 cm box (5.2 kg) in two palms: the wrist drives are stable at the 1/120 s step, so the box
    follows the wrists (it never rises faster than them) and holds. With the earlier stiffer wrist slides
    (2·10⁴ N/m, ω·dt ≈ 2) every two-hand grasp of such a box squeezed it out and flung it off."""
    heavy = box_asset((0.085, 0.095, 0.08), name="heavy")
    both = [g for g in synthesize_pregrasps(heavy, spec, FAST) if all(g.hands)][:2]
    assert both, "a 17 × 19 cm box gets two-hand grasps"
    cfg = LiftTestCfg()
    trace: list = []
    res = lift_test([heavy], [both], spec, cfg, device="cpu", trace=trace)
    poses = torch.stack(trace)  # [T, worlds, bodies, 7]: body 0 the object, 1 the left wrist, 17 the right
    rise_obj = poses[:, :, 0, 2] - poses[0, :, 0, 2]
    rise_wrists = (poses[:, :, 1, 2] + poses[:, :, 17, 2]) / 2 - (poses[0, :, 1, 2] + poses[0, :, 17, 2]) / 2
    assert float((rise_obj - rise_wrists).max()) < 0.01
    assert [r.held for r in res] == [True] * len(both)


def test_cache_round_trip_and_attach(spec, shapes, tmp_path, monkeypatch):
    monkeypatch.setenv("OMNIGRASP_CACHE", str(tmp_path))
    asset, _ = shapes["box"]
    fresh = box_asset((0.03, 0.03, 0.03), name="box6")
    report = build_pregrasps([asset], spec=spec, cfg=FAST, validate=False, workers=1, progress=False)
    assert report.cached == 0 and report.usable[0]
    assert asset.meta["pregrasps"] == report.usable[0]
    path = pregrasp_cache_path(fresh, spec)
    assert path.is_file()
    stored, header = load_pregrasps(path)
    assert not header["validated"] and len(stored) == len(report.grasps[0])
    np.testing.assert_array_equal(stored[0].meta["close_q"], report.grasps[0][0].meta["close_q"])
    assert attach_pregrasps([fresh], spec=spec) == 1
    np.testing.assert_array_equal(fresh.meta["pregrasps"][0].body_pos, report.usable[0][0].body_pos)
    bank = PreGraspBank([fresh.meta["pregrasps"]], "cpu")
    assert bank.poses.shape == (1, len(report.usable[0]), 32, 7)
    again = build_pregrasps([box_asset((0.03, 0.03, 0.03), name="box6")], spec=spec, cfg=FAST, validate=False,
                            workers=1, progress=False)
    assert again.cached == 1 and not again.synth_seconds
    # other settings synthesise again and replace the entry
    other = build_pregrasps([fresh], spec=spec, cfg=PreGraspSynthesisCfg(**{**FAST.__dict__, "max_grasps": 2}), validate=False,
                            workers=1, progress=False)
    assert other.cached == 0 and len(load_pregrasps(path)[0]) <= 2


def test_cli_pregrasp(tmp_path, monkeypatch, capsys):
    from omnigrasp.cli import main

    monkeypatch.setenv("OMNIGRASP_CACHE", str(tmp_path))
    png = tmp_path / "grasps.png"
    argv = ["objects", "pregrasp", "procedural", "--family", "box", "--limit", "1", "--no-validate", "--workers", "1",
            "--max-grasps", "3", "--show", str(png)]
    assert main(argv) == 0
    assert png.is_file() and png.stat().st_size > 10_000
    assert "1 objects, 0 from the cache" in capsys.readouterr().out
    assert main(argv[:-2]) == 0  # the second run reads the cache
    assert "1 objects, 1 from the cache" in capsys.readouterr().out
    # a set that does not exist is one clear line and exit code 2, not a traceback
    assert main(["objects", "pregrasp", "no-such-set"]) == 2
    assert "no-such-set" in capsys.readouterr().err


def test_pregrasp_holds_synth_overrides_are_typed_and_checked():
    """The benchmark's --synth KEY=VALUE: values take the field's type (tuples split on commas); unknown keys or
    a missing '=' stop with a message naming the item."""
    from benchmarks.pregrasp_holds import cfg_overrides

    def synth_overrides(items):
        return cfg_overrides(PreGraspSynthesisCfg, items, "--synth")

    got = synth_overrides(["table_clearance=0.002", "top_pitch_deg=0,35", "max_grasps=12", "bimanual=false", "hands=R"])
    assert got == {"table_clearance": 0.002, "top_pitch_deg": (0.0, 35.0), "max_grasps": 12, "bimanual": False, "hands": ("R",)}
    assert isinstance(got["max_grasps"], int)
    with pytest.raises(SystemExit, match="no_such_field"):
        synth_overrides(["no_such_field=1"])
    with pytest.raises(SystemExit, match="max_grasps"):
        synth_overrides(["max_grasps"])
    assert cfg_overrides(LiftTestCfg, ["wrist_ke=5000", "cuda_graph=0"], "--lift") == {"wrist_ke": 5000.0, "cuda_graph": False}
    with pytest.raises(SystemExit, match=r"--lift 'wrist_k=1'.*LiftTestCfg"):
        cfg_overrides(LiftTestCfg, ["wrist_k=1"], "--lift")


def test_ensure_pregrasps_synthesises_only_objects_never_built(spec, tmp_path, monkeypatch):
    """What demo, eval and play call first: cached grasps are attached, an object whose synthesis ran and left none
    is not synthesised again, and only never-built objects are (with build_pregrasps' defaults)."""
    store = sys.modules[ensure_pregrasps.__module__]  # where it looks build_pregrasps up

    monkeypatch.setenv("OMNIGRASP_CACHE", str(tmp_path))
    built = box_asset((0.03, 0.03, 0.03), name="built")
    build_pregrasps([built], spec=spec, cfg=FAST, validate=False, workers=1, progress=False)
    empty = box_asset((0.031, 0.03, 0.03), name="empty")
    save_pregrasps(pregrasp_cache_path(empty, spec), "empty", [], {"validated": True})
    new = box_asset((0.032, 0.03, 0.03), name="new")
    calls = []
    monkeypatch.setattr(store, "build_pregrasps", lambda assets, **kw: calls.append([a.name for a in assets]))
    objects = [box_asset((0.03, 0.03, 0.03), name="built"), empty, new]
    assert ensure_pregrasps(objects, spec=spec) == ["new"]
    assert calls == [["new"]]
    assert objects[0].meta["pregrasps"] and "pregrasps" not in empty.meta
    calls.clear()
    assert ensure_pregrasps(objects[:2], spec=spec) == [] and not calls
