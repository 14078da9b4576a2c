#!/usr/bin/env bash
# Physics-only throughput at 1024/4096/8192 worlds with sparse and dense mass-matrix factorisation, variants
# at 4096, a kernel profile of the dense step, and the procedural set resting on the table.
set -uo pipefail
. benchmarks/gpu/env.sh
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
for mm in "" "--dense-mass-matrix"; do
  python -m benchmarks.physics --envs 1024 4096 8192 --steps 100 --device cuda:0 --json $mm 2>&1 | grep -E '^\{|Error' | tee -a "$OUT/physics.jsonl"
done
for v in "--substeps 1" "--substeps 1 --dense-mass-matrix" "--dense-mass-matrix --iterations 4 --ls-iterations 4" "--dense-mass-matrix --no-self-collision"; do
  python -m benchmarks.physics --envs 4096 --steps 100 --device cuda:0 --json $v 2>&1 | grep -E '^\{|Error' | sed "s/^{/{\"variant\": \"$v\", /" | tee -a "$OUT/physics_variants.jsonl"
done
python -m benchmarks.physics --envs 4096 --steps 3 --device cuda:0 --profile --dense-mass-matrix 2>&1 | tail -18 > "$OUT/profile_dense.txt"
python benchmarks/objects_rest.py --device cuda:0 --json "$OUT/objects_rest.json" 2>&1 | tail -8 | tee "$OUT/objects_rest.txt"
