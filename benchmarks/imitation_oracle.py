"""How far does the kinematic tracker get? Each procedural clip played once with PD targets at the reference's next
hinge angles (:meth:`ImitationEnv.reference_actions`, no feedback, no balance), under the default physics, with the
imitation evaluation's success and errors (docs/motion_prior.md, "Metrics that judge the prior"). It is the floor a
learned PHC-X must rise above, and per clip kind it shows which motions need balance the PD targets alone cannot give::

    python -m benchmarks.imitation_oracle --clips 64 --json oracle.json        # 2-core CPU: about 3 minutes
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from benchmarks.prior_common import emit_report


def clip_kind(name: str) -> str:
    """The motion kind of a procedural clip name (``proc_<seed>_<index>_<kind>``)."""
    parts = name.split("_")
    return "_".join(parts[3:]) if len(parts) > 3 and parts[0] == "proc" else name


def by_kind(names: list[str], success: list) -> dict[str, dict]:
    """Clips and success rate per kind."""
    groups: dict[str, list[float]] = defaultdict(list)
    for name, s in zip(names, success, strict=True):
        groups[clip_kind(name)].append(float(s))
    return {k: {"clips": len(v), "success": round(float(np.mean(v)), 3)} for k, v in sorted(groups.items())}


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--clips", type=int, default=64, help="the first N clips of the procedural set")
    p.add_argument("--seed", type=int, default=0, help="procedural set seed (0: the imitator's training clips)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)

    import warp as wp

    wp.config.quiet = True
    from omnigrasp.motion_prior.training import ImitationEvalCfg, evaluate_imitation
    from omnigrasp.rl.imitation import load_motion_lib

    lib = load_motion_lib("procedural", device=args.device, seed=args.seed, max_clips=args.clips)
    t0 = time.perf_counter()
    result = evaluate_imitation(lambda env: (lambda obs: env.reference_actions()), lib,
                                ImitationEvalCfg(device=args.device, max_clips=args.clips), progress=True)
    report = {
        "tracker": "kinematic (PD targets at the reference's next hinge angles)",
        "device": args.device,
        "clips": len(result["clips"]),
        "seed": args.seed,
        "wall_s": round(time.perf_counter() - t0, 1),
        "overall": result["overall"],
        "by_kind": by_kind(result["clips"], result["per_clip"]["success"]),
    }
    emit_report(report, args.json)


if __name__ == "__main__":
    main()
