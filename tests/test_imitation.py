"""The PHC-X imitation env: reward and goal by hand, reference state initialisation, drift resets, clip ends,
PPO training with checkpoints and resume in pieces (compact state, curves over resumes), the bounded state's size,
and the evaluation over clips (PHC's frame-weighted errors)."""

import dataclasses
import json
import math

import numpy as np
import pytest
import torch
import warp as wp

from omnigrasp.kernels.imitation import GOAL_VALUES_PER_BODY, compute_imitation_goal_kernel
from omnigrasp.motion import MotionLib, ProceduralMotionCfg, generate_procedural_motions
from omnigrasp.motion_prior import STATE_FILE_LIMIT, compact_state_bytes, mlp_parameter_count, module_state_bytes
from omnigrasp.motion_prior.training import (
    IMITATION_CURVE_KEYS,
    ClipMiningCfg,
    ImitationEvalCfg,
    ImitationPPOCfg,
    ImitationTrainCfg,
    bounded_imitation_ppo_cfg,
    check_imitation_state,
    evaluate_imitation,
    export_imitation_policy,
    imitation_state_bytes,
    load_imitation_policy,
    remine_clips,
    summarize_imitation,
    train_imitation,
)
from omnigrasp.rl.grasp import HardNegativeMiner, MiningCfg
from omnigrasp.rl.imitation import (
    IMITATION_ERROR_NAMES,
    ImitationEnv,
    ImitationEnvCfg,
    ImitationRewardCfg,
    imitation_reward,
)
from omnigrasp.rl.ppo import Runner, checkpoint_progress, latest_checkpoint
from omnigrasp.rotations import quat_from_yaw


def test_reward_matches_hand_computation():
    # two bodies; sim = reference shifted by (0.1, 0, 0), turned 0.2 rad about z, velocities off by
    # (1, 1, 1) m/s and (0, 0, 3) rad/s
    ref_pos = torch.tensor([[[0.0, 0.0, 1.0], [0.2, 0.0, 1.0]]])
    ref_rot = torch.tensor([[[0.0, 0.0, 0.0, 1.0]] * 2])
    zeros = torch.zeros(1, 2, 3)
    r = imitation_reward(
        body_pos=ref_pos + torch.tensor([0.1, 0.0, 0.0]),
        body_rot=quat_from_yaw(torch.full((1, 2), 0.2)),
        body_vel=zeros + 1.0,
        body_ang_vel=zeros + torch.tensor([0.0, 0.0, 3.0]),
        ref_pos=ref_pos,
        ref_rot=ref_rot,
        ref_vel=zeros,
        ref_ang_vel=zeros,
    )
    # Δp² = mean over bodies and axes of squares = 0.01/3; Δθ² = 0.04; Δv² = 1; Δω² = 9/3 = 3
    expected = (
        0.5 * math.exp(-100 * 0.01 / 3) + 0.3 * math.exp(-10 * 0.04) + 0.1 * math.exp(-0.1 * 1) + 0.1 * math.exp(-0.1 * 3)
    )  # = 0.35827 + 0.20110 + 0.09048 + 0.07408 = 0.72393
    assert r.total.item() == pytest.approx(expected, abs=1e-5)
    assert r.total.item() == pytest.approx(0.72393, abs=1e-4)
    assert r.terms["rot"].item() == pytest.approx(0.3 * math.exp(-0.4), abs=1e-5)
    # perfect tracking gives the sum of the weights
    w = ImitationRewardCfg()
    perfect = imitation_reward(
        body_pos=ref_pos, body_rot=ref_rot, body_vel=zeros, body_ang_vel=zeros,
        ref_pos=ref_pos, ref_rot=ref_rot, ref_vel=zeros, ref_ang_vel=zeros,
    )
    assert perfect.total.item() == pytest.approx(sum(t.weight for t in w.terms.values()))
    assert sum(t.weight for t in w.terms.values()) == pytest.approx(1.0)  # 0.5 + 0.3 + 0.1 + 0.1


def test_goal_kernel_by_hand():
    nb = 52
    body_q = torch.zeros(1, nb + 2, 7)
    body_q[..., 6] = 1.0
    yaw = quat_from_yaw(torch.tensor(math.pi / 2))  # the humanoid faces +y
    body_q[0, :nb, 3:] = yaw
    body_q[0, 0, :3] = torch.tensor([1.0, 2.0, 0.9])
    body_q[0, 5, :3] = torch.tensor([1.0, 2.5, 0.9])
    body_qd = torch.zeros(1, nb + 2, 6)
    body_qd[0, 5, 3] = 1.0  # body 5 spins at 1 rad/s about x, its centre of mass at rest
    com = torch.zeros(nb, 3)
    com[5] = torch.tensor([0.0, 0.0, 0.1])  # centre of mass 0.1 m above the origin along the body's z (= world z)
    ref_pos = body_q[:, :nb, :3].clone()
    ref_pos[0, 5] += torch.tensor([1.0, 0.0, 0.0])  # the reference is 1 m further along world x
    ref_rot = body_q[:, :nb, 3:].clone()
    ref_rot[0, 0] = torch.tensor([0.0, 0.0, 1.0, 0.0])  # root reference: yaw π
    out = torch.zeros(1, GOAL_VALUES_PER_BODY * nb)
    wp.launch(
        compute_imitation_goal_kernel,
        dim=(1, nb),
        inputs=[
            wp.from_torch(body_q, dtype=wp.transform),
            wp.from_torch(body_qd, dtype=wp.spatial_vector),
            wp.from_torch(com, dtype=wp.vec3),
            wp.from_torch(ref_pos),
            wp.from_torch(ref_rot),
            wp.from_torch(torch.zeros(1, nb, 3)),
            wp.from_torch(torch.zeros(1, nb, 3)),
        ],
        outputs=[wp.from_torch(out)],
        device="cpu",
    )
    g = out[0]

    def at(block_start: int, width: int, body: int) -> torch.Tensor:
        return g[block_start * nb + width * body : block_start * nb + width * (body + 1)]

    # rotation difference of body 5 is the identity: 6D (x axis, z axis) = (1,0,0, 0,0,1)
    assert torch.allclose(at(0, 6, 5), torch.tensor([1.0, 0, 0, 0, 0, 1]), atol=1e-6)
    # root: q̂·q⁻¹ = yaw π·yaw(−π/2) = yaw π/2 → x axis to +y, z stays
    assert torch.allclose(at(0, 6, 0), torch.tensor([0.0, 1, 0, 0, 0, 1]), atol=1e-6)
    # Δp: world +x seen by a humanoid facing +y is its −y (heading frame: x forward, y left)
    assert torch.allclose(at(6, 3, 5), torch.tensor([0.0, -1.0, 0.0]), atol=1e-6)
    # origin velocity v_o = v_c − ω × r = −(1,0,0) × (0,0,0.1) = (0, 0.1, 0); Δv = −v_o = (0, −0.1, 0) world
    # → heading frame (rotate by −π/2): (−0.1, 0, 0)
    assert torch.allclose(at(9, 3, 5), torch.tensor([-0.1, 0.0, 0.0]), atol=1e-6)
    # Δω = −ω = (−1, 0, 0) world → heading frame (0, 1, 0)
    assert torch.allclose(at(12, 3, 5), torch.tensor([0.0, 1.0, 0.0]), atol=1e-6)
    # reference rotation of body 5 in the heading frame: yaw π/2 removed → identity
    assert torch.allclose(at(15, 6, 5), torch.tensor([1.0, 0, 0, 0, 0, 1]), atol=1e-6)
    # reference position relative to the root: world (1, 0.5, 0) → heading frame (0.5, −1, 0)
    assert torch.allclose(at(21, 3, 5), torch.tensor([0.5, -1.0, 0.0]), atol=1e-6)


@pytest.fixture(scope="module")
def motion_lib():
    cfg = ProceduralMotionCfg(clip_count=3, duration_range=(1.0, 1.5), kind_weights=(1, 1, 0, 0, 0, 0, 0, 0, 0))
    return MotionLib(generate_procedural_motions(cfg))


@pytest.fixture(scope="module")
def env(motion_lib):
    return ImitationEnv(ImitationEnvCfg(num_envs=4, log_interval=2), motion_lib=motion_lib)


def test_env_contract_and_reference_state_init(env, motion_lib):
    env.start_clips(torch.tensor([0, 1, 2, 0]))
    obs = env.get_observations()
    assert obs["policy"].shape == (4, 778 + 24 * 52) and env.num_obs == 2026
    assert torch.equal(obs["policy"], obs["critic"])
    assert env.num_actions == 153
    # reference state initialisation: the humanoid is exactly in the reference's first frame
    f = motion_lib.sample_frame(env.clip_ids, env.clip_start_time)
    assert (env.scene.body_pos - f.body_pos).norm(dim=-1).max() < 1e-4
    assert (env.body_origin_velocity() - f.body_vel).norm(dim=-1).max() < 0.02  # m/s (finite differences)
    prev = obs["policy"]
    for _ in range(2):
        obs, rew, done, extras = env.step(env.reference_actions())
    assert obs["policy"].data_ptr() != prev.data_ptr()  # fresh tensors every step
    assert rew.shape == (4,) and done.dtype == torch.bool and not done.any()
    assert (rew > 0.9).all()  # PD targets at the reference pose track it closely for a few steps
    assert extras["time_outs"].shape == (4,)
    assert "/reward/pos" in extras["log"] and "/imitation/success_rate" in extras["log"]
    buf = env.episode_length_buf
    assert buf.tolist() == [2, 2, 2, 2]
    env.episode_length_buf = torch.tensor([1, 2, 3, 4])
    assert env.episode_length_buf is buf and buf.tolist() == [1, 2, 3, 4]


def test_drifting_world_is_reset(env, motion_lib):
    env.start_clips(torch.tensor([0, 1, 2, 0]))
    scene = env.scene
    q = scene.joint_q_all.clone()
    q[1, 0] += 0.3  # world 1's humanoid, all bodies, 0.3 m off its reference
    mask = torch.tensor([False, True, False, False])
    scene.reset_worlds(mask, joint_q=q, joint_qd=scene.joint_qd_all.clone())
    _, _, done, extras = env.step(env.reference_actions())
    assert done.tolist() == [False, True, False, False]
    assert env.last_terminated.tolist() == [False, True, False, False]
    assert not extras["time_outs"].any()
    assert env.last_episode["success"][1] == 0.0 and torch.isnan(env.last_episode["success"][0])
    assert env.episode_length_buf.tolist() == [1, 0, 1, 1]
    # world 1 restarted on its new reference's frame
    f = motion_lib.sample_frame(env.clip_ids[1:2], env.clip_start_time[1:2])
    assert (scene.body_pos[1] - f.body_pos[0]).norm(dim=-1).max() < 1e-4


def test_clip_end_is_a_time_out(env, motion_lib):
    ids = torch.tensor([0, 1, 2, 0])
    times = motion_lib.clip_duration[ids] - env.dt  # one step before each clip's last frame
    times[3] = 0.0
    env.start_clips(ids, times)
    _, _, done, extras = env.step(env.reference_actions())
    assert done.tolist() == [True, True, True, False]
    assert extras["time_outs"].tolist() == [True, True, True, False]
    assert env.last_episode["success"][:3].tolist() == [1.0, 1.0, 1.0]
    assert env.last_episode["frames"][:3].tolist() == [1.0, 1.0, 1.0]


def _curve(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_train_two_iterations_checkpoint_resume_and_reload(env, tmp_path):
    ppo = ImitationPPOCfg(num_steps_per_env=4, mlp_hidden_dims=(32, 32), save_interval=1)
    state = tmp_path / "state.pt"
    cfg = ImitationTrainCfg(env=env.cfg, ppo=ppo, max_iterations=2, run_dir=str(tmp_path / "a"), bc_iterations=1,
                            compact_checkpoint=str(state), keep_checkpoints=1)
    assert ImitationPPOCfg().init_std == 0.05 and ImitationPPOCfg().learning_rate == 2e-5  # paper values
    assert ImitationPPOCfg().schedule == "fixed"  # constant, whatever the grasp policy's default
    # PHC's critic: normalised value targets, unclipped value loss (rsl-rl's clip moves a value 0.2 per update)
    assert ImitationPPOCfg().value_normalization and not ImitationPPOCfg().clip_value_loss
    assert ppo.runner_dict(4)["algorithm"]["use_clipped_value_loss"] is False
    runner, run_dir = train_imitation(cfg, env=env)
    assert (run_dir / "config.yaml").is_file()
    assert [p.name for p in run_dir.glob("model_*.pt")] == ["model_1.pt"]  # keep_checkpoints=1
    assert not list(run_dir.glob("*.tmp"))
    policy = load_imitation_policy(run_dir / "model_1.pt", env)
    with torch.inference_mode():
        actions = policy(env.get_observations())
    assert actions.shape == (4, 153) and torch.isfinite(actions).all()
    # the curve: one warm-start record, then one per PPO iteration with the imitation extras; 4 worlds × 4 steps each
    first = _curve(run_dir / "curves.jsonl")
    assert [(r.get("phase"), r["iteration"]) for r in first] == [("bc", 0), (None, 0), (None, 1)]
    assert [r["samples"] for r in first] == [16, 32, 48]
    assert all(key in first[-1] for key in IMITATION_CURVE_KEYS) and first[-1]["/reward/total"] > 0.0
    assert first[-1]["wall_s"] >= first[0]["wall_s"] > 0.0
    # the compact state: the whole training state with bf16 Adam moments, within the size computed up front
    data = torch.load(state, weights_only=False)
    moments = [v for s in data["optimizer_state_dict"]["state"].values() for k, v in s.items() if v.numel() > 1]
    assert moments and all(v.dtype == torch.bfloat16 for v in moments)
    assert data["iter"] == 1 and data["infos"]["progress"]["samples"] == 48
    assert state.stat().st_size <= imitation_state_bytes(ppo)
    # a later piece resumes from it in a fresh folder (another machine): the count and the totals go on
    cfg2 = ImitationTrainCfg(env=env.cfg, ppo=ppo, max_iterations=2, run_dir=str(tmp_path / "b"), bc_iterations=1,
                             resume=str(state), compact_checkpoint=str(state))
    runner, run_dir2 = train_imitation(cfg2, env=env)
    assert runner.current_learning_iteration == 3
    assert runner.alg.value_normalizer is not None and runner.alg.value_normalizer.count > 0  # statistics resumed
    second = _curve(run_dir2 / "curves.jsonl")
    assert [r["iteration"] for r in second] == [2, 3]  # no warm start on a resume
    assert [r["samples"] for r in second] == [64, 80] and second[0]["wall_s"] > first[-1]["wall_s"]
    assert torch.load(state, weights_only=False)["iter"] == 3
    # resume "auto" from the first folder, as before
    cfg.resume, cfg.compact_checkpoint = "auto", None
    runner, _ = train_imitation(cfg, env=env)
    assert runner.current_learning_iteration == 3
    assert latest_checkpoint(run_dir).name == "model_3.pt"
    # another network is refused by name, with the sizes that load
    other = ImitationTrainCfg(env=env.cfg, ppo=ImitationPPOCfg(num_steps_per_env=4, mlp_hidden_dims=(64,)),
                              max_iterations=1, run_dir=str(tmp_path / "c"), resume=str(state))
    with pytest.raises(ValueError, match=r"actor \[32, 32\] and critic \[32, 32\].*--hidden 32,32 --critic-hidden 32,32"):
        train_imitation(other, env=env)
    # the policy alone (a distillation's teacher): the same actions as the state, no critic or optimizer, not resumable
    alone = export_imitation_policy(state, tmp_path / "policy.pt")
    assert set(torch.load(alone, weights_only=False)) == {"actor_state_dict", "iter", "infos"}
    assert alone.stat().st_size < 0.5 * state.stat().st_size
    obs = env.get_observations()
    with torch.inference_mode():
        want = load_imitation_policy(state, env)(obs)
        got = load_imitation_policy(alone, env)(obs)
    torch.testing.assert_close(got, want, rtol=0, atol=0)
    again = ImitationTrainCfg(env=env.cfg, ppo=ppo, max_iterations=1, run_dir=str(tmp_path / "d"), resume=str(alone))
    with pytest.raises(ValueError, match=r"policy alone.*resume from the state it was exported from"):
        train_imitation(again, env=env)


def test_clip_mining_counts_drifts_and_reweights_the_starts(env, motion_lib):
    env.take_clip_counts()
    env.start_clips(torch.tensor([0, 1, 2, 0]))
    q = env.scene.joint_q_all.clone()
    q[1, 0] += 0.3  # world 1 (clip 1) drifts off: a failure
    env.scene.reset_worlds(torch.tensor([False, True, False, False]), joint_q=q, joint_qd=env.scene.joint_qd_all.clone())
    env.step(env.reference_actions())
    ids = torch.tensor([0, 1, 2, 0])
    env.start_clips(ids, motion_lib.clip_duration[ids] - env.dt)  # every clip ends after one step: no failures
    env.step(env.reference_actions())
    failures, episodes = env.take_clip_counts()
    assert failures.tolist() == [0.0, 1.0, 0.0] and episodes.tolist() == [2.0, 2.0, 1.0]
    assert env.clip_episodes.sum() == 0 and env.clip_failures.sum() == 0  # taken
    # re-weighting: clip 1 failed 1 of 2 episodes, the others none; half the draws by rate, half by duration
    miner = HardNegativeMiner(3, MiningCfg(memory=1.0))
    env.clip_failures.copy_(failures)
    env.clip_episodes.copy_(episodes)
    record = remine_clips(env, miner, share=0.5)
    by_duration = motion_lib.clip_duration / motion_lib.clip_duration.sum()
    assert torch.allclose(env.clip_probabilities, 0.5 * torch.tensor([0.0, 1.0, 0.0]) + 0.5 * by_duration)
    assert record["episodes"] == 5 and record["failure_rate"] == 0.2
    assert record["most_drawn"][0]["clip"] == motion_lib.names[1]
    assert set(record["failure_rate_by_kind"]) <= {"stand", "reach"}
    draws = torch.stack([env.sample_starts()[0] for _ in range(200)])
    assert abs((draws == 1).float().mean().item() - env.clip_probabilities[1].item()) < 0.05
    env.set_clip_probabilities(None)
    assert torch.allclose(env.clip_probabilities, by_duration)
    with pytest.raises(ValueError, match="3 finite values"):
        env.set_clip_probabilities(torch.tensor([1.0, float("nan"), 0.0]))
    with pytest.raises(ValueError, match="share"):
        ClipMiningCfg(share=1.5)


def test_clip_mining_state_travels_with_the_checkpoint(env, tmp_path):
    ppo = ImitationPPOCfg(num_steps_per_env=2, mlp_hidden_dims=(16,), save_interval=1)
    mining = ClipMiningCfg(interval=1, share=1.0)
    cfg = ImitationTrainCfg(env=env.cfg, ppo=ppo, max_iterations=2, run_dir=str(tmp_path / "a"), clip_mining=mining,
                            chunk_iterations=1)
    train_imitation(cfg, env=env)
    records = [json.loads(line) for line in (tmp_path / "a" / "mining.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in records] == [0, 1]
    mined = checkpoint_progress(latest_checkpoint(tmp_path / "a"))["mining"]
    assert len(mined["failures"]) == 3 and len(mined["episodes"]) == 3
    # a resume draws its first starts from the checkpoint's counts: give them by hand (clip 2 alone fails)
    checkpoint = latest_checkpoint(tmp_path / "a")
    data = torch.load(checkpoint, weights_only=False)
    data["infos"]["progress"]["mining"] = {"failures": [0.0, 0.0, 4.0], "episodes": [4.0, 4.0, 4.0]}
    torch.save(data, checkpoint)
    env.set_clip_probabilities(None)
    resumed = ImitationTrainCfg(env=env.cfg, ppo=ppo, max_iterations=1, run_dir=str(tmp_path / "b"), resume=str(checkpoint),
                                clip_mining=dataclasses.replace(mining, interval=5))
    train_imitation(resumed, env=env)
    assert env.clip_probabilities.tolist() == [0.0, 0.0, 1.0]
    env.set_clip_probabilities(None)


def test_a_piece_stops_at_its_minutes(env, tmp_path):
    ppo = ImitationPPOCfg(num_steps_per_env=2, mlp_hidden_dims=(16,), save_interval=100)
    cfg = ImitationTrainCfg(env=env.cfg, ppo=ppo, max_iterations=50, run_dir=str(tmp_path), max_minutes=1e-6,
                            chunk_iterations=1)
    runner, run_dir = train_imitation(cfg, env=env)
    assert runner.current_learning_iteration == 0  # one chunk of one iteration, then the clock said stop
    assert latest_checkpoint(run_dir).name == "model_0.pt"


def test_bounded_state_size():
    # (3+1)·4 + (4+1)·2 = 26 weights and biases; 8 bytes each, 4 per buffer value, 64 KiB of overhead
    assert mlp_parameter_count(3, (4,), 2) == 26
    assert compact_state_bytes(26, 5) == 26 * 8 + 5 * 4 + 65536
    # the paper's PHC-X (21.5 M parameters) cannot be one state file; the resumable pieces' network is
    paper = ImitationPPOCfg()
    assert imitation_state_bytes(paper) > 10 * STATE_FILE_LIMIT
    with pytest.raises(ValueError, match=r"164\.1 MiB, over the 16 MiB.*--hidden 512,512,256 --critic-hidden 256,128"):
        check_imitation_state(paper, "checkpoints/prior_imitate/state.pt")
    bounded = bounded_imitation_ppo_cfg()
    assert 15 * 2**20 < imitation_state_bytes(bounded) <= STATE_FILE_LIMIT
    check_imitation_state(bounded, "state.pt")


def test_state_size_counts_the_built_networks(env):
    ppo = ImitationPPOCfg(mlp_hidden_dims=(24, 8), critic_hidden_dims=(16,))
    runner = Runner(env, ppo.runner_dict(env.num_envs), log_dir=None)
    # the same networks, normalisers and σ; the modules count the fixed σ (153 values, never trained) as a
    # parameter with Adam moments, the estimate as the plain fp32 values the file holds
    assert module_state_bytes([runner.alg.actor, runner.alg.critic]) - imitation_state_bytes(ppo) == 4 * 153


def test_evaluation_over_clips(motion_lib):
    # the kinematic tracker (PD targets at the reference's next pose) follows a 1 s reaching clip
    result = evaluate_imitation(
        lambda e: (lambda obs: e.reference_actions()), motion_lib, ImitationEvalCfg(max_clips=1), progress=False
    )
    o = result["overall"]
    assert result["clips"] == motion_lib.names[:1] and o["clips"] == 1
    assert o["success"] == 1.0
    frames = motion_lib.clip_frames[0].item() - 1  # steps from the first to the last frame
    assert result["per_clip"]["frames"] == [float(frames)]
    assert 0.0 < o["e_g_mpjpe"] < 60.0 and 0.0 < o["e_mpjpe"] < 60.0  # mm
    assert 0.0 < o["e_vel"] < 10.0 and 0.0 < o["e_acc"] < 10.0
    # every error is a mean over the clip's frames; E_acc needs two earlier frames, so it has one fewer
    assert result["per_clip"]["e_mpjpe_frames"] == [float(frames)]
    assert result["per_clip"]["e_acc_frames"] == [float(frames - 1)]


def test_errors_are_means_over_the_frames_of_successful_clips():
    nan = float("nan")
    values = {
        "success": np.array([1.0, 1.0, 0.0]),
        "frames": np.array([1.0, 3.0, 2.0]),
        **{k: np.array([10.0, 40.0, 100.0]) for k in IMITATION_ERROR_NAMES},
        **{f"{k}_frames": np.array([1.0, 3.0, 2.0]) for k in IMITATION_ERROR_NAMES},
    }
    values["e_acc"][0], values["e_acc_frames"][0] = nan, 0.0  # a one-frame clip has no acceleration
    o = summarize_imitation(values, ["a", "b", "c"])["overall"]
    assert o["success"] == pytest.approx(2 / 3)
    # PHC: the frames of the successful clips concatenated, one mean: (10·1 + 40·3) / 4 = 32.5 (a mean of clip
    # means would say 25)
    assert o["e_mpjpe"] == pytest.approx(32.5) and o["e_g_mpjpe"] == pytest.approx(32.5)
    # all clips: (10 + 120 + 200) / 6 = 55
    assert o["e_vel_all"] == pytest.approx(55.0)
    assert o["e_acc"] == pytest.approx(40.0)  # only clip b's three frames
    del values["e_vel_frames"]  # per-clip means alone: each clip weighs the same
    assert summarize_imitation(values, ["a", "b", "c"])["overall"]["e_vel"] == pytest.approx(25.0)


def test_oracle_groups_success_by_clip_kind():
    from benchmarks.imitation_oracle import by_kind, clip_kind

    assert clip_kind("proc_0_0003_pick_carry") == "pick_carry" and clip_kind("walk_01") == "walk_01"
    groups = by_kind(["proc_0_0000_walk", "proc_0_0001_walk", "proc_0_0002_stand"], [1.0, 0.0, 1.0])
    assert groups == {"stand": {"clips": 1, "success": 1.0}, "walk": {"clips": 2, "success": 0.5}}


def test_critic_fit_benchmark_reads_every_update_and_restores_it(env, tmp_path):
    from benchmarks.critic_fit import critic_fit_records
    from omnigrasp.rl.ppo.update import HostLightPPO

    before = HostLightPPO.update
    cfg = ImitationTrainCfg(env=env.cfg, ppo=ImitationPPOCfg(num_steps_per_env=4, mlp_hidden_dims=(32, 32)),
                            max_iterations=2, run_dir=str(tmp_path))
    with critic_fit_records([]) as records:
        train_imitation(cfg, env=env)
    assert HostLightPPO.update is before
    assert [r["iteration"] for r in records] == [0, 1]
    assert all(np.isfinite(r["explained_variance"]) and r["return_std"] >= 0.0 for r in records)
