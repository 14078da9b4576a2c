"""Build Warp's CUDA kernel cache on a machine without a GPU, by running the CPU versions of the GPU jobs.

Python imports this file at start-up when its folder is on ``PYTHONPATH`` (see ``prebuild_kernels.sh``). With
``OMNIGRASP_AOT_ARCH`` set (e.g. ``90`` for the H100 and H200), every Warp module that a CPU run loads is
also compiled by NVRTC for that CUDA architecture, into the same kernel cache: the ``.sm90.cubin`` file that
the GPU machine would otherwise spend minutes building on its first launch. Copy the cache there (same Warp,
Newton and MuJoCo-Warp versions) and those modules should load as ``(cached)``: the cubins' names match
what a CUDA launch looks up (tests/test_gpu_prebuild.py). On an H200 on 2026-12-20 the archive's 89 modules
loaded and 22 more compiled there (the kernels-count suite counts them); the first 4096-world physics build took
22 s against 184 s with a cold cache (benchmarks/RESULTS.md).

Two things differ between a CPU and a CUDA launch, and this hook undoes both:
- block size: a CPU launch resolves its block size to 1 while CUDA uses the requested one (256 when none
  is given); the module hash depends on it, so the CUDA variant is compiled with the size the launch asked for;
- output format: Warp on the GPU picks cubin when its NVRTC is newer than the driver (CUDA 13.4 against
  the 13.0 driver of the H100 machines here), else PTX; this hook writes cubins, ``OMNIGRASP_AOT_PTX=1``
  writes PTX at Warp's default PTX architecture instead.

Modules that only a CUDA run loads (CUDA-graph helpers, tile kernels chosen on GPUs) are not covered and
compile on the GPU as before; a cache entry that does not match is simply not used.
"""

from __future__ import annotations

import atexit
import os
import sys
import threading
import time


def _install(arch: int, use_ptx: bool) -> None:
    import warp as wp
    from warp._src import context as wctx

    requested = threading.local()  # the block size the current launch asked for, before CPU resolution
    built: set[tuple[str, int]] = set()
    tally = {"built": 0, "failed": 0, "seconds": 0.0}

    @atexit.register
    def report() -> None:
        if tally["built"] or tally["failed"]:
            msg = f"{tally['built']} modules built, {tally['failed']} failed, {tally['seconds']:.0f} s"
            print(f"[aot] sm_{arch}: {msg}", file=sys.stderr)

    resolve = wctx._resolve_launch_block_dim
    load = wctx.Module.load
    tiled = wctx.launch_tiled

    def resolve_launch_block_dim(device, block_dim):
        if getattr(device, "is_cpu", False) and not getattr(requested, "tiled", False):
            requested.value = block_dim
        return resolve(device, block_dim)

    def launch_tiled(*args, **kwargs):
        # launch_tiled resolves the size (to 1 on CPU) and hands that to launch: keep the caller's request
        requested.value, requested.tiled = kwargs.get("block_dim"), True
        try:
            return tiled(*args, **kwargs)
        finally:
            requested.tiled = False

    def module_load(self, device, block_dim=None, *args, **kwargs):
        out = load(self, device, block_dim, *args, **kwargs)
        dev = wctx.runtime.get_device(device)
        if dev.is_cpu:
            want = getattr(requested, "value", None)
            cuda_block_dim = want if isinstance(want, int) and want > 0 else self.options["block_dim"]
            key = (self.get_module_identifier(cuda_block_dim), cuda_block_dim)
            if key not in built:
                built.add(key)
                self.get_module_hash(cuda_block_dim)
                options = self.resolved_options[cuda_block_dim]
                target = wctx.runtime.default_ptx_arch if use_ptx else arch
                t0 = time.perf_counter()
                try:
                    if self._compile(None, output_arch=target, use_ptx=use_ptx, options=options):
                        tally["built"] += 1
                except Exception as err:  # the module then compiles on the GPU, as without this hook
                    tally["failed"] += 1
                    print(f"[aot] {self.name}: not prebuilt ({str(err).splitlines()[-1][:160]})", file=sys.stderr)
                tally["seconds"] += time.perf_counter() - t0
        return out

    wctx._resolve_launch_block_dim = resolve_launch_block_dim
    wctx.Module.load = module_load
    wctx.launch_tiled = wp.launch_tiled = launch_tiled
    wp.config.quiet = True  # child processes that parse their stdout (glfw's version probe) run this file too


if os.environ.get("OMNIGRASP_AOT_ARCH"):
    _install(int(os.environ["OMNIGRASP_AOT_ARCH"]), os.environ.get("OMNIGRASP_AOT_PTX") == "1")
