#!/usr/bin/env bash
# Every GPU figure of this session in one call, most needed first, each stage's results written to $OUT as it
# ends (a call cut off at its time limit still brings back what finished).
#   1 physics-only throughput, dense and sparse mass-matrix factorisation      (issue 2)
#   2 full env throughput vs physics, PPO samples/s at 4096 worlds             (issue 4)
#   3 the procedural set resting on the table, one batch                       (issue 3)
#   4 pre-grasps of the procedural set in the floating-hand lift test          (issue 5)
#   5 latent vs joint actions at equal wall-clock (also the learning evidence) (issues 4, 6)
set -uo pipefail
. benchmarks/gpu/env.sh
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
P="python -m benchmarks.physics --steps 60 --device cuda:0 --json"
$P --envs 4096 --dense-mass-matrix 2>&1 | grep -E '^\{|Error' | tee -a "$OUT/physics.jsonl"
$P --envs 4096 2>&1 | grep -E '^\{|Error' | tee -a "$OUT/physics.jsonl"
DENSE=$(python -c "
import json; r=[json.loads(l) for l in open('$OUT/physics.jsonl') if l.startswith('{')]
d={x['dense_mass_matrix']: x['policy_steps_per_s'] for x in r}
print('--dense-mass-matrix' if d.get(True, 0) > d.get(False, 0) else '')")
echo "faster: ${DENSE:-sparse}" 
$P --envs 1024 8192 $DENSE 2>&1 | grep -E '^\{|Error' | tee -a "$OUT/physics.jsonl"
python -m benchmarks.env --envs 4096 1024 8192 --steps 60 --objects 16 --train-envs 4096 --train-iterations 3 $DENSE \
  --device cuda:0 --out "$OUT/env.jsonl" 2>&1 | grep -E '^\{|Error|error' | cut -c1-300
python benchmarks/objects_rest.py --device cuda:0 --json "$OUT/objects_rest.json" 2>&1 | tail -6
python benchmarks/pregrasp_holds.py --device cuda:0 --out "$OUT/pregrasp_holds.json" 2>&1 | grep -v '^Module' | tail -25
python -m benchmarks.ablation_latent_vs_joint --device cuda:0 --envs 4096 --objects 8 --minutes "${MIN:-3}" --out "$OUT/ablation" 2>&1 \
  | grep -E '^\{|Error|error' | tail -8
rm -rf "$OUT/ablation/latent" "$OUT/ablation/joint"
