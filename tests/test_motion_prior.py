"""PULSE-X: KL and normaliser math by hand, DAgger distillation with checkpoints and resume, the self-contained
prior file (read in a fresh interpreter without the training code), latent actions in the grasp env, and the
shipped prior."""

import json
import math
import subprocess
import sys

import pytest
import torch
import torch.nn.functional as F

from omnigrasp.motion import MotionLib, ProceduralMotionCfg, generate_procedural_motions
from omnigrasp.motion_prior import (
    PRIOR_FORMAT,
    PRIOR_VERSION,
    DistillCfg,
    ImitationPPOCfg,
    ImitationTrainCfg,
    PulseXCfg,
    RunningNorm,
    action_fit,
    dagger_memory_iterations,
    default_prior_path,
    gaussian_kl,
    latent_action_decoder,
    load_pulsex,
    train_distillation,
    train_imitation,
)
from omnigrasp.objects._asset import box_asset
from omnigrasp.rl.grasp_env import GraspEnv, GraspEnvCfg
from omnigrasp.rl.imitation_env import ImitationEnv, ImitationEnvCfg
from omnigrasp.rl.train import PPOCfg, TrainCfg, latest_checkpoint, load_policy, train_grasp

TINY = PulseXCfg(latent_dim=8, encoder_hidden_dims=(32,), prior_hidden_dims=(32,), decoder_hidden_dims=(32, 32))


def test_gaussian_kl_by_hand():
    # KL(N(1, 1) ‖ N(0, 1)) = 1/2; KL(N(0, 0.5²) ‖ N(0, 1)) = ln 2 + 0.25/2 − 1/2 = 0.31815
    kl = gaussian_kl(
        torch.tensor([[1.0], [0.0]]), torch.tensor([[0.0], [math.log(0.5)]]), torch.zeros(2, 1), torch.zeros(2, 1)
    )
    assert kl.tolist() == pytest.approx([0.5, math.log(2) + 0.125 - 0.5], abs=1e-6)
    # summed over the latent axis: two identical dimensions double it
    assert gaussian_kl(torch.ones(1, 2), torch.zeros(1, 2), torch.zeros(1, 2), torch.zeros(1, 2)).item() == pytest.approx(1.0)


def test_running_norm_merges_batches_exactly():
    g = torch.Generator().manual_seed(0)
    x = torch.randn(100, 3, generator=g) * torch.tensor([1.0, 2.0, 5.0]) + 3.0
    norm = RunningNorm(3, eps=0.0, clip=100.0)
    for chunk in x.split(30):
        norm.update(chunk)
    assert torch.allclose(norm.mean, x.mean(0), atol=1e-5)
    assert torch.allclose(norm.std, x.std(0, unbiased=False), atol=1e-5)
    assert torch.allclose(norm(x).mean(0), torch.zeros(3), atol=1e-5)


def test_kl_weight_warm_up():
    cfg = DistillCfg(kl_coef_min=1e-3, kl_coef_max=1e-2, kl_anneal_iterations=1000)
    assert cfg.beta(0) == pytest.approx(1e-3)
    assert cfg.beta(500) == pytest.approx(5.5e-3)  # halfway: 0.001 + 0.5·0.009
    assert cfg.beta(5000) == pytest.approx(1e-2)


def test_dagger_memory_is_bounded_in_samples():
    cfg = DistillCfg(num_steps_per_env=16, aggregate_iterations=1000)  # 2**20 samples by default
    assert dagger_memory_iterations(cfg, 8) == 1000  # 128 samples per iteration: the iteration count binds
    assert dagger_memory_iterations(cfg, 4096) == 16  # 65,536 per iteration: 16 fill 2**20
    assert dagger_memory_iterations(DistillCfg(num_steps_per_env=16, aggregate_max_samples=10), 4096) == 1


def test_action_fit_by_hand():
    err = torch.tensor([[3.0, 4.0], [0.0, 1.0]])
    assert float(action_fit(err, "norm")) == pytest.approx(3.0)  # (5 + 1) / 2
    assert float(action_fit(err, "mse")) == pytest.approx(6.5)  # (9 + 16 + 0 + 1) / 4
    with pytest.raises(ValueError, match="action_loss"):
        DistillCfg(action_loss="l1")
    with pytest.raises(ValueError, match="'l1'"):
        action_fit(err, "l1")


def test_latent_decoder_by_hand(tmp_path):
    # proprio 2, latent 1, action 1, no hidden layers: prior μ = s_n[0] + 0.5, decoder a = s0 + 2·s1 + 3·z + 0.1
    data = {
        "format": PRIOR_FORMAT,
        "version": PRIOR_VERSION,
        "config": {
            "proprio_dim": 2, "action_dim": 1, "latent_dim": 1, "prior_hidden_dims": [], "decoder_hidden_dims": [],
            "activation": "silu", "obs_clip": 5.0, "norm_eps": 0.0,
        },
        "proprio_mean": torch.tensor([1.0, 2.0]),
        "proprio_std": torch.tensor([2.0, 4.0]),
        "prior": {"layers.0.weight": torch.tensor([[1.0, 0.0], [0.0, 0.0]]), "layers.0.bias": torch.tensor([0.5, -1.0])},
        "decoder": {"layers.0.weight": torch.tensor([[1.0, 2.0, 3.0]]), "layers.0.bias": torch.tensor([0.1])},
    }
    path = tmp_path / "hand.pt"
    torch.save(data, path)
    dec = latent_action_decoder(path)
    assert dec.latent_dim == 1
    # obs (3, 10, 99): s_n = ((3−1)/2, (10−2)/4) = (1, 2); μ_p = 1.5; z = 0.25 + 1.5; a = 1 + 4 + 5.25 + 0.1
    out = dec(torch.tensor([[3.0, 10.0, 99.0]]), torch.tensor([[0.25]]))
    assert out.item() == pytest.approx(10.35, abs=1e-5)
    # a clipped input: s_n = (min(49.5, 5), 0) = (5, 0); μ_p = 5.5; a = 5 + 3·5.5 + 0.1 = 21.6
    assert dec(torch.tensor([[100.0, 2.0]]), torch.zeros(1, 1)).item() == pytest.approx(21.6, abs=1e-5)
    assert not any(p.requires_grad for p in dec.parameters())
    with pytest.raises(ValueError, match="not an omnigrasp motion prior"):
        torch.save({"format": "other"}, tmp_path / "bad.pt")
        latent_action_decoder(tmp_path / "bad.pt")


@pytest.fixture(scope="module")
def imitation_env():
    cfg = ProceduralMotionCfg(clip_count=2, duration_range=(1.0, 1.5), kind_weights=(1, 1, 0, 0, 0, 0, 0))
    return ImitationEnv(ImitationEnvCfg(num_envs=4), motion_lib=MotionLib(generate_procedural_motions(cfg)))


@pytest.fixture(scope="module")
def distilled(imitation_env, tmp_path_factory):
    """A 1-iteration PHC-X teacher and a 2-iteration PULSE-X distilled from its checkpoint."""
    root = tmp_path_factory.mktemp("prior")
    ppo = ImitationPPOCfg(num_steps_per_env=2, mlp_hidden_dims=(32,))
    _, teacher_dir = train_imitation(
        ImitationTrainCfg(env=imitation_env.cfg, ppo=ppo, max_iterations=1, run_dir=str(root / "imitate")),
        env=imitation_env,
    )
    cfg = DistillCfg(
        teacher=str(latest_checkpoint(teacher_dir)), env=imitation_env.cfg, pulse=TINY, num_steps_per_env=4,
        max_iterations=2, save_interval=1, run_dir=str(root / "distill"),
    )
    return cfg, train_distillation(cfg, env=imitation_env)


def test_distillation_writes_checkpoints_and_a_prior(distilled, imitation_env):
    cfg, result = distilled
    run = result.run_dir
    assert [r["iteration"] for r in result.records] == [0, 1]
    lines = (run / "distill.jsonl").read_text().splitlines()
    assert [json.loads(x)["iteration"] for x in lines] == [0, 1]
    rec = result.records[-1]
    assert rec["beta"] == pytest.approx(cfg.beta(1)) and math.isfinite(rec["action_mse"]) and rec["kl"] >= 0.0
    # the pre-clip gradient norm is logged as its mean and peak over the iteration's steps
    assert 0.0 < rec["grad_norm"] <= rec["grad_norm_max"] and math.isfinite(rec["grad_norm_max"])
    assert latest_checkpoint(run).name == "model_1.pt" and not list(run.glob("*.tmp"))
    model = load_pulsex(run / "model_1.pt")
    with torch.no_grad():
        actions = model.act(imitation_env.get_observations()["policy"])
    assert actions.shape == (4, 153) and torch.isfinite(actions).all()
    dec = latent_action_decoder(result.prior_path)
    assert (dec.latent_dim, dec.proprio_dim, dec.action_dim) == (8, 778, 153)
    assert dec.training_record["iterations"] == 2
    # resume continues the iteration count
    resumed = train_distillation(DistillCfg(**{**cfg.__dict__, "resume": "auto", "max_iterations": 1}), env=imitation_env)
    assert [r["iteration"] for r in resumed.records] == [2]
    assert latest_checkpoint(run).name == "model_2.pt"


def _manual_mlp(state: dict, x: torch.Tensor) -> torch.Tensor:
    n = len([k for k in state if k.endswith(".weight")])
    for i in range(n):
        x = F.linear(x, state[f"layers.{2 * i}.weight"], state[f"layers.{2 * i}.bias"])
        if i < n - 1:
            x = F.silu(x)
    return x


def test_prior_file_loads_on_its_own(distilled, imitation_env, tmp_path):
    _, result = distilled
    obs = imitation_env.get_observations()["policy"][:, :778].clone()
    z = torch.randn(4, 8, generator=torch.Generator().manual_seed(1))
    torch.save({"obs": obs, "z": z}, tmp_path / "inputs.pt")
    script = (
        "import json, sys, torch\n"
        "from omnigrasp.motion_prior import latent_action_decoder\n"
        "d = latent_action_decoder(sys.argv[1])\n"
        "x = torch.load(sys.argv[2], weights_only=True)\n"
        "out = d(x['obs'], x['z'])\n"
        "heavy = sorted(m for m in sys.modules if m.split('.')[0] in ('warp', 'newton', 'rsl_rl', 'mujoco_warp')\n"
        "               or m.startswith(('omnigrasp.rl', 'omnigrasp.sim', 'omnigrasp.motion.'))\n"
        "               or m in ('omnigrasp.motion_prior._distill', 'omnigrasp.motion_prior._imitation'))\n"
        "print(json.dumps({'heavy': heavy, 'out': out.tolist()}))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script, str(result.prior_path), str(tmp_path / "inputs.pt")],
        capture_output=True, text=True, timeout=120, check=True,
    )
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["heavy"] == []  # neither the simulator, rsl-rl nor the training code was imported
    fresh = torch.tensor(got["out"])
    assert torch.allclose(fresh, latent_action_decoder(result.prior_path)(obs, z), atol=1e-6)
    # the documented format is enough to run it by hand: plain tensors, no pickled classes
    data = torch.load(result.prior_path, weights_only=True)
    c = data["config"]
    s = ((obs - data["proprio_mean"]) / (data["proprio_std"] + c["norm_eps"])).clamp(-c["obs_clip"], c["obs_clip"])
    mu = _manual_mlp(data["prior"], s)[:, : c["latent_dim"]]
    manual = _manual_mlp(data["decoder"], torch.cat([s, z + mu], dim=-1))
    assert torch.allclose(fresh, manual, atol=1e-5)


def test_grasp_training_with_latent_actions(distilled, tmp_path):
    _, result = distilled
    decoder = latent_action_decoder(result.prior_path)
    env = GraspEnv(
        GraspEnvCfg(num_envs=4, log_interval=4, terminate_distance=1.0), objects=[box_asset()], action_decoder=decoder
    )
    assert env.num_actions == 8
    ppo = PPOCfg(num_steps_per_env=4, mlp_hidden_dims=(32, 32, 32), rnn_hidden_dim=16, save_interval=1)
    _, run_dir = train_grasp(TrainCfg(env=env.cfg, ppo=ppo, max_iterations=2, run_dir=str(tmp_path), action="latent",
                                          prior=str(result.prior_path)), env=env)
    ckpt = latest_checkpoint(run_dir)
    assert ckpt.name == "model_1.pt"
    policy = load_policy(ckpt, env)
    with torch.inference_mode():
        z = policy(env.get_observations())
        obs, rew, _, _ = env.step(z)
    assert z.shape == (4, 8) and torch.isfinite(obs["policy"]).all() and torch.isfinite(rew).all()
    # the latent action went through the decoder into PD targets
    with torch.inference_mode():
        z = torch.zeros(4, 8)
        expected = env.action_map(decoder(env.get_observations()["policy"], z))
        env.step(z)
    assert torch.allclose(env.scene.pd_targets, expected, atol=1e-6)


def test_shipped_prior():
    path = default_prior_path()
    assert path.is_file() and path.stat().st_size <= 20 * 2**20
    dec = latent_action_decoder()  # None: the shipped prior
    assert (dec.latent_dim, dec.proprio_dim, dec.action_dim) == (48, 778, 153)
    rec = dec.training_record
    assert rec["label"].startswith("GPU prior") and rec["distillation"]["iterations"] > 0
    assert path.with_suffix(".md").is_file()
    assert json.loads(path.with_suffix(".json").read_text())["created"] == rec["created"]  # the record of this file
    out = dec(torch.zeros(2, 778), torch.zeros(2, 48))
    assert out.shape == (2, 153) and torch.isfinite(out).all()


def test_cli_registers_imitate_and_distill():
    from omnigrasp.cli import build_parser

    p = build_parser()
    a = p.parse_args(["train", "imitate", "--device", "cpu", "--envs", "4", "--small-net"])
    assert a.task == "imitate" and a.lr == 2e-5 and a.std == 0.05
    a = p.parse_args(["train", "distill", "--teacher", "x.pt", "--latent-dim", "16"])
    assert a.task == "distill" and a.latent_dim == 16 and a.hidden == "3096,2048,1024"


def test_cli_trains_imitation_then_distillation(imitation_env, tmp_path):
    from omnigrasp.cli import main

    motions = imitation_env.motion_lib.save(tmp_path / "motions.pt")
    common = ["--device", "cpu", "--envs", "2", "--max-iterations", "1", "--horizon", "2", "--small-net"]
    assert main(["train", "imitate", *common, "--motions", str(motions), "--run-dir", str(tmp_path / "im")]) == 0
    teacher = latest_checkpoint(tmp_path / "im")
    assert teacher.name == "model_0.pt"
    out = tmp_path / "mine.pt"
    assert main(["train", "distill", *common, "--teacher", str(teacher), "--run-dir", str(tmp_path / "di"),
                 "--out", str(out)]) == 0
    dec = latent_action_decoder(out)
    assert dec.latent_dim == 48 and dec.training_record["motions"] == str(motions)  # the teacher's data by default
