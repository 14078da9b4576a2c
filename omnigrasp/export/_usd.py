"""A :class:`Recording` as a USD stage: time-sampled rigid bodies, a UsdSkel skeleton, the object, table and path.

Stage layout (``/Episode`` is the default prim)::

    /Episode                        Xform
        Humanoid/<body>             Xform, time-sampled translate + orient (world pose of the body)
            <body>                  Mesh: the body's collision geom, tessellated, in the body frame
        HumanoidSkel                SkelRoot (only with skeleton=True)
            Skeleton                Skeleton: joints, restTransforms, bindTransforms
            Animation               SkelAnimation: translations, rotations, scales per frame
            Geom/<body>             Mesh rigidly bound to its joint (points in the bind pose)
        Object                      Xform, time-sampled
            <asset name>            Mesh: the object's surface
        Table                       Xform, time-sampled (the episode's table pose) with time-sampled visibility
            Table                   Mesh (invisible from the first frame after the table left)
        Reference                   Xform (only with a reference trajectory)
            Path                    BasisCurves (linear): the reference positions
            Target                  Xform, time-sampled: the reference pose
                Target              Mesh: the object's surface, translucent

Frame ``t`` of the recording is time code ``t``; ``timeCodesPerSecond = framesPerSecond = fps``.
Everything is authored through ``Sdf`` inside one ``Sdf.ChangeBlock`` (no ``Usd.Stage`` notices).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from pxr import Gf, Sdf, Tf, Vt

from ..rotations import quat_apply_inverse, quat_conjugate, quat_mul
from ._mesh import PolyMesh, asset_mesh, box_mesh, geom_mesh
from ._recording import Recording

USD_SUFFIXES = (".usd", ".usda", ".usdc")
"""File extensions :func:`write_usd` writes (``.usd`` is binary crate, like ``.usdc``)."""

ROOT = "Episode"
"""Name of the default prim."""

_COLORS = {
    "body": (0.80, 0.62, 0.50),
    "hand": (0.86, 0.56, 0.44),
    "object": (0.95, 0.55, 0.10),
    "table": (0.55, 0.40, 0.26),
    "reference": (0.10, 0.80, 0.30),
}
_XFORM_OPS = ["xformOp:translate", "xformOp:orient"]


def _valid_name(name: str) -> str:
    return Tf.MakeValidIdentifier(str(name)) or "_"


def _continuous(q: np.ndarray) -> np.ndarray:
    """Flip quaternion signs along the time axis (axis 0) so consecutive samples lie in one hemisphere."""
    q = np.array(q, dtype=np.float64)
    if len(q) > 1:
        dots = np.einsum("t...k,t...k->t...", q[1:], q[:-1])
        flips = np.cumprod(np.where(dots < 0.0, -1.0, 1.0), axis=0)
        q[1:] *= flips[..., None]
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


class _Author:
    """Small helpers over ``Sdf`` specs."""

    def __init__(self, layer: Sdf.Layer):
        self.layer = layer

    def prim(self, parent, name: str, type_name: str) -> Sdf.PrimSpec:
        return Sdf.PrimSpec(parent, name, Sdf.SpecifierDef, type_name)

    def attr(self, prim, name, type_name, value=None, *, uniform=False, interpolation=None, element_size=None):
        a = Sdf.AttributeSpec(prim, name, type_name, Sdf.VariabilityUniform if uniform else Sdf.VariabilityVarying)
        if value is not None:
            a.default = value
        if interpolation is not None:
            a.SetInfo("interpolation", interpolation)
        if element_size is not None:
            a.SetInfo("elementSize", element_size)
        return a

    def rel(self, prim, name: str, target: Sdf.Path) -> None:
        r = Sdf.RelationshipSpec(prim, name, custom=False)
        r.targetPathList.explicitItems = [target]

    def api_schemas(self, prim, *names: str) -> None:
        prim.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=list(names)))

    def samples(self, attr: Sdf.AttributeSpec, values) -> None:
        """Time samples 0..T-1 from an indexable of Gf/Vt values (the default is frame 0)."""
        path, layer = attr.path, self.layer
        for t in range(len(values)):
            layer.SetTimeSample(path, float(t), values[t])

    def animated_xform(self, prim, pos: np.ndarray, quat_xyzw: np.ndarray) -> None:
        """float3 translate + quatf orient samples [T, 3], [T, 4] (xyzw), op order translate, orient."""
        p = Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(pos, dtype=np.float32))
        q = Vt.QuatfArray.FromNumpy(np.ascontiguousarray(_continuous(quat_xyzw), dtype=np.float32))
        tr = self.attr(prim, "xformOp:translate", Sdf.ValueTypeNames.Float3, p[0])
        ori = self.attr(prim, "xformOp:orient", Sdf.ValueTypeNames.Quatf, q[0])
        self.attr(prim, "xformOpOrder", Sdf.ValueTypeNames.TokenArray, Vt.TokenArray(_XFORM_OPS), uniform=True)
        self.samples(tr, p)
        self.samples(ori, q)

    def visibility(self, prim, visible: np.ndarray) -> None:
        """Time-sampled ``visibility`` [T] bool: a held (token) sample at frame 0 and wherever it changes."""
        tokens = np.where(np.asarray(visible, dtype=bool), "inherited", "invisible")
        attr = self.attr(prim, "visibility", Sdf.ValueTypeNames.Token, str(tokens[0]))
        for t in range(len(tokens)):
            if t == 0 or tokens[t] != tokens[t - 1]:
                self.layer.SetTimeSample(attr.path, float(t), str(tokens[t]))

    def static_xform(self, prim, pos, quat_xyzw=(0.0, 0.0, 0.0, 1.0)) -> None:
        x, y, z, w = (float(v) for v in quat_xyzw)
        self.attr(prim, "xformOp:translate", Sdf.ValueTypeNames.Float3, Gf.Vec3f(*(float(v) for v in pos)))
        self.attr(prim, "xformOp:orient", Sdf.ValueTypeNames.Quatf, Gf.Quatf(w, x, y, z))
        self.attr(prim, "xformOpOrder", Sdf.ValueTypeNames.TokenArray, Vt.TokenArray(_XFORM_OPS), uniform=True)

    def mesh(self, parent, name: str, mesh: PolyMesh, color, opacity: float | None = None) -> Sdf.PrimSpec:
        prim = self.prim(parent, name, "Mesh")
        tn = Sdf.ValueTypeNames
        pts = np.ascontiguousarray(mesh.points, dtype=np.float32)
        self.attr(prim, "points", tn.Point3fArray, Vt.Vec3fArray.FromNumpy(pts))
        self.attr(prim, "faceVertexCounts", tn.IntArray, Vt.IntArray.FromNumpy(mesh.face_counts.astype(np.int32)))
        self.attr(prim, "faceVertexIndices", tn.IntArray, Vt.IntArray.FromNumpy(mesh.face_indices.astype(np.int32)))
        self.attr(
            prim,
            "normals",
            tn.Normal3fArray,
            Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(mesh.normals, dtype=np.float32)),
            interpolation=mesh.normals_interpolation,
        )
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        self.attr(prim, "extent", tn.Float3Array, Vt.Vec3fArray.FromNumpy(np.stack((lo, hi))))
        self.attr(prim, "subdivisionScheme", tn.Token, "none", uniform=True)
        self.attr(
            prim, "primvars:displayColor", tn.Color3fArray, Vt.Vec3fArray([Gf.Vec3f(*color)]), interpolation="constant"
        )
        if opacity is not None:
            self.attr(
                prim, "primvars:displayOpacity", tn.FloatArray, Vt.FloatArray([opacity]), interpolation="constant"
            )
        return prim


def _local_transforms(rec: Recording) -> tuple[np.ndarray, np.ndarray]:
    """Joint-local translations [T, B, 3] and rotations [T, B, 4] (xyzw); the root's are its world pose."""
    pos = torch.as_tensor(rec.body_pos, dtype=torch.float64)
    rot = torch.as_tensor(rec.body_rot, dtype=torch.float64)
    parents = [max(int(p), 0) for p in rec.body_parents]
    p_pos, p_rot = pos[:, parents], rot[:, parents]
    local_t = quat_apply_inverse(p_rot, pos - p_pos)
    local_q = quat_mul(quat_conjugate(p_rot), rot)
    local_t[:, 0] = pos[:, 0]
    local_q[:, 0] = rot[:, 0]
    return local_t.numpy(), local_q.numpy()


def _translation_matrices(translations: np.ndarray) -> Vt.Matrix4dArray:
    return Vt.Matrix4dArray(
        [Gf.Matrix4d(1.0).SetTranslate(Gf.Vec3d(*t)) for t in np.asarray(translations, np.float64).tolist()]
    )


def joint_paths(rec: Recording) -> list[str]:
    """UsdSkel joint paths (``Pelvis``, ``Pelvis/L_Hip``, ...), parents first, as the skeleton lists them."""
    paths: list[str] = []
    for i, name in enumerate(rec.body_names):
        p = int(rec.body_parents[i])
        paths.append(_valid_name(name) if p < 0 else f"{paths[p]}/{_valid_name(name)}")
    return paths


def write_usd(
    recording: Recording,
    path: str | Path,
    *,
    skeleton: bool = True,
    rigid_bodies: bool = True,
    capsule_segments: int = 16,
    capsule_rings: int = 4,
) -> Path:
    """Write ``recording`` as a USD stage (``.usda`` text, ``.usdc``/``.usd`` binary, by extension).

    Args:
        recording: the episode.
        path: output file.
        skeleton: also write the humanoid as a UsdSkel ``SkelRoot`` (Skeleton + SkelAnimation with rigidly
            bound meshes), the form DCC tools import as an armature with keyframes.
        rigid_bodies: write the humanoid as one time-sampled Xform per body (with its mesh), the form every
            USD reader plays back as is. With both on, the humanoid appears twice in the same place; hide or
            delete one in the DCC tool.
        capsule_segments: tessellation of each capsule around its axis.
        capsule_rings: tessellation bands of each capsule end cap.

    Returns:
        The path written.
    """
    path = Path(path)
    if path.suffix.lower() not in USD_SUFFIXES:
        raise ValueError(f"{path}: USD output must end in one of {', '.join(USD_SUFFIXES)}")
    if not (skeleton or rigid_bodies):
        raise ValueError("write_usd: skeleton and rigid_bodies are both off; enable at least one humanoid form")
    rec = recording
    rec.validate()
    t_count = rec.frame_count
    layer = Sdf.Layer.CreateAnonymous(path.suffix)
    au = _Author(layer)
    tn = Sdf.ValueTypeNames
    spec = rec.spec
    hands = set(spec.hand_bodies("L")) | set(spec.hand_bodies("R"))
    names = [_valid_name(n) for n in rec.body_names]
    body_meshes = [geom_mesh(b.geom, segments=capsule_segments, rings=capsule_rings) for b in spec.bodies]
    body_colors = [_COLORS["hand"] if i in hands else _COLORS["body"] for i in range(rec.body_count)]
    obj_mesh = asset_mesh(rec.asset)

    with Sdf.ChangeBlock():
        layer.defaultPrim = ROOT
        layer.startTimeCode = 0.0
        layer.endTimeCode = float(t_count - 1)
        layer.timeCodesPerSecond = float(rec.fps)
        layer.framesPerSecond = float(rec.fps)
        layer.pseudoRoot.SetInfo("upAxis", "Z")
        layer.pseudoRoot.SetInfo("metersPerUnit", 1.0)
        layer.documentation = (
            f"omnigrasp episode: humanoid {spec.name!r}, object {rec.asset.name!r}, "
            f"{t_count} frames at {rec.fps:g} fps (frame t = time code t)"
        )
        layer.customLayerData = {"omnigrasp": json.dumps(rec.meta, default=str)}
        root = au.prim(layer.pseudoRoot, ROOT, "Xform")
        root.SetInfo("kind", "assembly")

        if rigid_bodies:
            hum = au.prim(root, "Humanoid", "Xform")
            for i, name in enumerate(names):
                body = au.prim(hum, name, "Xform")
                au.animated_xform(body, rec.body_pos[:, i], rec.body_rot[:, i])
                au.mesh(body, name, body_meshes[i], body_colors[i])

        if skeleton:
            _write_skeleton(au, root, rec, names, body_meshes, body_colors)

        obj = au.prim(root, "Object", "Xform")
        au.animated_xform(obj, rec.object_pose[:, :3], rec.object_pose[:, 3:])
        au.mesh(obj, _valid_name(rec.asset.name), obj_mesh, _COLORS["object"])

        if rec.table is not None:
            table = au.prim(root, "Table", "Xform")
            if rec.table_pose is None:
                au.static_xform(table, rec.table.center)
            else:  # where the episode had it, and hidden from the first frame without it
                au.animated_xform(table, rec.table_pose[:, :3], rec.table_pose[:, 3:])
                au.visibility(table, rec.table_visible)
            au.mesh(table, "Table", box_mesh(rec.table.half_extents), _COLORS["table"])

        if rec.reference is not None:
            ref = au.prim(root, "Reference", "Xform")
            curve = au.prim(ref, "Path", "BasisCurves")
            pts = np.ascontiguousarray(rec.reference[:, :3], dtype=np.float32)
            au.attr(curve, "type", tn.Token, "linear", uniform=True)
            au.attr(curve, "wrap", tn.Token, "nonperiodic", uniform=True)
            au.attr(curve, "points", tn.Point3fArray, Vt.Vec3fArray.FromNumpy(pts))
            au.attr(curve, "curveVertexCounts", tn.IntArray, Vt.IntArray([t_count]))
            au.attr(curve, "widths", tn.FloatArray, Vt.FloatArray([0.01]), interpolation="constant")
            au.attr(
                curve,
                "extent",
                tn.Float3Array,
                Vt.Vec3fArray.FromNumpy(np.stack((pts.min(0) - 0.005, pts.max(0) + 0.005))),
            )
            au.attr(
                curve,
                "primvars:displayColor",
                tn.Color3fArray,
                Vt.Vec3fArray([Gf.Vec3f(*_COLORS["reference"])]),
                interpolation="constant",
            )
            target = au.prim(ref, "Target", "Xform")
            au.animated_xform(target, rec.reference[:, :3], rec.reference[:, 3:])
            au.mesh(target, "Target", obj_mesh, _COLORS["reference"], opacity=0.3)

    path.parent.mkdir(parents=True, exist_ok=True)
    if not layer.Export(str(path)):
        raise OSError(f"{path}: USD could not write the file; check the folder exists and is writable")
    return path


def _write_skeleton(au: _Author, root, rec: Recording, names, body_meshes, body_colors) -> None:
    tn = Sdf.ValueTypeNames
    spec = rec.spec
    t_count = rec.frame_count
    skel_root = au.prim(root, "HumanoidSkel", "SkelRoot")
    skel = au.prim(skel_root, "Skeleton", "Skeleton")
    anim = au.prim(skel_root, "Animation", "SkelAnimation")
    joints = Vt.TokenArray(joint_paths(rec))
    rest_world = spec.rest_body_positions()
    rest_local = np.array([b.pos for b in spec.bodies], dtype=np.float64)
    rest_local[0] = rest_world[0]

    au.api_schemas(skel, "SkelBindingAPI")
    au.attr(skel, "joints", tn.TokenArray, joints, uniform=True)
    au.attr(skel, "jointNames", tn.TokenArray, Vt.TokenArray(names), uniform=True)
    au.attr(skel, "bindTransforms", tn.Matrix4dArray, _translation_matrices(rest_world), uniform=True)
    au.attr(skel, "restTransforms", tn.Matrix4dArray, _translation_matrices(rest_local), uniform=True)
    au.rel(skel, "skel:animationSource", anim.path)

    local_t, local_q = _local_transforms(rec)
    local_q = _continuous(local_q)
    au.attr(anim, "joints", tn.TokenArray, joints, uniform=True)
    trans = [Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(local_t[t], dtype=np.float32)) for t in range(t_count)]
    rots = [Vt.QuatfArray.FromNumpy(np.ascontiguousarray(local_q[t], dtype=np.float32)) for t in range(t_count)]
    au.samples(au.attr(anim, "translations", tn.Float3Array, trans[0]), trans)
    au.samples(au.attr(anim, "rotations", tn.QuatfArray, rots[0]), rots)
    ones = Vt.Vec3hArray.FromNumpy(np.ones((rec.body_count, 3), dtype=np.float16))
    au.attr(anim, "scales", tn.Half3Array, ones)

    geom = au.prim(skel_root, "Geom", "Scope")
    for i, name in enumerate(names):
        prim = au.mesh(geom, name, body_meshes[i].translated(rest_world[i]), body_colors[i])
        au.api_schemas(prim, "SkelBindingAPI")
        au.rel(prim, "skel:skeleton", skel.path)
        au.attr(
            prim, "primvars:skel:jointIndices", tn.IntArray, Vt.IntArray([i]), interpolation="constant", element_size=1
        )
        au.attr(
            prim,
            "primvars:skel:jointWeights",
            tn.FloatArray,
            Vt.FloatArray([1.0]),
            interpolation="constant",
            element_size=1,
        )
        au.attr(prim, "primvars:skel:geomBindTransform", tn.Matrix4d, Gf.Matrix4d(1.0))
