#!/usr/bin/env bash
# The current tree's throughput against an older commit's, on the same card in one call, runs interleaved (issue 50:
# "throughput is not measurably worse on the GPU"): the full grasp env step and PPO training at ENVS worlds
# (python -m benchmarks.env, the same options on both sides), ROUNDS times each, before and after alternating.
# Before the call, on the CPU machine, pack the older commit's code (git archive, ~1.5 MB):
#   BEFORE=274170c bash benchmarks/gpu/compare_commits.sh --pack     # .old/tree.tar.xz, git-ignored
# then, after the bundle calls, carry [".old", ".ogc", ".wkc"] with the last part and run
#   COMMIT=<hash> bash benchmarks/gpu/compare_commits.sh                 # $OUT/before.jsonl, $OUT/after.jsonl
# 274170c is the commit before the env skeleton (9eac9f2) and the rl split (272569b), whose fixed-seed rollouts
# tests/test_env_regression.py still matches. Its kernels are not in the CPU-prebuilt set: the first round compiles
# them on the GPU (both sides' first round is a warm-up; compare the later rounds). Both sides train PPOCfg()'s
# defaults, the same MLP actor [512, 256, 128] and critic [256, 256, 128] (274170c's record labels its network
# "GRU 512 + MLP" by a fixed string). Checked on CPU: DEVICE=cpu ENVS=4 STEPS=5 ITERS=1 ROUNDS=1 (64 s).
set -uo pipefail
BEFORE=${BEFORE:-274170c}
if [ "${1:-}" = --pack ]; then
  mkdir -p .old
  git archive --format=tar "$BEFORE" omnigrasp benchmarks/__init__.py benchmarks/env.py benchmarks/physics.py \
    pyproject.toml assets | xz -T0 > .old/tree.tar.xz
  git rev-parse --short "$BEFORE" > .old/commit
  echo "packed $(cat .old/commit) into .old/tree.tar.xz ($(du -h .old/tree.tar.xz | cut -f1))"
  exit 0
fi
[ -f .old/tree.tar.xz ] || { echo "no .old/tree.tar.xz: run 'BEFORE=<commit> bash $0 --pack' and carry .old" >&2; exit 2; }
. benchmarks/gpu/env.sh
python -m benchmarks run kernels  # the current tree's kernels prebuilt on CPU (.wkc), if carried
ROUNDS=${ROUNDS:-3}
ENVS=${ENVS:-4096}
STEPS=${STEPS:-200}
ITERS=${ITERS:-10}
old=/tmp/before_tree
rm -rf "$old" && mkdir -p "$old" && tar -xJf .old/tree.tar.xz -C "$old"
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null || echo cpu; } | tee "$OUT/device.txt"
echo "before $(cat .old/commit), after ${COMMIT:-unknown}" | tee -a "$OUT/device.txt"
args=(--device "${DEVICE:-cuda:0}" --envs "$ENVS" --steps "$STEPS" --objects 8 --train-envs "$ENVS"
      --train-iterations "$ITERS" --cone elliptic --impratio 10)
for round in $(seq "$ROUNDS"); do
  echo "## round $round: before at ${SECONDS}s"
  (cd "$old" && PYTHONPATH=/tmp/site:$old python -m benchmarks.env "${args[@]}" --out "$OUT/before.jsonl") 2>&1 \
    | grep -E "steps/s|samples/s|Error|Traceback" | tail -4
  echo "## round $round: after at ${SECONDS}s"
  python -m benchmarks.env "${args[@]}" --out "$OUT/after.jsonl" 2>&1 | grep -E "steps/s|samples/s|Error|Traceback" | tail -4
done
echo "## done at ${SECONDS}s"
