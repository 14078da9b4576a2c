#!/usr/bin/env bash
# One piece of grasp training that continues across device calls: resume from the repository's training state
# (checkpoints/$RUN/state.pt, if there is one), train for MIN minutes at 4096 worlds on the first OBJECTS procedural
# training objects (PROTOCOL, default lift; the defaults of `omnigrasp train grasp`), and bring back the new state, the
# iterations' curves and the run's config in $OUT, also when the call is cut off (the state is rewritten every
# 10 iterations, the curves copied every 15 s). Locally, benchmarks/gpu/keep_training_state.py then replaces the
# repository's state and appends the curves. Before the first call of a session:
#   ../shared/hooks/device-bundle >/dev/null && bash benchmarks/gpu/split_bundle.sh   # the bundle in parts that fit a call
#   mkdir -p .ogc && cp -r ~/.cache/omnigrasp/objects .ogc/     # objects + pre-grasps (build them first if absent)
#   bash benchmarks/gpu/prebuild_kernels.sh                       # optional: .wkc, saves ~2 min of a cold GPU
# then the calls split_bundle.sh prints, the last one running e.g.
#   MIN=7 bash benchmarks/gpu/train_grasp.sh
#   MIN=5 EVAL=10 bash benchmarks/gpu/train_grasp.sh    # then `omnigrasp eval --repeats 10` of the new state
# A second call on the still-warm machine continues from the first call's state (kept in /tmp there); keep each
# call's files locally, in order, with keep_training_state.py.
# Pre-grasps come from the carried object cache (.ogc: OMNIGRASP_CACHE) or are built here, on the GPU.
# FROM=checkpoints/<other run>/state.pt starts a run that has no state yet from another run's (its networks, optimizer
# and observation normaliser; iterations and samples count on), e.g. the paper's 3D trajectories (PROTOCOL=generated,
# M3's Succ_traj) on the whole split from the lift policy:
#   RUN=grasp_gen_all OBJECTS=all PROTOCOL=generated FROM=checkpoints/grasp_lift_all/state.pt MIN=7 bash benchmarks/gpu/train_grasp.sh
# (that run is in the tree now, checkpoints/grasp_gen_all/: RUN=grasp_gen_all OBJECTS=all PROTOCOL=generated resumes it)
# The repository keeps one run's state (the latest); a parent's state stays in git history once its child's is kept.
# TRAIN_ARGS passes more options to `omnigrasp train grasp` (e.g. "--mining-interval 100").
set -uo pipefail
. benchmarks/gpu/env.sh
python -m benchmarks run kernels  # the Warp kernels prebuilt on CPU (.wkc), if carried
RUN=${RUN:-grasp_lift8}
PROTOCOL=${PROTOCOL:-lift}
OBJECTS=${OBJECTS:-8}  # the first N procedural training objects, or "all" (the whole split, for M3)
MIN=${MIN:-7}
ENVS=${ENVS:-4096}
STATE=checkpoints/$RUN/state.pt
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null || echo cpu; } | tee "$OUT/device.txt"
echo "${COMMIT:-unknown}" | tee -a "$OUT/device.txt"
python - <<PY
from omnigrasp.objects import load_objects
from omnigrasp.grasps import build_pregrasps
objects = load_objects("procedural", "train", limit=None if "$OBJECTS" == "all" else int("$OBJECTS"), device="${DEVICE:-cuda:0}")
report = build_pregrasps(objects, device="${DEVICE:-cuda:0}", progress=False)
held = {o.name: len(o.meta.get("pregrasps") or []) for o in objects}
none = [name for name, n in held.items() if n == 0]
print(f"pre-grasps: {sum(held.values())} held grasps on {len(held) - len(none)} of {len(held)} objects;",
      f"none held for {len(none)}: {', '.join(none[:12])}{' ...' if len(none) > 12 else ''}" if none else "every object has one")
PY
# a warm machine keeps the state of this session's previous call (newer than the repository's until it is kept)
kept=/tmp/kept_$RUN.pt
[ -f "$kept" ] && STATE=$kept
if [ ! -f "$STATE" ] && [ -n "${FROM:-}" ]; then
  [ -f "$FROM" ] || { echo "FROM=$FROM: no such training state" >&2; exit 2; }
  echo "$RUN has no state yet: starting from $FROM"
  STATE=$FROM
fi
limit=(--max-objects "$OBJECTS")
[ "$OBJECTS" = all ] && limit=()
resume=()
[ -f "$STATE" ] && resume=(--resume "$STATE") && echo "resuming $STATE"
work=/tmp/train_$RUN
rm -rf "$work"  # a fresh run folder per call: the state to continue is the carried one
mkdir -p "$work"
( while sleep 15; do cp "$work/curves.jsonl" "$work/config.yaml" "$OUT/" 2>/dev/null; cp "$work/mining.jsonl" "$OUT/" 2>/dev/null; done ) & copier=$!
python -m omnigrasp.cli train grasp --envs "$ENVS" --device "${DEVICE:-cuda:0}" "${limit[@]}" --protocol "$PROTOCOL" \
  --minutes "$MIN" --max-iterations 100000 --run-dir "$work" --compact-checkpoint "$OUT/state.pt" --logger jsonl \
  ${TRAIN_ARGS:-} "${resume[@]}" 2>&1 | grep -E "resum|warning|Error:|Traceback|run directory|device:|^\[" | tail -20
kill "$copier" 2>/dev/null
cp "$work/curves.jsonl" "$work/config.yaml" "$OUT/"; cp "$work/mining.jsonl" "$OUT/" 2>/dev/null
[ -f "$OUT/state.pt" ] && cp "$OUT/state.pt" "$kept"
if [ -n "${EVAL:-}" ] && [ -f "$OUT/state.pt" ]; then
  # the paper's evaluation on the plain start: every training object EVAL times, the training's protocol
  python -m omnigrasp.cli eval "$OUT/state.pt" --objects procedural --split train "${limit[@]}" \
    --protocol "$PROTOCOL" --repeats "$EVAL" --device "${DEVICE:-cuda:0}" --out "$OUT/eval" 2>&1 | grep -vE "^Module|Warp" | tail -20
fi
echo "## done at ${SECONDS}s"
