"""``omnigrasp bench``: throughput benchmarks (code in the checkout's ``benchmarks/``)."""

from __future__ import annotations

import importlib
import sys


def _benchmarks(module: str):
    from .._paths import repo_root

    root = repo_root()
    if root is None:
        raise SystemExit(
            "omnigrasp bench runs the scripts in the source checkout's benchmarks/ folder; "
            "install omnigrasp from a clone with `pip install -e .` to use it"
        )
    if str(root) not in sys.path:
        sys.path.insert(0, str(root))
    return importlib.import_module(f"benchmarks.{module}")


def register(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="physics-only throughput (humanoids standing under PD on the ground)",
        description="Physics-only throughput: policy-steps/s and sim-steps/s of N standing humanoids with contacts.",
    )
    try:
        mod = _benchmarks("physics")
    except SystemExit as err:
        p.set_defaults(func=lambda args, e=err: (_ for _ in ()).throw(e))
        return
    mod.add_arguments(p)
    p.set_defaults(func=lambda args: (mod.run_from_args(args), 0)[1])
