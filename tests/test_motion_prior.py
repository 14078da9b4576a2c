"""PULSE-X: KL and normaliser math by hand, DAgger distillation with checkpoints and resume, the self-contained
prior file (read in a fresh interpreter without the training code), latent actions in the grasp env, and the
shipped prior."""

import dataclasses
import hashlib
import json
import math
import subprocess
import sys

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from omnigrasp.motion import MotionLib, ProceduralMotionCfg, generate_procedural_motions
from omnigrasp.motion_prior import (
    PRIOR_FORMAT,
    PRIOR_VERSION,
    STATE_FILE_LIMIT,
    LatentActionDecoder,
    PulseX,
    PulseXCfg,
    RunningNorm,
    action_fit,
    checkpoint_action_decoder,
    default_prior_path,
    gaussian_kl,
    latent_action_decoder,
    module_state_bytes,
)
from omnigrasp.motion_prior.training import (
    DistillCfg,
    ImitationPPOCfg,
    ImitationTrainCfg,
    bounded_pulsex_cfg,
    check_distillation_state,
    dagger_memory_iterations,
    distillation_state_bytes,
    load_pulsex,
    train_distillation,
    train_imitation,
)
from omnigrasp.objects import box_asset
from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg, TrainCfg, check_prior_of_checkpoint, train_grasp
from omnigrasp.rl.imitation import ImitationEnv, ImitationEnvCfg
from omnigrasp.rl.ppo import PPOCfg, latest_checkpoint, load_policy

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


class _ScaleMap:
    """A PD action map by hand: target = scale·a, no limits."""

    def __init__(self, scale):
        self.scale = torch.tensor(scale)

    def __call__(self, a):
        return a * self.scale


def test_latent_authority_by_hand():
    # proprio 1, latent 2, actions 2, linear: a = s + W z with W = [[3, 0], [0, 2]] (the prior adds a constant
    # 0.7 to z, which a linear decoder turns into a constant: it cancels in every difference)
    data = {
        "format": PRIOR_FORMAT, "version": PRIOR_VERSION,
        "config": {"proprio_dim": 1, "action_dim": 2, "latent_dim": 2, "prior_hidden_dims": [],
                   "decoder_hidden_dims": [], "activation": "silu", "obs_clip": 5.0, "norm_eps": 0.0},
        "proprio_mean": torch.zeros(1), "proprio_std": torch.ones(1),
        "prior": {"layers.0.weight": torch.zeros(4, 1), "layers.0.bias": torch.tensor([0.7, 0.7, 0.0, 0.0])},
        "decoder": {"layers.0.weight": torch.tensor([[1.0, 3.0, 0.0], [1.0, 0.0, 2.0]]), "layers.0.bias": torch.zeros(2)},
    }
    dec = LatentActionDecoder(data)
    states = torch.linspace(-1.0, 1.0, 8)[:, None]
    a = dec.latent_authority(states, _ScaleMap([0.5, 3.0]), sigma=0.5, generator=torch.Generator().manual_seed(3))
    # ∂a/∂z = W: top singular value 3; for the targets diag(0.5, 3)·W = diag(1.5, 6): 6 rad per unit z
    assert a["jacobian_top_sv"] == pytest.approx(3.0) and a["jacobian_top_sv_rad"] == pytest.approx(6.0)
    assert a["jacobian_top_sv_rad_max"] == pytest.approx(6.0) and a["states"] == 8
    # the step: z = 0.5·ε with the same draws, Δtarget = (1.5 z₀, 6 z₁)
    z = 0.5 * torch.randn(8, 2, generator=torch.Generator().manual_seed(3))
    step = torch.stack([1.5 * z[:, 0], 6.0 * z[:, 1]], dim=-1)
    assert a["pd_step_rad"] == pytest.approx(float(step.abs().mean()), rel=1e-5)
    assert a["pd_step_rms_rad"] == pytest.approx(float(step.square().mean().sqrt()), rel=1e-5)


def test_prior_sample_draws_from_the_prior_sigma():
    # prior output (μ, log σ) = (0.7, 0.7, log 0.5, log 2) at every state; log σ is clamped to the file's bounds
    data = {
        "format": PRIOR_FORMAT, "version": PRIOR_VERSION,
        "config": {"proprio_dim": 1, "action_dim": 2, "latent_dim": 2, "prior_hidden_dims": [],
                   "decoder_hidden_dims": [], "activation": "silu", "obs_clip": 5.0, "norm_eps": 0.0,
                   "log_std_max": 0.0},
        "proprio_mean": torch.zeros(1), "proprio_std": torch.ones(1),
        "prior": {"layers.0.weight": torch.zeros(4, 1),
                  "layers.0.bias": torch.tensor([0.7, 0.7, math.log(0.5), math.log(2.0)])},
        "decoder": {"layers.0.weight": torch.zeros(2, 3), "layers.0.bias": torch.zeros(2)},
    }
    dec = LatentActionDecoder(data)
    obs = torch.zeros(5, 4)  # the policy observation: proprio first, then anything
    z = dec.prior_sample(obs, temperature=2.0, generator=torch.Generator().manual_seed(1))
    eps = torch.randn(5, 2, generator=torch.Generator().manual_seed(1))
    # σ = (0.5, min(2, e⁰) = 1), no μ (the decoder adds it), times the temperature
    assert torch.allclose(z, 2.0 * eps * torch.tensor([0.5, 1.0]))
    assert torch.equal(dec.prior_sample(obs, temperature=0.0), torch.zeros(5, 2))


def test_prior_latent_reports_the_shipped_prior_authority(tmp_path, capsys):
    from benchmarks.prior_latent import main as prior_latent

    out = prior_latent(["--clips", "2", "--envs", "2", "--states", "4", "--out", str(tmp_path / "a.json")])
    a = out["authority"]
    assert out["prior"] == str(default_prior_path()) and a["states"] == 4
    # the shipped prior's small gain (0.0064 rad per step, 0.084 per unit z on 64 states): positive, far below 0.05
    assert 0.0 < a["pd_step_rad"] < a["pd_step_rms_rad"] < 0.05
    assert 0.0 < a["jacobian_top_sv"] < a["jacobian_top_sv_rad"] <= a["jacobian_top_sv_rad_max"] < 1.0
    assert json.loads((tmp_path / "a.json").read_text())["authority"] == a
    assert "a latent step of σ 0.36 moves the PD targets by" in capsys.readouterr().out


@pytest.fixture(scope="module")
def imitation_env():
    cfg = ProceduralMotionCfg(clip_count=2, duration_range=(1.0, 1.5), kind_weights=(1, 1, 0, 0, 0, 0, 0, 0, 0))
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
    lines = [json.loads(x) for x in (run / "curves.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in lines] == [0, 1]
    assert [r["samples"] for r in lines] == [16, 32]  # 4 worlds × 4 steps per iteration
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
    # resume continues the iteration count and the totals
    resumed = train_distillation(DistillCfg(**{**cfg.__dict__, "resume": "auto", "max_iterations": 1}), env=imitation_env)
    assert [r["iteration"] for r in resumed.records] == [2]
    assert resumed.records[0]["samples"] == 48 and resumed.records[0]["wall_s"] >= lines[-1]["wall_s"]
    assert latest_checkpoint(run).name == "model_2.pt"


def test_distillation_resumes_from_its_compact_state(distilled, imitation_env, tmp_path):
    cfg, _ = distilled
    state = tmp_path / "state.pt"
    first = DistillCfg(**{**cfg.__dict__, "run_dir": str(tmp_path / "a"), "resume": None, "max_iterations": 2,
                          "save_interval": 1, "compact_checkpoint": str(state), "keep_checkpoints": 1})
    a = train_distillation(first, env=imitation_env)
    assert [p.name for p in a.run_dir.glob("model_*.pt")] == ["model_1.pt"]
    data = torch.load(state, weights_only=True)  # plain tensors: loads without pickled classes
    moments = [v for s in data["optimizer"]["state"].values() for v in s.values() if v.numel() > 1]
    assert moments and all(v.dtype == torch.bfloat16 for v in moments)
    assert data["iter"] == 1 and data["progress"]["samples"] == 32 and len(data["teacher_sha256"]) == 64
    assert state.stat().st_size <= distillation_state_bytes(cfg.pulse)
    # the next piece, in a fresh folder: the iteration count, the β schedule and the totals go on
    b = train_distillation(DistillCfg(**{**first.__dict__, "run_dir": str(tmp_path / "b"), "resume": str(state),
                                         "max_iterations": 1}), env=imitation_env)
    rec = b.records[0]
    assert rec["iteration"] == 2 and rec["beta"] == pytest.approx(cfg.beta(2)) and rec["samples"] == 48
    assert rec["wall_s"] > a.records[-1]["wall_s"]
    assert torch.load(state, weights_only=True)["iter"] == 2
    # networks of another size are refused by name
    other = DistillCfg(**{**first.__dict__, "run_dir": str(tmp_path / "c"), "resume": str(state),
                          "pulse": PulseXCfg(latent_dim=8, encoder_hidden_dims=(16,), prior_hidden_dims=(32,),
                                             decoder_hidden_dims=(32, 32))})
    with pytest.raises(ValueError, match=r"encoder_hidden_dims \(32,\), this run builds encoder_hidden_dims \(16,\)"):
        train_distillation(other, env=imitation_env)


def test_distillation_state_size():
    with pytest.raises(ValueError, match=r"281\.8 MiB, over the 16 MiB.*--encoder-hidden 384,256 --prior-hidden 256,256"):
        check_distillation_state(PulseXCfg(), "checkpoints/prior_distill/state.pt")
    assert 14 * 2**20 < distillation_state_bytes(bounded_pulsex_cfg()) <= STATE_FILE_LIMIT
    # the model's own count: the same parameters; its normalisers' std is derived, count is float64 (8 bytes)
    model = PulseX(778, 1248, 153, bounded_pulsex_cfg())
    assert module_state_bytes([model]) == distillation_state_bytes(bounded_pulsex_cfg())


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
        "               or m.startswith(('omnigrasp.rl', 'omnigrasp.sim', 'omnigrasp.motion.', 'omnigrasp.motion_prior.training')))\n"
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


def _grasp_checkpoint(path, cfg):
    torch.save({"actor_state_dict": {}, "iter": 0, "infos": {"omnigrasp": cfg}}, path)
    return path


def test_old_grasp_checkpoints_refuse_a_replaced_prior(tmp_path):
    shipped = default_prior_path()
    now = hashlib.sha256(shipped.read_bytes()).hexdigest()
    current = _grasp_checkpoint(tmp_path / "current.pt", {"action": "latent", "prior": None, "prior_fingerprint": now})
    assert checkpoint_action_decoder(current, "cpu").fingerprint == now  # trained through the shipped prior: accepted
    # a checkpoint trained through a prior shipped earlier (same path, other weights) is refused
    earlier = "0" * 64
    old = _grasp_checkpoint(tmp_path / "old.pt", {"action": "latent", "prior": None, "prior_fingerprint": earlier})
    with pytest.raises(ValueError, match=r"old\.pt was trained through the motion prior the shipped prior .*"
                                         r"pass the prior file it was trained with \(--prior FILE"):
        checkpoint_action_decoder(old, "cpu")
    with pytest.raises(ValueError, match=earlier[:12]):
        check_prior_of_checkpoint(old, latent_action_decoder(shipped))
    # a checkpoint that names its prior file is held to it the same way when the file is replaced
    mine = tmp_path / "mine.pt"
    mine.write_bytes(shipped.read_bytes())
    named = _grasp_checkpoint(tmp_path / "named.pt", {"action": "latent", "prior": str(mine), "prior_fingerprint": now})
    assert checkpoint_action_decoder(named, "cpu").fingerprint == now
    data = torch.load(mine, weights_only=True)
    data["decoder"]["layers.0.bias"] = data["decoder"]["layers.0.bias"] + 0.01
    torch.save(data, mine)
    with pytest.raises(ValueError, match=f"through the motion prior {mine}"):
        checkpoint_action_decoder(named, "cpu")
    # checkpoints written before fingerprints, and joint-action ones, are not checked
    decoder = latent_action_decoder(mine)
    check_prior_of_checkpoint(_grasp_checkpoint(tmp_path / "older.pt", {"action": "latent", "prior": None}), decoder)
    assert checkpoint_action_decoder(_grasp_checkpoint(tmp_path / "joint.pt", {"action": "joint"}), "cpu") is None


def test_cli_registers_imitate_and_distill():
    from omnigrasp.cli import build_parser

    p = build_parser()
    a = p.parse_args(["train", "imitate", "--device", "cpu", "--envs", "4", "--small-net"])
    assert a.task == "imitate" and a.lr == 2e-5 and a.std == 0.05
    a = p.parse_args(["train", "distill", "--teacher", "x.pt", "--latent-dim", "16"])
    assert a.task == "distill" and a.latent_dim == 16 and a.hidden is None  # None: the checkpoint's, or the paper's


def test_cli_resumes_an_imitation_run_with_its_own_critic_form(imitation_env, tmp_path):
    """A run trained with rsl-rl's raw, clipped value loss (before PHC's critic became the default) resumes as it was
    trained: the value normaliser is part of the critic's state, so the CLI takes the checkpoint's choice."""
    from omnigrasp.cli import main

    motions = imitation_env.motion_lib.save(tmp_path / "motions.pt")
    env_cfg = dataclasses.replace(imitation_env.cfg, motions=str(motions))
    old = ImitationPPOCfg(num_steps_per_env=2, mlp_hidden_dims=(256, 256, 128), value_normalization=False,
                          clip_value_loss=True)
    train_imitation(ImitationTrainCfg(env=env_cfg, ppo=old, max_iterations=1, run_dir=str(tmp_path / "old")))
    ckpt = latest_checkpoint(tmp_path / "old")
    assert main(["train", "imitate", "--device", "cpu", "--envs", "2", "--max-iterations", "1", "--horizon", "2",
                 "--resume", str(ckpt), "--run-dir", str(tmp_path / "on")]) == 0
    saved = torch.load(latest_checkpoint(tmp_path / "on"), weights_only=False)["infos"]["omnigrasp"]["ppo"]
    assert saved["value_normalization"] is False and saved["clip_value_loss"] is True


def test_cli_trains_imitation_then_distillation(imitation_env, tmp_path):
    from omnigrasp.cli import main

    motions = imitation_env.motion_lib.save(tmp_path / "motions.pt")
    common = ["--device", "cpu", "--envs", "2", "--max-iterations", "1", "--horizon", "2"]
    state = tmp_path / "imitate_state.pt"
    assert main(["train", "imitate", *common, "--small-net", "--motions", str(motions), "--run-dir",
                 str(tmp_path / "im"), "--minutes", "5", "--compact-checkpoint", str(state), "--logger", "jsonl"]) == 0
    teacher = latest_checkpoint(tmp_path / "im")
    assert teacher.name == "model_0.pt" and state.is_file()
    # the next piece: from the state alone, in a new folder; network and data are the checkpoint's
    assert main(["train", "imitate", *common, "--resume", str(state), "--run-dir", str(tmp_path / "im2"),
                 "--compact-checkpoint", str(state)]) == 0
    assert latest_checkpoint(tmp_path / "im2").name == "model_1.pt"
    assert torch.load(state, weights_only=False)["infos"]["omnigrasp"]["env"]["motions"] == str(motions)
    out = tmp_path / "mine.pt"
    dstate = tmp_path / "distill_state.pt"
    assert main(["train", "distill", *common, "--small-net", "--teacher", str(state), "--run-dir", str(tmp_path / "di"),
                 "--out", str(out), "--compact-checkpoint", str(dstate), "--minutes", "5"]) == 0
    dec = latent_action_decoder(out)
    assert dec.latent_dim == 48 and dec.training_record["motions"] == str(motions)  # the teacher's data by default
    assert main(["train", "distill", *common, "--teacher", str(state), "--resume", str(dstate), "--run-dir",
                 str(tmp_path / "di2"), "--compact-checkpoint", str(dstate),
                 "--out", str(tmp_path / "di2" / "prior.pt")]) == 0  # --out may name the file the run writes itself
    assert torch.load(dstate, weights_only=True)["iter"] == 1
    # the student's own imitation numbers, in the teacher's table
    assert main(["train", "distill", "--device", "cpu", "--evaluate", str(dstate), "--max-clips", "1", "--out",
                 str(tmp_path / "ev")]) == 0
    ev = json.loads((tmp_path / "ev" / "pulsex_eval.json").read_text())
    assert ev["overall"]["clips"] == 1 and 0.0 <= ev["overall"]["success"] <= 1.0
    assert ev["clips"] == imitation_env.motion_lib.names[:1]


def test_cli_evaluates_on_held_out_clips(tmp_path, capsys):
    from omnigrasp.cli import main

    run = tmp_path / "im"
    assert main(["train", "imitate", "--device", "cpu", "--envs", "1", "--max-iterations", "1", "--horizon", "2",
                 "--small-net", "--clips", "1", "--run-dir", str(run)]) == 0
    ckpt = latest_checkpoint(run)
    assert main(["train", "imitate", "--device", "cpu", "--evaluate", str(ckpt), "--split", "heldout"]) == 0
    ev = json.loads((run / "imitation_eval_heldout.json").read_text())
    assert ev["clips"][0].startswith("proc_1_")  # seed 1's clip: the checkpoint trained on seed 0's
    assert "heldout split: procedural seed 1 (1 clips)" in capsys.readouterr().out
    motions = tmp_path / "m.pt"
    MotionLib(generate_procedural_motions(ProceduralMotionCfg(clip_count=1, duration_range=(1.0, 1.2)))).save(motions)
    assert main(["train", "imitate", "--device", "cpu", "--evaluate", str(ckpt), "--split", "heldout", "--motions",
                 str(motions)]) == 2
    assert "--split heldout plays procedural clips of another seed" in capsys.readouterr().err


def test_cli_refuses_a_state_over_one_file_before_any_work(tmp_path, capsys, monkeypatch):
    from omnigrasp.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["train", "imitate", "--device", "cpu", "--envs", "1", "--compact-checkpoint", "s.pt"]) == 2
    err = capsys.readouterr().err
    assert "164.1 MiB, over the 16 MiB" in err and "--hidden 512,512,256 --critic-hidden 256,128" in err
    assert main(["train", "imitate", "--device", "cpu", "--envs", "1", "--hidden", "512,512,256", "--critic-hidden",
                 "256,128", "--resume", "gone.pt"]) == 2
    assert "--resume gone.pt: no such checkpoint" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_walk_stats_by_hand():
    from types import SimpleNamespace

    from benchmarks.prior_walk import walk_stats

    # 3 frames at 10 Hz, bodies root and head: the root walks 0.3 m along x in two steps, the head falls from 1.5 m
    # to 0.5 m relative to it (posture speed: head 0.5 m per frame, root 0, over two bodies)
    pos = np.zeros((3, 2, 3), dtype=np.float32)
    pos[:, 0, 0] = [0.0, 0.1, 0.3]
    pos[:, 1] = pos[:, 0]
    pos[:, 1, 2] = [1.5, 1.0, 0.5]
    stats = walk_stats(SimpleNamespace(body_pos=pos, fps=10.0, body_names=("Pelvis", "Head")))
    assert stats["frames"] == 3 and stats["seconds"] == 0.3
    assert stats["root_travel_m"] == pytest.approx(0.3) and stats["root_path_m"] == pytest.approx(0.3)
    assert stats["posture_speed_m_s"] == pytest.approx(0.25 * 10.0)
    assert stats["head_height_min_m"] == pytest.approx(0.5) and stats["fell"]
