"""Kernels of the object reference trajectories: the random 3D generator, the lift protocol, given
trajectories, finite-difference velocities and the sampling of future reference frames.

Every random number is a hash of (world seed, episode counter, draw index): a world's trajectory
depends on nothing else, so regenerating some worlds leaves the others untouched and the same seed
gives the same trajectory on every device (up to the last bits of sin/cos).
"""

import warp as wp

VERTEX_STREAM = wp.constant(0)
"""Draw indices 4·v .. 4·v + 3 belong to path vertex v (heading, sharp-turn coin, sharp angle, speed)."""
KNOT_STREAM = wp.constant(1 << 26)
"""Draw index KNOT_STREAM + j + 1 is the value of height knot j (j ≥ −1)."""
EPISODE_STREAM = wp.constant(1 << 27)
"""Draw indices of the per-episode values: start heading, raise height, final rotation."""

TWO_PI = wp.constant(6.283185307179586)


@wp.struct
class TrajectoryParams:
    """Scalar settings of the random generator, in SI units (see ``omnigrasp.rl.TrajectoryCfg``)."""

    fps: float
    vertex_dt: float
    speed_min: float
    speed_max: float
    accel_max: float
    heading_change_max: float
    sharp_turn_prob: float
    height_min: float
    height_max: float
    knot_dt: float
    knot_amplitude: float
    still_time: float
    raise_time: float
    raise_height_min: float
    raise_height_max: float
    rotation_end_time: float
    random_rotation: int


@wp.func
def _draw(key: wp.uint32, n: int) -> float:
    """Uniform number in [0, 1) for draw index n of the stream ``key``."""
    state = wp.rand_init(wp.int32(key), n)
    return wp.randf(state)


@wp.func
def _knot(key: wp.uint32, j: int, amplitude: float) -> float:
    """Height knot j (j ≥ −1), uniform in [−amplitude, amplitude]."""
    return amplitude * (2.0 * _draw(key, KNOT_STREAM + j + 1) - 1.0)


@wp.func
def _pchip_slope(a: float, b: float, c: float) -> float:
    """PCHIP (Fritsch–Carlson) slope at the middle of three equally spaced knots, times the spacing."""
    d0 = b - a
    d1 = c - b
    if d0 * d1 <= 0.0:
        return 0.0
    return 2.0 * d0 * d1 / (d0 + d1)


@wp.func
def _height_curve(key: wp.uint32, m: float, knot_dt: float, amplitude: float) -> float:
    """Monotone cubic (PCHIP) through random knots every ``knot_dt`` seconds, at motion time m ≥ 0."""
    s = m / knot_dt
    j = int(wp.floor(s))
    f = s - float(j)
    k0 = _knot(key, j - 1, amplitude)
    k1 = _knot(key, j, amplitude)
    k2 = _knot(key, j + 1, amplitude)
    k3 = _knot(key, j + 2, amplitude)
    m1 = _pchip_slope(k0, k1, k2)
    m2 = _pchip_slope(k1, k2, k3)
    f2 = f * f
    f3 = f2 * f
    return (2.0 * f3 - 3.0 * f2 + 1.0) * k1 + (f3 - 2.0 * f2 + f) * m1 + (-2.0 * f3 + 3.0 * f2) * k2 + (f3 - f2) * m2


@wp.func
def _slerp(a: wp.quat, b: wp.quat, t: float) -> wp.quat:
    """Shortest-path spherical interpolation from a (t = 0, returned exactly) to b (t = 1)."""
    if t <= 0.0:
        return a
    d = wp.dot(a, b)
    if d < 0.0:
        b = -b
        d = -d
    if d > 0.9995:
        return wp.normalize(a + t * (b - a))
    theta = wp.acos(wp.min(d, 1.0))
    s = wp.sin(theta)
    return wp.normalize((wp.sin((1.0 - t) * theta) / s) * a + (wp.sin(t * theta) / s) * b)


@wp.func
def _random_rotation(key: wp.uint32) -> wp.quat:
    """Uniformly distributed rotation (Shoemake's method) from three episode draws."""
    u1 = _draw(key, EPISODE_STREAM + 2)
    u2 = _draw(key, EPISODE_STREAM + 3)
    u3 = _draw(key, EPISODE_STREAM + 4)
    r1 = wp.sqrt(1.0 - u1)
    r2 = wp.sqrt(u1)
    return wp.quat(
        r1 * wp.sin(TWO_PI * u2), r1 * wp.cos(TWO_PI * u2), r2 * wp.sin(TWO_PI * u3), r2 * wp.cos(TWO_PI * u3)
    )


@wp.func
def _vertex_heading(key: wp.uint32, v: int, heading: float, p: TrajectoryParams) -> float:
    """Heading [rad] of path segment v ≥ 1: a small change, or with probability p a sharp turn."""
    change = p.heading_change_max * (2.0 * _draw(key, VERTEX_STREAM + 4 * v) - 1.0)
    if _draw(key, VERTEX_STREAM + 4 * v + 1) < p.sharp_turn_prob:
        change = TWO_PI * _draw(key, VERTEX_STREAM + 4 * v + 2)
    return wp.mod(heading + change, TWO_PI)


@wp.func
def _vertex_speed(key: wp.uint32, v: int, speed: float, p: TrajectoryParams) -> float:
    """Speed [m/s] of path segment v: drawn afresh (accel_max < 0) or a bounded random walk."""
    u = _draw(key, VERTEX_STREAM + 4 * v + 3)
    if p.accel_max < 0.0 or v == 0:
        return p.speed_min + (p.speed_max - p.speed_min) * u
    return wp.clamp(speed + p.accel_max * p.vertex_dt * (2.0 * u - 1.0), p.speed_min, p.speed_max)


@wp.kernel(enable_backward=False)
def generate_random_reference_kernel(
    world_mask: wp.array[wp.bool],
    start_poses: wp.array[wp.transform],
    world_seeds: wp.array[wp.int32],
    params: TrajectoryParams,
    # output
    episode_counter: wp.array[wp.int32],
    positions: wp.array2d[wp.vec3],
    quaternions: wp.array2d[wp.quat],
):
    """Write a fresh random reference trajectory into every masked world and bump its episode counter."""
    w = wp.tid()
    if not world_mask[w]:
        return
    episode = episode_counter[w] + 1
    episode_counter[w] = episode
    key = wp.rand_init(world_seeds[w], episode)

    p0 = wp.transform_get_translation(start_poses[w])
    q0 = wp.normalize(wp.transform_get_rotation(start_poses[w]))
    q1 = q0
    if params.random_rotation != 0:
        q1 = _random_rotation(key)
    raise_height = params.raise_height_min + (params.raise_height_max - params.raise_height_min) * _draw(
        key, EPISODE_STREAM + 1
    )
    move_time = params.still_time + params.raise_time
    height_at_move = _height_curve(key, 0.0, params.knot_dt, params.knot_amplitude)

    # path vertices a → b of the current segment, streamed as the frames advance
    seg = wp.int32(0)
    heading = float(TWO_PI * _draw(key, EPISODE_STREAM))
    speed = float(_vertex_speed(key, 0, 0.0, params))
    a = wp.vec2(p0[0], p0[1])
    b = wp.vec2(a + speed * params.vertex_dt * wp.vec2(wp.cos(heading), wp.sin(heading)))

    num_frames = positions.shape[1]
    for t in range(num_frames):
        tau = float(t) / params.fps
        pos = p0
        if tau >= move_time:
            s = (tau - move_time) / params.vertex_dt
            while float(seg + 1) <= s:
                seg = seg + 1
                heading = _vertex_heading(key, seg, heading, params)
                speed = _vertex_speed(key, seg, speed, params)
                a = b
                b = a + speed * params.vertex_dt * wp.vec2(wp.cos(heading), wp.sin(heading))
            xy = a + (s - float(seg)) * (b - a)
            dz = raise_height + _height_curve(key, tau - move_time, params.knot_dt, params.knot_amplitude)
            z = wp.clamp(p0[2] + dz - height_at_move, params.height_min, params.height_max)
            pos = wp.vec3(xy[0], xy[1], z)
        elif tau >= params.still_time:
            frac = (tau - params.still_time) / params.raise_time
            pos = wp.vec3(p0[0], p0[1], wp.clamp(p0[2] + raise_height * frac, params.height_min, params.height_max))
        weight = wp.clamp((tau - params.still_time) / (params.rotation_end_time - params.still_time), 0.0, 1.0)
        positions[w, t] = pos
        quaternions[w, t] = _slerp(q0, q1, weight)


@wp.kernel(enable_backward=False)
def generate_lift_reference_kernel(
    world_mask: wp.array[wp.bool],
    start_poses: wp.array[wp.transform],
    fps: float,
    still_time: float,
    rise_time: float,
    lift_height: float,
    # output
    positions: wp.array2d[wp.vec3],
    quaternions: wp.array2d[wp.quat],
):
    """Write the lift protocol (hold still, rise straight up at constant speed, hold) into masked worlds."""
    w, t = wp.tid()
    if not world_mask[w]:
        return
    p0 = wp.transform_get_translation(start_poses[w])
    tau = float(t) / fps
    frac = 0.0
    if tau >= still_time + rise_time:
        frac = 1.0
    elif tau > still_time:
        frac = (tau - still_time) / rise_time
    positions[w, t] = wp.vec3(p0[0], p0[1], p0[2] + lift_height * frac)
    quaternions[w, t] = wp.normalize(wp.transform_get_rotation(start_poses[w]))


@wp.kernel(enable_backward=False)
def write_given_reference_kernel(
    world_mask: wp.array[wp.bool],
    given_positions: wp.array2d[wp.vec3],
    given_quaternions: wp.array2d[wp.quat],
    # output
    positions: wp.array2d[wp.vec3],
    quaternions: wp.array2d[wp.quat],
):
    """Copy given trajectories (one shared row or one per world) into masked worlds, holding the last frame."""
    w, t = wp.tid()
    if not world_mask[w]:
        return
    src = wp.min(w, given_positions.shape[0] - 1)
    f = wp.min(t, given_positions.shape[1] - 1)
    positions[w, t] = given_positions[src, f]
    quaternions[w, t] = given_quaternions[src, f]


@wp.kernel(enable_backward=False)
def compute_reference_velocities_kernel(
    world_mask: wp.array[wp.bool],
    positions: wp.array2d[wp.vec3],
    quaternions: wp.array2d[wp.quat],
    fps: float,
    # output
    lin_vel: wp.array2d[wp.vec3],
    ang_vel: wp.array2d[wp.vec3],
):
    """Central finite differences (one-sided at the ends) of masked worlds' reference poses [m/s, rad/s]."""
    w, t = wp.tid()
    if not world_mask[w]:
        return
    last = positions.shape[1] - 1
    i0 = wp.max(t - 1, 0)
    i1 = wp.min(t + 1, last)
    if i1 == i0:
        lin_vel[w, t] = wp.vec3(0.0)
        ang_vel[w, t] = wp.vec3(0.0)
        return
    inv_h = fps / float(i1 - i0)
    lin_vel[w, t] = (positions[w, i1] - positions[w, i0]) * inv_h
    # world-frame angular velocity: q1 = dq ⊗ q0, dq as axis-angle over the elapsed time
    dq = quaternions[w, i1] * wp.quat_inverse(quaternions[w, i0])
    v = wp.vec3(dq[0], dq[1], dq[2])
    c = dq[3]
    if c < 0.0:
        v = -v
        c = -c
    s = wp.length(v)
    scale = 2.0
    if s > 1.0e-9:
        scale = 2.0 * wp.atan2(s, c) / s
    ang_vel[w, t] = v * (scale * inv_h)


@wp.kernel(enable_backward=False)
def sample_reference_frames_kernel(
    positions: wp.array2d[wp.vec3],
    quaternions: wp.array2d[wp.quat],
    lin_vel: wp.array2d[wp.vec3],
    ang_vel: wp.array2d[wp.vec3],
    step: wp.array[wp.int32],
    offset: int,
    stride: int,
    # output
    out_positions: wp.array2d[wp.vec3],
    out_quaternions: wp.array2d[wp.quat],
    out_lin_vel: wp.array2d[wp.vec3],
    out_ang_vel: wp.array2d[wp.vec3],
):
    """Gather reference frames step + offset + stride·i (clamped to the last frame) of every world."""
    w, i = wp.tid()
    f = wp.clamp(step[w] + offset + stride * i, 0, positions.shape[1] - 1)
    out_positions[w, i] = positions[w, f]
    out_quaternions[w, i] = quaternions[w, f]
    out_lin_vel[w, i] = lin_vel[w, f]
    out_ang_vel[w, i] = ang_vel[w, f]
