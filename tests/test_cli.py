"""The command line as a new user meets it: --version, --help with every default, one device resolver, and
one-line errors (exit status 2) for impossible devices and world counts, before anything is built."""

import argparse
import subprocess
import sys

import pytest
import torch

import omnigrasp
from omnigrasp.cli import build_parser, main


def _parsers(parser=None, path=()):
    """Every (sub)command parser with its command words."""
    parser = parser or build_parser()
    yield " ".join(path), parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, (*path, name))


def _one_line_error(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("device: ")]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture
def nothing_is_built(monkeypatch):
    """Fail the test if a command gets as far as building objects, scenes or envs."""

    def built(*args, **kwargs):
        raise AssertionError("the command built something before rejecting its input")

    import benchmarks.physics
    import omnigrasp.objects
    import omnigrasp.rl.grasp.train

    monkeypatch.setattr(omnigrasp.objects, "load_objects", built)
    monkeypatch.setattr(omnigrasp.objects, "build_objects", built)
    monkeypatch.setattr(omnigrasp.rl.grasp.train, "GraspEnv", built)
    monkeypatch.setattr(benchmarks.physics, "run_physics_bench", built)


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"omnigrasp {omnigrasp.__version__}"


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["bench", "--envs", "0"], "--envs"),
        (["bench", "--envs", "-5"], "--envs"),
        (["bench", "--envs", "4", "lots"], "--envs"),
        (["train", "grasp", "--envs", "0"], "--envs"),
        (["train", "imitate", "--envs", "-1"], "--envs"),
        (["eval", "model_0.pt", "--max-worlds", "0"], "--max-worlds"),
        (["eval", "model_0.pt", "--repeats", "0"], "--repeats"),
        (["demo", "--objects", "0"], "--objects"),
        (["play", "model_0.pt", "--max-steps", "-3"], "--max-steps"),
        (["bench", "--device", "banana"], "--device"),
        (["eval", "model_0.pt", "--device", "gpu0"], "--device"),
    ],
)
def test_bad_values_are_one_line_errors(argv, option, capsys, nothing_is_built):
    assert main(argv) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert line.startswith(f"omnigrasp {argv[0]}") and option in line and "--help" in line


@pytest.mark.parametrize("command", [["bench"], ["train", "grasp"], ["eval", "model_0.pt"], ["demo"], ["play", "x.pt"]])
def test_a_cuda_device_this_machine_lacks_is_one_line(command, capsys, nothing_is_built):
    device = f"cuda:{torch.cuda.device_count() + 7}" if torch.cuda.is_available() else "cuda:7"
    assert main([*command, "--device", device]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert f"--device {device}" in line and ("--device cpu" in line or "or --device auto" in line)


def test_auto_device_says_which_it_took(capsys, monkeypatch, tmp_path):
    import omnigrasp.rl.grasp

    seen = []

    def train(cfg, **kwargs):
        seen.append(cfg.env.device)
        return None, tmp_path

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(omnigrasp.rl.grasp, "train_grasp", train)
    assert main(["train", "grasp", "--envs", "1", "--action", "joint"]) == 0
    expected = "cuda:0" if torch.cuda.is_available() else "cpu"
    assert seen == [expected]
    notes = [line for line in capsys.readouterr().err.splitlines() if line.startswith("device: ")]
    assert len(notes) == 1 and notes[0].startswith(f"device: {expected}") and "--device auto" in notes[0]


def test_no_cuda_driver_noise_but_other_native_output_passes():
    from omnigrasp.warp_setup import DRIVER_MISSING, drop_driver_missing

    text = f"Warp CUDA warning: {DRIVER_MISSING}. GPU execution will not be available.\nWarp CUDA error: other\n"
    assert drop_driver_missing(text) == "Warp CUDA error: other\n"
    # a fresh interpreter: Warp starts through quiet_warp, as every command does
    code = "from omnigrasp.warp_setup import quiet_warp; quiet_warp(); import warp; print(warp.get_devices())"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert DRIVER_MISSING not in run.stderr and "cpu" in run.stdout


def test_every_option_is_documented_with_its_default():
    for name, parser in _parsers():
        text = parser.format_help()
        assert "SPEC" not in text and "``" not in text, name  # no documents the user lacks, no raw RST
        formatter = parser._get_formatter()
        for action in parser._actions:
            if isinstance(action, (argparse._HelpAction, argparse._VersionAction, argparse._SubParsersAction)):
                continue
            assert action.help, f"{name} {action.option_strings or action.dest}: no help text"
            if action.option_strings and action.default is not None and action.nargs != 0:
                assert "default" in formatter._get_help_string(action), f"{name} {action.option_strings}"


def test_help_names_devices_units_and_resume_semantics():
    helps = {name: parser.format_help() for name, parser in _parsers()}
    for name in ("train grasp", "eval", "play", "demo", "bench", "objects add", "export-usd", "train imitate"):
        assert '"auto" (CUDA when torch sees a GPU, else the CPU)' in " ".join(helps[name].split()), name
    grasp = " ".join(helps["train grasp"].split())
    assert "--max-iterations N then runs N more iterations" in grasp
    assert "policy steps of 1/30 s" in grasp and "[px]" in helps["play"]
    bench = " ".join(helps["bench"].split())
    assert "integrator steps/s (the 1/120 s substeps: 2 per 1/60 s sim step" in bench and "sim-steps" not in bench


def test_bench_reports_integrator_steps():
    from benchmarks.physics import format_result

    r = {"num_worlds": 4, "device": "cpu", "policy_steps_per_s": 100.0, "integrator_steps_per_s": 400.0,
         "integrator_steps_per_policy_step": 4, "integrator_dt": 1 / 120, "iterations": 5,
         "contacts_per_world_at_end": 19.0, "constraint_rows_per_world_at_end": 76.0, "upright_fraction": 1.0,
         "build_s": 1.0}
    text = format_result(r)
    assert "100 policy-steps/s" in text and "400 integrator steps/s (4 of 8.33 ms per 1/30 s policy step" in text
    assert "sim-steps" not in text


def test_many_worlds_on_the_cpu_get_a_note_with_the_quick_run(capsys, monkeypatch, tmp_path):
    import omnigrasp.rl.grasp.train

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(omnigrasp.rl.grasp, "train_grasp", lambda cfg, **kwargs: (None, tmp_path))
    assert main(["train", "grasp", "--device", "cpu", "--action", "joint", "--max-iterations", "2"]) == 0
    notes = [line for line in capsys.readouterr().err.splitlines() if line.startswith("note: ")]
    # 4096 worlds x 32 steps x 2 iterations at 190 world-steps/s: 1380 s = 23 min of physics
    assert notes == ["note: 4096 worlds on the CPU are slow (the physics alone: about 23 min on 2 cores); for a quick "
                     "CPU run: --envs 4 --small-net --max-iterations 5"]
    assert main(["train", "grasp", "--device", "cpu", "--action", "joint", "--envs", "4"]) == 0
    assert "note: " not in capsys.readouterr().err


def test_train_grasp_defaults_to_the_reach_curriculum_and_sets_the_termination_distance(monkeypatch, tmp_path):
    import omnigrasp.rl.grasp

    seen = []

    def train(cfg, **kwargs):
        seen.append(cfg)
        return None, tmp_path

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(omnigrasp.rl.grasp, "train_grasp", train)
    argv = ["train", "grasp", "--device", "cpu", "--envs", "1", "--action", "joint"]
    assert main(argv) == 0 and main([*argv, "--terminate-distance", "0.12"]) == 0
    assert [c.env.terminate_distance for c in seen] == [0.25, 0.12]
    assert main([*argv, "--terminate-distance", "0"]) == 2 and len(seen) == 2  # refused before training
    # the CLI's defaults are the library's training setting, the reach curriculum that first lifted objects
    from omnigrasp.rl.grasp import TrainCfg, train_grasp_env_cfg

    recipe, cli = train_grasp_env_cfg(), seen[0].env
    assert TrainCfg().env.start == recipe.start and TrainCfg().env.terminate_distance == recipe.terminate_distance
    assert cli.start.pregrasp_share == recipe.start.pregrasp_share == 0.8
    assert cli.start.share_at(10**9) == 0.8 and cli.start.reach_progress == recipe.start.reach_progress == (0.0, 1.0)
    main([*argv, "--reach-progress", "1", "0.5"])
    assert seen[-1].env.start.reach_progress == (0.5, 1.0)
