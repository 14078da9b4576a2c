#!/usr/bin/env bash
# The device bundle (../shared/hooks/device-bundle) in parts small enough to travel beside this repository: a call
# carries at most 64 MiB, the tracked tree is ~31 MiB (the grasp training state in checkpoints/, the shipped policy), so the
# hook's two 46 MiB parts no longer fit. Run from the project root after the hook (which builds and caches the
# bundle); writes .dw1 .. .dwN of at most PART_MIB MiB (default: the largest that fits beside the tree) and prints the
# calls to make back to back.
#   ../shared/hooks/device-bundle >/dev/null && bash benchmarks/gpu/split_bundle.sh
set -euo pipefail
bundle=$(ls -t "${XDG_CACHE_HOME:-$HOME/.cache}"/omnigrasp-device/site-*.tar.xz | head -1)
tree=$(git ls-files -z | xargs -0 du -cb 2>/dev/null | tail -1 | cut -f1)
# default: the largest part that fits a call beside the tree, the carried caches (.ogc, .wkc) and a 4 MiB margin
extra=$(du -cb .ogc .wkc 2>/dev/null | tail -1 | cut -f1)
PART_MIB=${PART_MIB:-$(( (64 * 1024 * 1024 - tree - ${extra:-0} - 4 * 1024 * 1024) / 1048576 ))}
size=$(stat -c %s "$bundle")
part=$((PART_MIB * 1024 * 1024))
n=$(( (size + part - 1) / part ))
if [ $((tree + part + 4 * 1024 * 1024)) -gt $((64 * 1024 * 1024)) ]; then
  echo "the tree ($((tree / 1048576)) MiB) and a part of $PART_MIB MiB do not fit a call of 64 MiB: lower PART_MIB" >&2
  exit 2
fi
rm -rf .dw[0-9]*
work=$(mktemp -d)
width=${#n}  # split's numeric suffix: as many digits as the part count has
( cd "$work" && split -n "$n" -d -a "$width" "$bundle" part. )
for i in $(seq 1 "$n"); do
  mkdir -p ".dw$i" && mv "$work/part.$(printf "%0${width}d" $((i - 1)))" ".dw$i/"
  grep -qx "/.dw$i/" .git/info/exclude 2>/dev/null || echo "/.dw$i/" >> .git/info/exclude
done
rmdir "$work"
echo "bundle $(basename "$bundle"): $((size / 1048576)) MiB in $n parts beside a $((tree / 1048576)) MiB tree; calls:"
for i in $(seq 1 $((n - 1))); do
  echo "  carry [\".dw$i\"]  command: mkdir -p /tmp/dw && cp .dw$i/part.* /tmp/dw/"
done
echo "  carry [\".dw$n\", \".ogc\", \".wkc\"]  command: mkdir -p /tmp/dw /tmp/site && cp .dw$n/part.* /tmp/dw/ && cat /tmp/dw/part.* | python3 -c \"import sys,tarfile; tarfile.open(fileobj=sys.stdin.buffer, mode='r|xz').extractall('/tmp/site')\" && rm -rf /tmp/dw && export PYTHONPATH=/tmp/site:\$PWD && COMMIT=$(git rev-parse --short HEAD) MIN=7 bash benchmarks/gpu/train_grasp.sh"
