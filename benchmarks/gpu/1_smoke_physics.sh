#!/usr/bin/env bash
# Smoke test on CUDA, then physics-only throughput at 1024/4096/8192 worlds, variants and a kernel profile.
set -uo pipefail
. benchmarks/gpu/env.sh
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$OUT/gpu.txt"
python benchmarks/gpu/check_env.py 2>&1 | tee -a "$OUT/gpu.txt"
python -m benchmarks.physics --envs 64 --steps 5 --device cuda:0 --json 2>&1 | tail -3 | tee "$OUT/smoke.txt"
python -m benchmarks.physics --envs 1024 4096 8192 --steps 200 --device cuda:0 --json 2>&1 | grep '^{' | tee "$OUT/physics.jsonl"
for v in "--substeps 1" "--iterations 4 --ls-iterations 4" "--no-self-collision" "--njmax 200"; do
  python -m benchmarks.physics --envs 4096 --steps 200 --device cuda:0 --json $v 2>&1 | grep '^{' | sed "s/^{/{\"variant\": \"$v\", /" | tee -a "$OUT/physics_variants.jsonl"
done
python -m benchmarks.physics --envs 4096 --steps 5 --device cuda:0 --profile 2>&1 | tail -18 | tee "$OUT/profile.txt"
