"""Curves of a training run kept across GPU calls: ``checkpoints/<run>/curves.jsonl`` → ``curves.png``.

    python -m benchmarks.plot_training checkpoints/grasp_lift8
    python -m benchmarks.plot_training checkpoints/prior_imitate

Six panels against samples (top axis: training wall-clock). Grasp runs: mean step reward, Succ_grasp and Succ_traj
of the episodes that started standing (the plain start evaluation uses) and at the pre-grasp, hand–object contact,
the share of pre-grasp starts, and the learning rate with the update's KL. PHC-X runs (records with imitation
extras): the reward per step and its terms, E_mpjpe and E_g-mpjpe, the finished episodes' success and the
terminated share, the episodes per iteration, the critic's loss, and the optimiser. Vertical lines mark where a call
resumed; a panel with no data says so.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def load(folder: Path) -> list[dict]:
    return [json.loads(line) for line in (folder / "curves.jsonl").read_text().splitlines() if line.strip()]


GRASP_PANELS = (
    ("mean step reward", [("/reward/total", "all episodes")]),
    ("Succ_grasp (finished episodes)", [("/metrics/succ_grasp_plain_start", "plain start"),
                                        ("/metrics/succ_grasp_pregrasp_start", "pre-grasp start")]),
    ("Succ_traj (finished episodes)", [("/metrics/succ_traj_plain_start", "plain start"),
                                       ("/metrics/succ_traj_pregrasp_start", "pre-grasp start")]),
    ("hand-object contact", [("/task/contact_rate", "share of steps")]),
    ("pre-grasp starts", [("/task/pregrasp_start_share", "share of running episodes")]),
    ("optimiser", [("learning_rate", "learning rate"), ("approx_kl", "KL per update")]),
)
"""(title, [(curve key, label)]) of a grasp run's panels."""
IMITATION_PANELS = (
    ("reward per step", [("/reward/total", "total"), ("/reward/pos", "position"), ("/reward/rot", "rotation"),
                         ("/reward/vel", "velocity"), ("/reward/ang_vel", "angular velocity")]),
    ("tracking error [mm]", [("/imitation/e_mpjpe_mm", "E_mpjpe"), ("/imitation/e_g_mpjpe_mm", "E_g-mpjpe")]),
    ("finished episodes", [("/imitation/success_rate", "success"), ("/imitation/terminated_rate", "terminated per step")]),
    ("episodes finished per log", [("/imitation/episodes", "episodes")]),
    ("critic", [("value_loss", "value loss")]),
    ("optimiser", [("learning_rate", "learning rate"), ("approx_kl", "KL per update"),
                   ("clip_fraction", "clip fraction")]),
)
"""(title, [(curve key, label)]) of a PHC-X run's panels."""


def panels_for(records: list[dict]) -> tuple:
    """The panels of a run's records: PHC-X's when they carry imitation extras, else the grasp task's."""
    return IMITATION_PANELS if any("/imitation/e_mpjpe_mm" in r for r in records) else GRASP_PANELS


def plot(records: list[dict], path: Path, title: str, resumes: list[int] = ()) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [r["samples"] / 1e6 for r in records]

    def series(key):
        pts = [(a, r.get(key)) for a, r in zip(x, records) if r.get(key) is not None]
        return [p[0] for p in pts], [p[1] for p in pts]

    fig, axes = plt.subplots(2, 3, figsize=(15, 7))
    for ax, (name, keys) in zip(axes.flat, panels_for(records)):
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
        else:
            ax.text(0.5, 0.5, "no data in these records", ha="center", va="center", transform=ax.transAxes, color="0.5")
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
               f"training {args.folder.name}: {len(records)} iterations, {records[-1]['samples'] / 1e6:.1f} M samples"
               if records else args.folder.name, resumes)
    print(out)


if __name__ == "__main__":
    main()
