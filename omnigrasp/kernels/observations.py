"""Observation kernels of the grasp task, all in the humanoid's heading frame (root yaw removed).

Layout of one world's observation (sizes in ``omnigrasp.rl.observations.ObsLayout``):
proprioception = root height (1), body positions relative to the root (51·3), body rotations as 6D (52·6),
body linear (52·3) and angular (52·3) velocities = 778; finger contact forces (30·3, each written as
direction·log(1+|F|)); goal = for 20 future reference frames (Δp 3, Δrot 6D, Δv 3, Δω 3) = 300, object
position and rotation (3 + 6); hand-to-object vectors from the 10 fingertips (30).
"""

import warp as wp


@wp.func
def heading_inverse(q: wp.quat) -> wp.quat:
    """Rotation about z that removes the heading (yaw of the rotated x axis) of ``q``."""
    fx = wp.quat_rotate(q, wp.vec3(1.0, 0.0, 0.0))
    yaw = wp.atan2(fx[1], fx[0])
    return wp.quat_from_axis_angle(wp.vec3(0.0, 0.0, 1.0), -yaw)


@wp.func
def write_tan_norm(q: wp.quat, obs: wp.array2d[wp.float32], w: int, offset: int):
    """Write the 6D rotation (rotated x axis, rotated z axis) of ``q`` at ``offset``."""
    t = wp.quat_rotate(q, wp.vec3(1.0, 0.0, 0.0))
    n = wp.quat_rotate(q, wp.vec3(0.0, 0.0, 1.0))
    for i in range(3):
        obs[w, offset + i] = t[i]
        obs[w, offset + 3 + i] = n[i]


@wp.func
def write_vec3(v: wp.vec3, obs: wp.array2d[wp.float32], w: int, offset: int):
    for i in range(3):
        obs[w, offset + i] = v[i]


@wp.kernel(enable_backward=False)
def compute_proprioception_kernel(
    body_q: wp.array2d[wp.transform],
    body_qd: wp.array2d[wp.spatial_vector],
    num_bodies: int,
    # output
    obs: wp.array2d[wp.float32],
):
    """Root height and every humanoid body's pose and velocity relative to the root, heading-normalised."""
    w, b = wp.tid()
    root = body_q[w, 0]
    hinv = heading_inverse(wp.transform_get_rotation(root))
    tf = body_q[w, b]
    vel = body_qd[w, b]
    if b == 0:
        obs[w, 0] = wp.transform_get_translation(root)[2]
    else:
        rel = wp.transform_get_translation(tf) - wp.transform_get_translation(root)
        write_vec3(wp.quat_rotate(hinv, rel), obs, w, 1 + 3 * (b - 1))
    rot_off = 1 + 3 * (num_bodies - 1)
    write_tan_norm(hinv * wp.transform_get_rotation(tf), obs, w, rot_off + 6 * b)
    vel_off = rot_off + 6 * num_bodies
    write_vec3(wp.quat_rotate(hinv, wp.spatial_top(vel)), obs, w, vel_off + 3 * b)
    write_vec3(wp.quat_rotate(hinv, wp.spatial_bottom(vel)), obs, w, vel_off + 3 * num_bodies + 3 * b)


@wp.kernel(enable_backward=False)
def compute_contact_obs_kernel(
    body_q: wp.array2d[wp.transform],
    forces: wp.array2d[wp.vec3],
    # output
    obs: wp.array2d[wp.float32],
):
    """Finger contact forces in the heading frame, each as direction·log(1 + |F|)."""
    w, k = wp.tid()
    hinv = heading_inverse(wp.transform_get_rotation(body_q[w, 0]))
    f = wp.quat_rotate(hinv, forces[w, k])
    mag = wp.length(f)
    out = wp.vec3(0.0)
    if mag > 1.0e-9:
        out = f * (wp.log(1.0 + mag) / mag)
    write_vec3(out, obs, w, 3 * k)


@wp.kernel(enable_backward=False)
def compute_goal_obs_kernel(
    body_q: wp.array2d[wp.transform],
    body_qd: wp.array2d[wp.spatial_vector],
    object_body: int,
    ref_pos: wp.array3d[wp.float32],
    ref_rot: wp.array3d[wp.float32],
    ref_vel: wp.array3d[wp.float32],
    ref_ang_vel: wp.array3d[wp.float32],
    frame: wp.array[wp.int32],
    frame_stride: int,
    # output
    obs: wp.array2d[wp.float32],
):
    """Differences between future reference frames and the current object state (15 values per frame)."""
    w, k = wp.tid()
    hinv = heading_inverse(wp.transform_get_rotation(body_q[w, 0]))
    h = wp.quat_inverse(hinv)
    obj = body_q[w, object_body]
    op = wp.transform_get_translation(obj)
    oq = wp.transform_get_rotation(obj)
    ov = body_qd[w, object_body]
    t = wp.min(frame[w] + frame_stride * (k + 1), ref_pos.shape[1] - 1)
    rp = wp.vec3(ref_pos[w, t, 0], ref_pos[w, t, 1], ref_pos[w, t, 2])
    rq = wp.normalize(wp.quat(ref_rot[w, t, 0], ref_rot[w, t, 1], ref_rot[w, t, 2], ref_rot[w, t, 3]))
    rv = wp.vec3(ref_vel[w, t, 0], ref_vel[w, t, 1], ref_vel[w, t, 2])
    rw = wp.vec3(ref_ang_vel[w, t, 0], ref_ang_vel[w, t, 1], ref_ang_vel[w, t, 2])
    base = 15 * k
    write_vec3(wp.quat_rotate(hinv, rp - op), obs, w, base)
    write_tan_norm(hinv * rq * wp.quat_inverse(oq) * h, obs, w, base + 3)
    write_vec3(wp.quat_rotate(hinv, rv - wp.spatial_top(ov)), obs, w, base + 9)
    write_vec3(wp.quat_rotate(hinv, rw - wp.spatial_bottom(ov)), obs, w, base + 12)


@wp.kernel(enable_backward=False)
def compute_object_obs_kernel(
    body_q: wp.array2d[wp.transform],
    object_body: int,
    fingertips: wp.array[wp.int32],
    # output
    obs: wp.array2d[wp.float32],
):
    """Object position (root-relative) and 6D rotation, then the fingertip-to-object vectors, heading frame."""
    w = wp.tid()
    root = body_q[w, 0]
    hinv = heading_inverse(wp.transform_get_rotation(root))
    obj = body_q[w, object_body]
    op = wp.transform_get_translation(obj)
    write_vec3(wp.quat_rotate(hinv, op - wp.transform_get_translation(root)), obs, w, 0)
    write_tan_norm(hinv * wp.transform_get_rotation(obj), obs, w, 3)
    for i in range(fingertips.shape[0]):
        tip = wp.transform_get_translation(body_q[w, fingertips[i]])
        write_vec3(wp.quat_rotate(hinv, op - tip), obs, w, 9 + 3 * i)
