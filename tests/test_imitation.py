"""The PHC-X imitation env: reward and goal by hand, reference state initialisation, drift resets, clip ends,
PPO training with checkpoints and resume, and the evaluation over clips."""

import math

import pytest
import torch
import warp as wp

from omnigrasp.kernels.imitation import GOAL_VALUES_PER_BODY, compute_imitation_goal_kernel
from omnigrasp.motion import MotionLib, ProceduralMotionCfg, generate_procedural_motions
from omnigrasp.motion_prior import (
    ImitationEvalCfg,
    ImitationPPOCfg,
    ImitationTrainCfg,
    evaluate_imitation,
    load_imitation_policy,
    train_imitation,
)
from omnigrasp.rl.imitation_env import ImitationEnv, ImitationEnvCfg, ImitationRewardCfg, imitation_reward
from omnigrasp.rl.train import latest_checkpoint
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
    assert perfect.total.item() == pytest.approx(w.w_pos + w.w_rot + w.w_vel + w.w_ang_vel)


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
    cfg = ProceduralMotionCfg(clip_count=3, duration_range=(1.0, 1.5), kind_weights=(1, 1, 0, 0, 0, 0, 0))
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


def test_train_two_iterations_checkpoint_resume_and_reload(env, tmp_path):
    ppo = ImitationPPOCfg(num_steps_per_env=4, mlp_hidden_dims=(32, 32), save_interval=1)
    cfg = ImitationTrainCfg(env=env.cfg, ppo=ppo, max_iterations=2, run_dir=str(tmp_path), bc_iterations=1)
    assert ImitationPPOCfg().init_std == 0.05 and ImitationPPOCfg().learning_rate == 2e-5  # paper values
    assert ImitationPPOCfg().schedule == "fixed"  # constant, whatever the grasp policy's default
    _, run_dir = train_imitation(cfg, env=env)
    assert (run_dir / "config.yaml").is_file()
    assert latest_checkpoint(run_dir).name == "model_1.pt"
    assert not list(run_dir.glob("*.tmp"))
    policy = load_imitation_policy(run_dir / "model_1.pt", env)
    with torch.inference_mode():
        actions = policy(env.get_observations())
    assert actions.shape == (4, 153) and torch.isfinite(actions).all()
    cfg.resume = "auto"
    runner, _ = train_imitation(cfg, env=env)
    assert runner.current_learning_iteration == 3
    assert latest_checkpoint(run_dir).name == "model_3.pt"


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
