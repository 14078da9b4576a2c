"""Reading and checking triangle meshes (obj, stl, ply, glb/gltf, off) and decimating large ones."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import trimesh

from ._errors import MeshError, MeshWarning

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")
"""File types the pipeline reads."""
MIN_SIZE = 0.01
"""Smallest accepted longest side of an object without an explicit scale [m]."""
MAX_SIZE = 1.5
"""Largest accepted longest side of an object without an explicit scale [m]."""
MAX_VERTICES = 50_000
"""Meshes with more vertices are decimated first."""


def read_mesh(path: str | Path) -> trimesh.Trimesh:
    """Read one mesh file as a single triangle mesh (a glTF scene is flattened with its transforms).

    Raises :class:`MeshError` for a missing, unsupported or unreadable file and for one without triangles.
    """
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"{path}: no such file; check the path")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise MeshError(
            f"{path}: unsupported mesh type {path.suffix!r}; convert it to one of {', '.join(MESH_SUFFIXES)}"
        )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = trimesh.load(str(path), force="mesh", process=False)
    except Exception as err:  # trimesh's loaders raise many types (ValueError, KeyError, struct.error, ...)
        raise MeshError(
            f"{path}: cannot read it as {path.suffix.lstrip('.').upper()} ({type(err).__name__}: {err}); "
            "re-export it from a mesh tool (Blender, MeshLab) as a triangle mesh"
        ) from err
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise MeshError(
            f"{path}: holds no triangles (empty geometry or a point cloud); export the object's surface as a mesh"
        )
    return loaded


def check_mesh(mesh: trimesh.Trimesh, source: str, *, scale: float | None = None) -> trimesh.Trimesh:
    """Validate and clean one mesh: finite, non-degenerate, with volume and a plausible size.

    Without ``scale`` the longest side must lie in [1 cm, 1.5 m] (the error suggests a unit scale);
    with one, the mesh is scaled and only warned about when the result lies outside that range.
    Non-watertight meshes are accepted with a :class:`MeshWarning`. Returns a cleaned copy [m].
    """
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if len(vertices) == 0 or len(faces) == 0:
        raise MeshError(f"{source}: holds no triangles; export the object's surface as a mesh")
    bad = ~np.isfinite(vertices).all(axis=1)
    if bad.any():
        rows = np.flatnonzero(bad)
        raise MeshError(
            f"{source}: {len(rows)} vertex(es) with NaN or Inf coordinates (first rows {rows[:5].tolist()}); "
            "repair or re-export the mesh"
        )
    if scale is not None:
        if not (np.isfinite(scale) and scale > 0):
            raise MeshError(f"{source}: scale must be a positive number, got {scale!r}")
        vertices = vertices * float(scale)
    mesh = trimesh.Trimesh(vertices, faces, process=True)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise MeshError(f"{source}: every triangle is degenerate (zero area); export the object's real surface")
    extents = mesh.extents
    longest = float(extents.max())
    if longest <= 0.0 or float(extents.min()) <= 1e-6 * longest:
        raise MeshError(
            f"{source}: zero volume: the mesh is flat (its bounding box is {_fmt_extents(extents)}); "
            "a graspable object needs thickness: give it a solid or a shell of a few millimetres"
        )
    size_ok = MIN_SIZE <= longest <= MAX_SIZE
    if not size_ok and scale is None:
        raise MeshError(f"{source}: longest side {longest:.4g} m is outside [{MIN_SIZE}, {MAX_SIZE}] m; {_scale_hint(longest)}")
    if not size_ok:
        warnings.warn(
            f"{source}: after scale={scale} the longest side is {longest:.4g} m, outside the usual "
            f"[{MIN_SIZE}, {MAX_SIZE}] m of graspable objects",
            MeshWarning,
            stacklevel=2,
        )
    try:
        hull_volume = float(mesh.convex_hull.volume)
    except Exception as err:  # qhull fails on coplanar input
        raise MeshError(f"{source}: zero volume: its vertices lie in one plane; give the object thickness") from err
    if hull_volume <= 1e-9 * longest**3:
        raise MeshError(f"{source}: zero volume (convex hull {hull_volume:.3g} m³); give the object thickness")
    if mesh.is_watertight:
        volume = float(mesh.volume)
        if volume < 0.0:
            mesh.invert()  # inside-out winding: flip it rather than fail
            volume = -volume
        if volume < 1e-3 * hull_volume:
            raise MeshError(
                f"{source}: zero volume: the closed surface encloses {volume:.3g} m³ (its convex hull "
                f"{hull_volume:.3g} m³), it folds onto itself; export the object as a solid"
            )
    else:
        open_edges = len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))
        closed = close_holes(mesh)
        if closed is not None and closed.is_watertight and closed.volume > 1e-3 * hull_volume:
            warnings.warn(
                f"{source}: mesh is not watertight ({open_edges} open edges); accepted: its holes were capped "
                "(a fan per hole) to make it a closed solid",
                MeshWarning,
                stacklevel=2,
            )
            return closed
        warnings.warn(
            f"{source}: mesh is not watertight ({open_edges} open edges) and its holes could not be capped; accepted: "
            "CoACD remeshes it as a thin shell (slower, and its mass is the shell's); close it for an exact solid",
            MeshWarning,
            stacklevel=2,
        )
    return mesh


def close_holes(mesh: trimesh.Trimesh) -> trimesh.Trimesh | None:
    """Cap every hole of a mesh whose boundary forms simple loops: a fan of triangles to each loop's
    centroid, wound to match the neighbouring faces. None when the boundary is not a set of simple loops."""
    faces = np.asarray(mesh.faces, dtype=np.int64)
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    once = trimesh.grouping.group_rows(np.sort(directed, axis=1), require_count=1)
    boundary = directed[once]
    if len(boundary) == 0:
        return mesh
    nxt: dict[int, int] = {}
    for a, b in boundary:  # the cap runs against each boundary edge: b -> a
        if b in nxt:
            return None  # a vertex where two holes touch: not a simple loop
        nxt[int(b)] = int(a)
    verts = [np.asarray(mesh.vertices, dtype=np.float64)]
    new_faces = [faces]
    count = len(verts[0])
    while nxt:
        start = next(iter(nxt))
        loop = [start]
        while True:
            v = nxt.pop(loop[-1], None)
            if v is None:
                return None  # an open chain
            if v == start:
                break
            loop.append(v)
        centre = verts[0][loop].mean(axis=0)
        verts.append(centre[None])
        ring = np.asarray(loop)
        new_faces.append(np.stack([ring, np.roll(ring, -1), np.full(len(ring), count)], axis=1))
        count += 1
    return trimesh.Trimesh(np.concatenate(verts), np.concatenate(new_faces), process=True)


def decimate_mesh(mesh: trimesh.Trimesh, max_vertices: int = MAX_VERTICES, *, method: str = "auto") -> trimesh.Trimesh:
    """Reduce a mesh to at most ``max_vertices`` vertices; smaller meshes come back unchanged.

    ``method``: "quadric" (edge-collapse quadric decimation, trimesh + the ``fast_simplification``
    package), "cluster" (quadric-error vertex clustering in numpy, the fallback without it), or
    "auto" (quadric when available).
    """
    if len(mesh.vertices) <= max_vertices:
        return mesh
    if method not in ("auto", "quadric", "cluster"):
        raise ValueError(f"decimation method must be 'auto', 'quadric' or 'cluster', got {method!r}")
    if method in ("auto", "quadric"):
        try:
            import fast_simplification  # noqa: F401
        except ImportError:
            if method == "quadric":
                raise
            method = "cluster"
        else:
            method = "quadric"
    if method == "quadric":
        out = mesh
        target = len(mesh.faces) * 0.95 * max_vertices / len(mesh.vertices)
        for _ in range(6):
            out = mesh.simplify_quadric_decimation(face_count=max(int(target), 4))
            if len(out.vertices) <= max_vertices:
                break
            target *= 0.8
        if len(out.vertices) <= max_vertices:
            return out
    vertices, faces = cluster_decimate(mesh.vertices, mesh.faces, max_vertices)
    return trimesh.Trimesh(vertices, faces, process=True)


def cluster_decimate(vertices: np.ndarray, faces: np.ndarray, max_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """Quadric-error vertex clustering: a grid merges vertices; each cell keeps the point that best fits
    the planes of the triangles around it (Lindstrom 2000). Returns (vertices [V', 3], faces [F', 3])."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    lo = v.min(axis=0)
    extent = float((v.max(axis=0) - lo).max())
    tri = v[f]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    normal = cross / np.maximum(area2, 1e-300)[:, None]
    weight = 0.5 * area2
    plane_a = weight[:, None, None] * normal[:, :, None] * normal[:, None, :]  # [F, 3, 3]
    plane_b = (weight * np.einsum("fi,fi->f", normal, tri[:, 0]))[:, None] * normal  # [F, 3]
    cells_per_side = max(2, int(np.sqrt(max_vertices / 2.0)))
    while True:
        size = extent / cells_per_side
        cell = np.floor((v - lo) / size).astype(np.int64)
        cell = np.minimum(cell, cells_per_side - 1)
        key = (cell[:, 0] * (cells_per_side + 1) + cell[:, 1]) * (cells_per_side + 1) + cell[:, 2]
        _, cluster = np.unique(key, return_inverse=True)
        count = int(cluster.max()) + 1
        if count <= max_vertices or cells_per_side <= 2:
            break
        cells_per_side = max(2, int(cells_per_side * 0.85))
    mean = np.zeros((count, 3))
    np.add.at(mean, cluster, v)
    mean /= np.bincount(cluster, minlength=count)[:, None]
    a = np.zeros((count, 3, 3))
    b = np.zeros((count, 3))
    for k in range(3):
        np.add.at(a, cluster[f[:, k]], plane_a)
        np.add.at(b, cluster[f[:, k]], plane_b)
    reg = 1e-3 * np.trace(a, axis1=1, axis2=2)[:, None, None] / 3.0 + 1e-12
    eye = np.eye(3)[None]
    x = np.linalg.solve(a + reg * eye, (b + reg[:, :, 0] * mean)[..., None])[..., 0]
    far = np.linalg.norm(x - mean, axis=1) > size  # ill-conditioned cells: keep their mean
    x[far] = mean[far]
    nf = cluster[f]
    keep = (nf[:, 0] != nf[:, 1]) & (nf[:, 1] != nf[:, 2]) & (nf[:, 0] != nf[:, 2])
    nf = nf[keep]
    _, first = np.unique(np.sort(nf, axis=1), axis=0, return_index=True)
    nf = nf[np.sort(first)]
    used = np.unique(nf)
    remap = np.full(count, -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return x[used], remap[nf]


def _fmt_extents(extents: np.ndarray) -> str:
    return " x ".join(f"{e:.4g}" for e in extents) + " m"


def _scale_hint(longest: float) -> str:
    for scale, unit in ((1e-3, "millimetres"), (1e-2, "centimetres"), (2.54e-2, "inches")):
        if MIN_SIZE <= longest * scale <= MAX_SIZE and longest > MAX_SIZE:
            return f"it looks like {unit}: pass scale={scale:g} (CLI: --scale {scale:g})"
    target = 0.1 / longest
    return f"pass a scale that brings it to object size, e.g. scale={target:.3g} for 10 cm (CLI: --scale)"
