"""Two training ranks on CPU (gloo): after the updates both hold identical parameters."""

import os
import socket

import pytest
import torch
import torch.multiprocessing as mp


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _rank(rank: int, world: int, port: int, run_dir: str, out: str) -> None:
    os.environ.update(
        {"RANK": str(rank), "LOCAL_RANK": str(rank), "WORLD_SIZE": str(world),
         "MASTER_ADDR": "127.0.0.1", "MASTER_PORT": str(port)}
    )
    torch.set_num_threads(1)

    from omnigrasp.warp_setup import quiet_warp

    quiet_warp()
    from omnigrasp.objects import box_asset
    from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg, TrainCfg, train_grasp
    from omnigrasp.rl.ppo import PPOCfg

    env_cfg = GraspEnvCfg(num_envs=1, seed=rank, log_interval=2)
    ppo = PPOCfg(num_steps_per_env=2, mlp_hidden_dims=(16, 16, 16), rnn_hidden_dim=8, save_interval=100)
    cfg = TrainCfg(env=env_cfg, ppo=ppo, max_iterations=2, run_dir=run_dir, action="joint")
    runner, _ = train_grasp(cfg, env=GraspEnv(env_cfg, objects=[box_asset()]))
    params = {k: v.detach().clone() for k, v in runner.alg.actor.named_parameters()}
    params.update({f"critic.{k}": v.detach().clone() for k, v in runner.alg.critic.named_parameters()})
    params["distributed"] = torch.tensor(float(runner.is_distributed and runner.gpu_world_size == world))
    torch.save(params, os.path.join(out, f"rank{rank}.pt"))
    torch.distributed.destroy_process_group()


@pytest.mark.slow
def test_two_ranks_hold_identical_parameters(tmp_path):
    port = _free_port()
    mp.spawn(_rank, args=(2, port, str(tmp_path / "run"), str(tmp_path)), nprocs=2, join=True)
    a = torch.load(tmp_path / "rank0.pt")
    b = torch.load(tmp_path / "rank1.pt")
    assert a.keys() == b.keys() and len(a) > 1
    assert a["distributed"].item() == 1.0 and b["distributed"].item() == 1.0  # both ran as ranks of one group
    for k in a:
        assert torch.equal(a[k], b[k]), k
    # the ranks saw different worlds (seed + rank), so identical parameters come from averaged gradients
    assert (tmp_path / "run" / "model_1.pt").is_file()  # rank 0 wrote the checkpoint
