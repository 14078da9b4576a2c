"""Warp settings shared by the command line, the benchmarks and the tests."""

from __future__ import annotations

import os
import sys
import tempfile

DRIVER_MISSING = "Could not find or load the NVIDIA CUDA driver"
"""What Warp's native library writes to the C ``stderr`` when it starts on a machine without an NVIDIA driver."""


def quiet_warp() -> None:
    """Silence Warp's start-up banner and its per-module load messages (they would mix into JSON output), and
    start Warp without its "Could not find or load the NVIDIA CUDA driver" line on machines without a GPU.

    That line is printed by Warp's C++ library (``fprintf(stderr, ...)`` in ``init_cuda_driver``) when
    ``wp.init()`` runs, so neither Python's ``warnings`` nor ``wp.config`` can hold it back. Warp is therefore
    started here with file descriptor 2 pointed at a temporary file; whatever else it wrote there is passed on
    to ``sys.stderr`` unchanged, only the driver line is dropped. Calling it again does nothing more.
    """
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    if _warp_initialized():
        return
    text = _native_stderr_of(wp.init)
    kept = drop_driver_missing(text)
    if kept:
        sys.stderr.write(kept)
        sys.stderr.flush()


def drop_driver_missing(text: str) -> str:
    """``text`` without the lines that report a missing NVIDIA driver (:data:`DRIVER_MISSING`)."""
    return "".join(line for line in text.splitlines(keepends=True) if DRIVER_MISSING not in line)


def _warp_initialized() -> bool:
    """Whether ``wp.init()`` has run (Warp 1.19 has no public query; its runtime object exists from then on)."""
    from warp._src import context

    return context.runtime is not None


def _native_stderr_of(call) -> str:
    """Run ``call()`` with file descriptor 2 redirected to a temporary file; return what was written to it."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as capture:
        os.dup2(capture.fileno(), 2)
        try:
            call()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        capture.seek(0)
        return capture.read().decode("utf-8", errors="replace")
