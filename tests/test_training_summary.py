"""The training-span summary counts only the span's samples, also for a run started from another run's state."""

import json

from benchmarks.training_summary import summarize


def _curves(tmp_path, first, start_samples, n=4, per_iter=100):
    rows = [{"iteration": first + i, "samples": start_samples + per_iter * (i + 1), "iteration_s": 2.0} for i in range(n)]
    (tmp_path / "curves.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))


def test_span_of_a_run_started_from_another_runs_state(tmp_path):
    _curves(tmp_path, first=650, start_samples=85_000)  # FROM= another run: samples count on from 85,000
    s = summarize(tmp_path, 650, 653)
    assert s["samples"] == 400 and s["samples_total"] == 85_400
    assert s["samples_per_s"] == 50.0  # 400 samples in 4 iterations of 2 s


def test_later_span_counts_from_the_record_before_it(tmp_path):
    _curves(tmp_path, first=0, start_samples=0, n=6)
    s = summarize(tmp_path, 3, 5)
    assert s["samples"] == 300 and s["training_wall_s"] == 6.0


def test_curves_plot_picks_the_panels_of_the_run(tmp_path):
    from benchmarks.plot_training import GRASP_PANELS, IMITATION_PANELS, panels_for, plot

    imitation = [{"iteration": i, "samples": 100 * (i + 1), "wall_s": 2.0 * (i + 1), "/reward/total": 0.6,
                  "/imitation/e_mpjpe_mm": 80.0 - i, "approx_kl": 0.05} for i in range(3)]
    grasp = [{"iteration": 0, "samples": 100, "wall_s": 1.0, "/metrics/succ_grasp_plain_start": 0.5}]
    assert panels_for(imitation) is IMITATION_PANELS and panels_for(grasp) is GRASP_PANELS
    assert panels_for([{"iteration": 0, "samples": 1, "wall_s": 1.0, "phase": "bc"}, *imitation]) is IMITATION_PANELS
    out = plot(imitation, tmp_path / "curves.png", "t")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
