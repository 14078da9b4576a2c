"""Pre-grasps of a set of objects: synthesised (in parallel), validated in one batched lift test, cached.

Entries live in ``cache_dir()/objects/pregrasps/<key>.npz`` next to the processed objects. The key hashes
the object (its name and convex parts), the humanoid table's bytes and the synthesis version, so an entry
is found again for the same object however its set is named, and a changed object never reads a stale
one. The synthesis and lift-test settings are stored in the entry: building with other settings
synthesises (or validates) again and replaces it; :func:`attach_pregrasps` reads whatever was built last.

Typical use (the grasp env then finds ``asset.meta["pregrasps"]``)::

    objects = load_objects("procedural", "train")
    build_pregrasps(objects, device="cuda:0")      # once: synthesise, validate, store
    attach_pregrasps(objects)                       # later runs: read the cache only
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import warnings
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from .._spawn import spawn_is_safe
from ..objects import ObjectAsset, objects_cache_dir
from ..sim import HumanoidSpec, load_humanoid_spec
from ._lift import LiftTestCfg, lift_test
from ._pregrasp import PreGrasp
from ._synthesis import SYNTHESIS_VERSION, PreGraspSynthesisCfg, PreGraspSynthesizer

_ARRAY_META = ("contact_q", "close_q", "palm_approach_m")
"""Meta entries of a synthesised grasp that are arrays (stored as arrays, not JSON)."""


def pregrasp_cache_dir() -> Path:
    """Folder of cached pre-grasps: ``cache_dir()/objects/pregrasps``."""
    path = objects_cache_dir() / "pregrasps"
    path.mkdir(parents=True, exist_ok=True)
    return path


def _plain(d: dict) -> dict:
    """A settings dict as it reads back from JSON (tuples become lists), for comparisons."""
    return json.loads(json.dumps(d))


def pregrasp_key(asset: ObjectAsset, spec: HumanoidSpec) -> str:
    """Cache key (hex sha256) of an object's pre-grasps: the object, the humanoid, the synthesis version."""
    h = hashlib.sha256()
    head = {"v": SYNTHESIS_VERSION, "name": asset.name}
    h.update(json.dumps(head, sort_keys=True).encode())
    h.update(Path(spec.source).read_bytes() if Path(spec.source).is_file() else spec.name.encode())
    for hull in asset.hulls:
        h.update(np.ascontiguousarray(hull, np.float32).tobytes())
        h.update(b"|")
    h.update(np.float64(asset.density).tobytes())
    return h.hexdigest()


def pregrasp_cache_path(asset: ObjectAsset, spec: HumanoidSpec | None = None) -> Path:
    """Where the pre-grasps of ``asset`` live (whether or not they exist yet)."""
    return pregrasp_cache_dir() / f"{pregrasp_key(asset, spec or load_humanoid_spec())}.npz"


def save_pregrasps(path: Path, object_name: str, grasps: Sequence[PreGrasp], header: dict) -> None:
    """Write grasps (and a JSON header) as a pickle-free ``.npz``, atomically."""
    k = len(grasps)

    def stack(get, shape, dtype=np.float32):
        return np.stack([np.asarray(get(g), dtype) for g in grasps]) if k else np.zeros((0, *shape), dtype)

    arrays = {
        "hands": stack(lambda g: g.hands, (2,), bool),
        "body_pos": stack(lambda g: g.body_pos, (32, 3)),
        "body_rot": stack(lambda g: g.body_rot, (32, 4)),
        "wrist_pose": stack(lambda g: g.wrist_pose, (2, 7)),
        "finger_q": stack(lambda g: g.finger_q, (2, 45)),
        "score": np.array([g.score for g in grasps], np.float32),
    }
    for key in _ARRAY_META:
        shape = (2,) if key == "palm_approach_m" else (2, 45)
        arrays[key] = stack(lambda g, key=key, shape=shape: g.meta.get(key, np.zeros(shape)), shape)
    metas = [{k2: v for k2, v in g.meta.items() if k2 not in _ARRAY_META} for g in grasps]
    info = {"object": object_name, "header": header, "meta": metas, "source": [g.source for g in grasps]}
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
    with open(tmp, "wb") as fh:
        np.savez(fh, info=np.frombuffer(json.dumps(info).encode(), dtype=np.uint8), **arrays)
    os.replace(tmp, path)


def load_pregrasps(path: Path) -> tuple[list[PreGrasp], dict]:
    """Read grasps written by :func:`save_pregrasps`: (grasps in stored order, header)."""
    with np.load(path, allow_pickle=False) as z:
        info = json.loads(z["info"].tobytes().decode())
        grasps = []
        for i, meta in enumerate(info["meta"]):
            meta = dict(meta)
            for key in _ARRAY_META:
                meta[key] = z[key][i].copy()
            grasps.append(
                PreGrasp(
                    hands=(bool(z["hands"][i, 0]), bool(z["hands"][i, 1])),
                    body_pos=z["body_pos"][i].copy(),
                    body_rot=z["body_rot"][i].copy(),
                    wrist_pose=z["wrist_pose"][i].copy(),
                    finger_q=z["finger_q"][i].copy(),
                    score=float(z["score"][i]),
                    source=info["source"][i],
                    meta=meta,
                )
            )
    return grasps, info["header"]


def usable(grasps: Sequence[PreGrasp], header: dict) -> list[PreGrasp]:
    """The grasps the env should use, best first: the held ones where validation ran, else all."""
    if header.get("validated"):
        grasps = [g for g in grasps if g.meta.get("held")]
    return sorted(grasps, key=lambda g: -g.score)


@dataclass(kw_only=True)
class PreGraspReport:
    """What :func:`build_pregrasps` did, per object (in input order)."""

    names: list[str]
    """Object names."""
    grasps: list[list[PreGrasp]]
    """Every stored grasp per object (validated or not), best first."""
    usable: list[list[PreGrasp]]
    """What :func:`attach_pregrasps` puts into each object's meta (held ones where validation ran)."""
    synth_seconds: dict[str, float] = field(default_factory=dict)
    """Synthesis time of the objects synthesised now [s]."""
    cached: int = 0
    """Objects whose grasps came from the cache."""
    validated: int = 0
    """Worlds run by the lift test now."""
    lift_seconds: float = 0.0
    """Wall time of the lift test [s] (model build included)."""
    seconds: float = 0.0
    """Total wall time [s]."""

    @property
    def held_share(self) -> float:
        """Share of objects with at least one usable grasp."""
        return sum(1 for u in self.usable if u) / max(1, len(self.usable))


_WORKER: dict = {}


@contextmanager
def cpu_only_children():
    """Hide GPUs from processes started inside the block (synthesis workers run torch on CPU; without
    this each would open a CUDA context when it imports Warp). The parent's own CUDA use is unaffected
    once the block ends (CUDA reads the variable when it initialises)."""
    old = os.environ.get("CUDA_VISIBLE_DEVICES")
    os.environ["CUDA_VISIBLE_DEVICES"] = ""
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("CUDA_VISIBLE_DEVICES", None)
        else:
            os.environ["CUDA_VISIBLE_DEVICES"] = old


def _worker_init(cfg_dict: dict, spec_path: str) -> None:
    """Spawned worker: one torch thread, one synthesiser (hand models built once)."""
    import torch

    torch.set_num_threads(1)
    _WORKER["syn"] = PreGraspSynthesizer(load_humanoid_spec(spec_path), PreGraspSynthesisCfg(**cfg_dict))


def _worker_run(asset: ObjectAsset) -> tuple[list[PreGrasp], float]:
    t0 = time.perf_counter()
    try:
        grasps = _WORKER["syn"].synthesize(asset)
    except Exception as err:  # name the object: a worker's traceback alone does not
        raise RuntimeError(f"pre-grasp synthesis of object {asset.name!r} failed: {type(err).__name__}: {err}") from err
    return grasps, time.perf_counter() - t0


def build_pregrasps(
    assets: Sequence[ObjectAsset],
    *,
    spec: HumanoidSpec | None = None,
    cfg: PreGraspSynthesisCfg | None = None,
    validate: bool = True,
    lift_cfg: LiftTestCfg | None = None,
    device: str = "cpu",
    workers: int | None = None,
    progress: bool = True,
    use_cache: bool = True,
    attach: bool = True,
) -> PreGraspReport:
    """Synthesise, validate and cache the pre-grasps of ``assets``; attach the usable ones to their meta.

    Args:
        assets: objects in their canonical frames (e.g. from :func:`omnigrasp.objects.load_objects`).
        spec: the humanoid (default: the shipped SMPL-X table).
        cfg: synthesis settings (stored with each entry: other settings synthesise again).
        validate: run the floating-hand lift test on every stored grasp not yet validated with ``lift_cfg``
            and keep only the grasps that held for the env.
        lift_cfg: lift-test settings.
        device: torch device of synthesis when ``workers`` is 1, and Warp device of the lift test.
        workers: synthesis processes on CPU (None: one per core, at most 8; 1: in this process on ``device``).
        progress: show tqdm bars.
        use_cache: False synthesises and validates everything again.
        attach: fill ``asset.meta["pregrasps"]`` with the usable grasps (objects without any are left
            without the key, so the env falls back to the geometric grasps).
    """
    from tqdm import tqdm

    start = time.perf_counter()
    spec = spec or load_humanoid_spec()
    cfg = cfg or PreGraspSynthesisCfg()
    lift_cfg = lift_cfg or LiftTestCfg()
    lift_dict = _plain(asdict(lift_cfg))
    cfg_dict = _plain(asdict(cfg))
    paths = [pregrasp_cache_path(a, spec) for a in assets]
    grasps: list[list[PreGrasp] | None] = [None] * len(assets)
    headers: list[dict] = [{} for _ in assets]
    report = PreGraspReport(names=[a.name for a in assets], grasps=[], usable=[])
    todo = []
    for i, p in enumerate(paths):
        if use_cache and p.is_file():
            try:
                g, h = load_pregrasps(p)
            except (OSError, ValueError, KeyError):
                g, h = None, {}  # damaged entry: synthesise again
            if g is not None and h.get("cfg") == cfg_dict:
                grasps[i], headers[i] = g, h
                report.cached += 1
                continue
        todo.append(i)
    if todo:
        n_workers = min(8, os.cpu_count() or 1) if workers is None else max(1, workers)
        n_workers = min(n_workers, len(todo)) if spawn_is_safe() else 1
        bar = tqdm(total=len(todo), desc="pre-grasps", unit="obj", disable=not progress)
        if n_workers == 1:
            syn = PreGraspSynthesizer(spec, cfg, device)
            for i in todo:
                t0 = time.perf_counter()
                grasps[i] = syn.synthesize(assets[i])
                report.synth_seconds[assets[i].name] = time.perf_counter() - t0
                bar.update()
        else:
            ctx = get_context("spawn")  # workers import torch afresh, never a parent's CUDA/OpenMP state
            with cpu_only_children(), ProcessPoolExecutor(n_workers, mp_context=ctx, initializer=_worker_init,
                                                          initargs=(asdict(cfg), str(spec.source))) as pool:
                for i, (g, secs) in zip(todo, pool.map(_worker_run, [assets[i] for i in todo])):
                    grasps[i] = g
                    report.synth_seconds[assets[i].name] = secs
                    bar.update()
        bar.close()
        for i in todo:
            headers[i] = {"validated": False, "synth_seconds": report.synth_seconds[assets[i].name], "cfg": cfg_dict}
    dirty = set(todo)  # entries to write
    if validate:
        need = [i for i in range(len(assets)) if grasps[i] and headers[i].get("lift_cfg") != lift_dict]
        if need:
            t0 = time.perf_counter()
            results = lift_test([assets[i] for i in need], [grasps[i] for i in need], spec, lift_cfg, device=device)
            report.lift_seconds = time.perf_counter() - t0
            report.validated = len(results)
            for r in results:
                g = grasps[need[r.object_index]][r.grasp_index]
                g.meta.update(held=r.held, lift_m=round(r.lift_m, 4), slip_m=round(min(r.slip_m, 1e3), 4),
                              hold_slip_m=round(min(r.hold_slip_m, 1e3), 4))
            for i in need:
                headers[i].update(validated=True, lift_cfg=lift_dict)
            dirty.update(need)
        for i in range(len(assets)):
            if not grasps[i] and headers[i].get("lift_cfg") != lift_dict:
                headers[i].update(validated=True, lift_cfg=lift_dict)
                dirty.add(i)
    for i, a in enumerate(assets):
        if i in dirty:
            save_pregrasps(paths[i], a.name, grasps[i], headers[i])
        report.grasps.append(sorted(grasps[i], key=lambda g: -g.score))
        report.usable.append(usable(grasps[i], headers[i]))
        if attach:
            _attach_one(a, report.usable[-1])
    report.seconds = time.perf_counter() - start
    return report


def _attach_one(asset: ObjectAsset, grasps: list[PreGrasp]) -> None:
    if grasps:
        asset.meta["pregrasps"] = grasps
    else:
        asset.meta.pop("pregrasps", None)


def attach_pregrasps(assets: Sequence[ObjectAsset], *, spec: HumanoidSpec | None = None) -> int:
    """Fill ``asset.meta["pregrasps"]`` (best first; held ones only where validation ran) from the cache.

    Reads only (what :func:`build_pregrasps` or ``omnigrasp objects pregrasp`` stored last); objects with no
    cached entry, or none usable, are left as they are (the grasp env then uses
    :func:`geometric_pregrasps`). The attached :class:`PreGrasp` objects are not JSON: attach after saving
    assets, never before.

    Returns:
        how many objects got pre-grasps.
    """
    spec = spec or load_humanoid_spec()
    count = 0
    for a in assets:
        path = pregrasp_cache_path(a, spec)
        if not path.is_file():
            continue
        try:
            grasps, header = load_pregrasps(path)
        except (OSError, ValueError, KeyError) as err:
            warnings.warn(f"pre-grasp cache entry {path} of object {a.name!r} is unreadable ({err}); rebuild it with "
                          "`omnigrasp objects pregrasp SET --rebuild`", stacklevel=2)
            continue
        good = usable(grasps, header)
        if good:
            a.meta["pregrasps"] = good
            count += 1
    return count


def ensure_pregrasps(assets: Sequence[ObjectAsset], *, spec: HumanoidSpec | None = None, device: str = "cpu",
                     progress: bool = True) -> list[str]:
    """Attach the cached pre-grasps of ``assets``, after synthesising and lift-testing (with the defaults of
    :func:`build_pregrasps`, cached for next time) those of the objects that never had them: what a policy trained
    on synthesised pre-grasps needs to play, evaluate or demo as it trained (its start poses and reward draw on
    them). Objects whose synthesis ran but left none that held are not synthesised again. Returns the names of the
    objects synthesised now."""
    spec = spec or load_humanoid_spec()
    attach_pregrasps(assets, spec=spec)
    todo = [a for a in assets if not a.meta.get("pregrasps") and not pregrasp_cache_path(a, spec).is_file()]
    if todo:
        build_pregrasps(todo, spec=spec, device=device, progress=progress)
    return [a.name for a in todo]
