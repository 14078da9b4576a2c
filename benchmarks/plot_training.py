"""Curves of a grasp training run kept across GPU calls: ``checkpoints/<run>/curves.jsonl`` → ``curves.png``.

    python -m benchmarks.plot_training checkpoints/grasp_lift8

Six panels against samples (top axis: training wall-clock): mean step reward, Succ_grasp and Succ_traj of the
episodes that started standing (the plain start evaluation uses) and at the pre-grasp, hand–object contact, the
share of pre-grasp starts, and the learning rate with the update's KL. Vertical lines mark where a call resumed.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def load(folder: Path) -> list[dict]:
    return [json.loads(line) for line in (folder / "curves.jsonl").read_text().splitlines() if line.strip()]


def plot(records: list[dict], path: Path, title: str, resumes: list[int] = ()) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [r["samples"] / 1e6 for r in records]

    def series(key):
        pts = [(a, r.get(key)) for a, r in zip(x, records) if r.get(key) is not None]
        return [p[0] for p in pts], [p[1] for p in pts]

    fig, axes = plt.subplots(2, 3, figsize=(15, 7))
    panels = (
        ("mean step reward", [("/reward/total", "all episodes")]),
        ("Succ_grasp (finished episodes)", [("/metrics/succ_grasp_plain_start", "plain start"),
                                            ("/metrics/succ_grasp_pregrasp_start", "pre-grasp start")]),
        ("Succ_traj (finished episodes)", [("/metrics/succ_traj_plain_start", "plain start"),
                                           ("/metrics/succ_traj_pregrasp_start", "pre-grasp start")]),
        ("hand-object contact", [("/task/contact_rate", "share of steps")]),
        ("pre-grasp starts", [("/task/pregrasp_start_share", "share of running episodes")]),
        ("optimiser", [("learning_rate", "learning rate"), ("approx_kl", "KL per update")]),
    )
    for ax, (name, keys) in zip(axes.flat, panels):
        for key, label in keys:
            xs, ys = series(key)
            if xs:
                ax.plot(xs, ys, label=label, lw=1.2)
        if name == "optimiser":
            ax.set_yscale("log")
        for it in resumes:
            at = next((a for a, r in zip(x, records) if r["iteration"] == it), None)
            if at is not None:
                ax.axvline(at, color="0.6", lw=0.8, ls="--")
        ax.set_title(name)
        ax.set_xlabel("samples [M]")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    if records:
        top = axes[0, 0].secondary_xaxis(
            "top", functions=(lambda s: s * records[-1]["wall_s"] / max(x[-1], 1e-9) / 60.0,
                              lambda m: m * 60.0 * max(x[-1], 1e-9) / records[-1]["wall_s"]))
        top.set_xlabel("training wall-clock [min]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("folder", type=Path, help="e.g. checkpoints/grasp_lift8")
    p.add_argument("--out", type=Path, default=None, help="the PNG (default: FOLDER/curves.png)")
    args = p.parse_args()
    records = load(args.folder)
    calls = args.folder / "calls.jsonl"
    resumes = []
    if calls.is_file():
        for line in calls.read_text().splitlines()[1:]:
            its = json.loads(line).get("iterations")
            if its:
                resumes.append(its[0])
    out = plot(records, args.out or args.folder / "curves.png",
               f"grasp training {args.folder.name}: {len(records)} iterations, {records[-1]['samples'] / 1e6:.1f} M samples"
               if records else args.folder.name, resumes)
    print(out)


if __name__ == "__main__":
    main()
