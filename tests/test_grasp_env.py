"""The grasp env: observation layout and heading invariance, the rsl-rl contract, training and resume."""

import dataclasses
import math

import pytest
import torch
import warp as wp
import yaml
from host_sync import HostSyncDetector

from omnigrasp.objects import box_asset
from omnigrasp.rl import JointActionCfg, ObsLayout, PDActionMap, compute_policy_obs
from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg, TrainCfg, grasp_training_runner, train_grasp
from omnigrasp.rl.ppo import ClippedNormalization, PPOCfg, latest_checkpoint
from omnigrasp.rotations import normalize, quat_apply, quat_from_yaw, quat_mul


def test_layout_sizes():
    lay = ObsLayout()
    assert lay.proprio == 1 + 52 * 15 - 3 == 778  # ref impl self-obs size
    assert lay.contact == 90
    assert lay.future + lay.object == 15 * 20 + 39 == 339  # ref impl goal without the shape code
    assert lay.policy == 778 + 90 + 339 + 512


def _obs(body_q, body_qd, forces, ref, frame, bps):

    return compute_policy_obs(
        layout=ObsLayout(),
        body_q=wp.from_torch(body_q.contiguous(), dtype=wp.transform),
        body_qd=wp.from_torch(body_qd.contiguous(), dtype=wp.spatial_vector),
        object_body=52,
        finger_force=forces,
        ref_pos=ref[0].contiguous(),
        ref_rot=ref[1].contiguous(),
        ref_vel=ref[2].contiguous(),
        ref_ang_vel=ref[3].contiguous(),
        frame=frame,
        fingertips=wp.array([20, 23, 26, 29, 32, 39, 42, 45, 48, 51], dtype=wp.int32, device="cpu"),
        bps=bps,
        device="cpu",
    )


def test_observations_are_heading_invariant():
    g = torch.Generator().manual_seed(0)
    n, b, t = 2, 54, 60
    r = lambda *s: torch.randn(*s, generator=g)  # noqa: E731
    body_q = torch.cat([r(n, b, 3), normalize(r(n, b, 4))], dim=-1)
    body_qd = r(n, b, 6)
    forces = r(n, 30, 3) * 5
    ref = (r(n, t, 3), normalize(r(n, t, 4)), r(n, t, 3), r(n, t, 3))
    frame = torch.tensor([0, 7], dtype=torch.int32)
    bps = torch.rand(n, 512, generator=g)
    base = _obs(body_q, body_qd, forces, ref, frame, bps)

    # rotate the whole world by 1.1 rad about z and shift it in x and y
    yaw = quat_from_yaw(torch.tensor(1.1))
    shift = torch.tensor([0.7, -2.0, 0.0])

    def rot(v):
        return quat_apply(yaw.expand(*v.shape[:-1], 4), v)

    def rotq(q):
        return quat_mul(yaw.expand(*q.shape[:-1], 4), q)

    body_q2 = torch.cat([rot(body_q[..., :3]) + shift, rotq(body_q[..., 3:])], dim=-1)
    body_qd2 = torch.cat([rot(body_qd[..., :3]), rot(body_qd[..., 3:])], dim=-1)
    ref2 = (rot(ref[0]) + shift, rotq(ref[1]), rot(ref[2]), rot(ref[3]))
    moved = _obs(body_q2, body_qd2, rot(forces), ref2, frame, bps)
    assert torch.allclose(base, moved, atol=2e-5), (base - moved).abs().max()
    # and the observation does depend on the state (a non-rigid change moves it)
    body_q3 = body_q.clone()
    body_q3[:, 5, 0] += 0.1
    assert not torch.allclose(base, _obs(body_q3, body_qd, forces, ref, frame, bps), atol=1e-3)


def test_pd_action_map_ref_impl_scale():
    lim = torch.tensor([[-math.pi, math.pi]] * 3 + [[math.radians(-90), math.radians(20)]] * 3).numpy()
    m = PDActionMap(lim, "cpu")
    # body joint: scale min(1.2·π, π) = π; finger joint: 1.2·90° = 108° on all three hinges
    assert m.scale[0].item() == pytest.approx(math.pi)
    assert m.scale[3].item() == pytest.approx(math.radians(108), rel=1e-6)
    out = m(torch.ones(1, 6))
    assert out[0, 3].item() == pytest.approx(math.radians(20))  # clipped to the hinge's upper limit


@pytest.fixture(scope="module")
def env():
    objects = [box_asset(), box_asset((0.02, 0.05, 0.04), name="flat")]
    # a generous termination distance: the reference rises at 1.25-1.5 s, and no episode ends early here
    return GraspEnv(GraspEnvCfg(num_envs=4, log_interval=4, terminate_distance=1.0), objects=objects)


def test_env_contract(env):
    obs = env.get_observations()
    # delta joint actions (the default): the policy also observes its PD targets' offsets from the joint angles
    assert env.delta_actions and env.layout.policy == ObsLayout().policy + 153 == 1872
    assert obs["policy"].shape == (4, env.layout.policy)
    assert obs["critic"].shape[0] == 4 and obs["critic"].shape[1] > obs["policy"].shape[1]
    assert env.num_actions == 153 + 2  # a delta per DoF and one closure synergy per hand
    prev = obs["policy"]
    for _ in range(4):
        obs, rew, done, extras = env.step(torch.zeros(4, env.num_actions))
    assert obs["policy"].data_ptr() != prev.data_ptr()  # fresh tensors every step
    assert rew.shape == (4,) and done.dtype == torch.bool
    assert extras["time_outs"].shape == (4,)
    assert "/reward/approach" in extras["log"] and "/metrics/succ_grasp" in extras["log"]
    # the outliers a mean hides: the step's largest |reward| of any world, and its fastest body (none moves fast
    # in a humanoid standing under PD control)
    assert float(extras["log"]["/health/max_abs_reward"]) == pytest.approx(float(rew.abs().max()))
    assert 0.0 < float(extras["log"]["/health/max_body_speed"]) < 5.0
    assert torch.isfinite(obs["policy"]).all()
    # the runner may write random episode lengths: the buffer is updated in place
    buf = env.episode_length_buf
    env.episode_length_buf = torch.tensor([1, 2, 3, 4])
    assert env.episode_length_buf is buf and buf.tolist() == [1, 2, 3, 4]
    # world objects are queryable, and the table leaves at 1.5 s
    assert env.world_object.tolist() == [0, 0, 1, 1]
    env.episode_length_buf = torch.full((4,), 44)
    env.step(torch.zeros(4, env.num_actions))
    assert not env.table_present.any()
    env.step(torch.zeros(4, env.num_actions))  # the simulated table pose follows on the next physics step
    assert (env.scene.body_q[:, env.scene.table_body, 2] < -1.0).all()  # parked below the ground


def test_stagger_episodes_delays_each_world_by_its_own_steps(env):
    """A staggered world keeps its table (and its reference at frame 0) for its own delay longer: after a reset
    of all worlds, the tables leave at step 45 + delay, world by world, not in lockstep."""
    env.reset_worlds(torch.ones(4, dtype=torch.bool))
    env.episode_length_buf = torch.full((4,), 43)
    env.stagger_episodes(max_delay_steps=4)
    delay = 43 - env.episode_length_buf
    assert delay.min() >= 0 and delay.max() <= 3 and len(set(delay.tolist())) > 1
    present = []
    for _ in range(5):
        env.step(torch.zeros(4, env.num_actions))
        present.append(env.table_present.clone())
    leave_step = torch.stack(present).int().sum(dim=0) + 44  # the first step without the table, 1-based
    assert leave_step.tolist() == (45 + delay).tolist()
    # from a fresh reset the delay counts up from below 0: the reference stays at its first frame
    env.reset_worlds(torch.ones(4, dtype=torch.bool))
    env.stagger_episodes(max_delay_steps=4)
    obs, _, _, _ = env.step(torch.zeros(4, env.num_actions))
    assert (env._frame == torch.clamp(env.episode_length_buf, min=0)).all() and torch.isfinite(obs["critic"]).all()
    with pytest.raises(ValueError, match="max_delay_steps"):
        env.stagger_episodes(max_delay_steps=0)


def test_grasp_training_runner_staggers_the_episodes_unless_told_not_to(env):
    """train_grasp and the training benchmarks build their runner through one function: it delays each world's
    episode by its own steps before rsl-rl's runner takes the env, and leaves the episodes alone when told."""
    ppo = PPOCfg(num_steps_per_env=2, mlp_hidden_dims=(16, 16, 16), rnn_hidden_dim=8)
    env.reset_worlds(torch.ones(4, dtype=torch.bool))
    grasp_training_runner(env, ppo, stagger_episodes=False)
    assert env.episode_length_buf.tolist() == [0, 0, 0, 0]
    runner = grasp_training_runner(env, ppo)
    start = env.episode_length_buf.tolist()
    assert runner.env is env and all(-45 < s <= 0 for s in start) and len(set(start)) > 1


def test_reset_sets_the_pregrasp_slots_in_use(env):
    """The reward reads the hand slots of each world's pre-grasp from a buffer that reset_worlds sets."""
    env.pregrasp_used.zero_()
    env.reset_worlds(torch.tensor([True, False, False, False]))
    assert env.pregrasp_used.any(dim=1).all()  # every pre-grasp uses some hand slots
    assert torch.equal(env.pregrasp_used, env._pregrasp_used())


def test_host_sync_detector_catches_syncs_and_passes_device_work():
    x = torch.arange(6.0).reshape(2, 3)
    with HostSyncDetector(package="tests") as sync:
        x[:, 1] = 2.0  # a Python scalar travels as a kernel argument
        wp.to_torch(wp.zeros(3, dtype=float, device="cpu"))  # a zero-copy view
        torch.where(x > 1.0, x, torch.zeros_like(x)).sum(dim=0)
    assert not sync.hits, sync.report()
    with HostSyncDetector(package="tests") as sync:
        x.sum().item()
        x[x > 1.0]
        x[:, [0, 2]]
    ops = [op for op, _ in sync.hits]
    assert ops[0] == "aten._local_scalar_dense.default"
    assert "aten.index.Tensor" in ops and "aten.lift_fresh.default" in ops
    assert all("test_grasp_env.py" in where for _, where in sync.hits)


def test_env_steps_outside_inference_mode_after_a_rollout_inside_it(env):
    """rsl-rl collects its rollouts under torch.inference_mode; a log window written there (log_interval 4) must not
    leave the env with inference tensors that a later step outside it (evaluation, a user's loop) updates in place."""
    with torch.inference_mode():
        for _ in range(4):
            env.step(torch.zeros(4, env.num_actions))
    obs, _, _, extras = env.step(torch.zeros(4, env.num_actions))
    assert torch.isfinite(obs["policy"]).all() and "log" in extras


def test_env_step_has_no_host_sync(env):
    """Every step kind (plain, logging, table removal, episode end with resets, the power term) does device
    work only: on CUDA a read-back or an upload in env.step would stall the GPU pipeline every step."""
    reward = env.cfg.reward
    env.cfg.reward = dataclasses.replace(reward, power_coef=0.0005)
    env.step(torch.zeros(4, env.num_actions))
    try:
        with HostSyncDetector() as sync:
            for _ in range(4):  # log_interval 4: one step writes the metrics window
                env.step(torch.zeros(4, env.num_actions))
            env.episode_length_buf = torch.full((4,), 44)  # the table leaves at 1.5 s
            env.step(torch.zeros(4, env.num_actions))
            env.episode_length_buf = torch.full((4,), env.max_episode_length - 1)
            _, _, done, _ = env.step(torch.zeros(4, env.num_actions))
    finally:
        env.cfg.reward = reward
    assert done.all()  # the last step ended every episode and reset every world
    assert not sync.hits, sync.report()


def test_train_two_iterations_checkpoint_and_resume(tmp_path):
    """A GRU policy on absolute joint actions (1,719 observations, not a multiple of 8): trains and resumes."""
    env = GraspEnv(GraspEnvCfg(num_envs=4, log_interval=4, terminate_distance=1.0,
                               action=JointActionCfg(mode="absolute")), objects=[box_asset()])
    ppo = PPOCfg(num_steps_per_env=4, mlp_hidden_dims=(64, 64, 64), rnn_type="gru", rnn_hidden_dim=32, save_interval=1)
    cfg = TrainCfg(env=env.cfg, ppo=ppo, max_iterations=2, run_dir=str(tmp_path), action="joint")
    runner, run_dir = train_grasp(cfg, env=env)
    assert (run_dir / "config.yaml").is_file()
    assert latest_checkpoint(run_dir).name == "model_1.pt"
    assert not list(run_dir.glob("*.tmp"))  # checkpoints are renamed into place
    cfg.resume = "auto"
    runner, _ = train_grasp(cfg, env=env)
    assert runner.current_learning_iteration == 3  # continued 2, 3 after iterations 0, 1
    assert latest_checkpoint(run_dir).name == "model_3.pt"
    for model in (runner.alg.actor, runner.alg.critic):  # PPOCfg.obs_clip, kept through the resume's load
        assert isinstance(model.obs_normalizer, ClippedNormalization) and model.obs_normalizer.clip == 5.0
        assert model.obs_normalizer.count > 0
    assert any(p.name.startswith("events.out.tfevents") for p in run_dir.iterdir())  # TensorBoard logs
    assert runner.alg.actor.rnn.rnn.input_size == 1720  # the 1,719 policy observations widened to a multiple of 8
    assert yaml.safe_load((run_dir / "config.yaml").read_text())["ppo"]["rnn_input_align"] == 8


def test_train_grasp_refuses_an_env_of_another_action_space(tmp_path):
    """Checkpoints record TrainCfg.action; an env that acts otherwise would write checkpoints that load wrong."""
    env = GraspEnv(GraspEnvCfg(num_envs=1), objects=[box_asset()])  # no decoder: joint actions
    cfg = TrainCfg(env=env.cfg, ppo=PPOCfg(num_steps_per_env=2), max_iterations=1, run_dir=str(tmp_path), action="latent")
    assert TrainCfg().action == "joint"  # the default: delta joint actions (the shipped prior does not steer yet)
    with pytest.raises(ValueError, match=r"acts in joint space but TrainCfg\.action is 'latent'"):
        train_grasp(cfg, env=env)


def test_objects_without_synthesised_pregrasps_are_named_with_the_reason():
    """Never built and built-but-none-held are told apart, each with what to do."""
    from omnigrasp.grasps import geometric_pregrasps, pregrasp_cache_path, save_pregrasps
    from omnigrasp.sim import load_humanoid_spec

    spec = load_humanoid_spec()
    unbuilt, unheld = box_asset(name="never_built"), box_asset((0.05, 0.05, 0.05), name="none_held")
    grasps = geometric_pregrasps(unheld, spec)[:1]
    for g in grasps:
        g.meta["held"] = False
    save_pregrasps(pregrasp_cache_path(unheld, spec), unheld.name, grasps, {"validated": True})
    with pytest.warns(UserWarning) as seen:
        GraspEnv(GraspEnvCfg(num_envs=2), objects=[unbuilt, unheld])
    text = " ".join(str(w.message) for w in seen)
    assert "2 of 2 objects have no synthesised pre-grasp" in text
    assert "1 never synthesised (e.g. never_built): build them first" in text
    assert "1 with none that held its lift test (e.g. none_held)" in text
