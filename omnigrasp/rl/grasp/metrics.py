"""Evaluation metrics of grasp-and-carry episodes (docs/evaluation.md), accumulated per world on the device.

Per episode, over its *following phase* (steps ≥ round(``start_time_s``·fps), λ = 1.5 s by default:
the paper scores the trajectory-following part; before λ the object rests on the table):

* ``succ_grasp`` — "held": hand contact for ≥ 0.5 s of consecutive steps (paper, the default), or
  "lifted": some step with hand contact and the object > 3 cm above its start height (ref impl); the
  start height is the object's height at the episode's first update.
* ``succ_traj`` — the object never strays > 0.25 m from the reference (and, when ``completed`` is
  passed to :meth:`EpisodeMetrics.finish`, the episode ran to its end).
* ``ttr`` — fraction of steps with the object < 0.12 m from the reference (aggregated over
  ``succ_traj`` episodes only).
* ``e_pos`` [mm], ``e_rot`` [rad] — mean position distance and rotation angle (of q̂ ⊗ q⁻¹).
* ``e_vel`` [mm/frame], ``e_acc`` [mm/frame²] — mean ‖Δv‖ and ‖Δa‖ of the per-frame finite
  differences v_t = p_t − p_{t−1}, a_t = p_t − 2p_{t−1} + p_{t−2} of object minus reference, counted at
  every following step whose one (two) previous steps were updated in the same episode.
* ``steps`` — following-phase steps seen.

Metrics without data (an episode that ended before λ) are NaN; aggregation skips NaNs. By default
the error metrics are aggregated over ``succ_traj`` episodes, as the ref impl's evaluation does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import torch
import warp as wp

from ...kernels.metrics import (
    GRASP_HELD,
    GRASP_LIFTED,
    NUM_COUNTS,
    NUM_SUMS,
    MetricParams,
    accumulate_episode_metrics_kernel,
    finish_episode_metrics_kernel,
)
from .trajectories import warp_device, world_mask

__all__ = [
    "METRIC_NAMES",
    "EpisodeMetrics",
    "MetricStats",
    "MetricsAggregator",
    "MetricsCfg",
    "MetricsSummary",
    "aggregate_by_object",
]

METRIC_NAMES = ("succ_grasp", "succ_traj", "ttr", "e_pos", "e_rot", "e_acc", "e_vel", "steps")
"""Keys of the per-episode metrics, in the kernel's column order."""

ERROR_METRICS = ("e_pos", "e_rot", "e_acc", "e_vel")


@dataclass(kw_only=True)
class MetricsCfg:
    """Thresholds of the evaluation metrics; the defaults are the paper's (docs/evaluation.md)."""

    fps: float = 30.0
    """Policy rate [Hz]; one update per policy step."""
    start_time_s: float = 1.5
    """The following phase, which the metrics score, starts at this time [s] (λ)."""
    ttr_distance: float = 0.12
    """A step reaches its target when the object is closer than this to the reference [m]."""
    traj_fail_distance: float = 0.25
    """A trajectory fails once the object is farther than this from the reference [m]."""
    grasp_criterion: str = "held"
    """"held": contact for ≥ grasp_hold_s (paper); "lifted": contact and > lift_height above start (ref impl)."""
    grasp_hold_s: float = 0.5
    """Contact time that makes a grasp successful under "held" [s]."""
    lift_height: float = 0.03
    """Rise above the start height that makes a grasp successful under "lifted" [m]."""

    @property
    def start_frame(self) -> int:
        """The following phase's first step index."""
        return round(self.start_time_s * self.fps)

    @property
    def hold_frames(self) -> int:
        """Consecutive contact steps that make a "held" grasp."""
        return max(1, round(self.grasp_hold_s * self.fps))

    def kernel_params(self) -> MetricParams:
        """The kernels' struct of thresholds."""
        if self.grasp_criterion not in ("held", "lifted"):
            raise ValueError(f"MetricsCfg.grasp_criterion = {self.grasp_criterion!r}: expected 'held' or 'lifted'")
        p = MetricParams()
        p.start_frame = self.start_frame
        p.ttr_distance = self.ttr_distance
        p.traj_fail_distance = self.traj_fail_distance
        p.grasp_mode = int(GRASP_HELD if self.grasp_criterion == "held" else GRASP_LIFTED)
        p.hold_frames = self.hold_frames
        p.lift_height = self.lift_height
        return p


def _f32(name: str, t: torch.Tensor, shape: tuple, device) -> torch.Tensor:
    t = t.to(device=device, dtype=torch.float32).contiguous()
    if tuple(t.shape) != shape:
        raise ValueError(f"{name} has shape {tuple(t.shape)}, expected {shape}")
    return t


class EpisodeMetrics:
    """Running per-episode metrics of K worlds, kept on the device (no host synchronisation).

    Call :meth:`update` once per policy step with the state after the step, and :meth:`finish` with
    the worlds whose episodes ended (before their reset); it returns those episodes' metrics and
    clears their sums.
    """

    def __init__(self, num_worlds: int, *, cfg: MetricsCfg | None = None, device="cpu"):
        self.cfg = cfg if cfg is not None else MetricsCfg()
        self._params = self.cfg.kernel_params()
        self.num_worlds = num_worlds
        self.device = torch.device(device)
        self._wp_device = warp_device(self.device)
        self.sums = torch.zeros((num_worlds, int(NUM_SUMS)), dtype=torch.float32, device=self.device)
        self.counts = torch.zeros((num_worlds, int(NUM_COUNTS)), dtype=torch.int32, device=self.device)
        self.obj_hist = torch.zeros((num_worlds, 2, 3), dtype=torch.float32, device=self.device)
        self.ref_hist = torch.zeros((num_worlds, 2, 3), dtype=torch.float32, device=self.device)
        self._all = torch.ones(num_worlds, dtype=torch.bool, device=self.device)
        self._state = [
            wp.from_torch(self.sums),
            wp.from_torch(self.counts),
            wp.from_torch(self.obj_hist, dtype=wp.vec3),
            wp.from_torch(self.ref_hist, dtype=wp.vec3),
        ]

    def update(
        self,
        *,
        obj_pos: torch.Tensor,
        obj_rot: torch.Tensor,
        ref_pos: torch.Tensor,
        ref_rot: torch.Tensor,
        contact: torch.Tensor,
        step: torch.Tensor,
        active: torch.Tensor | None = None,
    ) -> None:
        """Add one step: object pose [K, 3] / [K, 4] (xyzw), its reference at this step, hand contact
        [K] bool, the step index [K] int of this state within its episode, and which worlds to count
        (None: all)."""
        k, dev = self.num_worlds, self.device
        step32 = step.to(device=dev, dtype=torch.int32).contiguous()
        if tuple(step32.shape) != (k,):
            raise ValueError(f"step has shape {tuple(step.shape)}, expected ({k},)")
        contact_b = contact.to(device=dev, dtype=torch.bool).contiguous()
        if tuple(contact_b.shape) != (k,):
            raise ValueError(f"contact has shape {tuple(contact.shape)}, expected ({k},)")
        active_b = self._all if active is None else world_mask(active, k, dev)
        if k == 0:
            return
        wp.launch(
            accumulate_episode_metrics_kernel,
            dim=k,
            inputs=[
                wp.from_torch(active_b),
                wp.from_torch(step32),
                wp.from_torch(_f32("obj_pos", obj_pos, (k, 3), dev), dtype=wp.vec3),
                wp.from_torch(_f32("obj_rot", obj_rot, (k, 4), dev), dtype=wp.quat),
                wp.from_torch(_f32("ref_pos", ref_pos, (k, 3), dev), dtype=wp.vec3),
                wp.from_torch(_f32("ref_rot", ref_rot, (k, 4), dev), dtype=wp.quat),
                wp.from_torch(contact_b),
                self._params,
            ],
            outputs=self._state,
            device=self._wp_device,
        )

    def finish(self, done: torch.Tensor, completed: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        """Close the episodes of the ``done`` worlds (bool mask [K] or indices).

        Args:
            done: the worlds whose episodes ended.
            completed: optional [K] bool, the episode ran to its full length (a time-out, not an early
                termination); when given, ``succ_traj`` requires it.

        Returns:
            {name: [K] float32} for :data:`METRIC_NAMES`, NaN in the rows of worlds not done. The done
            worlds' sums are cleared for their next episode.
        """
        k, dev = self.num_worlds, self.device
        done_b = world_mask(done, k, dev)
        completed_b = self._all if completed is None else completed.to(device=dev, dtype=torch.bool).contiguous()
        out = torch.empty((k, len(METRIC_NAMES)), dtype=torch.float32, device=dev)
        if k:
            wp.launch(
                finish_episode_metrics_kernel,
                dim=k,
                inputs=[wp.from_torch(done_b), wp.from_torch(completed_b), self._params],
                outputs=[*self._state[:2], wp.from_torch(out)],
                device=self._wp_device,
            )
        return dict(zip(METRIC_NAMES, out.unbind(1)))

    def reset(self, worlds=None) -> None:
        """Clear the running sums of the selected worlds without reporting them."""
        self.finish(world_mask(worlds, self.num_worlds, self.device))


class MetricStats(NamedTuple):
    """Mean, population standard deviation and number of episodes of one metric (per object [O], or
    scalars for all episodes together)."""

    mean: torch.Tensor
    std: torch.Tensor
    count: torch.Tensor


class MetricsSummary(NamedTuple):
    """Per-object statistics ({name: MetricStats of [O]}) and those of all episodes together."""

    per_object: dict[str, MetricStats]
    overall: dict[str, MetricStats]


class MetricsAggregator:
    """Sums of finished episodes' metrics per object id, on the device (no host synchronisation in
    :meth:`add`). ``ttr`` counts only ``succ_traj`` episodes; the error metrics too unless
    ``errors_over="all"``; NaN values are skipped."""

    def __init__(self, num_objects: int, *, errors_over: str = "succ_traj", device="cpu"):
        if errors_over not in ("succ_traj", "all"):
            raise ValueError(f"errors_over = {errors_over!r}: expected 'succ_traj' or 'all'")
        self.num_objects = num_objects
        self.errors_over = errors_over
        self.device = torch.device(device)
        shape = (len(METRIC_NAMES), num_objects)
        self._sum = torch.zeros(shape, dtype=torch.float64, device=self.device)
        self._sumsq = torch.zeros(shape, dtype=torch.float64, device=self.device)
        self._count = torch.zeros(shape, dtype=torch.float64, device=self.device)

    def add(self, metrics: dict[str, torch.Tensor], done: torch.Tensor, object_ids: torch.Tensor) -> None:
        """Add the episodes of the ``done`` worlds: ``metrics`` as :meth:`EpisodeMetrics.finish`
        returns, ``done`` [K] bool, ``object_ids`` [K] int in [0, num_objects)."""
        done = done.to(device=self.device, dtype=torch.bool)
        ids = object_ids.to(device=self.device, dtype=torch.long)
        succ_traj = metrics["succ_traj"].to(self.device) > 0.5
        for i, name in enumerate(METRIC_NAMES):
            x = metrics[name].to(device=self.device, dtype=torch.float64)
            valid = done & torch.isfinite(x)
            if name == "ttr" or (name in ERROR_METRICS and self.errors_over == "succ_traj"):
                valid = valid & succ_traj
            x = torch.where(valid, x, torch.zeros_like(x))
            self._sum[i].index_add_(0, ids, x)
            self._sumsq[i].index_add_(0, ids, x * x)
            self._count[i].index_add_(0, ids, valid.double())

    def clear(self) -> None:
        """Forget every episode added, in place: the sums stay the tensors they were, so an aggregator made outside
        ``torch.inference_mode`` and cleared inside it (rsl-rl's rollout) still takes :meth:`add` outside it."""
        for t in (self._sum, self._sumsq, self._count):
            t.zero_()

    @staticmethod
    def _stats(s: torch.Tensor, ss: torch.Tensor, n: torch.Tensor) -> MetricStats:
        safe = n.clamp_min(1.0)
        mean = torch.where(n > 0, s / safe, torch.full_like(s, float("nan")))
        var = (ss / safe - (s / safe) ** 2).clamp_min(0.0)
        std = torch.where(n > 0, var.sqrt(), torch.full_like(s, float("nan")))
        return MetricStats(mean, std, n.long())

    def summary(self) -> MetricsSummary:
        """Mean ± std per object and over all episodes."""
        per_object, overall = {}, {}
        for i, name in enumerate(METRIC_NAMES):
            per_object[name] = self._stats(self._sum[i], self._sumsq[i], self._count[i])
            overall[name] = self._stats(self._sum[i].sum(), self._sumsq[i].sum(), self._count[i].sum())
        return MetricsSummary(per_object, overall)


def aggregate_by_object(
    metrics: dict[str, torch.Tensor], object_ids: torch.Tensor, num_objects: int, *, errors_over: str = "succ_traj"
) -> MetricsSummary:
    """Mean ± std per object of finished episodes' metrics ({name: [N]}, object ids [N]); see
    :class:`MetricsAggregator` for which episodes count for which metric."""
    agg = MetricsAggregator(num_objects, errors_over=errors_over, device=object_ids.device)
    agg.add(metrics, torch.ones(object_ids.shape[0], dtype=torch.bool, device=object_ids.device), object_ids)
    return agg.summary()
