"""Dynamic balance of the procedural motion set by clip kind: how often the zero-moment point of the linear
inverted pendulum leaves the feet on the floor (``check_motion_lib``'s ``zmp_outside_support``). A reference whose
zero-moment point leaves the feet can only be followed with a force other than the floor's, so the imitator cannot
track it however long it trains::

    python -m benchmarks.motion_balance --json balance.json        # 400 clips, 2-core CPU: ~1 min
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from benchmarks.prior_common import emit_report


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--clips", type=int, default=400, help="clips of the procedural set")
    p.add_argument("--seed", type=int, default=0, help="seed of the procedural set")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)

    import warp as wp

    wp.config.quiet = True
    from omnigrasp.motion import MotionLib, ProceduralMotionCfg, check_motion_lib, generate_procedural_motions
    from omnigrasp.sim import load_humanoid_spec

    t0 = time.perf_counter()
    spec = load_humanoid_spec()
    cfg = ProceduralMotionCfg(seed=args.seed, clip_count=args.clips)
    clips = generate_procedural_motions(cfg, spec=spec, progress=True)
    lib = MotionLib(clips, spec=spec)
    frames: dict = {}
    report = check_motion_lib(lib, per_frame=frames)
    d = frames["zmp_outside_support"].cpu().numpy()
    starts = np.cumsum([0] + [c.frame_count for c in clips])
    by_kind: dict[str, list[np.ndarray]] = defaultdict(list)
    for i, clip in enumerate(clips):
        by_kind[clip.kind].append(d[starts[i] : starts[i + 1]])
    kinds = {}
    for kind, parts in sorted(by_kind.items()):
        v = np.concatenate(parts)
        v = v[~np.isnan(v)]
        kinds[kind] = {
            "frames": len(v),
            "p90_cm": round(100 * float(np.quantile(v, 0.9)), 2),
            "p99_cm": round(100 * float(np.quantile(v, 0.99)), 2),
            "outside_3cm": round(float(np.mean(v > 0.03)), 4),
            "outside_6cm": round(float(np.mean(v > 0.06)), 4),
        }
    emit_report({
        "clips": args.clips, "seed": args.seed, "wall_s": round(time.perf_counter() - t0, 1),
        "zmp_outside_support_p99_m": round(report.zmp_outside_support_p99, 4),
        "zmp_outside_support_frac_3cm": round(report.zmp_outside_support_frac_3cm, 4),
        "by_kind": kinds,
    }, args.json)  # fmt: skip


if __name__ == "__main__":
    main()
