"""``omnigrasp bench``: throughput benchmarks (code in the checkout's ``benchmarks/``)."""

from __future__ import annotations

import importlib
import sys

from ._parser import CliError, add_device_argument


def _benchmarks(module: str):
    from .._paths import repo_root

    root = repo_root()
    if root is None:
        raise CliError(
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
        description="Physics-only throughput of N humanoids standing under PD control, with contacts: policy steps/s "
                    "(1/30 s each) and integrator steps/s (the 1/120 s substeps: 2 per 1/60 s sim step, 4 per policy "
                    "step). The run is checked (finite, moving) before its time is reported.",
    )
    try:
        mod = _benchmarks("physics")
    except CliError as err:
        p.set_defaults(func=lambda args, e=err: (_ for _ in ()).throw(e))
        return
    mod.add_arguments(p)
    add_device_argument(p, "device of the simulation", load=lambda a: (
        max(a.envs), sum(a.envs) * (a.steps + 5), "--envs 16 --steps 20"))  # 5 warm-up steps per run
    p.set_defaults(func=lambda args: (mod.run_from_args(args), 0)[1])
