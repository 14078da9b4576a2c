"""Convex parts: hull vertex sets, mass properties, the union surface, canonical frames; the procedural set."""

import collections

import numpy as np
import pytest
import trimesh

from omnigrasp.objects import (
    PROCEDURAL_FAMILIES,
    MeshError,
    asset_from_parts,
    clean_hull,
    hulls_mass_properties,
    procedural_recipes,
    shapes,
    union_surface,
)


def _area(vertices, faces) -> float:
    return float(trimesh.Trimesh(vertices, faces, process=False).area)


def test_clean_hull_drops_interior_points_and_is_a_fixed_point():
    cube = shapes.box((0.1, 0.1, 0.1))
    pts = np.concatenate([cube, [[0.0, 0.0, 0.0], [0.01, 0.02, -0.01]]])  # two interior points
    v = clean_hull(pts)
    assert v.dtype == np.float32 and len(v) == 8
    assert len(trimesh.convex.convex_hull(v.astype(np.float64)).vertices) == 8  # the scene re-hulls: same 8
    ball = trimesh.creation.icosphere(subdivisions=2).vertices * 0.05  # 162 vertices, all extreme
    assert len(clean_hull(ball, max_vertices=72)) <= 72
    with pytest.raises(MeshError, match="no volume"):
        clean_hull([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])


def test_mass_properties_of_a_box_by_hand():
    # 10 x 20 x 30 cm at 1000 kg/m³: m = 6 kg, I_xx = m(0.2² + 0.3²)/12 = 0.065, I_yy = m(0.1² + 0.3²)/12 = 0.05,
    # I_zz = m(0.1² + 0.2²)/12 = 0.025 kg·m²
    p = hulls_mass_properties([shapes.box((0.1, 0.2, 0.3), (1.0, 2.0, 3.0))])
    assert p.mass == pytest.approx(6.0)
    np.testing.assert_allclose(p.com, [1.0, 2.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(p.inertia, np.diag([0.065, 0.05, 0.025]), atol=1e-9)


def test_two_parts_move_to_their_common_centre_of_mass():
    # a 10 cm cube (1 kg) at x = 0 and a 10 x 10 x 20 cm block (2 kg) beside it at x = 0.1, both on z = 0:
    # COM x = (1·0 + 2·0.1)/3 = 0.0667, z = (1·0.05 + 2·0.1)/3 = 0.0833; so the rest height is 0.0833
    a = shapes.box((0.1, 0.1, 0.1), (0.0, 0.0, 0.05))
    b = shapes.box((0.1, 0.1, 0.2), (0.1, 0.0, 0.1))
    asset = asset_from_parts([a, b], name="step", family="test")
    assert asset.meta["mass"] == pytest.approx(3.0, rel=1e-6)
    np.testing.assert_allclose(asset.meta["origin_in_source"], [0.2 / 3, 0.0, 0.25 / 3], atol=1e-7)
    assert asset.rest_height == pytest.approx(0.25 / 3, abs=1e-6)
    np.testing.assert_allclose(asset.meta["com_offset"], 0.0, atol=1e-6)  # origin at the centre of mass


def test_union_surface_of_an_L_has_the_area_worked_out_by_hand():
    # L of two 2 cm thick boxes: 10 x 2 cm along x, 2 x 6 cm along y, overlapping in a 2 x 2 cm corner.
    # top + bottom: 2·(10·2 + 2·6 − 2·2) = 56 cm²; sides: perimeter 2·(10 + 6) = 32 cm × 2 cm = 64 cm²;
    # total 120 cm² (the overlap's inner faces are gone)
    a = shapes.box((0.10, 0.02, 0.02), (0.05, 0.01, 0.01))
    b = shapes.box((0.02, 0.06, 0.02), (0.01, 0.03, 0.01))
    v, f = union_surface([a, b])
    assert _area(v, f) == pytest.approx(120e-4, rel=1e-6)
    # two 4 cm cubes side by side touching along a face: 2·6·16 − 2·16 = 160 cm² (the shared face vanishes)
    c1 = shapes.box((0.04, 0.04, 0.04), (0.0, 0.0, 0.0))
    c2 = shapes.box((0.04, 0.04, 0.04), (0.04, 0.0, 0.0))
    v, f = union_surface([c1, c2])
    assert _area(v, f) == pytest.approx(160e-4, rel=1e-6)


def test_procedural_set_is_large_varied_fixed_and_household_sized():
    recipes = procedural_recipes()
    assert len(recipes) == 312 and len(set(r.name for r in recipes)) == 312
    fams = collections.Counter(r.family for r in recipes)
    assert len(fams) == len(PROCEDURAL_FAMILIES) == 14 and min(fams.values()) >= 12
    # per family of 24: round(2.4) = 2 val, 2 test; of 12: 1 and 1 → 12·20 + 2·10 = 260 train, 26 val, 26 test
    assert collections.Counter(r.split for r in recipes) == {"train": 260, "val": 26, "test": 26}
    again = procedural_recipes()
    assert [(r.name, r.params, r.split) for r in again] == [(r.name, r.params, r.split) for r in recipes]
    longest = np.array([r.extents().max() for r in recipes])
    assert longest.min() >= 0.03 - 1e-9 and longest.max() <= 0.25
    decomposed = {r.family for r in recipes if r.decomposed}
    assert decomposed == {"ring", "star"}  # the only families that need CoACD


def test_every_convex_family_builds_within_the_part_limits():
    recipes = procedural_recipes()
    first = {}
    for r in recipes:
        if not r.decomposed and r.family not in first:
            first[r.family] = r
    expected_parts = {"mug": 19, "bowl": 25, "bottle": 3, "box": 1, "sphere": 1}  # 12 wall + 1 base + 6 handle, ...
    for fam, r in first.items():
        asset = r.build()
        assert asset.hull_count == r.part_count() <= 32
        assert max(len(h) for h in asset.hulls) <= 72
        if fam in expected_parts:
            assert asset.hull_count == expected_parts[fam], fam
        np.testing.assert_allclose(asset.meta["com_offset"], 0.0, atol=1e-6)
        assert asset.rest_height > 0.0 and len(asset.faces) > 0
        np.testing.assert_allclose(asset.extents, r.extents(), atol=2e-6)  # the geometry the description reports


def test_a_star_goes_through_coacd_into_several_parts():
    star = next(r for r in procedural_recipes() if r.family == "star")
    asset = star.build()
    # a 5- to 7-pointed star cannot be one convex part; CoACD returns a handful, each within 72 vertices
    assert 2 <= asset.hull_count <= 32 and max(len(h) for h in asset.hulls) <= 72
    assert asset.meta["watertight"] is True
    # its parts cover the star: their summed volume is within 10 % of the mesh's own volume
    v, f = star.geometry()
    assert asset.meta["volume"] == pytest.approx(trimesh.Trimesh(v, f).volume, rel=0.1)
