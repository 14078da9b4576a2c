"""A gather-form sparse LDLᵀ factorisation of the mass matrix, for MuJoCo-Warp models with deep DoF trees.

MuJoCo-Warp factorises every tree of more than 64 DoF with a level-scheduled sparse LDLᵀ
(``mujoco_warp._src.smooth._factor_i_sparse``): one launch per depth of the DoF tree, in which each thread takes
one (row i, descendant row k) update and subtracts k's row segment from i's with global atomics, one 4-byte
value at a time at a stride of a whole world's matrix. The humanoid's tree is 35 levels deep and implicitfast
factorises twice per integrator step; at 4096 worlds that was 58 % of the GPU step (docs/simulation.md).

Here each thread owns one entry (i, j) of a row at the level and gathers what i's descendant rows k
contribute:

    L[i, j] -= Σ_k L[k, i] · L[k, j] / L[k, k]

in chunks of at most ``CHUNK`` descendants per thread (rows near the root have up to 158), so no thread runs a
long serial loop; the chunks of one entry meet in one atomic subtraction each, and adjacent threads read
adjacent entries. The scaling L[k, i] /= L[k, k] that the atomic kernel does in place is deferred until after
the last level, which gives the same factor because no later level reads an entry an earlier level would have
scaled (checked when a model is registered; :func:`register` refuses a model that fails the check). The levels
run either in one launch, a thread block per world with a barrier between levels, or in one launch each
(``LAUNCH``).

Only models passed to :func:`register` use it (``SceneCfg.gather_factorisation``, on by default); every other
model in the process keeps MuJoCo-Warp's own code path.

What it patches (the one place omnigrasp reaches into MuJoCo-Warp's internals): the first :func:`register` replaces
``mujoco_warp._src.smooth._factor_i_sparse`` process-wide with a function that runs the gather kernels for the
registered models and calls the original for every other model. It was written against mujoco-warp
:data:`WRITTEN_FOR` (the signature ``(m, d, M, L, D)`` and the layout ``qLD_updates`` / ``M_rowadr`` /
``M_rownnz``); under another version :func:`register` patches nothing and says so.
"""

from __future__ import annotations

import importlib.metadata
import os
import warnings
import weakref
from dataclasses import dataclass

import numpy as np
import warp as wp


@wp.struct
class _PlanArrays:
    """The gather schedule on the device, one struct for every kernel."""

    level_first: wp.array(dtype=wp.int32)
    """First work item of each level, then the item count (the fused launch's level bounds)."""
    elem_dst: wp.array(dtype=wp.int32)
    """Per work item (one entry L[i, j] and a chunk of its updates): the address of L[i, j] in a world's matrix."""
    elem_col: wp.array(dtype=wp.int32)
    """Per work item: j, the position of the entry in row i (and in each descendant row k)."""
    elem_upd: wp.array(dtype=wp.vec2i)
    """Per work item: [first, end) of its chunk of row i's updates in the update arrays."""
    upd_ki: wp.array(dtype=wp.int32)
    """Per (i, k) update: the address of L[k, i]."""
    upd_rowk: wp.array(dtype=wp.int32)
    """Per update: the first address of row k."""
    upd_diagk: wp.array(dtype=wp.int32)
    """Per update: the address of L[k, k]."""
    diag: wp.array(dtype=wp.int32)
    """Per DoF: the address of its diagonal entry."""


@dataclass(frozen=True)
class _Plan:
    arrays: _PlanArrays
    levels: tuple[tuple[int, int], ...]
    """(first work item, item count) of each level, in the order the levels are factorised (deepest first)."""
    updates: int
    """Number of (i, k) updates (the deferred scalings)."""
    dofs: int


LAUNCH = os.environ.get("OMNIGRASP_LDL_LAUNCH", "fused")
""""fused": one launch, a thread block per world and a barrier between levels; "levels": one launch per level
(environment variable ``OMNIGRASP_LDL_LAUNCH``; both give the same factor; which is faster on the GPU is still to
be measured: ``python -m benchmarks run factorisation-profile``)."""
if LAUNCH not in ("fused", "levels"):
    raise ValueError(f"OMNIGRASP_LDL_LAUNCH={LAUNCH!r}: expected 'fused' or 'levels' (or leave it unset)")
BLOCK_DIM = 128
"""Threads per world of the fused launch."""
CHUNK = 16
"""Descendant rows one thread sums (the critical path of a level, in loop iterations)."""

WRITTEN_FOR = "3.17.0"
"""The mujoco-warp version whose internal ``smooth._factor_i_sparse`` this module replaces."""

_PLANS: dict[int, tuple[weakref.ref, _Plan]] = {}
"""id of a registered MuJoCo-Warp model -> (a weak reference to it, its plan); an entry goes with its model."""
_ORIGINAL = None


@wp.func
def _gather_entry(world: int, e: int, p: _PlanArrays, L: wp.array2d(dtype=wp.float32)):
    """Work item e: L[i, j] -= Σ L[k, i] · L[k, j] / L[k, k] over its chunk of row i's descendants k."""
    j = p.elem_col[e]
    span = p.elem_upd[e]
    acc = wp.float32(0.0)
    for u in range(span[0], span[1]):
        acc += L[world, p.upd_ki[u]] * L[world, p.upd_rowk[u] + j] / L[world, p.upd_diagk[u]]
    wp.atomic_sub(L, world, p.elem_dst[e], acc)


@wp.func
def _scale_entry(world: int, u: int, p: _PlanArrays, L: wp.array2d(dtype=wp.float32)):
    """The deferred scaling of update u: L[k, i] /= L[k, k]."""
    L[world, p.upd_ki[u]] = L[world, p.upd_ki[u]] / L[world, p.upd_diagk[u]]


@wp.kernel(enable_backward=False)
def _gather_level_kernel(first: int, p: _PlanArrays, L: wp.array2d(dtype=wp.float32)):
    world, e = wp.tid()
    _gather_entry(world, first + e, p, L)


@wp.func_native(snippet="WP_TILE_SYNC();")
def _sync_block():
    """Barrier of a thread block (Warp's tile barrier, as MuJoCo-Warp's fused sparse solve uses it)."""


@wp.kernel(enable_backward=False)
def _gather_fused_kernel(p: _PlanArrays, L: wp.array2d(dtype=wp.float32), D: wp.array2d(dtype=wp.float32)):
    # one thread block per world walks every level, a barrier between levels
    world, tid = wp.tid()
    nthreads = wp.block_dim()
    for level in range(p.level_first.shape[0] - 1):
        for e in range(p.level_first[level] + tid, p.level_first[level + 1], nthreads):
            _gather_entry(world, e, p, L)
        _sync_block()
    # the deferred scaling reads diagonals, which it does not write: no barrier before the inverse diagonal
    for u in range(tid, p.upd_ki.shape[0], nthreads):
        _scale_entry(world, u, p, L)
    for dof in range(tid, p.diag.shape[0], nthreads):
        D[world, dof] = 1.0 / L[world, p.diag[dof]]


@wp.kernel(enable_backward=False)
def _scale_kernel(p: _PlanArrays, L: wp.array2d(dtype=wp.float32)):
    world, u = wp.tid()
    _scale_entry(world, u, p, L)


@wp.kernel(enable_backward=False)
def _diag_inverse_kernel(p: _PlanArrays, L: wp.array2d(dtype=wp.float32), D: wp.array2d(dtype=wp.float32)):
    world, dof = wp.tid()
    D[world, dof] = 1.0 / L[world, p.diag[dof]]


def build_plan(updates_per_level: list[np.ndarray], rowadr: np.ndarray, rownnz: np.ndarray, device) -> _Plan | None:
    """The gather schedule of MuJoCo-Warp's update lists (``m.qLD_updates``: per level, rows of (i, k, adr of
    L[k, i]), factorised last level first); None where deferring the scaling would change the factor."""
    order = [np.asarray(u, dtype=np.int64).reshape(-1, 3) for u in reversed(updates_per_level)]
    # deferred scaling is exact only if no later level reads an entry L[k, i] scaled at an earlier one: a later
    # update (i2, k) reads row k at positions below rownnz[i2]
    scaled_at: dict[int, list[int]] = {}  # k -> positions in row k scaled so far
    for level in order:
        for i, k, _adr in level:
            if any(p < rownnz[i] for p in scaled_at.get(int(k), ())):
                return None
        for _i, k, adr in level:
            scaled_at.setdefault(int(k), []).append(int(adr - rowadr[k]))
    elem_dst, elem_col, elem_upd, upd_ki, upd_rowk, upd_diagk, levels = [], [], [], [], [], [], []
    for level in order:
        first = len(elem_dst)
        for i in sorted({int(i) for i in level[:, 0]}):
            rows = level[level[:, 0] == i]
            span = (len(upd_ki), len(upd_ki) + len(rows))
            for _, k, adr in rows:
                upd_ki.append(adr)
                upd_rowk.append(rowadr[k])
                upd_diagk.append(rowadr[k] + rownnz[k] - 1)
            for j in range(int(rownnz[i])):
                for start in range(span[0], span[1], CHUNK):
                    elem_dst.append(rowadr[i] + j)
                    elem_col.append(j)
                    elem_upd.append((start, min(start + CHUNK, span[1])))
        levels.append((first, len(elem_dst) - first))

    def arr(values, dtype=wp.int32):
        return wp.array(np.asarray(values, dtype=np.int32), dtype=dtype, device=device)

    arrays = _PlanArrays()
    arrays.level_first = arr([first for first, _ in levels] + [len(elem_dst)])
    arrays.elem_dst = arr(elem_dst)
    arrays.elem_col = arr(elem_col)
    arrays.elem_upd = arr(elem_upd, wp.vec2i)
    arrays.upd_ki = arr(upd_ki)
    arrays.upd_rowk = arr(upd_rowk)
    arrays.upd_diagk = arr(upd_diagk)
    arrays.diag = arr(rowadr + rownnz - 1)
    return _Plan(arrays=arrays, levels=tuple(levels), updates=len(upd_ki), dofs=len(rowadr))


def gather_factor(plan: _Plan, M: wp.array2d, L: wp.array2d, D: wp.array2d) -> None:
    """L ← the LDLᵀ factor of M in MuJoCo's sparse layout (unit-lower entries scaled, diagonal D⁻¹ in D)."""
    wp.copy(L, M)
    n, p, dev = L.shape[0], plan.arrays, L.device
    if LAUNCH == "fused":
        # a CPU launch runs one thread per world (its block size resolves to 1) but asks for the CUDA size, so
        # that benchmarks/gpu/prebuild_kernels.sh builds the module the GPU loads
        threads = BLOCK_DIM if dev.is_cuda else 1
        wp.launch(_gather_fused_kernel, dim=(n, threads), inputs=[p, L], outputs=[D], block_dim=BLOCK_DIM, device=dev)
        return
    for first, count in plan.levels:
        wp.launch(_gather_level_kernel, dim=(n, count), inputs=[first, p, L], device=dev)
    wp.launch(_scale_kernel, dim=(n, plan.updates), inputs=[p, L], device=dev)
    wp.launch(_diag_inverse_kernel, dim=(n, plan.dofs), inputs=[p, L], outputs=[D], device=dev)


def _factor_i_sparse(m, d, M, L, D):
    entry = _PLANS.get(id(m))
    if entry is None or entry[0]() is not m:
        return _ORIGINAL(m, d, M, L, D)
    gather_factor(entry[1], M, L, D)


def factor_discrepancy(mjw_model, mjw_data) -> dict[str, float]:
    """Both factorisations of the data's current mass matrices, side by side: the factor's largest entry, and the
    largest difference of the gather factor from MuJoCo-Warp's relative to that entry (L) and to each entry
    (D⁻¹). A check of a registered model on a new device (the physics and env benchmarks report it), not part
    of the step."""
    if _ORIGINAL is None:
        raise RuntimeError("no model registered: factor_discrepancy compares the gather kernels with MuJoCo-Warp's")
    b = mjw_model.qLD_block_total
    factors = []
    for fn in (_ORIGINAL, _factor_i_sparse):
        L, D = wp.zeros_like(mjw_data.qLD), wp.zeros_like(mjw_data.qLDiagInv)
        fn(mjw_model, mjw_data, mjw_data.M, L[:, b:], D)
        factors.append((L.numpy()[:, b:], D.numpy()))
    (L0, D0), (L1, D1) = factors
    return {
        "L_max_abs": float(np.abs(L0).max()),
        "L_max_rel": float(np.abs(L1 - L0).max() / np.abs(L0).max()),
        "D_max_rel": float((np.abs(D1 - D0) / np.abs(D0)).max()),
    }


def mujoco_warp_version() -> str:
    """The installed mujoco-warp's version."""
    return importlib.metadata.version("mujoco-warp")


def register(mjw_model) -> bool:
    """Factorise this MuJoCo-Warp model's sparse mass-matrix blocks with the gather kernels from now on.
    False (and nothing changed) if the model has no sparse block, its layout fails the check, or the installed
    mujoco-warp is not the version the patch was written for (with a warning)."""
    global _ORIGINAL
    version = mujoco_warp_version()
    if version != WRITTEN_FOR:
        warnings.warn(
            f"omnigrasp's gather factorisation replaces mujoco_warp._src.smooth._factor_i_sparse of mujoco-warp "
            f"{WRITTEN_FOR}, but {version} is installed: keeping MuJoCo-Warp's own factorisation (about half the "
            f"physics speed on a GPU). Install mujoco-warp=={WRITTEN_FOR}, or pass SceneCfg(gather_factorisation="
            "False) to ask for MuJoCo-Warp's path without this warning",
            stacklevel=3,
        )
        return False
    import mujoco_warp._src.smooth as smooth

    updates = [u.numpy() for u in mjw_model.qLD_updates]
    if not updates:
        return False
    plan = build_plan(updates, mjw_model.M_rowadr.numpy(), mjw_model.M_rownnz.numpy(), mjw_model.M_rowadr.device)
    if plan is None:
        return False
    if _ORIGINAL is None:
        _ORIGINAL = smooth._factor_i_sparse
        smooth._factor_i_sparse = _factor_i_sparse
    _PLANS[id(mjw_model)] = (weakref.ref(mjw_model), plan)
    weakref.finalize(mjw_model, _PLANS.pop, id(mjw_model), None)
    return True
