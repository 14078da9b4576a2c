"""Keep what a device call of ``train_grasp.sh`` brought back: the training state replaces the repository's
(``checkpoints/<run>/state.pt``, one file rewritten in place), the call's curve records go to
``checkpoints/<run>/curves.jsonl`` (replacing any kept from the call's first iteration on), its evaluation (if it ran one)
replaces ``checkpoints/<run>/eval/``, its mining records (if it mined) are appended to ``checkpoints/<run>/mining.jsonl``,
and one line per call goes to ``checkpoints/<run>/calls.jsonl`` (device,
commit, date, iterations, samples).

    python benchmarks/gpu/keep_training_state.py /work/.device/<call folder> --run grasp_lift8
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path


def _brought_back(files: Path) -> float:
    """When the call's files came back (their newest modification time): the call's date, also when it is kept later."""
    return max((p.stat().st_mtime for p in files.rglob("*") if p.is_file()), default=time.time())


def keep(files: Path, run: str, root: Path = Path("checkpoints")) -> dict:
    folder = root / run
    folder.mkdir(parents=True, exist_ok=True)
    curves = folder / "curves.jsonl"
    kept = [json.loads(line) for line in curves.read_text().splitlines() if line.strip()] if curves.is_file() else []
    new = [json.loads(line) for line in (files / "curves.jsonl").read_text().splitlines() if line.strip()]
    if new:
        # the call continued the state it resumed, so its records replace any kept from its first iteration on: the
        # curves of a call cut off between two state writes run a few iterations past its state, and a checkout
        # whose state is older than its curves resumes from further back
        first = new[0]["iteration"]
        replaced = sum(r["iteration"] >= first for r in kept)
        if replaced:
            print(f"{curves}: the call resumed at iteration {first}; its records replace {replaced} kept ones")
        kept = [r for r in kept if r["iteration"] < first]
    tmp = curves.with_name(curves.name + ".tmp")
    tmp.write_text("".join(json.dumps(r) + "\n" for r in kept + new))
    tmp.replace(curves)
    state = files / "state.pt"
    if state.is_file():
        shutil.copyfile(state, folder / "state.pt")
    for name in ("results.json", "results.md"):  # the call's evaluation, if it ran one (EVAL=R)
        if (files / "eval" / name).is_file():
            (folder / "eval").mkdir(exist_ok=True)
            shutil.copyfile(files / "eval" / name, folder / "eval" / name)
    if (files / "mining.jsonl").is_file():  # the call's hard-negative mining records (one per env rebuild), appended
        with (folder / "mining.jsonl").open("a") as f:
            f.write((files / "mining.jsonl").read_text())
    device = (files / "device.txt").read_text().split("\n") if (files / "device.txt").is_file() else ["?", "?"]
    record = {
        "date": time.strftime("%Y-%m-%d %H:%M", time.gmtime(_brought_back(files))),
        "device": device[0].strip(),
        "commit": device[1].split()[0] if len(device) > 1 and device[1].strip() else "?",
        "iterations": [new[0]["iteration"], new[-1]["iteration"]] if new else None,
        "samples_total": new[-1]["samples"] if new else None,
        "wall_s_total": new[-1]["wall_s"] if new else None,
        "state_bytes": state.stat().st_size if state.is_file() else None,
    }
    with (folder / "calls.jsonl").open("a") as f:
        f.write(json.dumps(record) + "\n")
    others = sorted(p for p in root.glob("*/state.pt") if p.parent != folder)
    if state.is_file() and others:  # every call carries the tree: it keeps one run's state
        print(f"also in the tree: {', '.join(map(str, others))}; once {folder / 'state.pt'} is committed, "
              "`git rm` the older state (history keeps it) so that the calls stay small")
    return record


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("files", type=Path, help="the folder the device call's $OUT files came back to")
    p.add_argument("--run", default="grasp_lift8")
    args = p.parse_args()
    print(json.dumps(keep(args.files, args.run)))


if __name__ == "__main__":
    main()
