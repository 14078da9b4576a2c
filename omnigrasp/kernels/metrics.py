"""Kernels of the evaluation metrics (docs/evaluation.md), accumulated per world and episode on the device."""

import warp as wp

from .rewards import rotation_angle

GRASP_HELD = wp.constant(0)
"""Succ_grasp: hand contact for ≥ hold_frames consecutive following-phase steps (paper)."""
GRASP_LIFTED = wp.constant(1)
"""Succ_grasp: some following-phase step with hand contact and the object > lift_height above its
start height (ref impl)."""

NUM_SUMS = wp.constant(6)
"""Float accumulator columns: Σ pos error, Σ rot error, Σ vel error, Σ acc error, max pos error, start z."""
NUM_COUNTS = wp.constant(8)
"""Int accumulator columns: following steps, reached steps, vel samples, acc samples, contact run,
grasped flag, history frames, updates."""


@wp.struct
class MetricParams:
    """Thresholds of the metrics (see ``omnigrasp.rl.MetricsCfg``)."""

    start_frame: int
    ttr_distance: float
    traj_fail_distance: float
    grasp_mode: int
    hold_frames: int
    lift_height: float


@wp.kernel(enable_backward=False)
def accumulate_episode_metrics_kernel(
    active: wp.array[wp.bool],
    step: wp.array[wp.int32],
    obj_pos: wp.array[wp.vec3],
    obj_rot: wp.array[wp.quat],
    ref_pos: wp.array[wp.vec3],
    ref_rot: wp.array[wp.quat],
    contact: wp.array[wp.bool],
    params: MetricParams,
    # output
    sums: wp.array2d[wp.float32],
    counts: wp.array2d[wp.int32],
    obj_hist: wp.array2d[wp.vec3],
    ref_hist: wp.array2d[wp.vec3],
):
    """Add one policy step of every active world to its episode's running metric sums."""
    w = wp.tid()
    if not active[w]:
        return
    p = obj_pos[w]
    r = ref_pos[w]
    if counts[w, 7] == 0:
        sums[w, 5] = p[2]
    counts[w, 7] = counts[w, 7] + 1
    hist = counts[w, 6]
    if step[w] >= params.start_frame:
        err = wp.length(p - r)
        counts[w, 0] = counts[w, 0] + 1
        sums[w, 0] = sums[w, 0] + err
        sums[w, 1] = sums[w, 1] + rotation_angle(ref_rot[w], obj_rot[w])
        sums[w, 4] = wp.max(sums[w, 4], err)
        if err < params.ttr_distance:
            counts[w, 1] = counts[w, 1] + 1
        if hist >= 1:
            dv = (p - obj_hist[w, 0]) - (r - ref_hist[w, 0])
            sums[w, 2] = sums[w, 2] + wp.length(dv)
            counts[w, 2] = counts[w, 2] + 1
        if hist >= 2:
            da = (p - 2.0 * obj_hist[w, 0] + obj_hist[w, 1]) - (r - 2.0 * ref_hist[w, 0] + ref_hist[w, 1])
            sums[w, 3] = sums[w, 3] + wp.length(da)
            counts[w, 3] = counts[w, 3] + 1
        if params.grasp_mode == GRASP_HELD:
            run = wp.int32(0)
            if contact[w]:
                run = counts[w, 4] + 1
            counts[w, 4] = run
            if run >= params.hold_frames:
                counts[w, 5] = 1
        elif contact[w] and p[2] > sums[w, 5] + params.lift_height:
            counts[w, 5] = 1
    obj_hist[w, 1] = obj_hist[w, 0]
    ref_hist[w, 1] = ref_hist[w, 0]
    obj_hist[w, 0] = p
    ref_hist[w, 0] = r
    counts[w, 6] = wp.min(hist + 1, 2)


@wp.kernel(enable_backward=False)
def finish_episode_metrics_kernel(
    done: wp.array[wp.bool],
    completed: wp.array[wp.bool],
    params: MetricParams,
    # output
    sums: wp.array2d[wp.float32],
    counts: wp.array2d[wp.int32],
    metrics: wp.array2d[wp.float32],
):
    """Write the metrics of every finished world's episode (NaN rows elsewhere) and clear its sums."""
    # metrics columns: succ_grasp, succ_traj, ttr, e_pos [mm], e_rot [rad], e_acc [mm/frame²],
    # e_vel [mm/frame], following steps
    w = wp.tid()
    if not done[w]:
        for c in range(8):
            metrics[w, c] = wp.nan
        return
    n = counts[w, 0]
    succ_traj = wp.float32(0.0)
    if n > 0 and sums[w, 4] <= params.traj_fail_distance and completed[w]:
        succ_traj = 1.0
    metrics[w, 0] = float(counts[w, 5])
    metrics[w, 1] = succ_traj
    metrics[w, 7] = float(n)
    if n > 0:
        metrics[w, 2] = float(counts[w, 1]) / float(n)
        metrics[w, 3] = 1000.0 * sums[w, 0] / float(n)
        metrics[w, 4] = sums[w, 1] / float(n)
    else:
        metrics[w, 2] = wp.nan
        metrics[w, 3] = wp.nan
        metrics[w, 4] = wp.nan
    metrics[w, 5] = wp.nan
    metrics[w, 6] = wp.nan
    if counts[w, 3] > 0:
        metrics[w, 5] = 1000.0 * sums[w, 3] / float(counts[w, 3])
    if counts[w, 2] > 0:
        metrics[w, 6] = 1000.0 * sums[w, 2] / float(counts[w, 2])
    for c in range(NUM_SUMS):
        sums[w, c] = 0.0
    for c in range(NUM_COUNTS):
        counts[w, c] = 0
