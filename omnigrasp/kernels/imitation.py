"""Goal observation of the motion imitator (PHC-X), in the humanoid's heading frame (root yaw removed).

Per humanoid body b and the next reference frame (hats), grouped by quantity in the paper's order:
rotation difference q̂_b·q_b⁻¹ as 6D (52·6), position difference p̂_b − p_b (52·3), linear velocity
difference v̂_b − v_b (52·3), angular velocity difference ω̂_b − ω_b (52·3), reference rotation q̂_b as 6D
(52·6), reference position relative to the current root p̂_b − p_root (52·3): 24 · 52 = 1248 values.

Simulated linear velocities are taken at the body origin (the reference's velocities are the origins'
finite differences), converted from the solver's centre-of-mass velocity by v_o = v_c − ω × (R·c).
"""

import warp as wp

from .observations import heading_inverse, write_tan_norm, write_vec3

GOAL_VALUES_PER_BODY = 24
"""Goal values per body: 6 + 3 + 3 + 3 + 6 + 3."""


@wp.func
def body_origin_velocity(tf: wp.transform, qd: wp.spatial_vector, com: wp.vec3) -> wp.vec3:
    """Linear velocity of the body origin from the centre-of-mass velocity (world frame)."""
    r = wp.quat_rotate(wp.transform_get_rotation(tf), com)
    return wp.spatial_top(qd) - wp.cross(wp.spatial_bottom(qd), r)


@wp.kernel(enable_backward=False)
def compute_imitation_goal_kernel(
    body_q: wp.array2d[wp.transform],
    body_qd: wp.array2d[wp.spatial_vector],
    body_com: wp.array[wp.vec3],
    ref_pos: wp.array3d[wp.float32],
    ref_rot: wp.array3d[wp.float32],
    ref_vel: wp.array3d[wp.float32],
    ref_ang_vel: wp.array3d[wp.float32],
    # output
    obs: wp.array2d[wp.float32],
):
    """The 24 goal values of body b of world w for its next reference frame (layout in the module doc)."""
    w, b = wp.tid()
    nb = ref_pos.shape[1]
    root = body_q[w, 0]
    hinv = heading_inverse(wp.transform_get_rotation(root))
    h = wp.quat_inverse(hinv)
    tf = body_q[w, b]
    qd = body_qd[w, b]
    p = wp.transform_get_translation(tf)
    q = wp.transform_get_rotation(tf)
    v = body_origin_velocity(tf, qd, body_com[b])
    om = wp.spatial_bottom(qd)
    rp = wp.vec3(ref_pos[w, b, 0], ref_pos[w, b, 1], ref_pos[w, b, 2])
    rq = wp.normalize(wp.quat(ref_rot[w, b, 0], ref_rot[w, b, 1], ref_rot[w, b, 2], ref_rot[w, b, 3]))
    rv = wp.vec3(ref_vel[w, b, 0], ref_vel[w, b, 1], ref_vel[w, b, 2])
    rw = wp.vec3(ref_ang_vel[w, b, 0], ref_ang_vel[w, b, 1], ref_ang_vel[w, b, 2])
    write_tan_norm(hinv * rq * wp.quat_inverse(q) * h, obs, w, 6 * b)
    write_vec3(wp.quat_rotate(hinv, rp - p), obs, w, 6 * nb + 3 * b)
    write_vec3(wp.quat_rotate(hinv, rv - v), obs, w, 9 * nb + 3 * b)
    write_vec3(wp.quat_rotate(hinv, rw - om), obs, w, 12 * nb + 3 * b)
    write_tan_norm(hinv * rq, obs, w, 15 * nb + 6 * b)
    write_vec3(wp.quat_rotate(hinv, rp - wp.transform_get_translation(root)), obs, w, 21 * nb + 3 * b)
