#!/usr/bin/env bash
# All the headline GPU figures in one short call (used when little device time is left).
set -uo pipefail
. benchmarks/gpu/env.sh
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
python -m benchmarks.physics --envs 1024 4096 8192 --steps 100 --device cuda:0 --json 2>&1 | grep -E '^\{|Error' | tee "$OUT/physics.jsonl"
python -m benchmarks.env --envs 1024 4096 --steps 50 --objects 16 --train-envs 4096 --train-iterations 2 \
  --device cuda:0 --out "$OUT/env.jsonl" 2>&1 | grep -E '^\{|Error' | cut -c1-400
python benchmarks/objects_rest.py --device cuda:0 --json "$OUT/objects_rest.json" 2>&1 | tail -6 | tee "$OUT/objects_rest.txt"
python -m benchmarks.physics --envs 4096 --steps 3 --device cuda:0 --profile 2>&1 | tail -17 | tee "$OUT/profile.txt"
