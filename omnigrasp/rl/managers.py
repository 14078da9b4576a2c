"""Rewards and terminations as tables of named terms, computed together and logged per term (mjlab's managers).

A term is a function of the task's explicit state of the step and its parameters: ``func(state, **params)``, a
reward term returning [N] values (then multiplied by its weight), a termination term [N] booleans. Adding one is a
function and an entry in the task config's table; the term is logged as ``/reward/<name>`` (its weighted mean) or
``/termination/<name>`` (the share of worlds it ended) without more code. A term may read a value that a fused
Warp kernel computed for several terms at once (the grasp task's stepwise signals): fusing stays possible.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import torch

__all__ = ["RewardManager", "RewardTerm", "TerminationManager", "TerminationTerm"]


@dataclass(kw_only=True)
class RewardTerm:
    """One weighted reward term."""

    func: Callable[..., torch.Tensor]
    """``func(state, **params)`` → [N] float: the term before its weight."""
    weight: float = 1.0
    """Multiplies the term in the total."""
    params: dict = field(default_factory=dict)
    """Keyword arguments of ``func``."""


@dataclass(kw_only=True)
class TerminationTerm:
    """One condition that ends an episode."""

    func: Callable[..., torch.Tensor]
    """``func(state, **params)`` → [N] bool: which worlds' episodes it ends."""
    time_out: bool = False
    """True: the episode is cut short (its value is bootstrapped), not failed."""
    params: dict = field(default_factory=dict)
    """Keyword arguments of ``func``."""


class RewardManager:
    """The total of a table of :class:`RewardTerm` and each weighted term of the last step.

    Args:
        terms: name → term, in the order the terms are logged.
        num_envs: worlds N (checks the terms' shapes).
    """

    def __init__(self, terms: Mapping[str, RewardTerm], num_envs: int):
        for name, term in terms.items():
            if not isinstance(term, RewardTerm) or not callable(term.func):
                raise TypeError(f"reward term {name!r} must be a RewardTerm with a callable func, got {term!r}")
        self.terms = dict(terms)
        self.num_envs = num_envs
        self.values: dict[str, torch.Tensor] = {}
        """The weighted terms of the last step, {name: [N]}."""

    def compute(self, state) -> torch.Tensor:
        """The total reward [N] of ``state``; the weighted terms are kept in :attr:`values`."""
        total = None
        for name, term in self.terms.items():
            value = term.func(state, **term.params)
            if value.shape != (self.num_envs,):
                raise ValueError(f"reward term {name!r} returned shape {tuple(value.shape)}, expected ({self.num_envs},)")
            weighted = value * term.weight
            self.values[name] = weighted
            total = weighted if total is None else total + weighted
        if total is None:
            raise ValueError("the reward table has no terms")
        return total

    def log(self) -> dict[str, torch.Tensor]:
        """``/reward/<name>``: each weighted term's mean over the worlds (device tensors, no host sync)."""
        return {f"/reward/{name}": value.mean() for name, value in self.values.items()}


class TerminationManager:
    """Which episodes a table of :class:`TerminationTerm` ends: failed (terminated) or cut short (time-outs).

    Args:
        terms: name → term.
        num_envs: worlds N (checks the terms' shapes).
    """

    def __init__(self, terms: Mapping[str, TerminationTerm], num_envs: int):
        for name, term in terms.items():
            if not isinstance(term, TerminationTerm) or not callable(term.func):
                raise TypeError(f"termination term {name!r} must be a TerminationTerm with a callable func, got {term!r}")
        if not any(t.time_out for t in terms.values()):
            raise ValueError("the termination table needs a time-out term (episodes must end)")
        self.terms = dict(terms)
        self.num_envs = num_envs
        self.values: dict[str, torch.Tensor] = {}
        """Each term's decision of the last step, {name: [N] bool}."""

    def compute(self, state) -> tuple[torch.Tensor, torch.Tensor]:
        """(terminated [N], time_out [N]) of ``state``: a world some failure term ends is terminated; one only a
        time-out term ends is timed out (a failure on the same step is not bootstrapped)."""
        failed = torch.zeros(self.num_envs, dtype=torch.bool, device=self._device(state))
        cut = torch.zeros_like(failed)
        for name, term in self.terms.items():
            value = term.func(state, **term.params)
            if value.shape != (self.num_envs,) or value.dtype != torch.bool:
                raise ValueError(f"termination term {name!r} returned {value.dtype} of shape {tuple(value.shape)}, "
                                 f"expected bool ({self.num_envs},)")
            self.values[name] = value
            if term.time_out:
                cut = cut | value
            else:
                failed = failed | value
        return failed, cut & ~failed

    def log(self) -> dict[str, torch.Tensor]:
        """``/termination/<name>``: the share of worlds each term ended in the last step."""
        return {f"/termination/{name}": value.float().mean() for name, value in self.values.items()}

    @staticmethod
    def _device(state) -> torch.device:
        return getattr(state, "device", None) or torch.device("cpu")
