"""A dependency-free rsl-rl log writer: every scalar as one JSON line (for machines without TensorBoard)."""

from __future__ import annotations

import json
from pathlib import Path

from rsl_rl.utils.log_writer import LogWriter


class JsonlLogWriter(LogWriter):
    """Writes ``{"it": step, "tag": ..., "value": ...}`` lines to ``<log_dir>/scalars.jsonl``."""

    def __init__(self, log_dir: str, flush_every: int = 50):
        self.path = Path(log_dir) / "scalars.jsonl"
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("a")
        self._pending = 0
        self._flush_every = flush_every

    def add_scalar(self, tag: str, scalar_value: float, global_step: int) -> None:
        self._file.write(json.dumps({"it": int(global_step), "tag": tag, "value": float(scalar_value)}) + "\n")
        self._pending += 1
        if self._pending >= self._flush_every:
            self._file.flush()
            self._pending = 0

    def flush(self) -> None:
        self._file.flush()
        self._pending = 0

    def stop(self) -> None:
        self._file.close()
