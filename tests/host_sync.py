"""Find host-synchronising torch calls on CPU, where ``torch.cuda.set_sync_debug_mode`` cannot look.

On CUDA these calls stall the CPU until the GPU catches up (or upload host data synchronously), which breaks
the "no host sync in a step" rule. A :class:`TorchDispatchMode` sees every aten op a step issues, so the same
calls can be caught in a CPU test:

- reading a value back: ``.item()``, ``bool(t)``, ``float(t)`` (``aten._local_scalar_dense``, ``is_nonzero``,
  ``equal``);
- ops whose output size depends on the data: ``nonzero``, ``masked_select``, ``unique``, ``repeat_interleave``,
  and indexing or index-assignment with a boolean mask;
- uploading host data: a tensor of one or more elements made from a Python list or a NumPy array
  (``aten.lift_fresh``) — on CUDA its copy to the device synchronises. Python scalars (0-dim) are exempt: they
  travel as kernel arguments. So are Warp's zero-copy views (``wp.to_torch``), which alias device memory on CUDA.

    with HostSyncDetector() as sync:
        env.step(actions)
    assert not sync.hits, sync.report()
"""

from __future__ import annotations

import traceback

import torch
from torch.utils._python_dispatch import TorchDispatchMode

aten = torch.ops.aten
_READ_BACK = {aten._local_scalar_dense, aten.is_nonzero, aten.equal}
_DATA_DEPENDENT = {aten.nonzero, aten.masked_select, aten._unique2, aten.unique_dim, aten.unique_consecutive,
                   aten.repeat_interleave}
_INDEXING = {aten.index, aten.index_put, aten.index_put_, aten._index_put_impl_}


def _bool_index(args, kwargs) -> bool:
    indices = args[1] if len(args) > 1 else kwargs.get("indices", ())
    return any(isinstance(i, torch.Tensor) and i.dtype in (torch.bool, torch.uint8) for i in indices or ())


class HostSyncDetector(TorchDispatchMode):
    """Records every host-synchronising torch call made inside the ``with`` block (see the module docstring)."""

    def __init__(self, package: str = "omnigrasp"):
        super().__init__()
        self.package = package
        self.hits: list[tuple[str, str]] = []
        """(op, the innermost ``package`` source line that issued it)."""

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        out = func(*args, **kwargs)
        op = func.overloadpacket
        if op in _READ_BACK or op in _DATA_DEPENDENT or (op in _INDEXING and _bool_index(args, kwargs)):
            self._record(str(func))
        elif op is aten.lift_fresh and out.dim() > 0:
            self._record(str(func))
        return out

    def _record(self, op: str) -> None:
        stack = traceback.extract_stack()[:-2]
        if any("/warp/" in f.filename for f in stack[-8:]):
            return  # wp.to_torch / wp.from_torch: zero-copy views of device memory on CUDA
        ours = [f for f in stack if f"/{self.package}/" in f.filename]
        where = f"{ours[-1].filename.split(f'/{self.package}/')[-1]}:{ours[-1].lineno}  {ours[-1].line}" if ours else "?"
        self.hits.append((op, where))

    def report(self) -> str:
        """One line per distinct (op, source line), with how often it was hit."""
        counts: dict[tuple[str, str], int] = {}
        for hit in self.hits:
            counts[hit] = counts.get(hit, 0) + 1
        return "host syncs:\n" + "\n".join(f"  {n}× {op} at {where}" for (op, where), n in counts.items())
