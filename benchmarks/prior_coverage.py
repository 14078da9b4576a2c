"""Does the procedural motion set cover what the grasp task needs? Reaching to the table top from a standing start
with either and both hands, hands closing in every synergy, and holding while walking, turning and lifting
(:func:`omnigrasp.motion.grasp_coverage`).

    python -m benchmarks.prior_coverage                       # the default set (400 clips, seed 0)
    python -m benchmarks.prior_coverage --clips 100 --json coverage.json

Every figure is printed only after the set was checked for finite values and its plausibility measured
(:func:`omnigrasp.motion.check_motion_lib`), so a broken generator does not report coverage.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clips", type=int, default=400, help="clips of the procedural set")
    ap.add_argument("--seed", type=int, default=0, help="seed of the procedural set")
    ap.add_argument("--stride", type=int, default=3, help="check self-penetration on every n-th frame")
    ap.add_argument("--json", type=Path, default=None, help="also write the figures here")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)

    from omnigrasp.motion import check_motion_lib, coverage_lines, grasp_coverage
    from omnigrasp.rl.imitation import load_motion_lib

    t0 = time.perf_counter()
    lib = load_motion_lib("procedural", procedural_clips=args.clips, seed=args.seed)  # cached per generator code
    if not (torch.isfinite(lib.dof_pos).all() and torch.isfinite(lib.root_pos).all()):
        raise SystemExit("the procedural set has non-finite values; nothing to report")
    plausibility = check_motion_lib(lib, penetration_stride=args.stride)
    coverage = grasp_coverage(lib)
    out = {"clips": args.clips, "seed": args.seed, "coverage": coverage, "plausibility": plausibility.__dict__,
           "wall_s": round(time.perf_counter() - t0, 1)}
    print("\n".join(coverage_lines(coverage)))
    print("plausibility: " + "; ".join(plausibility.lines()))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    main()
