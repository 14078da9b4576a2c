"""Whether worker processes started with the ``spawn`` method can run from here.

A spawned worker imports the parent's main script again before it runs its task. Where that script calls omnigrasp
from its top level, outside an ``if __name__ == "__main__":`` block (a README snippet saved as a file), each worker
would run the call again and Python stops it with "An attempt has been made to start a new process before the
current process has finished its bootstrapping phase". Object building and pre-grasp synthesis ask
:func:`spawn_is_safe` first and work in the calling process where it is not.
"""

from __future__ import annotations

import ast
import sys
from functools import lru_cache
from pathlib import Path


def spawn_is_safe() -> bool:
    """False where a spawned worker would re-run the current call: the main module is a script file and the call
    comes from its top-level code outside an ``if __name__ == "__main__":`` block; True otherwise (an interactive
    session, ``python -c``, ``python -m package``, a guarded script or module, a call from inside a function)."""
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if main is None or path is None:
        return True
    name = getattr(getattr(main, "__spec__", None), "name", None)
    if name is not None and (name == "__main__" or name.endswith(".__main__")):
        return True  # `python -m package`: a spawned worker does not import a package's __main__ again
    frame = sys._getframe(1)
    while frame is not None:
        if frame.f_globals is main.__dict__ and frame.f_code.co_name == "<module>":
            return _guarded(str(Path(path).resolve()), frame.f_lineno)
        frame = frame.f_back
    return True  # the main script's top level is not calling (e.g. a thread, an atexit hook)


def _guarded(path: str, line: int) -> bool:
    """Whether ``line`` of the script ``path`` lies inside an ``if __name__ == "__main__":`` block (unreadable or
    unparsable scripts count as unguarded)."""
    return any(start <= line <= end for start, end in _main_blocks(path))


@lru_cache(maxsize=8)
def _main_blocks(path: str) -> tuple[tuple[int, int], ...]:
    try:
        tree = ast.parse(Path(path).read_text())
    except (OSError, SyntaxError, ValueError):
        return ()
    blocks = []
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and _is_main_test(node.test):
            blocks.append((node.body[0].lineno, node.body[-1].end_lineno or node.body[-1].lineno))
    return tuple(blocks)


def _is_main_test(test: ast.expr) -> bool:
    """``__name__ == "__main__"`` (either side)."""
    if not (isinstance(test, ast.Compare) and len(test.ops) == 1 and isinstance(test.ops[0], ast.Eq)):
        return False
    sides = [test.left, test.comparators[0]]
    return (any(isinstance(s, ast.Name) and s.id == "__name__" for s in sides)
            and any(isinstance(s, ast.Constant) and s.value == "__main__" for s in sides))
