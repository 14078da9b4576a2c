"""Point sets of convex building blocks (each stands for its convex hull) and a few closed meshes."""

from __future__ import annotations

import numpy as np


def box(size, centre=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Corners of an axis-aligned box of full ``size`` (sx, sy, sz) [8, 3] [m]."""
    h = np.asarray(size, dtype=np.float64) / 2.0
    c = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
    return c * h + np.asarray(centre, dtype=np.float64)


def ring(radius_a: float, radius_b: float, z: float, segments: int, phase: float = 0.0) -> np.ndarray:
    """``segments`` points on an ellipse of radii (a, b) at height z in the xy-plane [S, 3]."""
    ang = phase + 2.0 * np.pi * np.arange(segments) / segments
    return np.stack([radius_a * np.cos(ang), radius_b * np.sin(ang), np.full(segments, z)], axis=1)


def revolve(profile, segments: int, phase: float = 0.0) -> np.ndarray:
    """Rings of a solid of revolution about z from a profile [(radius, z), ...]; convex when the radius
    is a concave function of z. A zero radius gives a single apex point."""
    pts = []
    for r, z in profile:
        pts.append(np.array([[0.0, 0.0, z]]) if r <= 0.0 else ring(r, r, z, segments, phase))
    return np.concatenate(pts)


def flat_phase(segments: int) -> float:
    """Phase that puts an edge of a regular ``segments``-gon at its bottom (so a lying prism rests flat)."""
    return -np.pi / 2.0 + np.pi / segments


def prism_x(radius: float, x0: float, x1: float, segments: int, centre_yz=(0.0, 0.0)) -> np.ndarray:
    """A regular prism lying along x (circumradius ``radius``) with a flat face at the bottom [2S, 3]."""
    ang = flat_phase(segments) + 2.0 * np.pi * np.arange(segments) / segments
    y = centre_yz[0] + radius * np.cos(ang)
    z = centre_yz[1] + radius * np.sin(ang)
    return np.concatenate([np.stack([np.full(segments, x), y, z], axis=1) for x in (x0, x1)])


def latlong(radii, rings: int, segments: int) -> np.ndarray:
    """An ellipsoid of semi-axes (a, b, c) as ``rings`` latitude rings (no pole points): flat caps at the
    poles, so it rests on its bottom cap [rings·segments, 3]."""
    a, b, c = radii
    lat = -np.pi / 2.0 + (np.arange(rings) + 0.5) * np.pi / rings
    return np.concatenate([ring(a * np.cos(t), b * np.cos(t), c * np.sin(t), segments) for t in lat])


def capsule_x(radius: float, length: float, segments: int = 10, cap_rings: int = 3) -> np.ndarray:
    """A capsule lying along x: cylinder of ``length`` between two hemispheres, flat face at the bottom."""
    pts = []
    ang = flat_phase(segments) + 2.0 * np.pi * np.arange(segments) / segments
    for side in (-1.0, 1.0):
        for k in range(cap_rings):
            t = k * (np.pi / 2.0) / cap_rings  # 0 at the equator
            r = radius * np.cos(t)
            x = side * (length / 2.0 + radius * np.sin(t))
            pts.append(np.stack([np.full(segments, x), r * np.cos(ang), r * np.sin(ang)], axis=1))
        pts.append(np.array([[side * (length / 2.0 + radius), 0.0, 0.0]]))
    return np.concatenate(pts)


def annular_sector(
    inner: tuple[float, float],
    outer: tuple[float, float],
    inner_top: tuple[float, float],
    outer_top: tuple[float, float],
    theta0: float,
    theta1: float,
    arc_points: int = 3,
) -> np.ndarray:
    """A wall piece of a solid of revolution between angles θ0..θ1: four profile points (radius, z)
    (inner/outer at the lower and upper level), each swept over ``arc_points`` angles [4·arc_points, 3]."""
    ang = np.linspace(theta0, theta1, arc_points)
    pts = []
    for r, z in (inner, outer, inner_top, outer_top):
        pts.append(np.stack([r * np.cos(ang), r * np.sin(ang), np.full(arc_points, z)], axis=1))
    return np.concatenate(pts)


def swept_rect(centre: np.ndarray, radial: np.ndarray, half_radial: float, half_width: float) -> np.ndarray:
    """Corners of a rectangle cross-section in the xz-plane: ±half_radial along ``radial``, ±half_width in y."""
    pts = []
    for s in (-1.0, 1.0):
        for w in (-1.0, 1.0):
            pts.append(centre + s * half_radial * radial + np.array([0.0, w * half_width, 0.0]))
    return np.asarray(pts)


def on_ground(points: np.ndarray) -> np.ndarray:
    """Shift a point set up or down so its lowest point is at z = 0."""
    p = np.asarray(points, dtype=np.float64).copy()
    p[:, 2] -= p[:, 2].min()
    return p


def star_prism(points: int, outer: float, inner: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    """A closed, outward-wound extruded star polygon (non-convex), base at z = 0: (vertices, faces)."""
    m = 2 * points
    ang = np.pi / 2.0 + np.arange(m) * np.pi / points
    r = np.where(np.arange(m) % 2 == 0, outer, inner)
    poly = np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)
    verts = np.concatenate(
        [np.c_[poly, np.zeros(m)], np.c_[poly, np.full(m, height)], [[0.0, 0.0, 0.0], [0.0, 0.0, height]]]
    )
    faces = []
    for k in range(m):
        a, b = k, (k + 1) % m
        faces += [[a, b, m + b], [a, m + b, m + a], [2 * m, b, a], [2 * m + 1, m + a, m + b]]
    return verts, np.asarray(faces, dtype=np.int64)


def torus(major: float, minor: float, major_sections: int = 24, minor_sections: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """A closed torus lying flat (axis z), with a ring of vertices at its very bottom: (vertices, faces)."""
    u = 2.0 * np.pi * np.arange(major_sections) / major_sections
    v = -np.pi / 2.0 + 2.0 * np.pi * np.arange(minor_sections) / minor_sections  # v = -π/2: bottom ring
    uu, vv = np.meshgrid(u, v, indexing="ij")
    rr = major + minor * np.cos(vv)
    verts = np.stack([rr * np.cos(uu), rr * np.sin(uu), minor * np.sin(vv)], axis=-1).reshape(-1, 3)
    faces = []
    for i in range(major_sections):
        for j in range(minor_sections):
            a = i * minor_sections + j
            b = ((i + 1) % major_sections) * minor_sections + j
            c = ((i + 1) % major_sections) * minor_sections + (j + 1) % minor_sections
            d = i * minor_sections + (j + 1) % minor_sections
            faces += [[a, b, c], [a, c, d]]
    return verts, np.asarray(faces, dtype=np.int64)
