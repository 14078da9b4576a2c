"""Watch a PHC-X imitator fail: play clips of one kind (or named clips) once each from their first frame, as the
imitation evaluation does, and record per step where the body is against its reference: the mean and the largest
body error (and which body), the pelvis's horizontal error, the pelvis and head heights, the pelvis's speed. Each
clip's summary says how it ended: fallen (the head sank below 60 % of its reference height), left behind or ahead
(the pelvis off its reference horizontally while the body still stands), or tracked to the end::

    python -m benchmarks.imitation_rollout --state checkpoints/prior_imitate/state.pt --kind walk --count 8 \\
        --png rollout.png --strip strip.png --json rollout.json

``--png`` plots the series of every clip played, ``--strip`` renders world 0's episode as a frame strip.
``--reference-targets`` plays the kinematic tracker instead of the policy (PD targets at the reference's hinge
angles): what the PD control alone makes of a clip, e.g. how far the body sags below the reference while it stands.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from benchmarks.prior_common import emit_report

SERIES = ("e_g_mm", "max_body_m", "pelvis_xy_m", "pelvis_z", "pelvis_z_ref", "head_z", "head_z_ref", "speed",
          "speed_ref")


def choose_clips(names: list[str], kinds: list[str], *, kind: str | None, clips: list[str] | None,
                 count: int) -> list[int]:
    """Indices of the clips to play: the named ones, or the first ``count`` of a kind (``MotionLib.kinds``)."""
    if clips:
        missing = [c for c in clips if c not in names]
        if missing:
            raise SystemExit(f"no clip named {missing[0]!r}; the data has e.g. {names[:3]}")
        return [names.index(c) for c in clips]
    if kind is not None and kind not in kinds:
        raise SystemExit(f"no clips of kind {kind!r}; the kinds are {', '.join(sorted(set(kinds)))}")
    ids = [i for i, k in enumerate(kinds) if kind is None or k == kind]
    return ids[:count]


def how_it_ended(row: dict) -> str:
    """A clip's end in words, from its last recorded step."""
    if row["success"]:
        return "tracked"
    if row["head_z"] < 0.6 * row["head_z_ref"]:
        return "fallen"
    if row["pelvis_xy_m"] > 0.3:
        return "left behind" if row["behind"] else "ahead or aside"
    return "drifted"


def roll_out(state: Path, ids: list[int], lib, *, device: str, strip: Path | None, reference_targets: bool = False,
             max_seconds: float | None = None):
    from omnigrasp.export import EpisodeRecorder
    from omnigrasp.motion_prior.training import load_imitation_policy
    from omnigrasp.rl.imitation import ImitationEnv
    from omnigrasp.rl.imitation.env import eval_imitation_env_cfg

    env = ImitationEnv(eval_imitation_env_cfg(num_envs=len(ids), device=device), motion_lib=lib)
    env.start_clips(torch.as_tensor(ids, device=env.device))
    policy = (lambda obs: env.reference_actions()) if reference_targets else load_imitation_policy(state, env)
    head = env.spec.body_names.index("Head")
    n = len(ids)
    live = torch.ones(n, dtype=torch.bool, device=env.device)
    series = {k: [] for k in SERIES}
    ended = {"success": torch.zeros(n, device=env.device), "frames": torch.zeros(n, device=env.device)}
    worst_body = torch.zeros(n, dtype=torch.long, device=env.device)
    behind = torch.zeros(n, dtype=torch.bool, device=env.device)
    recorder = EpisodeRecorder(env.scene, world=0) if strip else None
    if recorder is not None:
        recorder.record()
    prev = env.scene.body_pos[:, 0, :2].clone()
    prev_ref = env.reference_frame()["pos"][:, 0, :2].clone()
    seconds = float(lib.clip_duration[ids].max()) if max_seconds is None else max_seconds
    steps = int(np.ceil(seconds / env.dt)) + 2
    obs = env.get_observations()
    for _ in range(steps):
        ref_pos = env.reference_frame()["pos"].clone()  # the frame this step's goal aims at
        with torch.inference_mode():
            obs, _, done, _ = env.step(policy(obs))
        pos = env.scene.body_pos  # a world that ended this step is reset already: its step is not recorded
        keep = live & ~done
        err = (pos - ref_pos).norm(dim=-1)
        d_xy = pos[:, 0, :2] - ref_pos[:, 0, :2]
        ref_step = ref_pos[:, 0, :2] - prev_ref
        values = {
            "e_g_mm": 1000.0 * err.mean(dim=-1), "max_body_m": err.max(dim=-1).values,
            "pelvis_xy_m": d_xy.norm(dim=-1), "pelvis_z": pos[:, 0, 2], "pelvis_z_ref": ref_pos[:, 0, 2],
            "head_z": pos[:, head, 2], "head_z_ref": ref_pos[:, head, 2],
            "speed": (pos[:, 0, :2] - prev).norm(dim=-1) / env.dt, "speed_ref": ref_step.norm(dim=-1) / env.dt,
        }  # fmt: skip
        for k, v in values.items():
            series[k].append(torch.where(keep, v, float("nan")).cpu())
        worst_body = torch.where(keep, err.argmax(dim=-1), worst_body)
        # behind: the pelvis lags along the reference's direction of travel
        behind = torch.where(keep, (d_xy * ref_step).sum(dim=-1) < 0.0, behind)
        new = done & live
        ended["success"] = torch.where(new, env.last_episode["success"], ended["success"])
        ended["frames"] = torch.where(new, env.last_episode["frames"], ended["frames"])
        if recorder is not None and bool(keep[0]):
            recorder.record()
        live &= ~done
        prev, prev_ref = pos[:, 0, :2].clone(), ref_pos[:, 0, :2]
        if not bool(live.any()):
            break
    arrays = {k: torch.stack(v).numpy() for k, v in series.items()}  # [T, n]
    rows = []
    for w, clip in enumerate(ids):
        t = int(np.max(np.nonzero(~np.isnan(arrays["e_g_mm"][:, w]))[0]))  # the world's last recorded step
        row = {
            "clip": lib.names[clip], "success": bool(ended["success"][w] > 0.5), "frames": int(ended["frames"][w]),
            "clip_frames": round(float(lib.clip_duration[clip]) / env.dt),
            **{k: round(float(arrays[k][t, w]), 3) for k in SERIES},
            "farthest_body": env.spec.body_names[int(worst_body[w])], "behind": bool(behind[w]),
            "mean_speed_ref": round(float(np.nanmean(arrays["speed_ref"][:, w])), 3),
            "mean_speed": round(float(np.nanmean(arrays["speed"][1:, w])), 3),
            # how far the pelvis stays below its reference over the clip's first second
            "pelvis_below_ref_1s_mm": round(1000.0 * float(np.nanmean(
                (arrays["pelvis_z_ref"] - arrays["pelvis_z"])[: max(1, round(1.0 / env.dt)), w])), 1),
        }  # fmt: skip
        row["ended"] = how_it_ended(row)
        rows.append(row)
    recording = recorder.recording(meta={"clip": lib.names[ids[0]]}) if recorder is not None else None
    return rows, arrays, env.dt, recording


def body_camera(body_pos: np.ndarray):
    """One camera from the front-right that frames the humanoid's whole episode (the imitation scene parks its
    object far away, which the default framing would include)."""
    from omnigrasp.export import CameraCfg

    pts = body_pos.reshape(-1, 3)
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    radius = float(np.linalg.norm(pts - centre, axis=-1).max()) + 0.15
    az, el = np.radians(-60.0), np.radians(15.0)
    direction = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    eye = centre + 1.1 * radius / np.sin(np.radians(20.0)) * direction
    return CameraCfg(eye=tuple(map(float, eye)), target=tuple(map(float, centre)))


def plot(arrays: dict, rows: list[dict], dt: float, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(arrays["e_g_mm"].shape[0]) * dt
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    panels = [("e_g_mm", None, "mean body error [mm]"), ("pelvis_xy_m", None, "pelvis horizontal error [m]"),
              ("pelvis_z", "pelvis_z_ref", "pelvis height [m] (dashed: reference)"),
              ("speed", "speed_ref", "pelvis speed [m/s] (dashed: reference)")]
    for ax, (key, ref, title) in zip(axes.flat, panels):
        for w, row in enumerate(rows):
            line, = ax.plot(t, arrays[key][:, w], lw=1, label=f"{row['clip']}: {row['ended']}")
            if ref:
                ax.plot(t, arrays[ref][:, w], lw=0.8, ls="--", color=line.get_color())
        ax.set_title(title)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--state", type=Path, default=Path("checkpoints/prior_imitate/state.pt"),
                   help="a PHC-X checkpoint or compact state")
    p.add_argument("--kind", default=None, help="play clips of this kind (walk, step, pick_carry, ...)")
    p.add_argument("--clip", action="append", default=None, help="play this clip (by name; repeatable)")
    p.add_argument("--count", type=int, default=8, help="clips of --kind played, one world each")
    p.add_argument("--split", choices=["train", "heldout"], default="train")
    p.add_argument("--device", default="cpu")
    p.add_argument("--png", type=Path, default=None, help="plot of every clip's series")
    p.add_argument("--strip", type=Path, default=None, help="frame strip of world 0's episode")
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--reference-targets", action="store_true",
                   help="play PD targets at the reference's hinge angles instead of the policy (--state: the data)")
    args = p.parse_args(argv)
    if not args.state.is_file():
        raise SystemExit(f"{args.state}: no such checkpoint; train one with `omnigrasp train imitate`")

    import warp as wp

    wp.config.quiet = True
    from omnigrasp.motion_prior.training import heldout_motion_seed, read_imitation_checkpoint
    from omnigrasp.rl.imitation import load_motion_lib

    trained = read_imitation_checkpoint(args.state)[0].get("env", {})
    seed = trained.get("motion_seed", 0)
    seed = heldout_motion_seed(seed) if args.split == "heldout" else seed
    lib = load_motion_lib(trained.get("motions", "procedural"), device=args.device,
                          procedural_clips=trained.get("procedural_clips", 400), seed=seed)
    ids = choose_clips(lib.names, lib.kinds, kind=args.kind, clips=args.clip, count=args.count)
    t0 = time.perf_counter()
    rows, arrays, dt, recording = roll_out(args.state, ids, lib, device=args.device, strip=args.strip,
                                           reference_targets=args.reference_targets)
    ends = [r["ended"] for r in rows]
    report = {
        "state": str(args.state), "split": args.split, "device": args.device, "kind": args.kind,
        "actions": "reference targets" if args.reference_targets else "policy",
        "wall_s": round(time.perf_counter() - t0, 1),
        "ended": {e: ends.count(e) for e in sorted(set(ends))}, "clips": rows,
    }  # fmt: skip
    if args.png:
        report["png"] = str(plot(arrays, rows, dt, args.png))
    if args.strip and recording is not None:
        from omnigrasp.export import render_strip

        seconds = recording.frame_count / recording.fps
        times = tuple(round(seconds * k / 4, 2) for k in range(5))
        report["strip"] = str(render_strip(recording, args.strip, times_s=times, device=args.device,
                                           camera=body_camera(recording.body_pos)))
    emit_report(report, args.json)


if __name__ == "__main__":
    main()
