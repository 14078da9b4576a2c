"""Cost of one hard-negative-mining reassignment: rebuilding the grasp env with a new world → object assignment.

    python -m benchmarks.mining_rebuild --envs 4 --objects 8 --device cpu
    python -m benchmarks.mining_rebuild --envs 4096 --objects 64 --device cuda:0

Builds the env once, feeds the miner made-up failure counts (two objects fail), then times ``--repeats`` calls of
:func:`omnigrasp.rl.grasp.train.remine` and prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", type=int, default=4)
    p.add_argument("--objects", type=int, default=8, help="procedural training objects")
    p.add_argument("--device", default="cpu")
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    from omnigrasp.objects import load_objects
    from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg, HardNegativeMiner, remine
    from omnigrasp.warp_setup import quiet_warp

    quiet_warp()
    objects = load_objects("procedural", "train", limit=args.objects, device=args.device)
    t = time.perf_counter()
    env = GraspEnv(GraspEnvCfg(num_envs=args.envs, device=args.device), objects=objects)
    first = time.perf_counter() - t
    miner = HardNegativeMiner(len(objects))
    failures = [0] * len(objects)
    failures[0], failures[-1] = 5, 3
    miner.add(failures, [5] * len(objects))
    times = []
    for _ in range(args.repeats):
        env, record = remine(env, miner)
        times.append(record["rebuild_s"])
    print(json.dumps({"envs": args.envs, "objects": len(objects), "device": args.device, "first_build_s": round(first, 3),
                      "rebuild_s": times, "rebuild_median_s": statistics.median(times)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
