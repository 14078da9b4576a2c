"""Kernels of the grasp-and-carry reward (docs/task.md): hand terms, object-following terms, power penalty
and the stepwise combination.

Rotation distance everywhere: the angle [rad] of the relative rotation q̂ ⊗ q⁻¹, in [0, π], computed as
2·atan2(‖v‖, |w|) of that quaternion (accurate for small angles, unlike 2·acos(|w|)).

Two error forms (``squared``): 0, the paper's text, e^{−k·‖Δ‖} and e^{−k·θ}; 1, the authors' code,
e^{−k·mean₃(Δ²)} (the squared error averaged over x, y, z) and e^{−k·θ²}.
"""

import warp as wp

PHASE_APPROACH = wp.constant(0)
"""t < λ and the hands farther than the close distance from the pre-grasp."""
PHASE_PREGRASP = wp.constant(1)
"""t < λ and the hands within the close distance of the pre-grasp."""
PHASE_FOLLOW = wp.constant(2)
"""t ≥ λ: object trajectory following."""

NUM_TERMS = wp.constant(9)
"""Columns of the signals output of :func:`compute_grasp_signals_kernel`."""


@wp.struct
class RewardGates:
    """The stepwise switch of the grasp reward: the grasp phase's end and the hands' close distance."""

    grasp_step: int
    close_distance: float


@wp.func
def rotation_angle(a: wp.quat, b: wp.quat) -> float:
    """Angle [rad] of the rotation a ⊗ b⁻¹, in [0, π]."""
    d = a * wp.quat_inverse(b)
    return 2.0 * wp.atan2(wp.length(wp.vec3(d[0], d[1], d[2])), wp.abs(d[3]))


@wp.kernel(enable_backward=False)
def compute_hand_terms_kernel(
    hand_pos: wp.array2d[wp.vec3],
    hand_pos_prev: wp.array2d[wp.vec3],
    hand_rot: wp.array2d[wp.quat],
    pregrasp_pos: wp.array2d[wp.vec3],
    pregrasp_rot: wp.array2d[wp.quat],
    used: wp.array2d[wp.bool],
    k_hp: float,
    k_hr: float,
    squared: int,
    clamp_progress: int,
    progress_min: float,
    progress_max: float,
    # output
    hand_dist: wp.array[wp.float32],
    approach: wp.array[wp.float32],
    r_hp: wp.array[wp.float32],
    r_hr: wp.array[wp.float32],
):
    """Mean distance of the used hand bodies to the pre-grasp, approach progress and the pre-grasp exps (of the
    mean error over the used bodies, in the ``squared`` form)."""
    w = wp.tid()
    n = wp.int32(0)
    dist = wp.float32(0.0)
    pos_err = wp.float32(0.0)
    progress = wp.float32(0.0)
    rot_err = wp.float32(0.0)
    for h in range(hand_pos.shape[1]):
        if used[w, h]:
            n += 1
            delta = pregrasp_pos[w, h] - hand_pos[w, h]
            cur = wp.length(delta)
            prev = wp.length(pregrasp_pos[w, h] - hand_pos_prev[w, h])
            p = prev - cur
            if clamp_progress != 0:
                p = wp.clamp(p, progress_min, progress_max)
            dist += cur
            progress += p
            angle = rotation_angle(pregrasp_rot[w, h], hand_rot[w, h])
            if squared != 0:
                pos_err += wp.dot(delta, delta) / 3.0
                rot_err += angle * angle
            else:
                pos_err += cur
                rot_err += angle
    if n == 0:
        # no pre-grasp hand body: no guidance, and never "close"
        hand_dist[w] = 1.0e30
        approach[w] = 0.0
        r_hp[w] = 0.0
        r_hr[w] = 0.0
        return
    inv = 1.0 / float(n)
    hand_dist[w] = dist * inv
    approach[w] = progress * inv
    r_hp[w] = wp.exp(-k_hp * pos_err * inv)
    r_hr[w] = wp.exp(-k_hr * rot_err * inv)


@wp.kernel(enable_backward=False)
def compute_object_terms_kernel(
    obj_pos: wp.array[wp.vec3],
    obj_rot: wp.array[wp.quat],
    obj_lin_vel: wp.array[wp.vec3],
    obj_ang_vel: wp.array[wp.vec3],
    ref_pos: wp.array[wp.vec3],
    ref_rot: wp.array[wp.quat],
    ref_lin_vel: wp.array[wp.vec3],
    ref_ang_vel: wp.array[wp.vec3],
    k_op: float,
    k_or: float,
    k_ov: float,
    k_oav: float,
    squared: int,
    # output
    r_op: wp.array[wp.float32],
    r_or: wp.array[wp.float32],
    r_ov: wp.array[wp.float32],
    r_oav: wp.array[wp.float32],
):
    """Object-following exps of position, rotation, linear and angular velocity errors (e^{−k·‖Δ‖}, or
    e^{−k·mean₃(Δ²)} and e^{−k·θ²} in the ``squared`` form)."""
    w = wp.tid()
    dp = ref_pos[w] - obj_pos[w]
    dv = ref_lin_vel[w] - obj_lin_vel[w]
    dw = ref_ang_vel[w] - obj_ang_vel[w]
    angle = rotation_angle(ref_rot[w], obj_rot[w])
    if squared != 0:
        r_op[w] = wp.exp(-k_op * wp.dot(dp, dp) / 3.0)
        r_or[w] = wp.exp(-k_or * angle * angle)
        r_ov[w] = wp.exp(-k_ov * wp.dot(dv, dv) / 3.0)
        r_oav[w] = wp.exp(-k_oav * wp.dot(dw, dw) / 3.0)
    else:
        r_op[w] = wp.exp(-k_op * wp.length(dp))
        r_or[w] = wp.exp(-k_or * angle)
        r_ov[w] = wp.exp(-k_ov * wp.length(dv))
        r_oav[w] = wp.exp(-k_oav * wp.length(dw))


@wp.kernel(enable_backward=False)
def compute_power_penalty_kernel(
    torques: wp.array2d[wp.float32],
    joint_vel: wp.array2d[wp.float32],
    coef: float,
    limit: float,
    # output
    penalty: wp.array[wp.float32],
):
    """Power penalty clamp(−coef·Σ|τ·q̇|, −limit, limit) per world."""
    w = wp.tid()
    power = wp.float32(0.0)
    for j in range(torques.shape[1]):
        power += wp.abs(torques[w, j] * joint_vel[w, j])
    penalty[w] = wp.clamp(-coef * power, -limit, limit)


@wp.kernel(enable_backward=False)
def compute_grasp_signals_kernel(
    step: wp.array[wp.int32],
    contact: wp.array[wp.bool],
    hand_dist: wp.array[wp.float32],
    approach: wp.array[wp.float32],
    r_hp: wp.array[wp.float32],
    r_hr: wp.array[wp.float32],
    r_op: wp.array[wp.float32],
    r_or: wp.array[wp.float32],
    r_ov: wp.array[wp.float32],
    r_oav: wp.array[wp.float32],
    power: wp.array[wp.float32],
    gates: RewardGates,
    # output
    signals: wp.array2d[wp.float32],
    phase: wp.array[wp.int32],
):
    """Gate the terms by phase (approach, pre-grasp or object following, by time and hand distance) and contact."""
    # signal columns: approach, pregrasp_pos, pregrasp_rot, object_pos, object_rot, object_vel, object_ang_vel,
    # contact, power — each gated, none weighted (the reward table weighs them)
    w = wp.tid()
    for c in range(NUM_TERMS):
        signals[w, c] = 0.0
    ph = PHASE_FOLLOW
    if step[w] < gates.grasp_step:
        if hand_dist[w] > gates.close_distance:
            ph = PHASE_APPROACH
            signals[w, 0] = approach[w]
        else:
            ph = PHASE_PREGRASP
            signals[w, 1] = r_hp[w]
            signals[w, 2] = r_hr[w]
    elif contact[w]:
        signals[w, 3] = r_op[w]
        signals[w, 4] = r_or[w]
        signals[w, 5] = r_ov[w]
        signals[w, 6] = r_oav[w]
        signals[w, 7] = 1.0
    signals[w, 8] = power[w]
    phase[w] = ph
