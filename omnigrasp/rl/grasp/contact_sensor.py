"""Hand–object contact of every world, exact from the solver's contact pairs (Newton reports them)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import warp as wp

from ...kernels.contacts import accumulate_hand_contacts_kernel
from ...sim import Scene


@dataclass(kw_only=True)
class ContactCfg:
    """How contact C ("the hands touch the object") is decided."""

    mode: str = "exact"
    """"exact": a hand body has a contact pair with the object (Newton's contacts); "heuristic": the
    paper's Isaac Gym guess (object within ``heuristic_radius`` of a hand, nonzero object contact force,
    nonzero object velocity)."""
    force_threshold: float = 1.0e-3
    """Smallest contact force counted as touching [N]."""
    heuristic_radius: float = 0.2
    """Hand–object distance of the heuristic [m]."""
    heuristic_min_speed: float = 1.0e-3
    """Object speed above which the heuristic calls it moving [m/s]."""


class HandContactSensor:
    """Per-world contact forces on the 32 hand bodies (30 finger bodies, then the two wrists).

    Slots 0–14 are the left fingers, 15–29 the right fingers (table order), 30 the left wrist, 31 the
    right wrist. ``update()`` reads the contacts the scene exported on its last policy step.
    """

    def __init__(self, scene: Scene, cfg: ContactCfg | None = None):
        if scene.contacts is None:
            raise ValueError("HandContactSensor needs a scene built with SceneCfg(contact_sensing=True)")
        if (cfg or ContactCfg()).mode not in ("exact", "heuristic"):
            raise ValueError(f"contact mode must be 'exact' or 'heuristic', got {cfg.mode!r}")
        self.scene = scene
        self.cfg = cfg or ContactCfg()
        spec = scene.spec
        left, right = spec.hand_bodies("L"), spec.hand_bodies("R")
        self.slot_bodies = [*left, *right, spec.body_index("L_Wrist"), spec.body_index("R_Wrist")]
        self.finger_slots = slice(0, len(left) + len(right))
        self.hand_slots = {
            "left": [*range(len(left)), len(left) + len(right)],
            "right": [*range(len(left), len(left) + len(right)), len(left) + len(right) + 1],
        }
        m = scene.model
        n = scene.cfg.num_worlds
        shape_body = m.shape_body.numpy()
        shape_world = m.shape_world.numpy()
        bpw = scene.bodies_per_world
        local = np.where(shape_body >= 0, shape_body - np.maximum(shape_world, 0) * bpw, -1)
        slot_of_body = np.full(bpw, -1, dtype=np.int32)
        slot_of_body[self.slot_bodies] = np.arange(len(self.slot_bodies), dtype=np.int32)
        hand_slot = np.where(local >= 0, slot_of_body[np.clip(local, 0, bpw - 1)], -1).astype(np.int32)
        is_object = (local == scene.object_body).astype(np.int32)
        dev = scene.device
        self._shape_world = wp.array(shape_world.astype(np.int32), dtype=wp.int32, device=dev)
        self._shape_hand_slot = wp.array(hand_slot, dtype=wp.int32, device=dev)
        self._shape_is_object = wp.array(is_object, dtype=wp.int32, device=dev)
        k = len(self.slot_bodies)
        self._hand_force = wp.zeros((n, k), dtype=wp.vec3, device=dev)
        self._hand_object_force = wp.zeros((n, k), dtype=wp.vec3, device=dev)
        self._object_force = wp.zeros(n, dtype=wp.vec3, device=dev)
        self.hand_force = wp.to_torch(self._hand_force)
        """Net contact force on each hand body from everything it touches [N, 32, 3] [N]."""
        self.hand_object_force = wp.to_torch(self._hand_object_force)
        """Contact force on each hand body from the object [N, 32, 3] [N]."""
        self.object_force = wp.to_torch(self._object_force)
        """Net contact force on the object [N, 3] [N]."""
        self._slot_bodies_t = torch.tensor(self.slot_bodies, device=scene.torch_device)
        # index tensors made once: indexing with Python lists copies them to the device every call
        self._hand_index = [torch.tensor(s, device=scene.torch_device) for s in self.hand_slots.values()]

    def update(self) -> None:
        """Accumulate the forces of the scene's last step (device work only, no host sync)."""
        c = self.scene.contacts
        self._hand_force.zero_()
        self._hand_object_force.zero_()
        self._object_force.zero_()
        wp.launch(
            accumulate_hand_contacts_kernel,
            dim=c.rigid_contact_max,
            inputs=[
                c.rigid_contact_count,
                c.rigid_contact_shape0,
                c.rigid_contact_shape1,
                self.scene.observables.contact_f,
                self._shape_world,
                self._shape_hand_slot,
                self._shape_is_object,
            ],
            outputs=[self._hand_force, self._hand_object_force, self._object_force],
            device=self.scene.device,
        )

    @property
    def finger_force(self) -> torch.Tensor:
        """Net contact force on the 30 finger bodies [N, 30, 3] (the observation's contact part)."""
        return self.hand_force[:, self.finger_slots]

    def hand_touches_object(self) -> torch.Tensor:
        """Per hand (left, right) whether it touches the object [N, 2] (exact pairs)."""
        touching = self.hand_object_force.norm(dim=-1) > self.cfg.force_threshold
        return torch.stack([touching[:, s].any(-1) for s in self._hand_index], dim=-1)

    def in_contact(self) -> torch.Tensor:
        """Contact C of the reward and metrics [N] bool, by the configured mode."""
        if self.cfg.mode == "exact":
            return self.hand_touches_object().any(-1)
        scene = self.scene
        hands = scene.body_pos[:, self._slot_bodies_t]
        near = (hands - scene.object_pose[:, None, :3]).norm(dim=-1).min(-1).values < self.cfg.heuristic_radius
        pushed = self.object_force.norm(dim=-1) > self.cfg.force_threshold
        moving = scene.object_vel[:, :3].norm(dim=-1) > self.cfg.heuristic_min_speed
        return near & pushed & moving
