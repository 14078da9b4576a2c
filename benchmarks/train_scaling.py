"""Multi-GPU scaling of grasp training: samples/s on 1, 2, 4, ... ranks (torchrun, one rank and one env per GPU).

    python -m benchmarks.train_scaling --gpus 1 2 4 --envs 4096 --iterations 5 --out scaling.jsonl    # GPUs
    python -m benchmarks.train_scaling --gpus 1 2 --device cpu --envs 2 --iterations 2 --small-net     # gloo check

For each rank count N it runs N ranks under ``torch.distributed.run``; every rank builds its own env of
``--envs`` worlds (seed + rank) and runs one warm-up PPO iteration, then ``--iterations`` timed ones (rsl-rl
averages the gradients across ranks). Rank 0 prints one JSON line: total samples/s = N · envs · horizon ·
iterations / the slowest rank's time, and the scaling efficiency against the 1-rank run of the same call.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time


def _worker(args) -> None:
    """One rank: build the env on its device, warm up, time the PPO iterations, report through rank 0."""
    import torch
    import torch.distributed as dist

    from omnigrasp.warp_setup import quiet_warp

    quiet_warp()
    from omnigrasp.objects import load_objects
    from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg, grasp_training_runner
    from omnigrasp.rl.ppo import PPOCfg

    rank, world, local = int(os.environ["RANK"]), int(os.environ["WORLD_SIZE"]), int(os.environ["LOCAL_RANK"])
    device = f"cuda:{local}" if args.device == "cuda" else "cpu"
    if device == "cpu":
        torch.set_num_threads(1)
    objects = load_objects("procedural", "train", limit=args.objects, device=device, workers=1)
    env = GraspEnv(GraspEnvCfg(num_envs=args.envs, device=device, seed=args.seed + rank), objects=objects)
    small = {"mlp_hidden_dims": (64, 64, 64), "rnn_hidden_dim": 32} if args.small_net else {}
    ppo = PPOCfg(num_steps_per_env=args.horizon, save_interval=10**9, logger="jsonl", **small)
    runner = grasp_training_runner(env, ppo)
    runner.learn(1)  # warm-up: allocations, graph capture, the process group's first collectives
    if device.startswith("cuda"):
        torch.cuda.synchronize()
    grouped = dist.is_available() and dist.is_initialized()  # rsl-rl forms the group only for several ranks
    if grouped:
        dist.barrier()
    t = time.perf_counter()
    runner.learn(args.iterations)
    if device.startswith("cuda"):
        torch.cuda.synchronize()
    elapsed = torch.tensor([time.perf_counter() - t], dtype=torch.float64)
    if grouped:
        dist.all_reduce(elapsed, op=dist.ReduceOp.MAX)
    if rank == 0:
        samples = world * args.envs * args.horizon * args.iterations
        print("RESULT " + json.dumps({"ranks": world, "envs_per_rank": args.envs, "iterations": args.iterations,
                                      "horizon": args.horizon, "device": args.device,
                                      "gpu": torch.cuda.get_device_name(0) if device.startswith("cuda") else None,
                                      "seconds": elapsed.item(), "samples_per_s": samples / elapsed.item()}), flush=True)
    if grouped:
        dist.destroy_process_group()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--gpus", type=int, nargs="+", default=[1, 2], help="rank counts to run, in order")
    p.add_argument("--device", default="cuda", choices=("cuda", "cpu"), help="cuda: one GPU per rank; cpu: gloo")
    p.add_argument("--envs", type=int, default=4096, help="worlds per rank")
    p.add_argument("--objects", type=int, default=16)
    p.add_argument("--iterations", type=int, default=5)
    p.add_argument("--horizon", type=int, default=32)
    p.add_argument("--small-net", action="store_true", help="a small network (CPU checks)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="append the JSON lines here")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker:
        _worker(args)
        return 0
    if args.device == "cuda":
        import torch

        have = torch.cuda.device_count()
        if max(args.gpus) > have:
            raise SystemExit(f"--gpus {max(args.gpus)} asked for, but this machine has {have} CUDA device(s)")
    base = None
    for n in args.gpus:
        cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", f"--nproc_per_node={n}",
               "-m", "benchmarks.train_scaling", "--worker", "--device", args.device, "--envs", str(args.envs),
               "--objects", str(args.objects), "--iterations", str(args.iterations), "--horizon", str(args.horizon),
               "--seed", str(args.seed)] + (["--small-net"] if args.small_net else [])
        env = {**os.environ, "OMP_NUM_THREADS": "1"}
        if args.device == "cpu":
            env["CUDA_VISIBLE_DEVICES"] = ""
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
        lines = [ln[len("RESULT "):] for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
        if proc.returncode != 0 or not lines:
            sys.stderr.write(proc.stdout[-3000:] + proc.stderr[-3000:])
            raise SystemExit(f"{n} rank(s) failed (exit code {proc.returncode})")
        rec = json.loads(lines[-1])
        base = base or (rec["samples_per_s"] if n == 1 else None)
        rec["efficiency_vs_1"] = rec["samples_per_s"] / (n * base) if base else None
        line = json.dumps(rec)
        print(line, flush=True)
        if args.out:
            with open(args.out, "a") as f:
                f.write(line + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
