"""Kernels of the Basis Point Set shape code: distances from fixed basis points to object surfaces."""

import warp as wp


@wp.func
def closest_point_triangle(p: wp.vec3, a: wp.vec3, b: wp.vec3, c: wp.vec3) -> wp.vec3:
    """Closest point to p on triangle abc (Ericson, Real-Time Collision Detection §5.1.5)."""
    ab = b - a
    ac = c - a
    ap = p - a
    d1 = wp.dot(ab, ap)
    d2 = wp.dot(ac, ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return a
    bp = p - b
    d3 = wp.dot(ab, bp)
    d4 = wp.dot(ac, bp)
    if d3 >= 0.0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        return a + ab * (d1 / (d1 - d3))
    cp = p - c
    d5 = wp.dot(ab, cp)
    d6 = wp.dot(ac, cp)
    if d6 >= 0.0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        return a + ac * (d2 / (d2 - d6))
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))
    denom = 1.0 / (va + vb + vc)
    return a + ab * (vb * denom) + ac * (vc * denom)


@wp.kernel(enable_backward=False)
def compute_bps_codes_kernel(
    basis: wp.array[wp.vec3],
    vertices: wp.array[wp.vec3],
    faces: wp.array[wp.vec3i],
    face_start: wp.array[wp.int32],
    # output
    codes: wp.array2d[wp.float32],
):
    """Distance from basis point i to the nearest surface point of object k (faces face_start[k]..[k+1])."""
    k, i = wp.tid()
    p = basis[i]
    best = float(1.0e30)  # noqa: UP018 (a typed variable, mutable in the loop)
    for f in range(face_start[k], face_start[k + 1]):
        tri = faces[f]
        q = closest_point_triangle(p, vertices[tri[0]], vertices[tri[1]], vertices[tri[2]])
        best = wp.min(best, wp.length_sq(p - q))
    codes[k, i] = wp.sqrt(best)
