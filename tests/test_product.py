"""What users touch: evaluation outputs, interrupted checkpoints, play with video and policy export."""

import dataclasses
import json

import imageio.v3 as iio
import numpy as np
import pytest
import torch

from omnigrasp.cli import main
from omnigrasp.objects import load_objects
from omnigrasp.rl.grasp import (
    METRIC_NAMES,
    TABLE_COLUMNS,
    EvalCfg,
    TrainCfg,
    TrajectoryCfg,
    eval_grasp_env_cfg,
    evaluate,
    train_grasp,
    write_results,
)
from omnigrasp.rl.ppo import PPOCfg, Runner, latest_checkpoint, load_policy


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A 1-iteration run on two procedural objects (tiny network): a real checkpoint to evaluate and play."""
    from omnigrasp.rl.grasp import GraspEnvCfg

    run_dir = tmp_path_factory.mktemp("run")
    env_cfg = GraspEnvCfg(num_envs=2, max_objects=2, protocol="lift")
    ppo = PPOCfg(num_steps_per_env=4, mlp_hidden_dims=(32, 32, 32), rnn_hidden_dim=16, save_interval=1)
    train_grasp(TrainCfg(env=env_cfg, ppo=ppo, max_iterations=1, run_dir=str(run_dir), action="joint"))
    return latest_checkpoint(run_dir)


def test_eval_writes_json_and_markdown_with_every_metric(trained, tmp_path):
    objects = load_objects("procedural", "train", limit=2)
    # a short lift episode (rise 0.3 m in 1 s after 1.25 s, hold 0.2 s) keeps the test quick
    base = eval_grasp_env_cfg(trajectory=TrajectoryCfg(lift_hold_s=0.2))
    result = evaluate(lambda env: load_policy(trained, env), objects, EvalCfg(repeats=2, protocol="lift"), env_cfg=base)
    js, md = write_results(result, tmp_path, "procedural train (2 objects)")
    data = json.loads(js.read_text())
    assert set(data["overall"]) == set(METRIC_NAMES)
    assert set(data["per_object"]) == {o.name for o in objects}
    assert np.asarray(data["episodes"]["succ_grasp"]).shape == (2, 2)  # objects x repeats, every episode ended
    assert np.isfinite(np.asarray(data["episodes"]["succ_traj"])).all()
    text = md.read_text()
    for _, title, _ in TABLE_COLUMNS:
        assert title in text
    assert all(o.name in text for o in objects)


def test_interrupted_checkpoint_keeps_the_previous_one(trained, tmp_path, monkeypatch):
    good = tmp_path / "model_0.pt"
    good.write_bytes(trained.read_bytes())

    def crash(obj, path, *a, **k):
        with open(path, "wb") as f:
            f.write(b"partial")  # the process dies half-way through writing
        raise KeyboardInterrupt

    runner = Runner.__new__(Runner)
    monkeypatch.setattr(torch, "save", crash)
    monkeypatch.setattr(Runner, "omnigrasp_cfg", {}, raising=False)
    from rsl_rl.runners import OnPolicyRunner

    monkeypatch.setattr(OnPolicyRunner, "save", lambda self, path, infos=None: torch.save({}, path))
    with pytest.raises(KeyboardInterrupt):
        runner.save(str(good))
    assert good.read_bytes() == trained.read_bytes()  # the previous checkpoint is intact


def test_play_writes_video_usd_and_exports_the_policy(trained, tmp_path):
    video, usd = tmp_path / "ep.mp4", tmp_path / "ep.usda"
    onnx, jit = tmp_path / "policy.onnx", tmp_path / "policy.pt"
    rc = main([
        "play", str(trained), "--split", "train", "--max-objects", "1", "--max-steps", "8", "--device", "cpu",
        "--video", str(video), "--width", "96", "--height", "72", "--usd", str(usd),
        "--torchscript", str(jit), "--onnx", str(onnx), "--out", str(tmp_path / "play"),
    ])  # fmt: skip
    assert rc == 0
    frames = iio.imread(video)
    assert frames.shape[0] >= 8 and frames.shape[1:3] == (72, 96)
    assert frames.std() > 5  # not a blank image
    assert usd.is_file() and "Humanoid" in usd.read_text()
    scripted = torch.jit.load(str(jit))
    assert scripted is not None
    assert onnx.is_file() and onnx.stat().st_size > 1000


def test_latent_action_checkpoint_loads_with_its_decoder(tmp_path):
    import shutil

    from omnigrasp.motion_prior import action_decoder_for, checkpoint_action_decoder, default_prior_path
    from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg

    prior = tmp_path / "prior.pt"
    shutil.copy(default_prior_path(), prior)
    env_cfg = GraspEnvCfg(num_envs=2, max_objects=1)
    ppo = PPOCfg(num_steps_per_env=2, mlp_hidden_dims=(16, 16, 16), rnn_hidden_dim=8, save_interval=1)
    cfg = TrainCfg(env=env_cfg, ppo=ppo, max_iterations=1, run_dir=str(tmp_path / "run"), action="latent",
                   prior=str(prior))
    with pytest.raises(ValueError, match="action_decoder_for"):  # rl does not pick the prior: its caller passes it in
        train_grasp(cfg)
    train_grasp(cfg, action_decoder=action_decoder_for(cfg.action, cfg.prior, "cpu"))
    ckpt = latest_checkpoint(tmp_path / "run")
    decoder = checkpoint_action_decoder(ckpt, "cpu")
    assert decoder is not None and decoder.latent_dim == 48  # the checkpoint remembers its action space
    env = GraspEnv(env_cfg, action_decoder=decoder)
    policy = load_policy(ckpt, env)
    with torch.inference_mode():
        z = policy(env.get_observations())
        assert z.shape == (2, 48)
        obs, *_ = env.step(z)  # the decoder turns the latent action into 153 PD targets inside the step
    assert torch.isfinite(obs["policy"]).all()
    # another prior under the same file name (a retrained or newly shipped one) is refused, for use and resume
    data = torch.load(prior, weights_only=True)
    data["decoder"] = {k: v + 0.01 for k, v in data["decoder"].items()}
    torch.save(data, prior)
    with pytest.raises(ValueError, match=r"trained through the motion prior .*prior\.pt"):
        checkpoint_action_decoder(ckpt, "cpu")
    with pytest.raises(ValueError, match="pass the prior file it was trained with"):
        train_grasp(dataclasses.replace(cfg, resume=str(ckpt), max_iterations=1),
                    action_decoder=action_decoder_for(cfg.action, cfg.prior, "cpu"))


def test_the_demo_lifts_with_the_shipped_policy(tmp_path, capsys):
    """`omnigrasp demo` on the CPU, its first object (box_000): the shipped policy (assets/policies/grasp_lift.pt)
    lifts it from the plain start (Succ_grasp 100 %), with the pre-grasps built on the way, and the demo writes its
    files. Guards the shipped policy against changes of the physics, observations or start states."""
    assert main(["demo", "--device", "cpu", "--objects", "1", "--out", str(tmp_path)]) == 0
    assert "policies/grasp_lift.pt" in capsys.readouterr().out  # the shipped one, not a fallback training run
    row = next(line for line in (tmp_path / "results.md").read_text().splitlines() if line.startswith("| box_000"))
    assert row.split("|")[2].strip() == "100.0%", row
    assert all((tmp_path / f).is_file() for f in ("demo.usdc", "trajectory.png", "episode.npz"))


def test_eval_of_the_shipped_policy_writes_under_runs_not_into_the_package(tmp_path, monkeypatch):
    """`omnigrasp eval` writes next to a run's checkpoint, but for the shipped policy (inside the package's assets)
    into runs/eval/ of the working folder."""
    from omnigrasp import shipped_policy_path

    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in shipped_policy_path().parent.iterdir())
    argv = ["eval", str(shipped_policy_path()), "--split", "train", "--max-objects", "1", "--protocol", "lift",
            "--repeats", "1", "--device", "cpu"]
    assert main(argv) == 0
    assert (tmp_path / "runs" / "eval" / "grasp_lift_procedural_train_lift" / "results.md").is_file()
    assert sorted(p.name for p in shipped_policy_path().parent.iterdir()) == before
