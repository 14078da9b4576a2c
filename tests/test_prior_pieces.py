"""What a device call of benchmarks/gpu/train_prior.sh brings back is kept per stage: the state replaced in place,
the curves continued from the call's first iteration, the evaluations and the exported prior replaced."""

import json
import tarfile

import pytest

from benchmarks.gpu.keep_prior_state import keep_prior


def _call(folder, stage, iterations, *, state=b"s", extra=()):
    folder.mkdir(parents=True)
    (folder / "stage.txt").write_text(stage + "\n")
    (folder / "device.txt").write_text("NVIDIA H100 80GB HBM3, 81559 MiB, 550\nabc1234\n")
    (folder / "state.pt").write_bytes(state)
    rows = [{"iteration": i, "samples": 100 * (i + 1), "wall_s": float(i)} for i in iterations]
    (folder / "curves.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    for name in extra:
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(name)
    return folder


def test_pieces_are_kept_per_stage(tmp_path):
    root = tmp_path / "checkpoints"
    first = keep_prior(_call(tmp_path / "c1", "imitate", range(3), extra=["eval/imitation_eval.json"]), root)
    assert first["stage"] == "imitate" and first["iterations"] == [0, 2] and first["kept"] == ["eval/imitation_eval.json"]
    # the first call's curves ran one iteration past its state (cut off between two state writes): the next call
    # resumed that state, re-ran iteration 2, and its records replace the kept one
    second = keep_prior(_call(tmp_path / "c2", "imitate", range(2, 5), state=b"newer"), root)
    assert second["iterations"] == [2, 4] and second["samples_total"] == 500
    folder = root / "prior_imitate"
    assert (folder / "state.pt").read_bytes() == b"newer"
    assert [json.loads(x)["iteration"] for x in (folder / "curves.jsonl").read_text().splitlines()] == [0, 1, 2, 3, 4]
    assert len((folder / "calls.jsonl").read_text().splitlines()) == 2
    assert (folder / "eval" / "imitation_eval.json").is_file()  # kept from the first call
    d = keep_prior(_call(tmp_path / "c3", "distill", range(2), extra=["prior.pt", "authority.json"]), root)
    assert d["kept"] == ["prior.pt", "authority.json"] and (root / "prior_distill" / "prior.pt").read_text() == "prior.pt"
    assert not (root / "prior_imitate" / "prior.pt").exists()


def test_packed_evaluations_are_unpacked(tmp_path):
    """train_prior.sh packs its evaluations into one eval.tar (8 files come back from a call at most)."""
    records = tmp_path / "records"
    for name in ("eval/distill_eval.json", "eval/distill_eval_heldout.json", "authority.json", "walk.json"):
        (records / name).parent.mkdir(parents=True, exist_ok=True)
        (records / name).write_text(name)
    call = _call(tmp_path / "c", "distill", range(2), extra=["prior.pt"])
    with tarfile.open(call / "eval.tar", "w") as tar:
        tar.add(records, arcname=".")
    d = keep_prior(call, tmp_path / "checkpoints")
    assert d["kept"] == ["prior.pt", "eval/distill_eval.json", "eval/distill_eval_heldout.json", "authority.json",
                         "walk.json"]
    folder = tmp_path / "checkpoints" / "prior_distill"
    assert (folder / "eval" / "distill_eval_heldout.json").read_text() == "eval/distill_eval_heldout.json"
    assert (folder / "authority.json").read_text() == "authority.json"


def test_a_folder_without_a_stage_is_refused(tmp_path):
    (tmp_path / "c").mkdir()
    with pytest.raises(SystemExit, match="stage '', expected one of"):
        keep_prior(tmp_path / "c", tmp_path / "checkpoints")


def test_a_call_from_an_older_state_replaces_the_curves_past_it(tmp_path):
    """A checkout whose state is older than its curves (the state not committed since) resumes from further back:
    the new call's records replace the kept ones from its first iteration on instead of being dropped."""
    root = tmp_path / "checkpoints"
    keep_prior(_call(tmp_path / "c1", "imitate", range(10)), root)
    keep_prior(_call(tmp_path / "c2", "imitate", range(4, 7), state=b"from4"), root)
    rows = [json.loads(x) for x in (root / "prior_imitate" / "curves.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in rows] == [0, 1, 2, 3, 4, 5, 6]
    assert (root / "prior_imitate" / "state.pt").read_bytes() == b"from4"
