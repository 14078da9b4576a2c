"""Basis Point Set shape codes: the shipped basis, the Warp kernel against a numpy reference, invariances."""

import numpy as np
import torch
import trimesh

from omnigrasp.objects import (
    ObjectAsset,
    box_asset,
    bps_codes,
    bps_normalization,
    compute_bps,
    load_bps_basis,
    make_bps_basis,
)


def _segment_distance(p, a, b):
    ab = b - a
    t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def _reference_codes(basis, vertices, faces):
    """Brute force in float64: per triangle, the plane distance where the projection falls inside the
    triangle, otherwise the nearest of its three edges."""
    centre, scale = bps_normalization(vertices[np.unique(faces)])
    v = (np.asarray(vertices, np.float64) - centre) * scale
    p = np.asarray(basis, np.float64)
    best = np.full(len(p), np.inf)
    for a, b, c in v[faces]:
        n = np.cross(b - a, c - a)
        n /= np.linalg.norm(n)
        d = (p - a) @ n
        q = p - d[:, None] * n
        inside = np.ones(len(p), bool)
        for x, y in ((a, b), (b, c), (c, a)):
            inside &= (np.cross(y - x, q - x) @ n) >= 0.0
        dist = np.where(
            inside, np.abs(d), np.minimum.reduce([_segment_distance(p, a, b), _segment_distance(p, b, c), _segment_distance(p, c, a)])
        )
        best = np.minimum(best, dist)
    return best


def test_shipped_basis_is_the_seeded_draw_inside_the_unit_ball():
    basis = load_bps_basis()
    assert basis.shape == (512, 3) and basis.dtype == np.float32
    np.testing.assert_array_equal(basis, make_bps_basis())
    r = np.linalg.norm(basis, axis=1)
    assert r.max() <= 1.0
    # uniform in the ball: P(r < 0.5) = 0.5³ = 1/8, i.e. 64 of 512 expected (binomial σ ≈ 7.5)
    assert 40 <= int((r < 0.5).sum()) <= 88


def test_kernel_matches_numpy_reference():
    basis = load_bps_basis()
    meshes = [
        trimesh.creation.box(extents=(0.04, 0.1, 0.07)),
        trimesh.creation.icosphere(subdivisions=1, radius=0.03),
        trimesh.Trimesh([[0, 0, 0], [0.1, 0, 0], [0, 0.05, 0], [0.01, 0.01, 0.08]], [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]),
    ]
    surfaces = [(np.asarray(m.vertices), np.asarray(m.faces)) for m in meshes]
    codes = compute_bps(surfaces)
    assert codes.shape == (3, 512) and codes.dtype == np.float32
    for k, (v, f) in enumerate(surfaces):
        np.testing.assert_allclose(codes[k], _reference_codes(basis, v, f), atol=1e-5, rtol=0)


def test_code_of_a_cube_at_its_centre_by_hand():
    # a cube of half-side 1: centred, its corners at distance √3 map to the unit sphere, so its faces lie
    # at 1/√3 = 0.57735 from the centre; a basis point at the centre reads 1/√3, one at (0.5, 0, 0) reads
    # 1/√3 − 0.5 = 0.07735 (inside, nearest the +x face)
    cube = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    basis = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]], np.float32)
    codes = compute_bps([(cube.vertices, cube.faces)], basis=basis)
    np.testing.assert_allclose(codes[0], [1 / np.sqrt(3), 1 / np.sqrt(3) - 0.5], atol=1e-6)


def test_codes_ignore_vertex_order_and_follow_shape():
    rng = np.random.default_rng(0)
    mesh = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=16)
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    perm = rng.permutation(len(v))
    inverse = np.argsort(perm)
    v2, f2 = v[perm], inverse[f][rng.permutation(len(f))]  # same surface, vertices and faces reordered
    f2 = np.roll(f2, 1, axis=1)  # and each triangle starting at another corner
    box = trimesh.creation.box(extents=(0.06, 0.06, 0.1))
    a, b, c = compute_bps([(v, f), (v2, f2), (box.vertices, box.faces)])
    np.testing.assert_allclose(a, b, atol=1e-7)
    assert np.abs(a - c).max() > 0.05  # a cylinder and a box of the same size read differently


def test_bps_codes_tensor_per_world():
    small, tall = box_asset((0.02, 0.02, 0.02), name="small"), box_asset((0.02, 0.02, 0.08), name="tall")
    codes = bps_codes([small, tall], object_ids=[1, 0, 1], device="cpu")
    assert isinstance(codes, torch.Tensor) and codes.shape == (3, 512) and codes.dtype == torch.float32
    torch.testing.assert_close(codes[0], codes[2])
    assert small.bps is not None and tall.bps is not None  # computed once, kept on the assets
    # a cube is scale-free: a 2 cm and a 4 cm cube share a code
    big = ObjectAsset(name="big", hulls=[small.hulls[0] * 2], vertices=small.vertices * 2, faces=small.faces)
    torch.testing.assert_close(bps_codes([big])[0], codes[1], atol=1e-6, rtol=0)
