"""Convex parts: exact hull vertex sets, mass properties of a union of hulls, and its outer surface."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from ._errors import MeshError

MAX_HULL_VERTICES = 72
"""Vertices per convex part (the reference implementation's limit)."""


def clean_hull(points: np.ndarray, max_vertices: int = MAX_HULL_VERTICES, *, source: str = "hull") -> np.ndarray:
    """The convex hull's vertices of ``points`` as float32 [V, 3], every one an extreme point.

    Hulls over ``max_vertices`` are reduced by farthest-point sampling of their vertices. The result is a
    fixed point: the hull of the float32 vertices has exactly those vertices (the scene re-hulls them).
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    for _ in range(8):
        try:
            with np.errstate(invalid="ignore", divide="ignore"):  # trimesh divides by a zero volume
                hull = trimesh.convex.convex_hull(pts, repair=True)
                volume = float(hull.volume)
        except Exception as err:  # qhull: coplanar or too few points
            raise MeshError(f"{source}: a convex part has no volume ({len(pts)} points, {err})") from err
        span = float(np.ptp(pts, axis=0).max())
        if not span > 0.0 or not volume > 1e-9 * span**3:
            raise MeshError(f"{source}: a convex part has no volume (its {len(pts)} points are flat or coincide)")
        verts = np.asarray(hull.vertices, dtype=np.float64)
        if len(verts) > max_vertices:
            verts = _farthest_points(verts, max_vertices)
        verts32 = verts.astype(np.float32)
        back = verts32.astype(np.float64)
        if len(back) == len(pts) and np.array_equal(_sorted_rows(back), _sorted_rows(pts)):
            return verts32
        pts = back
    raise MeshError(f"{source}: convex part did not settle to a stable vertex set (near-degenerate geometry)")


def convex_excess(mesh: trimesh.Trimesh) -> float | None:
    """How far a closed mesh is from convex: its convex hull's volume over its own, minus 1 (0 for a convex mesh,
    e.g. 0.33 for a thick ring); None where the mesh encloses no well-defined volume (open, inconsistently
    wound, or of zero or negative volume)."""
    if not (mesh.is_watertight and mesh.is_winding_consistent):
        return None
    with np.errstate(invalid="ignore", divide="ignore"):
        volume = float(mesh.volume)
        if not volume > 0.0:
            return None
        return max(0.0, float(mesh.convex_hull.volume) / volume - 1.0)


def hull_mesh(vertices: np.ndarray) -> trimesh.Trimesh:
    """The closed, outward-oriented triangle mesh of a convex part (float64)."""
    return trimesh.convex.convex_hull(np.asarray(vertices, dtype=np.float64), repair=True)


def hull_faces(vertices: np.ndarray) -> np.ndarray:
    """Outward-oriented triangle indices [3·F] int32 of the convex hull of ``vertices``, which must all be extreme points
    (:func:`clean_hull`'s output), in their own order (a Newton mesh takes them with the vertices)."""
    hull = trimesh.convex.convex_hull(np.asarray(vertices, dtype=np.float64), repair=True)
    if len(hull.vertices) != len(vertices):
        raise ValueError(
            f"hull has {len(vertices)} vertices of which only {len(hull.vertices)} lie on its convex hull; "
            "pass the hull's own vertices"
        )
    # map hull vertices back to the input order
    order = {tuple(np.round(v, 9)): i for i, v in enumerate(np.asarray(vertices, dtype=np.float64))}
    remap = np.array([order[tuple(np.round(v, 9))] for v in hull.vertices])
    return remap[hull.faces].astype(np.int32).reshape(-1)


@dataclass(kw_only=True)
class MassProperties:
    """Mass properties of a solid union of convex parts, as the simulator computes them (parts summed)."""

    mass: float
    """Total mass [kg]."""
    volume: float
    """Summed part volume [m³]."""
    com: np.ndarray
    """Centre of mass [3] [m]."""
    inertia: np.ndarray
    """Inertia tensor about the centre of mass [3, 3] [kg·m²]."""


def hulls_mass_properties(hulls: list[np.ndarray], density: float = 1000.0) -> MassProperties:
    """Mass, centre of mass and inertia of convex parts of uniform ``density`` [kg/m³], summed per part
    (overlaps count twice, as they do in Newton's ``compute_inertia``)."""
    meshes = [hull_mesh(h) for h in hulls]
    vols = np.array([m.volume for m in meshes])
    coms = np.array([m.center_mass for m in meshes])
    volume = float(vols.sum())
    if volume <= 0.0:
        raise MeshError("convex parts enclose no volume")
    com = (vols[:, None] * coms).sum(axis=0) / volume
    inertia = np.zeros((3, 3))
    for m, v, c in zip(meshes, vols, coms):
        r = c - com
        # trimesh's moment_inertia is about the part's own centre of mass, for its density (1 by default)
        inertia += density * np.asarray(m.moment_inertia) + density * v * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    return MassProperties(mass=density * volume, volume=volume, com=com, inertia=inertia)


def union_surface(hulls: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The outer surface of a union of convex parts: each hull's triangles clipped against the others.

    A piece of hull i's face is kept where the point just outside it (x + ε·n) lies outside every other
    hull, so faces shared by touching parts vanish; where the point just inside it (x − ε·n) lies in an
    earlier hull j < i, the face coincides with j's own outer face and only j keeps it (no duplicates).
    Returns (vertices [V, 3] float32, faces [F, 3] int32).
    """
    meshes = [hull_mesh(h) for h in hulls]
    planes = [_hull_planes(m) for m in meshes]
    boxes = np.array([[m.bounds[0], m.bounds[1]] for m in meshes])  # [H, 2, 3]
    size = float((boxes[:, 1].max(axis=0) - boxes[:, 0].min(axis=0)).max())
    eps = 1e-6 * size
    out_polys: list[np.ndarray] = []
    for i, m in enumerate(meshes):
        tris = np.asarray(m.vertices)[np.asarray(m.faces)]
        normals = np.asarray(m.face_normals)
        for tri, n in zip(tris, normals):
            lo, hi = tri.min(axis=0) - eps, tri.max(axis=0) + eps
            polys = [tri]
            for j in range(len(meshes)):
                if j == i or np.any(hi < boxes[j, 0]) or np.any(lo > boxes[j, 1]):
                    continue
                nj, dj = planes[j]
                coplanar = j < i and np.any((nj @ n > 1.0 - 1e-9) & (np.abs(dj - n @ tri[0]) < 2.0 * eps))
                for shift in (eps * n, -eps * n) if coplanar else (eps * n,):
                    polys = [piece - shift for p in polys for piece in _subtract_convex(p + shift, nj, dj)]
                if not polys:
                    break
            out_polys.extend(polys)
    verts, faces = [], []
    base = 0
    for p in out_polys:  # convex polygons: fan triangulation
        k = len(p)
        verts.append(p)
        faces.append(np.stack([np.full(k - 2, base), base + np.arange(1, k - 1), base + np.arange(2, k)], axis=1))
        base += k
    mesh = trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=False)
    mesh.merge_vertices(digits_vertex=int(np.ceil(-np.log10(eps))) + 1)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    return np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces, np.int32)


def _hull_planes(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Unique face planes n·x = d (outward n) of a convex mesh."""
    n = np.asarray(mesh.face_normals, dtype=np.float64)
    d = np.einsum("fi,fi->f", n, np.asarray(mesh.vertices)[np.asarray(mesh.faces)[:, 0]])
    key = np.round(np.concatenate([n, d[:, None] * 1e3], axis=1), 9)
    _, idx = np.unique(key, axis=0, return_index=True)
    return n[idx], d[idx]


def _clip(poly: np.ndarray, n: np.ndarray, d: float, keep_outside: bool) -> np.ndarray:
    """Sutherland–Hodgman: the part of a convex polygon with n·x ≤ d (or ≥ d when ``keep_outside``)."""
    s = poly @ n - d
    if keep_outside:
        s = -s
    out = []
    k = len(poly)
    for a in range(k):
        b = (a + 1) % k
        pa, pb, sa, sb = poly[a], poly[b], s[a], s[b]
        if sa <= 0.0:
            out.append(pa)
        if (sa < 0.0 < sb) or (sb < 0.0 < sa):
            out.append(pa + (pb - pa) * (sa / (sa - sb)))
    return np.asarray(out) if len(out) >= 3 else np.zeros((0, 3))


def _subtract_convex(poly: np.ndarray, normals: np.ndarray, offsets: np.ndarray) -> list[np.ndarray]:
    """Convex pieces of ``poly`` outside the open convex set {x: n_k·x < d_k for all k}."""
    s = poly @ normals.T - offsets  # [P, K]
    if np.any(np.all(s >= 0.0, axis=0)):  # wholly outside one plane: untouched
        return [poly]
    if np.all(s < 0.0):  # wholly inside
        return []
    pieces = []
    rest = poly
    for k in np.flatnonzero(np.any(s > 0.0, axis=0)):
        outside = _clip(rest, normals[k], offsets[k], keep_outside=True)
        if len(outside) and _area(outside) > 0.0:
            pieces.append(outside)
        rest = _clip(rest, normals[k], offsets[k], keep_outside=False)
        if len(rest) == 0:
            break
    return pieces


def _area(poly: np.ndarray) -> float:
    return 0.5 * float(np.linalg.norm(np.cross(poly[1:-1] - poly[0], poly[2:] - poly[0]).sum(axis=0)))


def _farthest_points(points: np.ndarray, count: int) -> np.ndarray:
    """``count`` points spread over ``points`` by greedy farthest-point sampling (deterministic)."""
    centre = points.mean(axis=0)
    chosen = [int(np.argmax(np.linalg.norm(points - centre, axis=1)))]
    dist = np.linalg.norm(points - points[chosen[0]], axis=1)
    for _ in range(count - 1):
        k = int(np.argmax(dist))
        chosen.append(k)
        dist = np.minimum(dist, np.linalg.norm(points - points[k], axis=1))
    return points[np.sort(chosen)]


def _sorted_rows(a: np.ndarray) -> np.ndarray:
    return a[np.lexsort(a.T[::-1])]
