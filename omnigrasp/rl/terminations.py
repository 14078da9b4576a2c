"""Termination terms of the tasks: functions of a step's explicit state (see :mod:`omnigrasp.rl.managers`)."""

from __future__ import annotations

import torch

__all__ = ["body_drift", "clip_end", "episode_time_out", "object_strayed"]


def object_strayed(state, *, distance: float) -> torch.Tensor:
    """The object is farther than ``distance`` [m] from its reference position [K] (the grasp task's failure)."""
    return (state.obj_pos - state.ref_pos).norm(dim=-1) > distance


def episode_time_out(state, *, max_steps: int) -> torch.Tensor:
    """The episode has run ``max_steps`` policy steps [K] (a time-out)."""
    return state.step >= max_steps


def body_drift(state, *, distance: float | None, reduce: str = "max") -> torch.Tensor:
    """The humanoid's bodies drifted from the reference pose: their largest (``reduce="max"``) or mean distance
    beyond ``distance`` [m] [K] (PHC's reset; None: never)."""
    if distance is None:
        return torch.zeros(state.body_error.shape[0], dtype=torch.bool, device=state.body_error.device)
    d = state.body_error.amax(dim=-1) if reduce == "max" else state.body_error.mean(dim=-1)
    return d > distance


def clip_end(state, *, max_steps: int) -> torch.Tensor:
    """The reference clip ends before the next step, or the episode ran ``max_steps`` [K] (a time-out)."""
    return state.clip_ended | (state.step >= max_steps)
