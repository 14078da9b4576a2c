"""Builds the humanoid of a :class:`HumanoidSpec` into a Newton ``ModelBuilder``."""

from __future__ import annotations

from dataclasses import dataclass

import newton
import numpy as np
import warp as wp

from ._humanoid_spec import GeomSpec, HumanoidSpec

_AXES = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def quat_z_to(direction: np.ndarray) -> np.ndarray:
    """Unit quaternion (xyzw) rotating +z onto ``direction``."""
    d = np.asarray(direction, dtype=np.float64)
    n = np.linalg.norm(d)
    if n < 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])
    d = d / n
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, d))
    if c < -1.0 + 1e-9:
        return np.array([1.0, 0.0, 0.0, 0.0])  # 180° about x
    axis = np.cross(z, d)
    q = np.array([axis[0], axis[1], axis[2], 1.0 + c])
    return q / np.linalg.norm(q)


def capsule_frame(geom: GeomSpec) -> tuple[np.ndarray, np.ndarray, float]:
    """Centre, orientation (xyzw, +z along the segment) and half segment length of a from-to capsule."""
    a, b = np.asarray(geom.fromto[:3]), np.asarray(geom.fromto[3:])
    return 0.5 * (a + b), quat_z_to(b - a), 0.5 * float(np.linalg.norm(b - a))


@dataclass(frozen=True)
class HumanoidHandles:
    """Indices of the humanoid inside the builder it was added to (one world's copy)."""

    body_start: int
    joint_start: int
    shape_start: int
    shape_count: int


def add_humanoid(
    builder: newton.ModelBuilder,
    spec: HumanoidSpec,
    *,
    root_xform: wp.transform | None = None,
    fixed_root: bool = False,
    self_collision: bool = True,
    label_prefix: str = "humanoid",
) -> HumanoidHandles:
    """Add one humanoid to ``builder``: a free root (or a fixed one) and 51 D6 joints of 3 limited hinges.

    Every hinge is PD-driven (position target) with the table's gains, torque limit and armature; geom masses
    come from densities. Collisions between a body and its parent are filtered by MuJoCo, those inside a
    ``self_collision_groups`` entry by negative Newton collision groups (which SolverMuJoCo compiles into
    contype/conaffinity masks); ``self_collision=False`` puts every humanoid shape in one negative group.
    """
    if root_xform is None:
        root_xform = wp.transform((0.0, 0.0, spec.root_height), wp.quat_identity())
    body_start = builder.body_count
    joint_start = builder.joint_count
    shape_start = builder.shape_count
    body_ids: list[int] = []
    joint_ids: list[int] = []
    rest = spec.rest_body_positions() - spec.rest_body_positions()[0]
    root_p = np.asarray(root_xform.p, dtype=np.float64)
    root_q = root_xform.q
    for i, body in enumerate(spec.bodies):
        world_pos = wp.transform_point(root_xform, wp.vec3(*rest[i])) if i else wp.vec3(*root_p)
        bid = builder.add_link(xform=wp.transform(world_pos, root_q), label=f"{label_prefix}/{body.name}")
        body_ids.append(bid)
        group = next((-(2 + k) for k, g in enumerate(spec.self_collision_groups) if body.name in g), 1)
        # Newton groups: equal negative groups never collide, anything else does (with self-collision on)
        cfg = newton.ModelBuilder.ShapeConfig(
            density=body.density, mu=spec.friction, collision_group=group if self_collision else -1
        )
        g = body.geom
        if g.type == "capsule":
            centre, quat, half = capsule_frame(g)
            builder.add_shape_capsule(
                bid,
                xform=wp.transform(wp.vec3(*centre), wp.quat(*quat)),
                radius=g.radius,
                half_height=half,
                cfg=cfg,
                label=f"{label_prefix}/{body.name}/geom",
            )
        else:
            builder.add_shape_box(
                bid,
                xform=wp.transform(wp.vec3(*g.at), wp.quat_identity()),
                hx=g.half[0],
                hy=g.half[1],
                hz=g.half[2],
                cfg=cfg,
                label=f"{label_prefix}/{body.name}/geom",
            )
        if i == 0:
            if fixed_root:
                jid = builder.add_joint_fixed(
                    parent=-1, child=bid, parent_xform=root_xform, label=f"{label_prefix}/{body.name}/root"
                )
            else:
                jid = builder.add_joint_free(child=bid, label=f"{label_prefix}/{body.name}/root")
        else:
            lim = body.range_rad
            axes = [
                newton.ModelBuilder.JointDofConfig(
                    axis=_AXES[k],
                    limit_lower=float(lim[k, 0]),
                    limit_upper=float(lim[k, 1]),
                    target_ke=body.kp,
                    target_kd=body.kd,
                    armature=spec.armature,
                    **({} if spec.effort_limit is None else {"effort_limit": spec.effort_limit}),
                    actuator_mode=newton.JointTargetMode.POSITION,
                )
                for k in range(3)
            ]
            parent = body_ids[spec.body_index(body.parent)]
            jid = builder.add_joint_d6(
                parent,
                bid,
                angular_axes=axes,
                parent_xform=wp.transform(wp.vec3(*body.pos), wp.quat_identity()),
                child_xform=wp.transform_identity(),
                # parent–child contacts are left to MuJoCo's own parent filter (on by default): encoding
                # 51 parent–child exclusions as well overflows the 32-bit contype/conaffinity masks that
                # SolverMuJoCo must compile when worlds hold different object meshes
                collision_filter_parent=False,
                label=f"{label_prefix}/{body.name}/joint",
            )
        joint_ids.append(jid)
    builder.add_articulation(joint_ids, label=f"{label_prefix}/articulation")

    return HumanoidHandles(
        body_start=body_start,
        joint_start=joint_start,
        shape_start=shape_start,
        shape_count=builder.shape_count - shape_start,
    )
