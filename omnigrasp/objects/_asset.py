"""The processed form of one object, ready for simulation: convex collision parts plus a surface mesh."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(kw_only=True)
class ObjectAsset:
    """One object in its canonical frame (origin at the centre of mass, z up as it rests on a table).

    ``hulls`` are the convex collision parts (vertices of each hull, in the canonical frame); every part
    is simulated as a convex mesh, so worlds can hold objects with different part counts. ``vertices`` /
    ``faces`` are the surface mesh used for shape codes, rendering and export.
    """

    name: str
    """Unique id inside its object set."""
    family: str = "custom"
    """Shape family (box, mug, ...), for reports and splits."""
    hulls: list[np.ndarray] = field(default_factory=list)
    """Convex parts: one [V, 3] float32 vertex array each [m]."""
    vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    """Surface mesh vertices [V, 3] [m]."""
    faces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int32))
    """Surface mesh triangles [F, 3]."""
    density: float = 1000.0
    """Density [kg/m³]."""
    friction: float = 1.0
    """Sliding friction coefficient."""
    bps: np.ndarray | None = None
    """512-d basis-point-set shape code, once computed."""
    meta: dict = field(default_factory=dict)
    """Provenance and mass properties (JSON-serialisable): ``mass`` [kg], ``volume`` [m³], ``inertia``
    [kg·m²] about the centre of mass, ``origin_in_source`` [m], ``source`` or ``recipe``, ``process``
    (the settings used), ``warnings``."""

    @property
    def rest_height(self) -> float:
        """Height of the origin above a supporting plane when the object rests upright [m]."""
        return float(-min(h[:, 2].min() for h in self.hulls))

    @property
    def extents(self) -> np.ndarray:
        """Axis-aligned size of the collision parts [3] [m]."""
        pts = np.concatenate(self.hulls, axis=0)
        return pts.max(axis=0) - pts.min(axis=0)

    @property
    def hull_count(self) -> int:
        """Number of convex collision parts."""
        return len(self.hulls)


def box_vertices(half: tuple[float, float, float], centre=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The 8 corners of an axis-aligned box [8, 3]."""
    hx, hy, hz = half
    corners = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return (corners + np.asarray(centre)).astype(np.float32)


def box_faces() -> np.ndarray:
    """Triangles of :func:`box_vertices`' corners, outward-facing."""
    return np.array(
        [
            [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # -x, +x
            [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # -y, +y
            [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],  # -z, +z
        ],
        dtype=np.int32,
    )


def box_asset(half: tuple[float, float, float] = (0.03, 0.03, 0.03), name: str = "box") -> ObjectAsset:
    """A solid box object of the given half-sizes [m]: the default object slot of a scene."""
    verts = box_vertices(half)
    return ObjectAsset(name=name, family="box", hulls=[verts], vertices=verts.copy(), faces=box_faces())
