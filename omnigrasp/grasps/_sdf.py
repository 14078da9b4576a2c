"""Signed distance to an object's convex parts, in torch: exact per-part plane tests and a grid for search.

The object collides in simulation as a union of convex parts, so distances are taken to those parts (not
to the surface mesh). For one convex part, ``max_i(n_i·x − d_i)`` over its face planes is its exact signed
distance inside and a lower bound outside (exact where the nearest point lies inside a face, too small
near edges and corners); the union's value is the minimum over parts. Searches read a trilinear grid whose
values are that plane test inside and, outside, the distance to dense samples of the parts' surfaces (a
k-d tree; within ``sample_spacing`` of exact), one ``grid_sample`` per query batch; final checks use the
plane test and exact point-to-triangle distances.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F
from scipy.spatial import cKDTree

from ..objects import ObjectAsset, hull_mesh


def _hull_planes(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique outward face planes (normals [P, 3], offsets [P]) and the triangles [T, 3, 3] of one convex part."""
    mesh = hull_mesh(vertices)
    normals = np.asarray(mesh.face_normals, np.float64)
    offsets = np.einsum("ij,ij->i", normals, np.asarray(mesh.triangles_center, np.float64))
    planes = np.concatenate([normals, offsets[:, None]], axis=1)
    # coplanar triangles share one plane (a box: 12 triangles, 6 planes)
    _, keep = np.unique(np.round(planes, 6), axis=0, return_index=True)
    return planes[np.sort(keep)], np.asarray(mesh.triangles, np.float64)


def triangle_samples(tris: np.ndarray, spacing: float) -> np.ndarray:
    """Points covering triangles [T, 3, 3] on a barycentric grid no coarser than ``spacing`` [m] (deterministic)."""
    out = [tris.reshape(-1, 3)]
    for tri in tris:
        n = int(np.ceil(max(np.linalg.norm(tri[1] - tri[0]), np.linalg.norm(tri[2] - tri[0]), np.linalg.norm(tri[2] - tri[1])) / spacing))
        if n < 2:
            continue
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = (i + j) <= n
        u, v = i[keep] / n, j[keep] / n
        out.append(tri[0] + u[:, None] * (tri[1] - tri[0]) + v[:, None] * (tri[2] - tri[0]))
    return np.concatenate(out)


def point_segment_distance(p: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Distance from points ``p`` [..., 3] to segments ``a``–``b`` [..., 3] (broadcasting)."""
    ab = b - a
    t = ((p - a) * ab).sum(-1) / (ab * ab).sum(-1).clamp_min(1e-12)
    closest = a + t.clamp(0.0, 1.0)[..., None] * ab
    return (p - closest).norm(dim=-1)


def point_triangle_distance(p: torch.Tensor, tri: torch.Tensor) -> torch.Tensor:
    """Exact distance from points [M, 3] to triangles [T, 3, 3]: [M, T]."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = torch.linalg.cross(b - a, c - a)
    n = n / n.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    rel = p[:, None, :] - a[None]  # [M, T, 3]
    height = (rel * n[None]).sum(-1)
    proj = p[:, None, :] - height[..., None] * n[None]
    # inside the triangle when the projection lies on the inner side of all three edges
    inside = torch.ones_like(height, dtype=torch.bool)
    for u, v in ((a, b), (b, c), (c, a)):
        side = (torch.linalg.cross((v - u)[None].expand_as(proj), proj - u[None], dim=-1) * n[None]).sum(-1)
        inside &= side >= 0.0
    edges = torch.stack(
        [point_segment_distance(p[:, None, :], u[None], v[None]) for u, v in ((a, b), (b, c), (c, a))], dim=-1
    )
    return torch.where(inside, height.abs(), edges.min(-1).values)


class ConvexPartsSDF:
    """Signed distance (negative inside) to the union of an object's convex parts, on a torch device.

    Args:
        asset: the object, in its canonical frame.
        device: torch device of the queries.
        cell: grid spacing [m] of :meth:`sample` (made coarser for large objects, see ``max_cells``).
        margin: how far the grid reaches beyond the parts' bounding box [m]; farther queries read the border.
        max_cells: most grid cells along one axis.
        sample_spacing: spacing of the surface samples behind the grid's outside values [m].
        band: outside distance up to which the samples refine the plane test's lower bound [m].
    """

    def __init__(
        self, asset: ObjectAsset, *, device: str | torch.device = "cpu", cell: float = 0.003, margin: float = 0.07,
        max_cells: int = 96, sample_spacing: float = 0.0015, band: float = 0.04,
    ):
        if not asset.hulls:
            raise ValueError(f"object {asset.name!r} has no convex parts; process it with omnigrasp.objects first")
        self.device = torch.device(device)
        self.name = asset.name
        planes, tris = zip(*(_hull_planes(h) for h in asset.hulls))
        pmax = max(len(p) for p in planes)
        padded = np.zeros((len(planes), pmax, 4))
        padded[:, :, 3] = 1e3  # padding planes: n = 0, offset 1e3 → value −1e3, never the maximum
        for k, p in enumerate(planes):
            padded[k, : len(p)] = p
        self.planes = torch.tensor(padded, dtype=torch.float32, device=self.device)
        """Face planes per part [H, P, 4] (outward normal, offset), padded."""
        self.triangles = torch.tensor(np.concatenate(tris), dtype=torch.float32, device=self.device)
        """All parts' boundary triangles [T, 3, 3]."""
        self.vertices = torch.tensor(np.concatenate(asset.hulls), dtype=torch.float32, device=self.device)
        """All parts' vertices [V, 3]."""
        pts = np.concatenate(asset.hulls)
        self.lo = torch.tensor(pts.min(0) - margin, dtype=torch.float32, device=self.device)
        self.hi = torch.tensor(pts.max(0) + margin, dtype=torch.float32, device=self.device)
        span = (self.hi - self.lo).cpu().numpy()
        step = max(cell, float(span.max()) / (max_cells - 1))
        shape = [int(np.ceil(s / step)) + 1 for s in span]
        self.hi = self.lo + torch.tensor([(n - 1) * step for n in shape], dtype=torch.float32, device=self.device)
        axes = [torch.linspace(float(self.lo[i]), float(self.hi[i]), shape[i], device=self.device) for i in range(3)]
        grid = torch.stack(torch.meshgrid(*axes, indexing="ij"), dim=-1).reshape(-1, 3)
        values = torch.cat([self.plane_sdf(chunk)[0] for chunk in grid.split(8192)])
        # outside: distance to surface samples (samples on faces hidden inside other parts are farther than
        # the union's surface from any outside point, so they never shorten a distance)
        tree = cKDTree(triangle_samples(np.concatenate(tris), sample_spacing))
        outside = (values > 0).cpu().numpy()
        # beyond the band, the plane test's lower bound is kept (inf from the bounded query → maximum picks it)
        dist, _ = tree.query(grid.cpu().numpy()[outside], distance_upper_bound=band, workers=1)
        dist[~np.isfinite(dist)] = -1.0
        # a sample grid of spacing h lies within h/√3 of every surface point: subtract that much at most,
        # never going below the plane test's lower bound
        near = torch.tensor(dist - sample_spacing / math.sqrt(3.0), dtype=torch.float32, device=self.device)
        values[torch.from_numpy(outside).to(self.device)] = torch.maximum(values[torch.from_numpy(outside).to(self.device)], near)
        # grid_sample wants [N, C, D, H, W] with (x, y, z) sampling coordinates along (W, H, D)
        self._grid = values.reshape(shape).permute(2, 1, 0)[None, None].contiguous()
        self.cell = step
        """Grid spacing [m]."""

    # ---- exact per-part plane test -----------------------------------------------------------------
    def plane_sdf(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Union value ``min_parts max_planes(n·x − d)`` of points [..., 3] and the outward normal of the
        active plane [..., 3]. Exact inside a part (minus the depth), a lower bound of the distance outside."""
        lead = points.shape[:-1]
        p = points.reshape(-1, 3)
        vals = torch.einsum("mk,hpk->mhp", p, self.planes[..., :3]) - self.planes[..., 3]
        per_part, arg = vals.max(-1)  # [M, H]
        best, part = per_part.min(-1)
        plane = arg.gather(1, part[:, None])[:, 0]
        normal = self.planes[part, plane, :3]
        return best.reshape(lead), normal.reshape(*lead, 3)

    def part_depth(self, points: torch.Tensor) -> torch.Tensor:
        """Deepest penetration of points [..., 3] into any single part [m] (0 outside all parts)."""
        return (-self.plane_sdf(points)[0]).clamp_min(0.0)

    def exact_sdf(self, points: torch.Tensor, chunk: int = 2048) -> torch.Tensor:
        """Exact signed distance to the union of parts [...]: outside, the nearest part triangle; inside,
        minus the depth into the part that holds the point deepest."""
        lead = points.shape[:-1]
        p = points.reshape(-1, 3)
        inside_val = self.plane_sdf(p)[0]
        out = torch.empty_like(inside_val)
        for s in range(0, len(p), chunk):
            out[s : s + chunk] = point_triangle_distance(p[s : s + chunk], self.triangles).min(-1).values
        return torch.where(inside_val < 0.0, inside_val, out).reshape(lead)

    # ---- grid lookups for search ---------------------------------------------------------------------
    def sample(self, points: torch.Tensor) -> torch.Tensor:
        """Trilinear grid value of the signed distance at points [..., 3] (border value beyond the margin)."""
        lead = points.shape[:-1]
        unit = 2.0 * (points.reshape(1, -1, 1, 1, 3) - self.lo) / (self.hi - self.lo) - 1.0
        vals = F.grid_sample(self._grid, unit, mode="bilinear", padding_mode="border", align_corners=True)
        return vals.reshape(lead)

    def normal(self, points: torch.Tensor, eps: float | None = None) -> torch.Tensor:
        """Outward unit normals [..., 3]: the grid's central-difference gradient at points [..., 3]."""
        h = eps or 0.5 * self.cell
        offs = torch.eye(3, device=points.device) * h
        p = points[..., None, :]
        grad = self.sample(p + offs) - self.sample(p - offs)
        return grad / grad.norm(dim=-1, keepdim=True).clamp_min(1e-9)
