"""Named object sets: the shipped ``procedural`` set and user folders of meshes, with fixed splits.

User sets live in a registry, ``cache_dir()/objects/sets.json``: the folder, the processing settings,
each object's file, family and split, and a summary (sizes, part counts) taken when it was added, so
describing a set never needs processing.
"""

from __future__ import annotations

import json
import os
import re
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ._asset import ObjectAsset
from ._bps import bps_basis_digest
from ._cache import ObjectSource, build_objects, cache_path, objects_cache_dir
from ._errors import MeshError, ObjectSetError
from ._mesh import MESH_SUFFIXES
from ._procedural import PROCEDURAL_SEED, family_splits, procedural_recipes
from ._process import ProcessCfg

PROCEDURAL = "procedural"
"""Name of the shipped set (generated from recipes, nothing to download)."""
SPLITS = ("train", "val", "test", "all")
"""Split names; "all" is their union."""
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def registry_path() -> Path:
    """The user-set registry file."""
    return objects_cache_dir() / "sets.json"


def _read_registry() -> dict:
    path = registry_path()
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text())
    except ValueError as err:
        raise ObjectSetError(f"object-set registry {path} is not valid JSON ({err}); delete it and add the sets again") from err


def _write_registry(reg: dict) -> None:
    path = registry_path()
    tmp = path.with_name(f".sets.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(reg, indent=1, sort_keys=True))
    os.replace(tmp, path)


def object_set_names() -> list[str]:
    """Every known set: ``procedural`` first, then the user sets in name order."""
    return [PROCEDURAL, *sorted(_read_registry())]


def object_sources(name: str = PROCEDURAL, split: str = "all") -> list[ObjectSource]:
    """What a set's split is made of (no processing)."""
    if split not in SPLITS:
        raise ObjectSetError(f"unknown split {split!r}; use one of {', '.join(SPLITS)}")
    if name == PROCEDURAL:
        sources = [ObjectSource(name=r.name, family=r.family, split=r.split, recipe=r) for r in procedural_recipes(PROCEDURAL_SEED)]
    else:
        entry = _entry(name)
        cfg = ProcessCfg(**entry["cfg"])
        root = Path(entry["folder"])
        sources = [
            ObjectSource(name=o["name"], family=o["family"], split=o["split"], path=str(root / o["file"]), cfg=cfg,
                         digest=_known_digest(root / o["file"], o))
            for o in entry["objects"]
        ]
    return [s for s in sources if split == "all" or s.split == split]


def load_objects(
    name: str = PROCEDURAL,
    split: str = "train",
    *,
    families: Sequence[str] | None = None,
    limit: int | None = None,
    device: str = "cpu",
    workers: int | None = None,
    progress: bool | None = None,
) -> list[ObjectAsset]:
    """The objects of a set's split, processed once and then read from the cache, shape codes included.

    Args:
        name: set name (``procedural`` or one added with :func:`add_object_set`).
        split: "train", "val", "test" or "all".
        families: keep only these families.
        limit: at most this many, taken round-robin over the families (a varied sample).
        device: Warp device of the shape-code kernel.
        workers: build processes (None: one per core).
        progress: tqdm bar (None: when many objects need processing).

    The result is what :class:`omnigrasp.sim.Scene` takes as ``objects``.
    """
    sources = object_sources(name, split)
    if families is not None:
        unknown = sorted(set(families) - {s.family for s in object_sources(name, "all")})
        if unknown:
            raise ObjectSetError(f"set {name!r} has no families {unknown}; see `omnigrasp objects show {name}`")
        sources = [s for s in sources if s.family in set(families)]
    if limit is not None:
        sources = round_robin(sources, limit)
    report = build_objects(sources, device=device, workers=workers, progress=progress, desc=f"{name}/{split}")
    if report.failures:
        first = next(iter(report.failures.values()))
        raise ObjectSetError(f"{len(report.failures)} object(s) of set {name!r} failed to build; first: {first}")
    return [a for a in report.assets if a is not None]


def _known_digest(path: Path, record: dict) -> str | None:
    """The content hash taken when the file was added, while the file is unchanged (same size and
    modification time) or gone (its cached object still serves); None when it changed: hash it again."""
    try:
        st = path.stat()
    except OSError:
        return record.get("sha256")
    if st.st_size == record.get("bytes") and st.st_mtime_ns == record.get("mtime_ns"):
        return record.get("sha256")
    return None


def round_robin(sources: Sequence[ObjectSource], limit: int) -> list[ObjectSource]:
    """Up to ``limit`` sources, one family at a time in turn, keeping each family's order."""
    by_family: dict[str, list[ObjectSource]] = {}
    for s in sources:
        by_family.setdefault(s.family, []).append(s)
    out: list[ObjectSource] = []
    queues = list(by_family.values())
    i = 0
    while len(out) < limit and any(queues):
        q = queues[i % len(queues)]
        if q:
            out.append(q.pop(0))
        i += 1
    return out


def describe_object_set(name: str = PROCEDURAL, split: str = "all") -> dict:
    """Counts, families, sizes and part counts of a set, without processing anything.

    Part counts of objects that only CoACD can tell are taken from the cache where built
    (``hulls_known`` says how many are known).
    """
    sources = object_sources(name, split)
    if name == PROCEDURAL:
        kind, where = "procedural", f"recipes (seed {PROCEDURAL_SEED}), built into {objects_cache_dir()}"
        rows = []
        digest = bps_basis_digest()
        for s in sources:
            r = s.recipe
            hulls = r.part_count()
            path = cache_path(s, digest)
            cached = path.is_file()
            if hulls is None and cached:
                with np.load(path, allow_pickle=False) as z:
                    hulls = len(z["hull_counts"])
            rows.append({"name": s.name, "family": s.family, "split": s.split, "size": float(r.extents().max()),
                         "hulls": hulls, "cached": cached})
    else:
        entry = _entry(name)
        kind, where = "folder", entry["folder"]
        summary = {o["name"]: o for o in entry["objects"]}
        digest = bps_basis_digest()
        rows = [{"name": s.name, "family": s.family, "split": s.split, "size": summary[s.name]["size"],
                 "hulls": summary[s.name]["hulls"], "cached": _is_cached(s, digest)} for s in sources]
    out = {"name": name, "kind": kind, "source": where, "split": split, "count": len(rows)}
    out["splits"] = dict(Counter(r["split"] for r in rows))
    out["cached"] = sum(r["cached"] for r in rows)
    out["families"] = {}
    for fam in dict.fromkeys(r["family"] for r in rows):
        sel = [r for r in rows if r["family"] == fam]
        out["families"][fam] = _stats(sel)
    out.update(_stats(rows))
    if name != PROCEDURAL:
        out["failed"] = _entry(name).get("failed", {})
    return out


def _is_cached(source: ObjectSource, digest: str) -> bool:
    try:
        return cache_path(source, digest).is_file()
    except MeshError:  # a changed file that can no longer be read
        return False


def _stats(rows: list[dict]) -> dict:
    sizes = [r["size"] for r in rows]
    hulls = [r["hulls"] for r in rows if r["hulls"] is not None]
    out = {"count": len(rows), "size_min_m": round(min(sizes), 4) if sizes else None, "size_max_m": round(max(sizes), 4) if sizes else None,
           "hulls_known": len(hulls)}
    if hulls:
        out.update({"hulls_min": int(min(hulls)), "hulls_max": int(max(hulls)), "hulls_mean": round(float(np.mean(hulls)), 2)})
    return out


def check_new_object_set(name: str, folder: str | Path, *, val: float = 0.1, test: float = 0.1,
                         overwrite: bool = False) -> tuple[Path, list[Path]]:
    """Raise :class:`ObjectSetError` if :func:`add_object_set` would refuse these arguments (a bad or taken name,
    split shares out of range, no folder, no mesh files), before any file is processed; returns the folder and its
    mesh files."""
    if not _NAME.match(name):
        raise ObjectSetError(f"set name {name!r} must be letters, digits, '_', '-' or '.', starting with a letter or digit")
    if name == PROCEDURAL:
        raise ObjectSetError(f"{PROCEDURAL!r} is the shipped set; choose another name")
    reg = _read_registry()
    if name in reg and not overwrite:
        raise ObjectSetError(f"set {name!r} exists (from {reg[name]['folder']}); remove it first or pass overwrite (--force)")
    if not 0.0 <= val < 1.0 or not 0.0 <= test < 1.0 or val + test >= 1.0:
        raise ObjectSetError(f"val ({val}) and test ({test}) fractions must be in [0, 1) with a sum under 1")
    root = Path(folder).expanduser().resolve()
    if not root.is_dir():
        raise ObjectSetError(f"{root}: not a folder; pass a folder of mesh files")
    files = sorted(p for p in root.rglob("*") if p.is_file() and p.suffix.lower() in MESH_SUFFIXES and not p.name.startswith("."))
    if not files:
        raise ObjectSetError(f"{root}: no mesh files ({', '.join(MESH_SUFFIXES)}) found")
    return root, files


def add_object_set(
    name: str,
    folder: str | Path,
    *,
    cfg: ProcessCfg | None = None,
    val: float = 0.1,
    test: float = 0.1,
    seed: int = 0,
    overwrite: bool = False,
    device: str = "cpu",
    workers: int | None = None,
    progress: bool | None = None,
) -> dict:
    """Turn a folder of meshes into a named set: process every file into the cache, fix the splits, register.

    Files are found recursively (obj, stl, ply, glb, gltf, off); a file's family is its first-level
    subfolder (``custom`` for files at the top). Files that fail are listed in the result (``failed``)
    and left out. Splits: per family, ``round(val·n)`` and ``round(test·n)`` objects (none for families
    under 3) by a seeded permutation, the rest train. Returns :func:`describe_object_set`'s summary.
    """
    cfg = cfg or ProcessCfg()
    root, files = check_new_object_set(name, folder, val=val, test=test, overwrite=overwrite)
    rel = [p.relative_to(root) for p in files]
    stems = [r.with_suffix("").as_posix() for r in rel]
    dup = {s for s, c in Counter(stems).items() if c > 1}
    names = [r.as_posix() if s in dup else s for r, s in zip(rel, stems)]
    fams = [r.parts[0] if len(r.parts) > 1 else "custom" for r in rel]
    sources = [ObjectSource(name=n, family=f, path=str(p), cfg=cfg) for n, f, p in zip(names, fams, files)]
    report = build_objects(sources, device=device, workers=workers, progress=progress, desc=f"add {name}")
    objects, failed = [], {}
    for src, r, asset in zip(sources, rel, report.assets):
        if asset is None:
            failed[r.as_posix()] = report.failures.get(src.name, "failed")
            continue
        st = Path(src.path).stat()
        objects.append({"name": src.name, "file": r.as_posix(), "family": src.family, "size": float(asset.extents.max()),
                        "hulls": asset.hull_count, "sha256": src.content_digest(), "bytes": st.st_size,
                        "mtime_ns": st.st_mtime_ns})
    if not objects:
        first = next(iter(failed.values()))
        raise ObjectSetError(f"{root}: none of {len(files)} mesh files could be processed; first error: {first}")
    rng_fams = sorted({o["family"] for o in objects})
    for fi, fam in enumerate(rng_fams):
        members = [o for o in objects if o["family"] == fam]
        labels = family_splits(len(members), np.random.default_rng([seed, fi]), val=val, test=test)
        for o, label in zip(members, labels):
            o["split"] = label
    reg = _read_registry()
    reg[name] = {"folder": str(root), "cfg": cfg.to_dict(), "objects": objects, "failed": failed, "seed": seed,
                 "added": time.strftime("%Y-%m-%dT%H:%M:%S")}
    _write_registry(reg)
    return describe_object_set(name)


def remove_object_set(name: str) -> None:
    """Forget a user set (its cached objects stay until the cache folder is cleared)."""
    reg = _read_registry()
    if name not in reg:
        raise ObjectSetError(f"no user set {name!r}; known sets: {', '.join(object_set_names())}")
    del reg[name]
    _write_registry(reg)


def _entry(name: str) -> dict:
    reg = _read_registry()
    if name not in reg:
        raise ObjectSetError(f"unknown object set {name!r}; known sets: {', '.join([PROCEDURAL, *sorted(reg)])} "
                             "(add one with `omnigrasp objects add NAME DIR`)")
    return reg[name]

