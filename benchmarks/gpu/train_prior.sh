#!/usr/bin/env bash
# One piece of motion-prior training that continues across device calls, as train_grasp.sh does for grasping:
# STAGE=imitate trains PHC-X, STAGE=distill distils PULSE-X from the repository's imitator. Each resumes from the
# repository's state of its stage (checkpoints/prior_$STAGE/state.pt, if there is one), trains for MIN minutes at ENVS
# worlds and brings back the new state (one compact file of at most 16 MiB), the iterations' curves and the run's
# config in $OUT, also when the call is cut off (the state is rewritten every 10 iterations, the curves copied every
# 15 s). A fresh stage starts with the networks that fit one state file (docs/motion_prior.md, "Bounded state"); a
# resumed one takes its checkpoint's networks and data. Locally, benchmarks/gpu/keep_prior_state.py then replaces the
# repository's state and appends the curves. After the bundle call of ../shared/hooks/device-bundle:
#   STAGE=imitate MIN=8 bash benchmarks/gpu/train_prior.sh
#   STAGE=imitate MIN=6 EVAL=400 bash benchmarks/gpu/train_prior.sh   # then success/E_mpjpe on 400 train + held-out clips
#   STAGE=distill MIN=6 EVAL=400 bash benchmarks/gpu/train_prior.sh   # + the student's and its decoder's authority
# On the CPU, to check the script end to end:
#   DEVICE=cpu ENVS=2 CLIPS=4 MIN=0.2 EVAL=1 TRAIN_ARGS="--horizon 4" OUT=/tmp/out bash benchmarks/gpu/train_prior.sh
set -uo pipefail
. benchmarks/gpu/env.sh
STAGE=${STAGE:-imitate}
MIN=${MIN:-8}
ENVS=${ENVS:-4096}
CLIPS=${CLIPS:-400}
BC=${BC:-10}
MINING=${MINING:-20}  # imitate: re-weight the clips by failure rate every MINING iterations (0: off)
DEVICE=${DEVICE:-cuda:0}
STATE=checkpoints/prior_$STAGE/state.pt
# the teacher of a distillation: the imitator's policy alone where the repository keeps one (a third of its state, so
# that a distillation state fits a call beside it: `omnigrasp train imitate --export-policy STATE FILE`), else its state
TEACHER=${TEACHER:-$( [ -f checkpoints/prior_imitate/policy.pt ] && echo checkpoints/prior_imitate/policy.pt || echo checkpoints/prior_imitate/state.pt )}
case "$STAGE" in imitate|distill) ;; *) echo "STAGE=$STAGE: use STAGE=imitate or STAGE=distill" >&2; exit 2 ;; esac
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null || echo cpu; } | tee "$OUT/device.txt"
echo "${COMMIT:-unknown}" | tee -a "$OUT/device.txt"
# the Warp kernels prebuilt on CPU (.wkc), if carried; their count joins device.txt (a call brings back 8 files at most)
OUT=/tmp/prior_kernels python -m benchmarks run kernels && cat /tmp/prior_kernels/kernels.txt >> "$OUT/device.txt" 2>/dev/null
echo "$STAGE" > "$OUT/stage.txt"
if [ -f "$STATE" ]; then
  start=(--resume "$STATE")  # its networks, data and totals
elif [ "$STAGE" = imitate ]; then
  start=(--clips "$CLIPS" --hidden 512,512,256 --critic-hidden 256,128 --bc-iterations "$BC")
else
  start=(--encoder-hidden 384,256 --prior-hidden 256,256 --decoder-hidden 512,512)
fi
work=/tmp/prior_$STAGE
rm -rf "$work"  # a fresh run folder per call: the state to continue is the carried one
mkdir -p "$work"
( while sleep 15; do cp "$work/curves.jsonl" "$work/config.yaml" "$OUT/" 2>/dev/null; cp "$work/mining.jsonl" "$OUT/" 2>/dev/null; done ) & copier=$!
common=(--envs "$ENVS" --device "$DEVICE" --minutes "$MIN" --max-iterations 100000 --run-dir "$work"
        --compact-checkpoint "$OUT/state.pt" --save-interval 10 --keep-checkpoints 1)
if [ "$STAGE" = imitate ]; then
  python -m omnigrasp.cli train imitate "${common[@]}" --logger jsonl --clip-mining-interval "$MINING" ${TRAIN_ARGS:-} \
    "${start[@]}" 2>&1 | grep -E "resum|Error|error:|Traceback|run directory|device:|^\[bc|^\[mining" | tail -20
else
  [ -f "$TEACHER" ] || { echo "no teacher $TEACHER: train STAGE=imitate first, or pass TEACHER=FILE" >&2; kill "$copier"; exit 2; }
  python -m omnigrasp.cli train distill --teacher "$TEACHER" "${common[@]}" --out "$OUT/prior.pt" ${TRAIN_ARGS:-} \
    "${start[@]}" 2>&1 | grep -E "resum|note|Error|error:|Traceback|run directory|device:|motion prior" | tail -20
fi
kill "$copier" 2>/dev/null
cp "$work/curves.jsonl" "$work/config.yaml" "$OUT/"
cp "$work/mining.jsonl" "$OUT/" 2>/dev/null
# the evaluations are written beside the run and travel as one file, eval.tar, once they are all done (a call brings
# back 8 files at most: state, curves, config, mining records, device, stage, and prior.pt for a distillation)
records=/tmp/prior_records
rm -rf "$records" && mkdir -p "$records"
if [ -n "${EVAL:-}" ] && [ -f "$OUT/state.pt" ]; then
  # every clip played once from its first frame: the first EVAL of the training set (clip i depends only on the
  # seed and i), and as many held-out ones (the next seed)
  for split in train heldout; do
    python -m omnigrasp.cli train "$STAGE" --evaluate "$OUT/state.pt" --split "$split" --clips "$EVAL" \
      --envs "$ENVS" --device "$DEVICE" --out "$records/eval" 2>&1 | grep -E "^\||Error|error:|Traceback" | tail -4
  done
  if [ "$STAGE" = distill ] && [ -f "$OUT/prior.pt" ]; then
    python -m benchmarks.prior_latent --prior "$OUT/prior.pt" --device "$DEVICE" --envs 64 --out "$records/authority.json" \
      2>&1 | grep -E "a latent step|Error|Traceback" | tail -3
    # a random walk through the new prior's latent space (the humanoid driven by the decoder alone): strip + stats
    python -m benchmarks.prior_walk --prior "$OUT/prior.pt" --device "$DEVICE" --worlds 16 --png "$records/walk.png" \
      --json "$records/walk.json" 2>&1 | grep -E '"fell"|Error|Traceback' | tail -3
  fi
  tar cf "$OUT/eval.tar" -C "$records" .
fi
echo "## done at ${SECONDS}s"
