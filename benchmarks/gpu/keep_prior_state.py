"""Keep what a device call of ``train_prior.sh`` brought back, as ``keep_training_state.py`` keeps a grasp piece:
the stage's training state replaces the repository's (``checkpoints/prior_<stage>/state.pt``, one file of at most
16 MiB rewritten in place), the call's curve records go to ``checkpoints/prior_<stage>/curves.jsonl`` (replacing any
kept from its first iteration on) and one line per call to its ``calls.jsonl``; the call's evaluations
(``eval/*_eval*.json|md``) replace the stage's ``eval/``, and a distillation's exported prior (``prior.pt``, ~4 MB),
its decoder authority (``authority.json``) and a random walk through its latent space (``walk.png``, ``walk.json``)
replace the stage's. The evaluations travel packed in one ``eval.tar`` (a call brings back 8 files at most); loose
files, as calls before it brought them, are kept the same way.

    python -m benchmarks.gpu.keep_prior_state /work/.device/<call folder>
"""

from __future__ import annotations

import argparse
import json
import shutil
import tarfile
import tempfile
from pathlib import Path

from benchmarks.gpu.keep_training_state import keep

STAGES = ("imitate", "distill")
"""The stages of ``train_prior.sh`` (its ``STAGE``)."""


def keep_prior(files: Path, root: Path = Path("checkpoints")) -> dict:
    """Keep one call's files (the folder its ``$OUT`` came back to) under ``root/prior_<stage>``; returns the
    call's record (``keep``'s, with the stage and what else was kept)."""
    stage_file = files / "stage.txt"
    stage = stage_file.read_text().strip() if stage_file.is_file() else ""
    if stage not in STAGES:
        raise SystemExit(f"{stage_file}: stage {stage!r}, expected one of {STAGES}; is {files} a train_prior.sh call?")
    record = {"stage": stage, **keep(files, f"prior_{stage}", root)}
    folder = root / f"prior_{stage}"
    kept = []
    with tempfile.TemporaryDirectory() as unpacked:
        sources = [files]
        if (files / "eval.tar").is_file():
            with tarfile.open(files / "eval.tar") as tar:
                tar.extractall(unpacked, filter="data")
            sources.append(Path(unpacked))
        for source in sources:
            evals = sorted((source / "eval").glob("*_eval*.*")) if (source / "eval").is_dir() else []
            if evals:
                (folder / "eval").mkdir(exist_ok=True)
                for path in evals:
                    shutil.copyfile(path, folder / "eval" / path.name)
                    kept.append(f"eval/{path.name}")
            for name in ("prior.pt", "authority.json", "walk.png", "walk.json"):
                if (source / name).is_file():
                    shutil.copyfile(source / name, folder / name)
                    kept.append(name)
    record["kept"] = kept
    return record


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("files", type=Path, help="the folder the device call's $OUT files came back to")
    p.add_argument("--root", type=Path, default=Path("checkpoints"), help="where the stages' folders are kept")
    args = p.parse_args()
    print(json.dumps(keep_prior(args.files, args.root)))


if __name__ == "__main__":
    main()
