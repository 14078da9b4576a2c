"""From a mesh file or a set of convex parts to an :class:`ObjectAsset` in its canonical frame."""

from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import trimesh

from ._asset import ObjectAsset
from ._errors import MeshError, MeshWarning
from ._hulls import MAX_HULL_VERTICES, clean_hull, convex_excess, hull_mesh, hulls_mass_properties, union_surface
from ._mesh import MAX_VERTICES, check_mesh, decimate_mesh, read_mesh

UP_AXES = ("auto", "+z", "-z", "+y", "-y", "+x", "-x", "stable")
"""Accepted values of :attr:`ProcessCfg.up_axis`."""


@dataclass(kw_only=True, frozen=True)
class ProcessCfg:
    """How a mesh becomes a simulated object (part of every cache key)."""

    scale: float | None = None
    """Factor from file units to metres; None: the file is in metres (longest side must be 1 cm–1.5 m)."""
    up_axis: str = "auto"
    """File axis that points up when the object rests: "+z", "-z", "+y", ... ; "auto" is +y for glTF
    (its convention) and +z otherwise; "stable" picks the most likely resting pose of the convex hull."""
    max_vertices: int = MAX_VERTICES
    """Meshes with more vertices are decimated to at most this many first."""
    decimation: str = "auto"
    """Decimation method: "auto", "quadric" (needs fast_simplification) or "cluster"."""
    threshold: float = 0.05
    """CoACD concavity threshold (smaller: more, tighter parts)."""
    convex_tolerance: float = 0.01
    """A closed mesh whose convex hull's volume exceeds its own by at most this fraction is convex: its hull is
    its one part and CoACD is skipped (a decimated 163k-vertex sphere is 4e-5 off, a thick ring 0.33)."""
    max_hulls: int = 32
    """Most convex parts per object (the reference implementation's limit)."""
    max_hull_vertices: int = MAX_HULL_VERTICES
    """Most vertices per convex part (the reference implementation's limit)."""
    resolution: int = 2000
    """CoACD sampling resolution."""
    mcts_iterations: int = 150
    """CoACD tree-search iterations."""
    preprocess_resolution: int = 50
    """CoACD manifold-preprocessing voxel resolution (non-manifold input only)."""
    seed: int = 0
    """CoACD random seed."""
    density: float = 1000.0
    """Density [kg/m³]."""
    friction: float = 1.0
    """Sliding friction coefficient."""

    def __post_init__(self):
        if self.up_axis not in UP_AXES:
            raise ValueError(f"up_axis must be one of {UP_AXES}, got {self.up_axis!r}")
        if self.max_hulls < 1 or self.max_hull_vertices < 4:
            raise ValueError(f"max_hulls must be >= 1 and max_hull_vertices >= 4, got {self.max_hulls}, {self.max_hull_vertices}")
        if not 0.0 < self.threshold <= 1.0:
            raise ValueError(f"threshold must be in (0, 1], got {self.threshold}")
        if not 0.0 <= self.convex_tolerance < 1.0:
            raise ValueError(f"convex_tolerance must be in [0, 1), got {self.convex_tolerance}")

    def to_dict(self) -> dict:
        return asdict(self)


def decompose_mesh(mesh: trimesh.Trimesh, cfg: ProcessCfg = ProcessCfg(), *, source: str = "mesh") -> list[np.ndarray]:
    """Convex parts of a mesh: the mesh's own hull when it is convex (its hull's volume within
    ``cfg.convex_tolerance`` of its own, :func:`convex_excess`), else CoACD's decomposition.

    Returns float64 vertex arrays (not yet cleaned to float32 hull vertex sets).
    """
    excess = convex_excess(mesh)
    if excess is not None and excess <= cfg.convex_tolerance:
        return [np.asarray(mesh.convex_hull.vertices, dtype=np.float64)]
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int32)),
        threshold=cfg.threshold,
        max_convex_hull=cfg.max_hulls,
        preprocess_mode="auto",
        preprocess_resolution=cfg.preprocess_resolution,
        resolution=cfg.resolution,
        mcts_iterations=cfg.mcts_iterations,
        decimate=True,
        max_ch_vertex=cfg.max_hull_vertices,
        seed=cfg.seed,
    )
    hulls = [np.asarray(v, dtype=np.float64) for v, _ in parts if len(v) >= 4]
    if not hulls:
        raise MeshError(f"{source}: CoACD returned no convex parts; check that the mesh encloses a volume")
    if len(hulls) > cfg.max_hulls:  # CoACD treats max_convex_hull as a merge target; enforce the cap
        hulls = _merge_smallest(hulls, cfg.max_hulls)
    return hulls


def asset_from_mesh(
    mesh: trimesh.Trimesh,
    *,
    name: str,
    family: str = "custom",
    cfg: ProcessCfg = ProcessCfg(),
    source: str = "mesh",
    up_axis: str = "+z",
    meta: dict | None = None,
) -> ObjectAsset:
    """A checked mesh [m] (see :func:`check_mesh`) as an object: decimated, turned z-up, decomposed,
    moved to its centre of mass; the surface is the (decimated) mesh itself."""
    original_vertices = len(mesh.vertices)
    mesh = decimate_mesh(mesh, cfg.max_vertices, method=cfg.decimation)
    info = dict(meta or {})
    if len(mesh.vertices) < original_vertices:
        info["decimated_from_vertices"] = original_vertices
        warnings.warn(
            f"{source}: decimated from {original_vertices} to {len(mesh.vertices)} vertices", MeshWarning, stacklevel=2
        )
    mesh = mesh.copy()
    mesh.apply_transform(_up_transform(mesh, up_axis))
    parts = decompose_mesh(mesh, cfg, source=source)
    info["watertight"] = bool(mesh.is_watertight)
    return _finish(parts, mesh.vertices, mesh.faces, name=name, family=family, cfg=cfg, source=source, meta=info)


def asset_from_file(path: str | Path, *, name: str | None = None, family: str = "custom", cfg: ProcessCfg = ProcessCfg()) -> ObjectAsset:
    """Read, check and process one mesh file (obj, stl, ply, glb/gltf, off) into an object.

    Raises :class:`MeshError` naming the file and the fix when it cannot be used.
    """
    path = Path(path)
    mesh = check_mesh(read_mesh(path), str(path), scale=cfg.scale)
    up = cfg.up_axis
    if up == "auto":
        up = "+y" if path.suffix.lower() in (".glb", ".gltf") else "+z"
    return asset_from_mesh(
        mesh,
        name=name or path.stem,
        family=family,
        cfg=cfg,
        source=str(path),
        up_axis=up,
        meta={"source": str(path), "up_axis": up},
    )


def asset_from_parts(
    parts: list[np.ndarray],
    *,
    name: str,
    family: str,
    cfg: ProcessCfg = ProcessCfg(),
    meta: dict | None = None,
) -> ObjectAsset:
    """An object made of convex parts (point sets, each standing for its convex hull), z up as given.

    The surface mesh is the outer surface of the union of the parts.
    """
    raw = [np.asarray(p, dtype=np.float64).reshape(-1, 3) for p in parts]
    if len(raw) > cfg.max_hulls:
        raise MeshError(f"{name}: {len(raw)} convex parts exceed max_hulls={cfg.max_hulls}")
    return _finish(raw, None, None, name=name, family=family, cfg=cfg, source=name, meta=dict(meta or {}))


def _finish(parts, surf_v, surf_f, *, name, family, cfg: ProcessCfg, source, meta) -> ObjectAsset:
    """Shift parts and surface to the centre of mass of the parts, clean hulls, fill mass properties."""
    hulls64 = [np.asarray(hull_mesh(p).vertices, dtype=np.float64) for p in parts]
    props = hulls_mass_properties(hulls64, cfg.density)
    com = props.com
    hulls = [clean_hull(h - com, cfg.max_hull_vertices, source=source) for h in hulls64]
    if surf_v is None:
        surf_v, surf_f = union_surface(hulls)
    else:
        surf_v = (np.asarray(surf_v, dtype=np.float64) - com).astype(np.float32)
        surf_f = np.asarray(surf_f, dtype=np.int32)
    props = hulls_mass_properties(hulls, cfg.density)  # of the float32 parts the simulator gets
    meta.update(
        {
            "mass": props.mass,
            "volume": props.volume,
            "com_offset": props.com.tolist(),
            "inertia": props.inertia.tolist(),
            "origin_in_source": com.tolist(),
            "process": cfg.to_dict(),
        }
    )
    return ObjectAsset(
        name=name,
        family=family,
        hulls=hulls,
        vertices=surf_v,
        faces=surf_f,
        density=cfg.density,
        friction=cfg.friction,
        meta=meta,
    )


def _up_transform(mesh: trimesh.Trimesh, up_axis: str) -> np.ndarray:
    """4x4 rotation taking the file's up axis to +z (or the most stable pose's rotation)."""
    if up_axis == "stable":
        transforms, probs = mesh.convex_hull.compute_stable_poses(n_samples=1)
        tf = np.array(transforms[int(np.argmax(probs))], dtype=np.float64)
        tf[:3, 3] = 0.0
        return tf
    axes = {"+x": [1, 0, 0], "-x": [-1, 0, 0], "+y": [0, 1, 0], "-y": [0, -1, 0], "+z": [0, 0, 1], "-z": [0, 0, -1]}
    up = np.asarray(axes[up_axis], dtype=np.float64)
    if up_axis == "+z":
        return np.eye(4)
    if up_axis == "-z":
        return trimesh.transformations.rotation_matrix(np.pi, [1, 0, 0])
    return trimesh.geometry.align_vectors(up, [0, 0, 1])


def _merge_smallest(hulls: list[np.ndarray], count: int) -> list[np.ndarray]:
    """Merge the smallest part into its nearest neighbour until ``count`` parts remain."""
    hulls = list(hulls)
    while len(hulls) > count:
        vols = [hull_mesh(h).volume for h in hulls]
        k = int(np.argmin(vols))
        small = hulls.pop(k)
        centre = small.mean(axis=0)
        j = int(np.argmin([np.linalg.norm(h.mean(axis=0) - centre) for h in hulls]))
        hulls[j] = np.concatenate([hulls[j], small])
    return hulls
