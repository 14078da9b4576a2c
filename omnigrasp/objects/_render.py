"""Contact sheets: a grid of small shaded views of objects, drawn headless with matplotlib's Agg canvas."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ._asset import ObjectAsset
from ._hulls import hull_mesh


def _view_matrix(azimuth: float, elevation: float) -> np.ndarray:
    """Rows: screen x, screen y, depth (towards the viewer) for a camera at (azimuth, elevation) [rad]."""
    ca, sa, ce, se = np.cos(azimuth), np.sin(azimuth), np.cos(elevation), np.sin(elevation)
    right = np.array([-sa, ca, 0.0])
    toward = np.array([ce * ca, ce * sa, se])  # from the object to the camera
    up = np.cross(toward, right)
    return np.stack([right, up, toward])


def _triangles(asset: ObjectAsset, style: str) -> tuple[np.ndarray, np.ndarray]:
    """Triangles [T, 3, 3] and a colour index per triangle (0 for the surface, the part number for hulls)."""
    if style == "hulls":
        tris, ids = [], []
        for k, h in enumerate(asset.hulls):
            m = hull_mesh(h)
            tris.append(np.asarray(m.vertices)[np.asarray(m.faces)])
            ids.append(np.full(len(m.faces), k))
        return np.concatenate(tris), np.concatenate(ids)
    tri = np.asarray(asset.vertices, np.float64)[np.asarray(asset.faces)]
    return tri, np.zeros(len(tri), dtype=np.int64)


def render_contact_sheet(
    assets: Sequence[ObjectAsset],
    path: str | Path,
    *,
    columns: int | None = None,
    style: str = "surface",
    title: str | None = None,
    cell_inches: float = 1.5,
    dpi: int = 110,
    azimuth: float = np.deg2rad(-60.0),
    elevation: float = np.deg2rad(25.0),
) -> Path:
    """Draw every asset in a grid cell (shaded, seen from above the table) and save a PNG.

    ``style``: "surface" colours each object by family; "hulls" colours each convex part. Each cell is
    labelled with the name, the longest side [cm] and the part count. Returns the path written.
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if style not in ("surface", "hulls"):
        raise ValueError(f"style must be 'surface' or 'hulls', got {style!r}")
    if not assets:
        raise ValueError("no objects to draw")
    n = len(assets)
    cols = columns or int(np.ceil(np.sqrt(n * 1.4)))
    rows = int(np.ceil(n / cols))
    head = 0.35 if title else 0.0
    fig = Figure(figsize=(cols * cell_inches, rows * cell_inches + head), dpi=dpi)
    FigureCanvasAgg(fig)
    if title:
        fig.suptitle(title, fontsize=10)
    view = _view_matrix(azimuth, elevation)
    light = np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8])
    cmap = matplotlib.colormaps["tab20"]
    families = list(dict.fromkeys(a.family for a in assets))
    h_frac = rows * cell_inches / (rows * cell_inches + head)
    for i, asset in enumerate(assets):
        r, c = divmod(i, cols)
        ax = fig.add_axes((c / cols, h_frac * (1 - (r + 1) / rows), 1 / cols, h_frac / rows))
        ax.set_axis_off()
        tri, ids = _triangles(asset, style)
        p = tri @ view.T  # [T, 3, 3]: screen x, screen y, depth
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]) @ view.T
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
        shade = 0.35 + 0.65 * np.abs(normal @ light)
        base = np.array([cmap(families.index(asset.family) % 20)[:3]] * len(ids)) if style == "surface" else \
            np.array([cmap(k % 20)[:3] for k in ids])
        pixels = max(32, round(cell_inches * dpi))
        img = _rasterize(p, np.clip(base * shade[:, None], 0.0, 1.0), 2 * pixels)
        ax.imshow(img.reshape(pixels, 2, pixels, 2, 3).mean(axis=(1, 3)))  # 2x2 supersampling
        size_cm = 100.0 * float(asset.extents.max())
        ax.text(0.5, 0.0, f"{asset.name}\n{size_cm:.1f} cm, {asset.hull_count} part{'s' if asset.hull_count > 1 else ''}",
                transform=ax.transAxes, ha="center", va="bottom", fontsize=5.5)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def _rasterize(p: np.ndarray, colours: np.ndarray, pixels: int) -> np.ndarray:
    """Z-buffer the view-space triangles p [T, 3, 3] (x, y, depth towards the viewer) into a white
    RGB image [pixels, pixels, 3]; the object fills the upper part, leaving room for the label."""
    xy = p[:, :, :2]
    lo, hi = xy.reshape(-1, 2).min(axis=0), xy.reshape(-1, 2).max(axis=0)
    span = float((hi - lo).max()) or 1.0
    usable = 0.78 * pixels  # the bottom 22 % holds the label
    scale = usable / span
    offset = np.array([(pixels - (hi[0] - lo[0]) * scale) / 2, pixels - 2 - (hi[1] - lo[1]) * scale])
    px = (xy - lo) * scale + offset  # pixel x right, pixel y up
    img = np.ones((pixels, pixels, 3))
    depth = np.full((pixels, pixels), -np.inf)
    for t in range(len(p)):
        a, b, c = px[t]
        x0, y0 = np.floor(np.minimum(np.minimum(a, b), c)).astype(int)
        x1, y1 = np.ceil(np.maximum(np.maximum(a, b), c)).astype(int)
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, pixels - 1), min(y1, pixels - 1)
        if x1 < x0 or y1 < y0:
            continue
        gx, gy = np.meshgrid(np.arange(x0, x1 + 1) + 0.5, np.arange(y0, y1 + 1) + 0.5)
        det = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1])
        if abs(det) < 1e-12:
            continue
        w0 = ((b[1] - c[1]) * (gx - c[0]) + (c[0] - b[0]) * (gy - c[1])) / det
        w1 = ((c[1] - a[1]) * (gx - c[0]) + (a[0] - c[0]) * (gy - c[1])) / det
        w2 = 1.0 - w0 - w1
        inside = (w0 >= -1e-9) & (w1 >= -1e-9) & (w2 >= -1e-9)
        if not inside.any():
            continue
        z = w0 * p[t, 0, 2] + w1 * p[t, 1, 2] + w2 * p[t, 2, 2]
        rows, cols = gy.astype(int), gx.astype(int)
        win = inside & (z > depth[rows, cols])
        depth[rows[win], cols[win]] = z[win]
        img[rows[win], cols[win]] = colours[t]
    return img[::-1]  # image rows go down
