"""Tessellated meshes of the humanoid's geoms (capsules, boxes) and of objects, in their body frames."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from ..objects import ObjectAsset, box_faces, box_vertices
from ..rotations import quat_to_matrix
from ..sim import GeomSpec, capsule_frame


@dataclass(frozen=True)
class PolyMesh:
    """A polygon mesh in the layout of ``UsdGeom.Mesh`` (right-handed, counter-clockwise faces outward)."""

    points: np.ndarray
    """Vertices [V, 3] [m]."""
    face_counts: np.ndarray
    """Vertices per face [F]."""
    face_indices: np.ndarray
    """Vertex indices of all faces, concatenated [sum(face_counts)]."""
    normals: np.ndarray
    """Normals: one per vertex (``"vertex"``) or one per face corner (``"faceVarying"``)."""
    normals_interpolation: str
    """``"vertex"`` (smooth) or ``"faceVarying"`` (flat)."""

    def translated(self, offset: np.ndarray) -> PolyMesh:
        """The same mesh moved by ``offset`` [3]."""
        return PolyMesh(
            self.points + np.asarray(offset, dtype=self.points.dtype),
            self.face_counts,
            self.face_indices,
            self.normals,
            self.normals_interpolation,
        )

    def triangles(self) -> np.ndarray:
        """Fan triangulation of the faces [K, 3] (for renderers that take triangles only)."""
        tris = []
        start = 0
        for n in self.face_counts.tolist():
            f = self.face_indices[start : start + n]
            tris.extend((f[0], f[k], f[k + 1]) for k in range(1, n - 1))
            start += n
        return np.asarray(tris, dtype=np.int32).reshape(-1, 3)


def _rotate(quat_xyzw: np.ndarray, v: np.ndarray) -> np.ndarray:
    m = quat_to_matrix(torch.as_tensor(np.asarray(quat_xyzw, dtype=np.float64))).numpy()
    return v @ m.T


def capsule_mesh(geom: GeomSpec, *, segments: int = 16, rings: int = 4) -> PolyMesh:
    """A from-to capsule as a closed mesh: ``segments`` around the axis, ``rings`` bands per hemisphere.

    Points lie exactly on the capsule surface; normals are smooth (per vertex).
    """
    if segments < 3 or rings < 1:
        raise ValueError(f"capsule tessellation needs segments >= 3 and rings >= 1, got {segments}, {rings}")
    centre, quat, h = capsule_frame(geom)
    r = geom.radius
    phi = 2.0 * math.pi * np.arange(segments) / segments
    ring_pts, ring_nrm = [], []
    # bottom hemisphere from next-to-pole up to the equator, then the top one from the equator up
    for k in range(1, rings + 1):
        th = 0.5 * math.pi * (1.0 - k / rings)
        n = np.stack((math.cos(th) * np.cos(phi), math.cos(th) * np.sin(phi), -math.sin(th) * np.ones_like(phi)), -1)
        ring_pts.append(n * r + (0.0, 0.0, -h))
        ring_nrm.append(n)
    for k in range(rings):
        th = 0.5 * math.pi * k / rings
        n = np.stack((math.cos(th) * np.cos(phi), math.cos(th) * np.sin(phi), math.sin(th) * np.ones_like(phi)), -1)
        ring_pts.append(n * r + (0.0, 0.0, h))
        ring_nrm.append(n)
    pts = np.concatenate([[(0.0, 0.0, -h - r)], *ring_pts, [(0.0, 0.0, h + r)]], axis=0)
    nrm = np.concatenate([[(0.0, 0.0, -1.0)], *ring_nrm, [(0.0, 0.0, 1.0)]], axis=0)
    n_rings = len(ring_pts)
    top = 1 + n_rings * segments

    def ring(i: int, j: int) -> int:
        return 1 + i * segments + (j % segments)

    counts, idx = [], []
    for j in range(segments):  # bottom fan
        counts.append(3)
        idx += [0, ring(0, j + 1), ring(0, j)]
    for i in range(n_rings - 1):  # bands
        for j in range(segments):
            counts.append(4)
            idx += [ring(i, j), ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)]
    for j in range(segments):  # top fan
        counts.append(3)
        idx += [ring(n_rings - 1, j), ring(n_rings - 1, j + 1), top]
    points = _rotate(quat, pts) + centre
    normals = _rotate(quat, nrm)
    return PolyMesh(
        points.astype(np.float32),
        np.asarray(counts, np.int32),
        np.asarray(idx, np.int32),
        normals.astype(np.float32),
        "vertex",
    )


def flat_normals(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Face normals repeated for each of a triangle's 3 corners [3·F, 3] (``faceVarying`` order)."""
    p = np.asarray(points, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.int64)
    n = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    n /= np.linalg.norm(n, axis=-1, keepdims=True).clip(min=1e-12)
    return np.repeat(n, 3, axis=0).astype(np.float32)


def triangle_mesh(points: np.ndarray, triangles: np.ndarray) -> PolyMesh:
    """A triangle mesh with flat normals."""
    tris = np.asarray(triangles, dtype=np.int32).reshape(-1, 3)
    return PolyMesh(
        np.asarray(points, np.float32),
        np.full(len(tris), 3, np.int32),
        tris.reshape(-1),
        flat_normals(points, tris),
        "faceVarying",
    )


def box_mesh(half: tuple[float, float, float], centre: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> PolyMesh:
    """An axis-aligned box with flat normals."""
    return triangle_mesh(box_vertices(half, centre), box_faces())


def geom_mesh(geom: GeomSpec, *, segments: int = 16, rings: int = 4) -> PolyMesh:
    """The mesh of one humanoid geom in its body's frame."""
    if geom.type == "capsule":
        return capsule_mesh(geom, segments=segments, rings=rings)
    if geom.type == "box":
        return box_mesh(geom.half, geom.at)
    raise ValueError(f"geom type must be 'capsule' or 'box', got {geom.type!r}")


def asset_mesh(asset: ObjectAsset) -> PolyMesh:
    """The surface mesh of an object in its canonical frame."""
    return triangle_mesh(asset.vertices, asset.faces)


def signed_volume(mesh: PolyMesh) -> float:
    """Enclosed volume [m³]; positive when the faces wind counter-clockwise seen from outside."""
    p = mesh.points.astype(np.float64)
    t = mesh.triangles()
    return float(np.einsum("ij,ij->i", p[t[:, 0]], np.cross(p[t[:, 1]], p[t[:, 2]])).sum() / 6.0)
