"""Run folders of ``omnigrasp train``: named up front, and removed again when a run fails before its first
checkpoint, so that a failed start leaves nothing behind."""

from __future__ import annotations

import shutil
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def new_run_dir(task: str) -> Path:
    """The dated folder of a new run: ``runs/<task>/<date_time>`` (not created here)."""
    return Path("runs") / task / time.strftime("%Y-%m-%d_%H-%M-%S")


@contextmanager
def discard_if_unstarted(folder: str | Path) -> Iterator[Path]:
    """Remove ``folder`` (and the parents it needed, if they are empty) when the block fails, by an exception or
    Ctrl-C, while the folder holds no checkpoint (``model_<iteration>.pt``: every trainer writes one after its
    first iteration). Folders that existed before the block are never touched."""
    folder = Path(folder)
    created = [p for p in (folder, *folder.parents) if not p.exists()]
    try:
        yield folder
    except BaseException:
        if created and folder.is_dir() and not any(folder.glob("model_*.pt")):
            shutil.rmtree(folder, ignore_errors=True)
            for parent in created[1:]:
                try:
                    parent.rmdir()  # only while empty
                except OSError:
                    break
        raise
