#!/usr/bin/env bash
# Physics-only throughput: dense and sparse mass-matrix factorisation at 4096 worlds, dense at 1024/8192, the
# 2-integrator-step variant, a kernel profile of the dense step, and the procedural set resting on the table.
set -uo pipefail
. benchmarks/gpu/env.sh
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
python -m benchmarks.physics --envs 4096 1024 8192 --steps 60 --device cuda:0 --json --dense-mass-matrix 2>&1 | grep -E '^\{|Error' | cut -c1-900 | tee -a "$OUT/physics.jsonl"
python -m benchmarks.physics --envs 4096 --steps 60 --device cuda:0 --json 2>&1 | grep -E '^\{|Error' | cut -c1-900 | tee -a "$OUT/physics.jsonl"
python benchmarks/objects_rest.py --device cuda:0 --json "$OUT/objects_rest.json" 2>&1 | tail -8 | tee "$OUT/objects_rest.txt"
python -m benchmarks.physics --envs 4096 --steps 60 --device cuda:0 --json --substeps 1 --dense-mass-matrix 2>&1 | grep -E '^\{|Error' | tee -a "$OUT/physics_variants.jsonl"
python -m benchmarks.physics --envs 4096 --steps 3 --device cuda:0 --profile --dense-mass-matrix 2>&1 | tail -18 > "$OUT/profile_dense.txt"
