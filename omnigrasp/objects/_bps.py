"""Basis Point Set shape codes (the paper's object representation): 512 fixed points in the unit ball, distances to the surface.

σᵢ = distance from basis point i to the nearest point of the object's surface, in the object's
canonical frame after centring it (on the centre of its bounding box) and scaling it into the unit
sphere (its farthest surface vertex at distance 1). Codes are therefore scale-free and in units of
that radius.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from .._paths import assets_dir
from ._asset import ObjectAsset

BPS_COUNT = 512
"""Basis points (the paper's 512)."""
BPS_SEED = 2024
"""Seed of the shipped basis (see :func:`make_bps_basis`)."""
BPS_FILE = "bps_basis_512.npy"
"""File of the shipped basis under ``assets/``."""


def make_bps_basis(count: int = BPS_COUNT, seed: int = BPS_SEED) -> np.ndarray:
    """``count`` points uniform in the unit ball [count, 3] float32: Gaussian directions, radius u^(1/3)."""
    rng = np.random.default_rng(seed)
    d = rng.standard_normal((count, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = rng.random(count) ** (1.0 / 3.0)
    return (d * r[:, None]).astype(np.float32)


@lru_cache(maxsize=1)
def _basis_cached() -> np.ndarray:
    path = assets_dir() / BPS_FILE
    if not path.is_file():
        raise FileNotFoundError(f"BPS basis {path} is missing; reinstall omnigrasp (it ships in assets/)")
    basis = np.load(path, allow_pickle=False)
    if basis.shape != (BPS_COUNT, 3) or basis.dtype != np.float32:
        raise ValueError(f"BPS basis {path} has shape {basis.shape} {basis.dtype}, expected ({BPS_COUNT}, 3) float32")
    basis.setflags(write=False)
    return basis


def load_bps_basis() -> np.ndarray:
    """The shipped 512-point basis [512, 3] float32 (read-only)."""
    return _basis_cached()


def bps_basis_digest() -> str:
    """Short hash of the shipped basis (part of every object cache key)."""
    return hashlib.sha256(load_bps_basis().tobytes()).hexdigest()[:16]


def bps_normalization(vertices: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre [3] (of the bounding box) and scale (1 / farthest vertex distance) that put a surface in
    the unit sphere: normalised = (v − centre) · scale."""
    v = np.asarray(vertices, dtype=np.float64)
    centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
    radius = float(np.linalg.norm(v - centre, axis=1).max())
    if radius <= 0.0:
        raise ValueError("cannot normalise a surface of zero size for its shape code")
    return centre, 1.0 / radius


def compute_bps(
    surfaces: Sequence[tuple[np.ndarray, np.ndarray]] | Sequence[ObjectAsset],
    *,
    device: str = "cpu",
    basis: np.ndarray | None = None,
) -> np.ndarray:
    """Shape codes of a batch of surfaces (or assets) in one kernel launch [N, 512] float32.

    Each surface is (vertices [V, 3], faces [F, 3]); it is normalised by :func:`bps_normalization`.
    """
    import warp as wp

    from ..kernels.bps import compute_bps_codes_kernel

    basis = load_bps_basis() if basis is None else np.asarray(basis, dtype=np.float32)
    verts, faces, starts = [], [], [0]
    offset = 0
    for s in surfaces:
        v, f = (s.vertices, s.faces) if isinstance(s, ObjectAsset) else s
        v = np.asarray(v, dtype=np.float64)
        f = np.asarray(f, dtype=np.int64)
        if len(f) == 0:
            raise ValueError("a surface without triangles has no shape code")
        centre, scale = bps_normalization(v[np.unique(f)])
        verts.append(((v - centre) * scale).astype(np.float32))
        faces.append((f + offset).astype(np.int32))
        offset += len(v)
        starts.append(starts[-1] + len(f))
    n = len(starts) - 1
    if n == 0:
        return np.zeros((0, len(basis)), np.float32)
    dev = wp.get_device(device)
    codes = wp.zeros((n, len(basis)), dtype=wp.float32, device=dev)
    wp.launch(
        compute_bps_codes_kernel,
        dim=(n, len(basis)),
        inputs=[
            wp.array(basis, dtype=wp.vec3, device=dev),
            wp.array(np.concatenate(verts), dtype=wp.vec3, device=dev),
            wp.array(np.concatenate(faces), dtype=wp.vec3i, device=dev),
            wp.array(np.asarray(starts, np.int32), dtype=wp.int32, device=dev),
        ],
        outputs=[codes],
        device=dev,
    )
    return codes.numpy()


def bps_codes(objects: Sequence[ObjectAsset], object_ids: Sequence[int] | None = None, *, device: str = "cpu"):
    """Shape codes as a torch tensor [N, 512] on ``device``: one row per world.

    ``objects`` are the per-world assets, or (with ``object_ids``, e.g. ``scene.objects`` and
    ``scene.world_object_ids``) a table of objects indexed per world. Codes cached on the assets are
    used; missing ones are computed (and stored on the assets).
    """
    import torch

    objects = list(objects)
    missing = [o for o in objects if o.bps is None]
    if missing:
        for o, code in zip(missing, compute_bps(missing, device=device)):
            o.bps = code
    table = torch.as_tensor(np.stack([np.asarray(o.bps, np.float32) for o in objects]) if objects else np.zeros((0, BPS_COUNT), np.float32))
    if object_ids is not None:
        table = table[torch.as_tensor(np.asarray(object_ids, dtype=np.int64))]
    return table.to(device if device != "cuda" else "cuda:0")
