"""Validation of pre-grasps in simulation: floating hands close on the object and lift it.

One Newton world per (object, grasp), all in one model on one device. Each world holds the object resting
on a ground plane (standing in for the table top: the canonical frame shifted up by ``rest_height``) and
both of the humanoid's hands, built from its table (the wrist box and 15 finger capsules per hand, the same
limits, PD gains and armature). Each wrist hangs from the world on a D6 joint (three slides, three hinges)
with stiff PD drives, its joint frame at the grasp's wrist pose; a hand the grasp does not use is parked a
metre away. Phases: ``settle`` at the pre-grasp, ``close`` (finger PD targets ramp to the predicted contact
angles; two-hand grasps move each palm to the surface), ``squeeze`` (on to the closing angles; palms push
``palm_push_m`` past the surface), ``lift`` (the wrists rise ``lift_m``), ``hold``. A grasp holds when the
object ends at least ``held_fraction`` of the lift above its start, drifted at most ``max_slip`` relative to
the wrists since the fingers closed and at most ``max_hold_slip`` during the hold (it is not sliding out).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import newton
import numpy as np
import torch
import warp as wp

from ..objects import ObjectAsset, hull_faces
from ..rotations import quat_apply_inverse
from ..sim import HumanoidSpec, capsule_frame, quiet_iteration_limits
from ._pregrasp import PreGrasp

_AXES = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
_PARK = {"L": (-1.0, 1.0, 1.0), "R": (-1.0, -1.0, 1.0)}
"""Where an unused hand's wrist waits, relative to the object [m]."""


@dataclass(kw_only=True)
class LiftTestCfg:
    """Settings of :func:`lift_test`."""

    dt: float = 1.0 / 120.0
    """Integrator step [s]: the paper's 1/60 s with 2 substeps, as the humanoid scene (the floating hands' drives
    below are tuned for this step)."""
    settle_s: float = 0.05
    """Time at the pre-grasp before closing [s]."""
    close_s: float = 0.35
    """Time the finger targets take to ramp from the pre-grasp to the predicted contact angles [s] (all
    touching fingers reach the surface together, so none pushes the object away alone)."""
    squeeze_s: float = 0.25
    """Time the finger targets then take to ramp on to the closing angles (contact plus squeeze) [s]."""
    squeeze_scale: float = 1.0
    """Scale of the grasp's squeeze (closing minus contact angles) the targets ramp to."""
    lift_s: float = 1.0
    """Time the wrists take to rise [s] (smoothstep: peak acceleration 6·lift_m/lift_s²; docs/pregrasps.md)."""
    hold_s: float = 0.4
    """Time held at the top [s]."""
    lift_m: float = 0.2
    """Rise of the wrists [m]."""
    held_fraction: float = 0.7
    """Share of the rise the object must follow to count as held."""
    max_slip: float = 0.05
    """Largest drift of the object relative to the wrists from closed to the end [m]."""
    max_hold_slip: float = 0.015
    """Largest drift relative to the wrists during the hold [m]: a grip still sliding out does not hold."""
    palm_push_m: float = 0.02
    """Two-hand grasps: how far past the surface each palm's target moves while closing [m] (with ``wrist_ke``
    5·10³ N/m up to 100 N per palm; part of it goes through the compliant fingers and thumb, which touch
    first)."""
    wrist_ke: float = 5.0e3
    """Stiffness of the wrist slides [N/m] (ω·dt ≈ 1 at ``dt`` on the 0.36 kg hand; docs/pregrasps.md)."""
    wrist_kd: float = 100.0
    """Damping of the wrist slides [N·s/m] (damping ratio ≈ 1.2 on the hand's mass)."""
    wrist_ke_rot: float = 300.0
    """Stiffness of the wrist hinges [N·m/rad]: the humanoid's own wrist kp, ω·dt ≈ 1 on the armature 0.02 plus
    the hand's own inertia about the wrist (under 0.002 kg·m²)."""
    wrist_kd_rot: float = 10.0
    """Damping of the wrist hinges [N·m·s/rad]."""
    iterations: int = 10
    """Constraint-solver iterations per step, at most (the whole-set figures' limit; docs/pregrasps.md)."""
    ls_iterations: int = 10
    """Line-search iterations per solver iteration."""
    cone: str = "elliptic"
    """Friction cone, "pyramidal" or "elliptic" (with ``impratio`` > 1 grips do not creep; docs/pregrasps.md)."""
    impratio: float = 10.0
    """Frictional-to-normal impedance ratio (stiffer friction than normal contact keeps grips from creeping)."""
    cuda_graph: bool = True
    """Capture the stepping in a CUDA graph on CUDA devices."""
    max_worlds: int = 4096
    """Most worlds in one model; larger tests run in batches of whole objects."""

    @property
    def steps(self) -> tuple[int, int, int, int]:
        """Integrator steps of the five phases (settle, close, squeeze, lift, hold)."""
        return tuple(
            max(2, round(t / self.dt)) for t in (self.settle_s, self.close_s, self.squeeze_s, self.lift_s, self.hold_s)
        )


@dataclass(kw_only=True)
class LiftResult:
    """Outcome of one (object, grasp) world."""

    object_index: int
    """Index into the objects passed to :func:`lift_test`."""
    grasp_index: int
    """Index into that object's grasp list."""
    held: bool
    """The object followed the lift and stayed in hand."""
    lift_m: float
    """Final height of the object above its start [m]."""
    slip_m: float
    """Drift of the object relative to the wrists since the fingers closed [m]."""
    hold_slip_m: float
    """Drift of the object relative to the wrists during the hold [m]."""
    finite: bool
    """The world stayed finite."""


def _add_hand(b: newton.ModelBuilder, spec: HumanoidSpec, side: str, cfg: LiftTestCfg) -> dict:
    """A floating hand: the wrist on a PD-driven D6 joint from the world, the 15 finger bodies as in the humanoid."""
    wrist = spec.body_index(f"{side}_Wrist")
    parents = spec.parent_indices()
    members = [wrist] + [i for i in range(spec.body_count) if i in spec.hand_bodies(side)]
    ids: dict[int, int] = {}
    joints = []
    shape_cfg_kw = {"mu": spec.friction, "collision_group": -1}  # hands never collide with each other
    lin = [
        newton.ModelBuilder.JointDofConfig(axis=a, target_ke=cfg.wrist_ke, target_kd=cfg.wrist_kd, armature=spec.armature,
                                           actuator_mode=newton.JointTargetMode.POSITION)
        for a in _AXES
    ]
    ang = [
        newton.ModelBuilder.JointDofConfig(axis=a, target_ke=cfg.wrist_ke_rot, target_kd=cfg.wrist_kd_rot,
                                           armature=spec.armature, actuator_mode=newton.JointTargetMode.POSITION)
        for a in _AXES
    ]
    rest = spec.rest_body_positions()
    for i in members:
        body = spec.bodies[i]
        bid = b.add_link(xform=wp.transform(wp.vec3(*(rest[i] - rest[wrist])), wp.quat_identity()), label=f"{side}/{body.name}")
        ids[i] = bid
        shape_cfg = newton.ModelBuilder.ShapeConfig(density=body.density, **shape_cfg_kw)
        g = body.geom
        if g.type == "capsule":
            centre, quat, half = capsule_frame(g)
            b.add_shape_capsule(bid, xform=wp.transform(wp.vec3(*centre), wp.quat(*quat)), radius=g.radius,
                                half_height=half, cfg=shape_cfg)
        else:
            b.add_shape_box(bid, xform=wp.transform(wp.vec3(*g.at), wp.quat_identity()), hx=g.half[0], hy=g.half[1],
                            hz=g.half[2], cfg=shape_cfg)
        if i == wrist:
            jid = b.add_joint_d6(-1, bid, linear_axes=lin, angular_axes=ang, parent_xform=wp.transform_identity(),
                                 child_xform=wp.transform_identity(), label=f"{side}/wrist")
        else:
            lim = body.range_rad
            axes = [
                newton.ModelBuilder.JointDofConfig(
                    axis=_AXES[k], limit_lower=float(lim[k, 0]), limit_upper=float(lim[k, 1]), target_ke=body.kp,
                    target_kd=body.kd, armature=spec.armature, actuator_mode=newton.JointTargetMode.POSITION,
                )
                for k in range(3)
            ]
            jid = b.add_joint_d6(ids[int(parents[i])], bid, angular_axes=axes,
                                 parent_xform=wp.transform(wp.vec3(*body.pos), wp.quat_identity()),
                                 child_xform=wp.transform_identity(), collision_filter_parent=False,
                                 label=f"{side}/{body.name}")
        joints.append(jid)
    b.add_articulation(joints, label=f"{side}/hand")
    return {"wrist_joint": joints[0], "wrist_body": ids[wrist], "finger_joints": joints[1:]}


def _world_builder(asset: ObjectAsset, spec: HumanoidSpec, cfg: LiftTestCfg) -> tuple[newton.ModelBuilder, dict]:
    b = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(b)
    b.rigid_gap = 0.0  # Newton's default gap makes MuJoCo generate many forceless contacts
    body = b.add_body(xform=wp.transform(wp.vec3(0.0, 0.0, asset.rest_height), wp.quat_identity()), label="object")
    shape_cfg = newton.ModelBuilder.ShapeConfig(density=asset.density, mu=asset.friction)
    for k, hull in enumerate(asset.hulls):
        mesh = newton.Mesh(np.asarray(hull, np.float32), hull_faces(hull), compute_inertia=True, is_solid=True)
        b.add_shape_convex_hull(body, mesh=mesh, cfg=shape_cfg, label=f"object/hull{k}")
    layout = {"object_body": body}
    for side in ("L", "R"):
        layout[side] = _add_hand(b, spec, side, cfg)
    return b, layout


def _contact_budget(max_hulls: int) -> tuple[int, int]:
    """Contacts and constraint rows per world: each hull on the ground (4 points), the 32 hand bodies on
    the object (up to 4 points each with multi-CCD, at most 2 per body on average) and on the ground."""
    ncon = 4 * max_hulls + 2 * 32 + 32
    # pyramidal cones: 4 rows per contact (elliptic: 3); 90 limited finger hinges
    return ncon, 4 * ncon + 90


def lift_test(
    assets: Sequence[ObjectAsset],
    grasps: Sequence[Sequence[PreGrasp]],
    spec: HumanoidSpec,
    cfg: LiftTestCfg | None = None,
    *,
    device: str = "cpu",
    trace: list | None = None,
) -> list[LiftResult]:
    """Close floating hands on every (object, grasp) pair and lift; one world each, all batched.

    Args:
        assets: the objects.
        grasps: per object, the pre-grasps to test (in the object's canonical frame); objects with none
            get no world.
        spec: the humanoid whose hands are used.
        cfg: phases, thresholds and drives.
        device: Warp/torch device ("cpu", "cuda:0").
        trace: if a list, every second step appends the body poses of all worlds to it (a [N, B, 7] CPU
            tensor; body 0 is the object, then the left hand's 16 bodies, then the right's), for inspection.

    Returns:
        one :class:`LiftResult` per world, objects in order, grasps in order.
    """
    cfg = cfg or LiftTestCfg()
    if len(assets) != len(grasps):
        raise ValueError(f"got {len(assets)} objects but {len(grasps)} grasp lists; pass one list per object")
    pairs = [(o, k) for o, gl in enumerate(grasps) for k in range(len(gl))]
    if not pairs:
        return []
    if len(pairs) > cfg.max_worlds:  # batches of whole objects, each its own model
        out: list[LiftResult] = []
        start = 0
        while start < len(assets):
            stop, count = start, 0
            while stop < len(assets) and (count + len(grasps[stop]) <= cfg.max_worlds or stop == start):
                count += len(grasps[stop])
                stop += 1
            for r in lift_test(assets[start:stop], grasps[start:stop], spec, cfg, device=device, trace=trace):
                r.object_index += start
                out.append(r)
            start = stop
        return out
    for o, k in pairs:
        if "close_q" not in grasps[o][k].meta:
            raise ValueError(
                f"grasp {k} of object {assets[o].name!r} has no closing angles (meta['close_q']); "
                "validate grasps made by synthesize_pregrasps"
            )
    n = len(pairs)
    wdev = wp.get_device(device)
    tdev = torch.device(str(device) if str(device) != "cuda" else "cuda:0")
    builder = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(builder)
    builder.rigid_gap = 0.0
    layout = None
    for o, gl in enumerate(grasps):
        if gl:
            tmpl, layout_o = _world_builder(assets[o], spec, cfg)
            layout = layout or layout_o
            builder.replicate(tmpl, len(gl))
    builder.add_ground_plane(cfg=newton.ModelBuilder.ShapeConfig(mu=1.0))
    model = builder.finalize(device=wdev)
    jpw = model.joint_count // n
    cpw = model.joint_coord_count // n
    bpw = model.body_count // n
    q_start = model.joint_q_start.numpy()[:jpw]

    # per-world wrist frames (joint X_p), finger angles and schedules
    x_p = model.joint_X_p.numpy().reshape(n, jpw, 7)
    rest = np.array([assets[o].rest_height for o, _ in pairs])
    q0 = model.joint_q.numpy().reshape(n, cpw).copy()
    fingers_pre = np.zeros((n, 2, 45), np.float32)
    fingers_close = np.zeros((n, 2, 45), np.float32)
    fingers_contact = np.zeros((n, 2, 45), np.float32)
    lift_local = np.zeros((n, 2, 3), np.float32)
    approach_local = np.zeros((n, 2, 3), np.float32)
    push_local = np.zeros((n, 2, 3), np.float32)
    used = np.zeros((n, 2), bool)
    for w, (o, k) in enumerate(pairs):
        g = grasps[o][k]
        for h, side in enumerate(("L", "R")):
            jw = layout[side]["wrist_joint"]
            if g.hands[h]:
                pose = g.wrist_pose[h].astype(np.float64).copy()
                pose[2] += rest[w]
                used[w, h] = True
            else:
                pose = np.array([*_PARK[side], 0.0, 0.0, 0.0, 1.0])
                pose[2] += rest[w]
            x_p[w, jw] = pose
            lift_local[w, h] = quat_apply_inverse(torch.tensor(pose[3:], dtype=torch.float32),
                                                  torch.tensor([0.0, 0.0, cfg.lift_m])).numpy()
            if g.hands[h]:
                if all(g.hands):  # palms move in along their normals (wrist −z): to the surface, then past it
                    approach_local[w, h, 2] = -float(np.asarray(g.meta.get("palm_approach_m", np.zeros(2)))[h])
                    push_local[w, h, 2] = -cfg.palm_push_m
                fingers_pre[w, h] = g.finger_q[h]
                fingers_close[w, h] = np.asarray(g.meta["close_q"])[h]
                fingers_contact[w, h] = np.asarray(g.meta.get("contact_q", g.meta["close_q"]))[h]
            for j, jid in enumerate(layout[side]["finger_joints"]):
                s = q_start[jid]
                q0[w, s : s + 3] = fingers_pre[w, h, 3 * j : 3 * j + 3]
    model.joint_X_p.assign(x_p.reshape(-1, 7))
    model.joint_q.assign(q0.reshape(-1))
    model.joint_target_q.assign(q0.reshape(-1))
    state_0, state_1 = model.state(), model.state()
    control = model.control()
    newton.eval_fk(model, model.joint_q, model.joint_qd, state_0)
    max_hulls = max(len(assets[o].hulls) for o, _ in pairs)
    nconmax, njmax = _contact_budget(max_hulls)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*nconmax.*")
        solver = newton.solvers.SolverMuJoCo(
            model, separate_worlds=True, nconmax=nconmax, njmax=njmax, iterations=cfg.iterations,
            ls_iterations=cfg.ls_iterations, cone=cfg.cone, integrator="implicitfast", impratio=cfg.impratio,
            enable_multiccd=True, use_mujoco_contacts=True, kinematic_switchable_roots=False,
        )

    quiet_iteration_limits(solver)  # reached routinely in squeezed grips

    # torch views
    targets = wp.to_torch(control.joint_target_q).view(n, cpw)
    body_q = [wp.to_torch(s.body_q).view(n, bpw, 7) for s in (state_0, state_1)]
    targets.copy_(torch.from_numpy(q0).to(tdev))
    finger_idx, wrist_idx = [], []
    for side in ("L", "R"):
        finger_idx.append([q_start[j] + a for j in layout[side]["finger_joints"] for a in range(3)])
        wrist_idx.append([q_start[layout[side]["wrist_joint"]] + a for a in range(3)])
    finger_idx_t = torch.tensor(finger_idx, device=tdev)  # [2, 45]
    wrist_idx_t = torch.tensor(wrist_idx, device=tdev)  # [2, 3]
    pre = torch.from_numpy(fingers_pre).to(tdev)
    close = torch.from_numpy(fingers_close).to(tdev)
    contact = torch.from_numpy(fingers_contact).to(tdev)
    lift_l = torch.from_numpy(lift_local).to(tdev)
    approach_l = torch.from_numpy(approach_local).to(tdev)
    push_l = torch.from_numpy(push_local).to(tdev)
    obj_b = layout["object_body"]
    wrist_b = torch.tensor([layout["L"]["wrist_body"], layout["R"]["wrist_body"]], device=tdev)
    used_t = torch.from_numpy(used).to(tdev)

    def set_targets(alpha: float, gamma: float, beta: float) -> None:
        """alpha: pre-grasp → contact, gamma: contact → closed, beta: lift (each 0..1)."""
        f = pre + alpha * (contact - pre) + gamma * cfg.squeeze_scale * (close - contact)
        targets[:, finger_idx_t.reshape(-1)] = f.reshape(n, -1)
        wrist = alpha * approach_l + gamma * push_l + beta * lift_l
        targets[:, wrist_idx_t.reshape(-1)] = wrist.reshape(n, -1)

    steps = cfg.steps
    states = [state_0, state_1]

    def two_steps() -> None:
        solver.step(states[0], states[1], control, None, cfg.dt)
        solver.step(states[1], states[0], control, None, cfg.dt)

    graph = None
    warm = 0
    if wdev.is_cuda and cfg.cuda_graph:
        torch.cuda.set_stream(wp.stream_to_torch(wp.get_stream(wdev)))
        with wp.ScopedDevice(wdev):
            two_steps()  # the first two settle steps, run once outside the capture to compile every kernel
            warm = 2
            with wp.ScopedCapture(wdev) as cap:
                two_steps()
            graph = cap.graph

    def advance(count: int, schedule) -> None:
        for i in range(0, count, 2):
            set_targets(*schedule(min(i + 2, count) / count))
            if graph is not None:
                wp.capture_launch(graph)
            else:
                with wp.ScopedDevice(wdev):
                    two_steps()
            if trace is not None:
                trace.append(body_q[0].detach().cpu().clone())

    start = body_q[0][:, obj_b, :3].clone()
    advance(steps[0] - warm, lambda s: (0.0, 0.0, 0.0))
    advance(steps[1], lambda s: (s, 0.0, 0.0))
    advance(steps[2], lambda s: (1.0, s, 0.0))
    rel0 = _object_rel_wrists(body_q[0], obj_b, wrist_b, used_t)
    advance(steps[3], lambda s: (1.0, 1.0, s * s * (3.0 - 2.0 * s)))
    rel_top = _object_rel_wrists(body_q[0], obj_b, wrist_b, used_t)
    advance(steps[4], lambda s: (1.0, 1.0, 1.0))
    end = body_q[0][:, obj_b, :3]
    rel1 = _object_rel_wrists(body_q[0], obj_b, wrist_b, used_t)
    finite = torch.isfinite(body_q[0].reshape(n, -1)).all(-1)
    lift = (end[:, 2] - start[:, 2]).nan_to_num(-1.0)
    slip = (rel1 - rel0).norm(dim=-1).nan_to_num(math.inf)
    hold_slip = (rel1 - rel_top).norm(dim=-1).nan_to_num(math.inf)
    held = finite & (lift >= cfg.held_fraction * cfg.lift_m) & (slip <= cfg.max_slip) & (hold_slip <= cfg.max_hold_slip)
    out = torch.stack([held.float(), lift, slip, hold_slip, finite.float()], -1).cpu().tolist()  # one host copy
    return [
        LiftResult(object_index=o, grasp_index=k, held=bool(row[0]), lift_m=row[1], slip_m=row[2], hold_slip_m=row[3],
                   finite=bool(row[4]))
        for (o, k), row in zip(pairs, out)
    ]


def _object_rel_wrists(body_q: torch.Tensor, obj: int, wrists: torch.Tensor, used: torch.Tensor) -> torch.Tensor:
    """Object position minus the mean position of the used wrists [N, 3] (world axes)."""
    w = body_q[:, wrists, :3]  # [N, 2, 3]
    m = used.float()[..., None]
    mean = (w * m).sum(1) / m.sum(1).clamp_min(1.0)
    return body_q[:, obj, :3] - mean
