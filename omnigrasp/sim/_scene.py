"""N parallel worlds of one humanoid, one table and one object on Newton's MuJoCo-Warp solver.

Invariant for CUDA-graph capture: every buffer that the captured step reads or writes is allocated
once here and only ever written in place (``copy_``, kernels). Torch views (``joint_q``, ``body_pos``,
...) alias Newton's state arrays, so they always show the latest step without a copy.
"""

from __future__ import annotations

import logging
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco_warp as mjw
import newton
import numpy as np
import torch
import warp as wp

from ..kernels.sim import (
    accumulate_overflow_kernel,
    articulation_mask_from_worlds_kernel,
    flag_nonfinite_worlds_kernel,
    reset_masked_worlds_kernel,
    set_fixed_root_pose_kernel,
)
from ..objects import ObjectAsset, box_asset, hull_faces
from . import mjwarp_patch
from ._humanoid_builder import add_humanoid
from ._humanoid_spec import HumanoidSpec, load_humanoid_spec

log = logging.getLogger(__name__)

TABLE_AWAY_Z = -5.0
"""Height [m] a removed table is parked at: below the ground, where nothing reaches it."""


STATIC_GROUP = -100
"""Newton collision group of the ground and the tables: they never collide with each other (both are
fixed to the world) and collide with everything else. A group rather than filter pairs keeps the
collision graph compilable into MuJoCo's 32-bit masks when worlds hold different object meshes."""


class ContactBufferOverflow(RuntimeError):
    """The solver dropped contacts or constraint rows: its buffers are too small for the scene."""


@dataclass(kw_only=True)
class SceneCfg:
    """Settings of the batched scene."""

    num_worlds: int = 4
    """Number of parallel worlds N."""
    device: str = "cpu"
    """Warp/torch device ("cpu", "cuda:0")."""
    policy_dt: float = 1.0 / 30.0
    """Policy step [s] (30 Hz)."""
    sim_dt: float = 1.0 / 60.0
    """Simulation step [s] (paper: 1/60)."""
    substeps: int = 2
    """Integrator substeps per simulation step (2: the integrator at the paper's 120 Hz; docs/simulation.md)."""
    iterations: int = 5
    """Constraint-solver (Newton) iterations per integrator step, at most (docs/simulation.md)."""
    ls_iterations: int = 5
    """Line-search iterations per solver iteration, at most."""
    cone: str = "pyramidal"
    """Friction cone: "pyramidal" or "elliptic"."""
    integrator: str = "implicitfast"
    """MuJoCo integrator: "implicitfast" or "implicit" (also the Coriolis terms' derivatives; docs/simulation.md)."""
    impratio: float = 1.0
    """Frictional-to-normal impedance ratio."""
    multiccd: bool = True
    """Up to 4 contact points per convex pair (flat faces of objects rest and grip stably; 1 point rocks)."""
    nconmax: int | None = None
    """Contacts per world; None derives it from the model (see :func:`contact_budget`)."""
    njmax: int | None = None
    """Constraint rows per world; None derives it from the contact budget and the limited DoF."""
    self_collision: bool = True
    """Humanoid self-collision (with the table's exclusions)."""
    fixed_root: bool = False
    """Weld the humanoid's root to the world (for tests and tuning of the PD gains)."""
    table_half_extents: tuple[float, float, float] = (0.3, 0.4, 0.38)
    """Table box half-sizes [m]; its top is at 2·hz."""
    table_xy: tuple[float, float] = (0.55, 0.0)
    """Table centre in the world frame [m] (the humanoid stands at the origin facing +x)."""
    object_xy: tuple[float, float] = (0.4, 0.0)
    """Default object position on the table [m]."""
    humanoid_path: str | None = None
    """Humanoid table (YAML); None uses the shipped SMPL-X humanoid."""
    cuda_graph: bool = True
    """Capture the physics step in a CUDA graph on CUDA devices."""
    health_check_interval: int = 100
    """Policy steps between host-side checks of overflow bits (0: only on :meth:`Scene.check_health`)."""
    on_overflow: str = "raise"
    """What a detected buffer overflow does: "raise" or "warn"."""
    contact_gap: float = 0.0
    """Extra contact detection distance of every shape [m] (Newton's 0.1 m adds inactive contacts)."""
    contact_sensing: bool = False
    """Export solver contacts with forces after each policy step (for hand–object contact sensing)."""
    gather_factorisation: bool = True
    """Factorise the mass matrix with the gather-form LDLᵀ of :mod:`omnigrasp.sim.mjwarp_patch` (False: MuJoCo-Warp's)."""

    @property
    def steps_per_policy_step(self) -> int:
        """Integrator steps per policy step."""
        n = self.policy_dt / self.sim_dt
        if abs(n - round(n)) > 1e-6 or round(n) < 1:
            raise ValueError(f"policy_dt {self.policy_dt} must be a whole multiple of sim_dt {self.sim_dt}")
        return round(n) * self.substeps

    @property
    def integrator_dt(self) -> float:
        return self.sim_dt / self.substeps

    @property
    def table_top(self) -> float:
        return 2.0 * self.table_half_extents[2]


def contact_budget(spec: HumanoidSpec, max_hulls: int) -> dict[str, int]:
    """Contacts per world the solver must hold, derived from the model.

    - ground: a fallen humanoid can touch the floor with every geom: 4 points per box, 2 per capsule;
    - self: about one self-contact per body (tangled limbs, fingers against each other and the palm);
    - object: each hull against the table (4 points) and against the 32 hand bodies (one each, but at
      most the 30 finger bodies and 2 wrists touch at once, two points each).

    A standing humanoid uses ~20 contacts and ~80 constraint rows; 90 steps of random joint actions (σ 0.36)
    reached 68 contacts and 276 rows in the worst of 4 worlds on CPU, and 5 % of 512 GPU worlds overflowed a
    budget of 658 rows within 30 s of such actions, hence the room for fallen, tangled humanoids.
    """
    boxes = sum(1 for b in spec.bodies if b.geom.type == "box")
    capsules = spec.body_count - boxes
    hand_bodies = len(spec.hand_bodies("L")) + len(spec.hand_bodies("R")) + 2
    budget = {
        "ground": 4 * boxes + 2 * capsules,
        "self": spec.body_count,
        "object_table": 4 * max_hulls,
        "object_hands": min(hand_bodies * max_hulls, 2 * hand_bodies),
    }
    budget["total"] = sum(budget.values())
    return budget


class Scene:
    """N worlds, each with one humanoid, one table (a box) and one object, on one ground plane.

    Worlds are independent (``SolverMuJoCo(separate_worlds=True)``). ``step(pd_targets)`` advances all
    worlds by one policy step; state is read through zero-copy torch views.
    """

    HUMANOID_BODIES = 52
    """Bodies of the humanoid per world; the object is body 52 and the table body 53 of each world."""

    def __init__(
        self,
        cfg: SceneCfg | None = None,
        *,
        objects: Sequence[ObjectAsset] | None = None,
        object_ids: Sequence[int] | None = None,
    ):
        self.cfg = cfg = cfg or SceneCfg()
        if cfg.num_worlds < 1:
            raise ValueError(f"num_worlds must be >= 1, got {cfg.num_worlds}")
        if cfg.on_overflow not in ("raise", "warn"):
            raise ValueError(f"on_overflow must be 'raise' or 'warn', got {cfg.on_overflow!r}")
        self.device = wp.get_device(cfg.device)
        self.torch_device = torch.device(str(cfg.device) if str(cfg.device) != "cuda" else "cuda:0")
        self.spec = load_humanoid_spec(cfg.humanoid_path)
        self.objects = list(objects) if objects is not None else [box_asset()]
        n = cfg.num_worlds
        if object_ids is None:
            object_ids = [i % len(self.objects) for i in range(n)]
        object_ids = [int(i) for i in object_ids]
        if len(object_ids) != n:
            raise ValueError(f"object_ids has {len(object_ids)} entries, expected one per world ({n})")
        bad = [i for i in object_ids if not 0 <= i < len(self.objects)]
        if bad:
            raise ValueError(f"object_ids {bad[:5]} out of range for {len(self.objects)} objects")
        self.world_object_ids = np.asarray(object_ids, dtype=np.int64)
        """Index into ``objects`` of the object each world holds."""

        self._build_model()
        self._build_solver()
        self._allocate()
        self._graph = None
        self._step_count = 0
        self.last_health: dict | None = None
        """The report of the latest periodic health check (every ``health_check_interval`` steps; :meth:`step`
        also returns it on the step that made it)."""
        if self.device.is_cuda and cfg.cuda_graph:
            self._capture()

    # ---------------------------------------------------------------------------------------------
    # construction
    def _new_builder(self) -> newton.ModelBuilder:
        b = newton.ModelBuilder()
        newton.solvers.SolverMuJoCo.register_custom_attributes(b)
        b.rigid_gap = self.cfg.contact_gap
        return b

    def _world_builder(self, asset: ObjectAsset, humanoid: newton.ModelBuilder) -> newton.ModelBuilder:
        """One world: a copy of the ``humanoid`` builder (built once per scene), the object and the table."""
        cfg = self.cfg
        b = self._new_builder()
        b.add_builder(humanoid)
        # object: a free body; every collision part a convex mesh (so part counts may differ per world)
        top = cfg.table_top
        obj_pos = wp.vec3(cfg.object_xy[0], cfg.object_xy[1], top + asset.rest_height)
        body = b.add_body(xform=wp.transform(obj_pos, wp.quat_identity()), label="object")
        shape_cfg = newton.ModelBuilder.ShapeConfig(density=asset.density, mu=asset.friction)
        for k, hull in enumerate(asset.hulls):
            mesh = newton.Mesh(np.asarray(hull, np.float32), hull_faces(hull), compute_inertia=True, is_solid=True)
            b.add_shape_convex_hull(body, mesh=mesh, cfg=shape_cfg, label=f"object/hull{k}")
        # table: a fixed root, which SolverMuJoCo drives as a mocap body, so it can be moved per world
        hx, hy, hz = cfg.table_half_extents
        table = b.add_link(label="table")
        table_xf = wp.transform(wp.vec3(cfg.table_xy[0], cfg.table_xy[1], hz), wp.quat_identity())
        jt = b.add_joint_fixed(parent=-1, child=table, parent_xform=table_xf, label="table/root")
        b.add_articulation([jt], label="table/articulation")
        b.add_shape_box(
            table, hx=hx, hy=hy, hz=hz, cfg=newton.ModelBuilder.ShapeConfig(mu=1.0, collision_group=STATIC_GROUP),
            label="table/geom",
        )
        return b

    def _build_model(self) -> None:
        builder = self._new_builder()
        # the humanoid is the same in every world: built once (its shapes' inertia is slow to add), copied per object
        humanoid = self._new_builder()
        add_humanoid(humanoid, self.spec, fixed_root=self.cfg.fixed_root, self_collision=self.cfg.self_collision)
        cache: dict[int, newton.ModelBuilder] = {}
        ids = self.world_object_ids
        start = 0
        while start < len(ids):  # one batched replicate per run of equal object ids
            stop = start
            while stop < len(ids) and ids[stop] == ids[start]:
                stop += 1
            oid = int(ids[start])
            if oid not in cache:
                cache[oid] = self._world_builder(self.objects[oid], humanoid)
            builder.replicate(cache[oid], stop - start)
            start = stop
        builder.add_ground_plane(cfg=newton.ModelBuilder.ShapeConfig(mu=1.0, collision_group=STATIC_GROUP))
        self._world_template = next(iter(cache.values()))
        self.model = builder.finalize(device=self.device)
        m, n = self.model, self.cfg.num_worlds
        self.bodies_per_world = m.body_count // n
        self.coords_per_world = m.joint_coord_count // n
        self.dofs_per_world = m.joint_dof_count // n
        self.joints_per_world = m.joint_count // n
        self.articulations_per_world = m.articulation_count // n
        nb = self.HUMANOID_BODIES
        self.object_body = nb
        self.table_body = nb + 1
        root_q = 0 if self.cfg.fixed_root else 7
        root_qd = 0 if self.cfg.fixed_root else 6
        self.dof_q_slice = slice(root_q, root_q + self.spec.dof_count)
        self.dof_qd_slice = slice(root_qd, root_qd + self.spec.dof_count)
        self.object_q_slice = slice(root_q + self.spec.dof_count, root_q + self.spec.dof_count + 7)
        self.object_qd_slice = slice(root_qd + self.spec.dof_count, root_qd + self.spec.dof_count + 6)
        self.table_joint = self.joints_per_world - 1
        assert self.bodies_per_world == nb + 2, self.bodies_per_world
        assert self.coords_per_world == root_q + self.spec.dof_count + 7, self.coords_per_world

    def _build_solver(self) -> None:
        cfg = self.cfg
        max_hulls = max(o.hull_count for o in self.objects)
        self.contact_budget = contact_budget(self.spec, max_hulls)
        nconmax = cfg.nconmax if cfg.nconmax is not None else self.contact_budget["total"]
        # pyramidal cones: 2·(condim−1) = 4 rows per contact; elliptic: condim = 3 rows
        rows_per_contact = 4 if cfg.cone == "pyramidal" else 3
        limited = int(np.sum(np.diff(self.spec.dof_limits(), axis=1)[:, 0] < 2 * math.pi - 1e-6))
        njmax = cfg.njmax if cfg.njmax is not None else rows_per_contact * nconmax + limited
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*nconmax.*")
            self.solver = newton.solvers.SolverMuJoCo(
                self.model,
                separate_worlds=True,
                nconmax=nconmax,
                njmax=njmax,
                iterations=cfg.iterations,
                ls_iterations=cfg.ls_iterations,
                cone=cfg.cone,
                integrator=cfg.integrator,
                impratio=cfg.impratio,
                enable_multiccd=cfg.multiccd,
                use_mujoco_contacts=True,
                kinematic_switchable_roots=False,
            )
        self.gather_factorisation = bool(cfg.gather_factorisation and mjwarp_patch.register(self.solver.mjw_model))
        """Whether the gather kernels factorise this scene's mass matrix (``SceneCfg.gather_factorisation``)."""
        layout_refused = mjwarp_patch.mujoco_warp_version() == mjwarp_patch.WRITTEN_FOR and self.solver.mjw_model.qLD_updates
        if cfg.gather_factorisation and not self.gather_factorisation and layout_refused:
            warnings.warn(
                "gather_factorisation: this model's sparse mass-matrix layout does not allow the deferred scaling "
                "(omnigrasp.sim.mjwarp_patch.build_plan); it keeps MuJoCo-Warp's factorisation. Pass "
                "gather_factorisation=False to silence this.",
                stacklevel=2,
            )
        self.nconmax = int(self.solver.mjw_data.naconmax // self.cfg.num_worlds)
        self.njmax = int(self.solver.mjw_data.njmax)
        quiet_iteration_limits(self.solver)  # check_health counts those worlds

    def _allocate(self) -> None:
        m, n, dev = self.model, self.cfg.num_worlds, self.device
        self.state_0 = m.state()
        self.state_1 = m.state()
        self.control = m.control()
        newton.eval_fk(m, m.joint_q, m.joint_qd, self.state_0)
        kinds = {self.solver.ObservableKind.OVERFLOW}
        self.contacts = None
        if self.cfg.contact_sensing:
            self.contacts = newton.Contacts(self.solver.get_max_contact_count(), 0, device=dev)
            kinds.add(self.solver.ObservableKind.CONTACT_F)
        self.observables = self.solver.observables(contacts=self.contacts, kinds=kinds)
        self._overflow_acc = wp.zeros(n, dtype=wp.int32, device=dev)
        self._nonfinite_count = wp.zeros(1, dtype=wp.int32, device=dev)
        self._nonfinite_mask = wp.zeros(n + 1, dtype=wp.bool, device=dev)
        self._reset_mask = wp.zeros(n + 1, dtype=wp.bool, device=dev)
        self._articulation_mask = wp.zeros(m.articulation_count, dtype=wp.bool, device=dev)
        self._default_q = wp.clone(m.joint_q).reshape((n, self.coords_per_world))
        self._default_qd = wp.clone(m.joint_qd).reshape((n, self.dofs_per_world))
        self._table_joint_index = wp.array(
            np.arange(n, dtype=np.int32) * self.joints_per_world + self.table_joint, dtype=wp.int32, device=dev
        )
        table_xf = m.joint_X_p.numpy()[self.table_joint :: self.joints_per_world].copy()
        self._table_home = wp.array(table_xf, dtype=wp.transform, device=dev)
        away = table_xf.copy()
        away[:, 2] = TABLE_AWAY_Z
        self._table_away = wp.array(away, dtype=wp.transform, device=dev)
        self._table_target = wp.clone(self._table_home)
        self._table_target_t = wp.to_torch(self._table_target).view(n, 7)
        self.table_pose = wp.to_torch(m.joint_X_p).view(n, self.joints_per_world, 7)[:, self.table_joint]
        """Each world's table pose as its mocap body is driven [N, 7] (position, xyzw quaternion), a read-only
        view: :meth:`set_table` and :meth:`set_table_poses` write it, and the next step moves the table there
        (``body_q`` shows the table where the last step had it, so it lags this by one step after a move)."""
        self._make_views()
        self.nonfinite_worlds = wp.to_torch(self._nonfinite_mask)[:n]
        """Worlds that turned non-finite in the last step (and were reset to their start state) [N] bool."""

    def _make_views(self) -> None:
        n, s, c = self.cfg.num_worlds, self.state_0, self.control
        self.joint_q_all = wp.to_torch(s.joint_q).view(n, self.coords_per_world)
        """All joint coordinates of each world [N, C] (root, 153 hinges, object pose)."""
        self.joint_qd_all = wp.to_torch(s.joint_qd).view(n, self.dofs_per_world)
        self.body_q = wp.to_torch(s.body_q).view(n, self.bodies_per_world, 7)
        self.body_qd = wp.to_torch(s.body_qd).view(n, self.bodies_per_world, 6)
        self._targets_all = wp.to_torch(c.joint_target_q).view(n, self.coords_per_world)
        nb = self.HUMANOID_BODIES
        self.body_pos = self.body_q[:, :nb, 0:3]
        """Humanoid body positions [N, 52, 3] (world frame) [m]."""
        self.body_rot = self.body_q[:, :nb, 3:7]
        """Humanoid body rotations [N, 52, 4] (xyzw quaternions)."""
        self.body_lin_vel = self.body_qd[:, :nb, 0:3]
        """Humanoid body centre-of-mass linear velocities [N, 52, 3] [m/s]."""
        self.body_ang_vel = self.body_qd[:, :nb, 3:6]
        """Humanoid body angular velocities [N, 52, 3] (world frame) [rad/s]."""
        self.joint_q = self.joint_q_all[:, self.dof_q_slice]
        """Hinge angles [N, 153] [rad]."""
        self.joint_qd = self.joint_qd_all[:, self.dof_qd_slice]
        """Hinge velocities [N, 153] [rad/s]."""
        self.pd_targets = self._targets_all[:, self.dof_q_slice]
        """The PD targets the last step used [N, 153] [rad]."""
        self.object_pose = self.body_q[:, self.object_body, :]
        """Object pose [N, 7] (position, xyzw quaternion)."""
        self.object_vel = self.body_qd[:, self.object_body, :]
        """Object velocity [N, 6] (COM linear, angular) [m/s, rad/s]."""
        self.actuator_torques = wp.to_torch(self.solver.mjw_data.qfrc_actuator).view(n, self.dofs_per_world)[
            :, self.dof_qd_slice
        ]
        """The PD torques the solver applied to the hinges in the last integrator step [N, 153] [N·m], after the
        humanoid table's effort limit."""

    # ---------------------------------------------------------------------------------------------
    # stepping
    def _simulate(self) -> None:
        """One policy step of physics plus the health kernels (the captured region)."""
        n = self.cfg.num_worlds
        steps = self.cfg.steps_per_policy_step
        dt = self.cfg.integrator_dt
        states = (self.state_0, self.state_1)
        for k in range(steps):
            last = k == steps - 1
            self.solver.step(
                states[k % 2],
                states[(k + 1) % 2],
                self.control,
                self.contacts,
                dt,
                observables=self.observables if last else None,
            )
        if steps % 2 == 1:
            self.state_0.assign(self.state_1)
        wp.launch(
            accumulate_overflow_kernel, dim=n, inputs=[self.observables.overflow], outputs=[self._overflow_acc]
        )
        wp.launch(
            flag_nonfinite_worlds_kernel,
            dim=n,
            inputs=[self._joint_q_2d(), self._joint_qd_2d()],
            outputs=[self._nonfinite_mask, self._nonfinite_count],
        )
        self._reset_worlds_to_default(self._nonfinite_mask)

    def _joint_q_2d(self):
        return self.state_0.joint_q.reshape((self.cfg.num_worlds, self.coords_per_world))

    def _joint_qd_2d(self):
        return self.state_0.joint_qd.reshape((self.cfg.num_worlds, self.dofs_per_world))

    def _reset_worlds_to_default(self, mask: wp.array) -> None:
        n = self.cfg.num_worlds
        wp.launch(
            reset_masked_worlds_kernel,
            dim=(n, max(self.coords_per_world, self.dofs_per_world)),
            inputs=[mask, self._default_q, self._default_qd],
            outputs=[self._joint_q_2d(), self._joint_qd_2d()],
        )
        self._refresh_masked(mask)

    def _refresh_masked(self, mask: wp.array) -> None:
        """Clear the solver's warm start and recompute body poses (FK) in the masked worlds only."""
        self.solver.reset(self.state_0, world_mask=mask, flags=0)
        wp.launch(
            articulation_mask_from_worlds_kernel,
            dim=self.model.articulation_count,
            inputs=[mask, self.articulations_per_world],
            outputs=[self._articulation_mask],
        )
        newton.eval_fk(self.model, self.state_0.joint_q, self.state_0.joint_qd, self.state_0, mask=self._articulation_mask)

    def _capture(self) -> None:
        # torch work must be ordered with the captured graph: run torch on Warp's stream from now on
        # (after finishing what torch queued on its own stream so far)
        torch.cuda.synchronize(self.torch_device)
        torch.cuda.set_stream(wp.stream_to_torch(wp.get_stream(self.device)))
        with wp.ScopedDevice(self.device):
            self._simulate()  # warm-up: compiles every kernel outside the capture
            wp.synchronize_device(self.device)
            with wp.ScopedCapture(self.device) as capture:
                self._simulate()
            self._graph = capture.graph
        self.reset_worlds(torch.ones(self.cfg.num_worlds, dtype=torch.bool, device=self.torch_device))

    def step(self, pd_targets: torch.Tensor) -> dict[str, int] | None:
        """Advance all worlds by one policy step with the given PD targets [N, 153] [rad].

        Returns the health report (:meth:`check_health`) on the steps that run the periodic check (every
        ``health_check_interval`` steps), None on the others."""
        if pd_targets.shape != self.pd_targets.shape:
            raise ValueError(f"pd_targets has shape {tuple(pd_targets.shape)}, expected {tuple(self.pd_targets.shape)}")
        self.pd_targets.copy_(pd_targets)
        return self.simulate()

    def simulate(self, *, use_graph: bool = True) -> dict[str, int] | None:
        """Advance one policy step with the PD targets already in :attr:`pd_targets`; returns the step's health
        report as :meth:`step` does.

        ``use_graph=False`` launches the kernels one by one even where the step was captured in a CUDA graph
        (for per-kernel profiling); the result is the same."""
        if self._graph is not None and use_graph:
            wp.capture_launch(self._graph)
        else:
            with wp.ScopedDevice(self.device):
                self._simulate()
        self._step_count += 1
        k = self.cfg.health_check_interval
        if k > 0 and self._step_count % k == 0:
            self.last_health = self.check_health()
            return self.last_health
        return None

    # ---------------------------------------------------------------------------------------------
    # resets and the table
    def _mask_tensor(self, worlds) -> torch.Tensor:
        n = self.cfg.num_worlds
        if isinstance(worlds, torch.Tensor) and worlds.dtype == torch.bool:
            if worlds.shape != (n,):
                raise ValueError(f"world mask has shape {tuple(worlds.shape)}, expected ({n},)")
            return worlds.to(self.torch_device)
        mask = torch.zeros(n, dtype=torch.bool, device=self.torch_device)
        idx = torch.as_tensor(worlds, dtype=torch.long, device=self.torch_device).reshape(-1)
        mask[idx] = True
        return mask

    def reset_worlds(
        self,
        worlds,
        joint_q: torch.Tensor | None = None,
        joint_qd: torch.Tensor | None = None,
    ) -> None:
        """Reset a subset of worlds to given states (or the start state) without touching the others.

        Args:
            worlds: a bool mask [N] or world indices.
            joint_q: full joint coordinates [N, C] (rows of unselected worlds are ignored); None = start state.
            joint_qd: full joint velocities [N, D]; None = zero / start state.
        """
        mask = self._mask_tensor(worlds)
        m = mask[:, None]
        dq = wp.to_torch(self._default_q)
        dqd = wp.to_torch(self._default_qd)
        self.joint_q_all.copy_(torch.where(m, dq if joint_q is None else joint_q, self.joint_q_all))
        self.joint_qd_all.copy_(torch.where(m, dqd if joint_qd is None else joint_qd, self.joint_qd_all))
        wp_mask = wp.to_torch(self._reset_mask)
        wp_mask[: self.cfg.num_worlds].copy_(mask)
        with wp.ScopedDevice(self.device):
            self._refresh_masked(self._reset_mask)

    def set_table(self, worlds, present: bool) -> None:
        """Put the table of the selected worlds at its home pose (``present``) or park it out of reach."""
        self._launch_table(worlds, self._table_home if present else self._table_away)

    def set_table_poses(self, worlds, poses: torch.Tensor) -> None:
        """Move the table of the selected worlds to the given poses [N, 7] (rows of others are ignored)."""
        self._table_target_t.copy_(poses)
        self._launch_table(worlds, self._table_target)

    def _launch_table(self, worlds, poses: wp.array) -> None:
        mask = self._mask_tensor(worlds)
        wp.to_torch(self._reset_mask)[: self.cfg.num_worlds].copy_(mask)
        wp.launch(
            set_fixed_root_pose_kernel,
            dim=self.cfg.num_worlds,
            inputs=[self._reset_mask, self._table_joint_index, poses],
            outputs=[self.model.joint_X_p],
            device=self.device,
        )

    @property
    def default_joint_q(self) -> torch.Tensor:
        """Start joint coordinates of every world [N, C] (a view: write to change the start state)."""
        return wp.to_torch(self._default_q)

    @property
    def default_joint_qd(self) -> torch.Tensor:
        return wp.to_torch(self._default_qd)

    # ---------------------------------------------------------------------------------------------
    # health
    def check_health(self) -> dict[str, int]:
        """Read (one host sync) the overflow bits and the non-finite reset count since the last call.

        Raises :class:`ContactBufferOverflow` (or warns, per ``cfg.on_overflow``) when any world overflowed a
        solver buffer. Worlds whose constraint solver stopped at its iteration or line-search limit are counted
        (``iteration_limit_worlds``), not raised: the step is less accurate, nothing was dropped.
        """
        acc = self._overflow_acc.numpy().copy()  # on CPU .numpy() aliases the array
        count = int(self._nonfinite_count.numpy()[0])
        self._overflow_acc.zero_()
        self._nonfinite_count.zero_()
        self.nonfinite_resets_total = getattr(self, "nonfinite_resets_total", 0) + count
        buffers = acc & ~ITERATION_LIMIT_BITS
        worlds = np.flatnonzero(buffers)
        report = {
            "overflow_worlds": len(worlds),
            "nonfinite_resets": count,
            "iteration_limit_worlds": int(np.count_nonzero(acc & ITERATION_LIMIT_BITS)),
        }
        if count:
            log.warning("%d world(s) turned non-finite and were reset to their start state", count)
        if len(worlds):
            bits = int(np.bitwise_or.reduce(buffers[worlds]))
            msg = (
                f"solver buffers overflowed in {len(worlds)} of {self.cfg.num_worlds} worlds "
                f"(overflow bits {bits:#x}: {describe_overflow(bits)}); nconmax={self.nconmax}, njmax={self.njmax} "
                "per world. Raise SceneCfg.nconmax / SceneCfg.njmax."
            )
            if self.cfg.on_overflow == "raise":
                raise ContactBufferOverflow(msg)
            log.warning(msg)
        return report

    def summary(self) -> dict:
        """Counts and sizes of the scene, for logs and benchmarks."""
        return {
            "num_worlds": self.cfg.num_worlds,
            "bodies_per_world": self.bodies_per_world,
            "coords_per_world": self.coords_per_world,
            "dofs_per_world": self.dofs_per_world,
            "nconmax_per_world": self.nconmax,
            "njmax_per_world": self.njmax,
            "contact_budget": self.contact_budget,
            "integrator_dt": self.cfg.integrator_dt,
            "steps_per_policy_step": self.cfg.steps_per_policy_step,
            "cuda_graph": self._graph is not None,
            "gather_factorisation": self.gather_factorisation,
        }


ITERATION_LIMIT_BITS = int(mjw.OverflowType.ITERATIONS | mjw.OverflowType.LS_ITERATIONS)
"""Bits of the solver's overflow mask that mean "stopped at the iteration limit", not "a buffer overflowed"."""


def quiet_iteration_limits(solver: newton.solvers.SolverMuJoCo) -> None:
    """Stop MuJoCo-Warp printing a line on every step where a world's solver reached its iteration or line-search
    limit: that only costs accuracy (buffer overflows still print)."""
    opt = solver.mjw_model.opt
    opt.warn_overflow = int(opt.warn_overflow) & ~ITERATION_LIMIT_BITS


def describe_overflow(bits: int) -> str:
    """Names of the set bits of a SolverMuJoCo overflow mask."""
    flags = [*mjw.OverflowType, *newton.solvers.SolverMuJoCo.OverflowBits]
    return ", ".join(f.name for f in flags if bits & int(f)) or "unknown"


__all__ = ["ContactBufferOverflow", "Scene", "SceneCfg", "contact_budget", "describe_overflow"]
