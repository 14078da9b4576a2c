"""Kernels of the batched scene: health checks, per-world resets and masks."""

import warp as wp


@wp.kernel(enable_backward=False)
def flag_nonfinite_worlds_kernel(
    joint_q: wp.array2d[wp.float32],
    joint_qd: wp.array2d[wp.float32],
    # output
    world_mask: wp.array[wp.bool],
    nonfinite_count: wp.array[wp.int32],
):
    """Mark worlds whose joint coordinates or velocities hold a NaN or Inf; count them."""
    w = wp.tid()
    bad = wp.int32(0)
    for i in range(joint_q.shape[1]):
        if not wp.isfinite(joint_q[w, i]):
            bad = 1
    for i in range(joint_qd.shape[1]):
        if not wp.isfinite(joint_qd[w, i]):
            bad = 1
    world_mask[w] = bad != 0
    if bad != 0:
        wp.atomic_add(nonfinite_count, 0, 1)


@wp.kernel(enable_backward=False)
def reset_masked_worlds_kernel(
    world_mask: wp.array[wp.bool],
    default_q: wp.array2d[wp.float32],
    default_qd: wp.array2d[wp.float32],
    # output
    joint_q: wp.array2d[wp.float32],
    joint_qd: wp.array2d[wp.float32],
):
    """Copy the default joint state into every masked world."""
    w, i = wp.tid()
    if not world_mask[w]:
        return
    if i < joint_q.shape[1]:
        joint_q[w, i] = default_q[w, i]
    if i < joint_qd.shape[1]:
        joint_qd[w, i] = default_qd[w, i]


@wp.kernel(enable_backward=False)
def articulation_mask_from_worlds_kernel(
    world_mask: wp.array[wp.bool],
    articulations_per_world: int,
    # output
    articulation_mask: wp.array[wp.bool],
):
    """Expand a per-world mask to the articulations of each world."""
    a = wp.tid()
    articulation_mask[a] = world_mask[a // articulations_per_world]


@wp.kernel(enable_backward=False)
def accumulate_overflow_kernel(
    overflow: wp.array[wp.int32],
    # output
    overflow_acc: wp.array[wp.int32],
):
    """OR the solver's per-world overflow bits of this step into a running mask."""
    w = wp.tid()
    bits = overflow[w]
    if bits != 0:
        wp.atomic_or(overflow_acc, w, bits)


@wp.kernel(enable_backward=False)
def set_fixed_root_pose_kernel(
    world_mask: wp.array[wp.bool],
    joint_index: wp.array[wp.int32],
    poses: wp.array[wp.transform],
    # output
    joint_X_p: wp.array[wp.transform],
):
    """Move a fixed-root (mocap) body of every masked world to its given pose."""
    w = wp.tid()
    if world_mask[w]:
        joint_X_p[joint_index[w]] = poses[w]
