"""Warnings of the ``omnigrasp`` command as one line each, without the package's source line."""

from __future__ import annotations

import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parents[1]


def is_omnigrasp_warning(category: type[Warning], filename: str) -> bool:
    """Whether a warning is omnigrasp's own: its class is defined in omnigrasp, or the code that issued it is."""
    if category.__module__.split(".")[0] == "omnigrasp":
        return True
    try:
        return Path(filename).resolve().is_relative_to(_PACKAGE)
    except (OSError, ValueError):
        return False


@contextmanager
def one_line_warnings() -> Iterator[None]:
    """Within the block, omnigrasp's warnings print as ``omnigrasp: warning: MESSAGE``; other packages' warnings
    keep Python's format (file, line and source), since there the location helps whoever reads them."""
    original = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if not is_omnigrasp_warning(category, filename):
            original(message, category, filename, lineno, file, line)
            return
        stream = file if file is not None else sys.stderr
        try:
            stream.write(f"omnigrasp: warning: {message}\n")
        except OSError:  # a closed stream: nowhere to warn
            pass

    warnings.showwarning = show
    try:
        yield
    finally:
        warnings.showwarning = original
