"""Inputs checked before work starts: every bad checkpoint given to eval, play, demo --policy and train --resume
is one line naming the file and the fix (exit status 2), nothing is built first, and a train run that fails
before its first iteration leaves no run folder behind."""

import hashlib
import os
import shutil
import signal
import time
from pathlib import Path

import pytest
import torch

import omnigrasp.rl.grasp.train
from omnigrasp import shipped_policy_path
from omnigrasp.cli import main
from omnigrasp.motion_prior import default_prior_path
from omnigrasp.rl.ppo import PPOCfg, to_yaml_dict


def _checkpoint(path, *, action="joint", ppo=None, task=None, prior=None, fingerprint=None, iteration=0,
                joint_actions="delta", policy_only=False):
    """A file laid out as a grasp checkpoint (networks left out: the checks read the header only); ``policy_only``:
    as ``policy_checkpoint`` writes it (no critic, no optimizer)."""
    cfg = {"env": {"action": {"mode": joint_actions}}, "ppo": to_yaml_dict(ppo or PPOCfg()), "action": action,
           "prior": prior}
    if task is not None:
        cfg["task"] = task
    if fingerprint is not None:
        cfg["prior_fingerprint"] = fingerprint
    data = {"actor_state_dict": {"w": torch.zeros(4)}, "iter": iteration, "infos": {"omnigrasp": cfg}}
    if not policy_only:
        data |= {"critic_state_dict": {"w": torch.zeros(4)}, "optimizer_state_dict": {"state": {}, "param_groups": []}}
    torch.save(data, path)
    return path


def _bad_checkpoints(folder):
    """{case: (path, words the message must hold)} for every way a checkpoint can be unusable."""
    folder.mkdir(parents=True, exist_ok=True)
    whole = _checkpoint(folder / "whole.pt").read_bytes()
    (folder / "empty.pt").write_bytes(b"")
    (folder / "truncated.pt").write_bytes(whole[: len(whole) // 2])
    (folder / "random.pt").write_bytes(os.urandom(4096))
    torch.save({"weights": torch.zeros(3)}, folder / "foreign.pt")
    _checkpoint(folder / "phcx.pt", task="imitate")
    shutil.copy(default_prior_path(), folder / "prior.pt")
    _checkpoint(folder / "other_prior.pt", action="latent", fingerprint="0" * 64)
    _checkpoint(folder / "lost_prior.pt", action="latent", prior=str(folder / "gone.pt"))
    run = folder / "run"
    run.mkdir()
    _checkpoint(run / "model_3.pt")
    return {
        "missing": (folder / "nope.pt", "does not exist"),
        "empty": (folder / "empty.pt", "is empty (0 bytes)"),
        "truncated": (folder / "truncated.pt", "is truncated"),
        "random bytes": (folder / "random.pt", "is not a PyTorch checkpoint"),
        "not omnigrasp's": (folder / "foreign.pt", "without omnigrasp's run config"),
        "imitation checkpoint": (folder / "phcx.pt", "PHC-X imitation checkpoint"),
        "prior file": (folder / "prior.pt", "a motion prior file"),
        "other prior": (folder / "other_prior.pt", "trained through the motion prior"),
        "prior gone": (folder / "lost_prior.pt", "which does not exist"),
        "folder": (run, "its latest, " + str(run / "model_3.pt")),
    }


@pytest.fixture(scope="module")
def bad(tmp_path_factory):
    return _bad_checkpoints(tmp_path_factory.mktemp("checkpoints"))


@pytest.fixture
def nothing_is_built(monkeypatch):
    def built(*args, **kwargs):
        raise AssertionError("the command built something before rejecting its input")

    import omnigrasp.objects

    monkeypatch.setattr(omnigrasp.objects, "load_objects", built)
    monkeypatch.setattr(omnigrasp.objects, "build_objects", built)
    monkeypatch.setattr(omnigrasp.rl.grasp.train, "GraspEnv", built)
    monkeypatch.setattr(omnigrasp.rl.grasp, "train_grasp", built)


def _one_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("device: ")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


COMMANDS = {
    "eval": lambda ckpt: ["eval", ckpt, "--device", "cpu"],
    "play": lambda ckpt: ["play", ckpt, "--device", "cpu"],
    "demo --policy": lambda ckpt: ["demo", "--policy", ckpt, "--device", "cpu"],
    "train --resume": lambda ckpt: ["train", "grasp", "--resume", ckpt, "--device", "cpu", "--envs", "1", "--action",
                                    "latent"],
}


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("case", ["missing", "empty", "truncated", "random bytes", "not omnigrasp's",
                                  "imitation checkpoint", "prior file", "other prior", "prior gone", "folder"])
def test_bad_checkpoint_is_one_line_naming_file_and_fix(command, case, bad, capsys, nothing_is_built, tmp_path,
                                                         monkeypatch):
    monkeypatch.chdir(tmp_path)  # train's default run folder would go here
    path, words = bad[case]
    assert main(COMMANDS[command](str(path))) == 2
    line = _one_line(capsys.readouterr().err)
    assert str(path) in line and words in line, line
    assert any(fix in line for fix in ("pass", "restore", "evaluate it with", "train a grasp policy")), line
    assert not (tmp_path / "runs").exists()


def test_resume_must_match_action_network_and_prior(tmp_path, capsys, nothing_is_built, monkeypatch):
    monkeypatch.chdir(tmp_path)
    resume = ["train", "grasp", "--device", "cpu", "--envs", "1", "--resume"]
    shipped = hashlib.sha256(default_prior_path().read_bytes()).hexdigest()
    latent_ckpt = _checkpoint(tmp_path / "latent0.pt", action="latent", fingerprint=shipped)
    assert main([*resume, str(latent_ckpt)]) == 2  # the default --action is joint
    assert "trained with --action latent" in _one_line(capsys.readouterr().err)
    small = _checkpoint(tmp_path / "small.pt", ppo=PPOCfg(mlp_hidden_dims=(256, 128, 64), rnn_type="gru",
                                                           rnn_hidden_dim=128))
    assert main([*resume, str(small), "--action", "joint"]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "its network is GRU 128 + MLP [256, 128, 64]" in line and "--small-net" in line
    absolute = _checkpoint(tmp_path / "absolute.pt", joint_actions="absolute")
    assert main([*resume, str(absolute)]) == 2
    assert "trained with --joint-actions absolute" in _one_line(capsys.readouterr().err)
    policy = _checkpoint(tmp_path / "policy.pt", policy_only=True)
    assert main([*resume, str(policy)]) == 2
    assert "is a policy file" in _one_line(capsys.readouterr().err)
    latent = _checkpoint(tmp_path / "latent.pt", action="latent", fingerprint=shipped)
    other = tmp_path / "other_prior.pt"
    other.write_bytes(default_prior_path().read_bytes() + b"\0")
    assert main([*resume, str(latent), "--action", "latent", "--prior", str(other)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert str(other) in line and "--prior FILE" in line
    assert main(["train", "grasp", "--device", "cpu", "--resume", "auto"]) == 2
    assert "--resume auto continues the latest checkpoint in --run-dir" in _one_line(capsys.readouterr().err)
    assert main(["train", "grasp", "--device", "cpu", "--action", "latent", "--prior", str(tmp_path / "no_prior.pt")]) == 2
    assert "no_prior.pt: no such motion prior file" in _one_line(capsys.readouterr().err)
    assert main(["train", "grasp", "--device", "cpu", "--prior", str(tmp_path / "no_prior.pt")]) == 2
    assert "is only used with --action latent" in _one_line(capsys.readouterr().err)


def test_resume_says_first_that_max_iterations_adds(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ckpt = _checkpoint(tmp_path / "model_5.pt", iteration=5)
    seen = []

    def train(cfg, **kwargs):
        seen.append(cfg)
        return None, tmp_path / "run"

    monkeypatch.setattr(omnigrasp.rl.grasp, "train_grasp", train)
    argv = ["train", "grasp", "--device", "cpu", "--envs", "1", "--action", "joint", "--resume", str(ckpt),
            "--max-iterations", "3"]
    assert main(argv) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first == f"[train] resuming {ckpt} (iteration 5 done): --max-iterations 3 means 3 more, iterations 6–8"
    assert seen[0].resume == str(ckpt) and seen[0].max_iterations == 3


def test_a_train_that_fails_before_its_first_iteration_leaves_no_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = ["train", "grasp", "--device", "cpu", "--envs", "1", "--max-objects", "1", "--action", "joint"]

    def fail_with(error):
        def env(*args, **kwargs):
            made = list((tmp_path / "runs" / "grasp").iterdir())
            assert len(made) == 1 and (made[0] / "config.yaml").is_file()  # the run had started its folder
            raise error

        monkeypatch.setattr(omnigrasp.rl.grasp.train, "GraspEnv", env)

    fail_with(KeyboardInterrupt())
    assert main(argv) == 130
    assert not (tmp_path / "runs").exists()

    def terminated(*args, **kwargs):  # `kill` or `timeout` while the env is being built ends it as Ctrl-C does
        assert len(list((tmp_path / "runs" / "grasp").iterdir())) == 1
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the signal's handler raises before this ends
        raise AssertionError("SIGTERM did not interrupt the run")

    monkeypatch.setattr(omnigrasp.rl.grasp.train, "GraspEnv", terminated)
    assert main(argv) == 130
    assert not (tmp_path / "runs").exists()
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the command's handler is gone again
    fail_with(RuntimeError("the env could not be built"))
    with pytest.raises(RuntimeError, match="could not be built"):
        main(argv)
    assert not (tmp_path / "runs").exists()
    # a folder that was there before is the user's: it stays, with what was in it
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")

    def env(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(omnigrasp.rl.grasp.train, "GraspEnv", env)
    assert main([*argv, "--run-dir", str(mine)]) == 130
    assert (mine / "notes.txt").read_text() == "keep" and (mine / "config.yaml").is_file()


def test_a_run_with_a_checkpoint_is_kept_when_it_fails_later(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs").mkdir()  # the user's folder of runs, there before

    def train(cfg, **kwargs):  # fails after its first iteration's checkpoint
        Path(cfg.run_dir).mkdir(parents=True)
        (Path(cfg.run_dir) / "model_0.pt").write_bytes(b"x")
        raise KeyboardInterrupt

    monkeypatch.setattr(omnigrasp.rl.grasp, "train_grasp", train)
    argv = ["train", "grasp", "--device", "cpu", "--envs", "1", "--max-objects", "1", "--action", "joint"]
    assert main(argv) == 130
    (run,) = (tmp_path / "runs" / "grasp").iterdir()
    assert (run / "model_0.pt").is_file()  # it started: kept

    def fail_at_once(cfg, **kwargs):
        Path(cfg.run_dir).mkdir(parents=True)
        raise KeyboardInterrupt

    monkeypatch.setattr(omnigrasp.rl.grasp, "train_grasp", fail_at_once)
    assert main([*argv, "--run-dir", "runs/grasp/second"]) == 130
    assert list((tmp_path / "runs" / "grasp").iterdir()) == [run]  # the unstarted one is gone, runs/ stays


def test_generator_and_pace_reach_the_env_and_only_with_generated(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    seen = []

    def train(cfg, **kwargs):
        seen.append(cfg)
        return None, tmp_path / "run"

    monkeypatch.setattr(omnigrasp.rl.grasp, "train_grasp", train)
    base = ["train", "grasp", "--device", "cpu", "--envs", "1", "--action", "joint"]
    assert main([*base, "--protocol", "generated", "--generator", "ref-impl", "--pace", "0.5"]) == 0
    traj = seen[0].env.trajectory
    assert traj.accel_max == pytest.approx(0.5 * 0.5**2) and traj.speed_max == pytest.approx(1.0)
    assert traj.height_min == 0.3  # the authors' heights
    capsys.readouterr()
    for argv in ([*base, "--protocol", "lift", "--pace", "0.5"],
                 ["eval", str(shipped_policy_path()), "--device", "cpu", "--protocol", "lift", "--generator",
                  "ref-impl"]):
        assert main(argv) == 2
        assert "shape the random trajectories of --protocol generated" in _one_line(capsys.readouterr().err)
    assert len(seen) == 1 and not (tmp_path / "runs").exists()


def test_imitation_policy_export_and_its_refused_resume(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    state = _checkpoint(tmp_path / "phcx.pt", task="imitate")
    policy = tmp_path / "teacher.pt"
    assert main(["train", "imitate", "--export-policy", str(state), str(policy)]) == 0
    out = capsys.readouterr()
    assert f"wrote {policy}" in out.out and "device:" not in out.err  # no device is resolved for a file copy
    data = torch.load(policy, weights_only=False)
    assert set(data) == {"actor_state_dict", "iter", "infos"}
    assert main(["train", "imitate", "--resume", str(policy), "--device", "cpu", "--envs", "1"]) == 2
    line = _one_line(capsys.readouterr().err)
    assert str(policy) in line and "resume from the state it was exported from" in line
    grasp = _checkpoint(tmp_path / "grasp.pt")
    assert main(["train", "imitate", "--export-policy", str(grasp), str(tmp_path / "x.pt")]) == 2
    assert "is not a PHC-X checkpoint" in _one_line(capsys.readouterr().err)
    assert not (tmp_path / "x.pt").exists() and not (tmp_path / "runs").exists()
