"""Building objects into the on-disk cache (``cache_dir()/objects``), in parallel, once per content.

A cache entry is keyed by what determines it: the pipeline version, the shape-code basis, the source
content (mesh file bytes or recipe text) and the processing settings. Entries are plain ``.npz`` files
(no pickle), written atomically, so parallel builders and repeated loads are safe.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
import time
import warnings
from collections.abc import Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from .._paths import cache_dir
from .._spawn import spawn_is_safe
from ._asset import ObjectAsset
from ._bps import bps_basis_digest, compute_bps
from ._errors import MeshError, MeshWarning, ObjectSetError
from ._procedural import Recipe
from ._process import ProcessCfg, asset_from_file

PIPELINE_VERSION = 1
"""Bumped whenever processing changes what an entry holds (invalidates every entry)."""


@dataclass(kw_only=True, frozen=True)
class ObjectSource:
    """One object to build: a procedural recipe or a mesh file, with its processing settings."""

    name: str
    """Object id inside its set."""
    family: str
    """Shape family."""
    split: str = "train"
    """"train", "val" or "test"."""
    recipe: Recipe | None = None
    """The recipe of a procedural object."""
    path: str | None = None
    """The mesh file of a user object."""
    cfg: ProcessCfg = field(default_factory=ProcessCfg)
    """Processing settings of a mesh file."""
    digest: str | None = None
    """sha256 of :meth:`content` when already known (a registered file that did not change)."""

    def content(self) -> bytes:
        """The bytes that determine the object (recipe text, or the file and its glTF buffers)."""
        if self.recipe is not None:
            return self.recipe.key().encode()
        if self.path is None:
            raise ValueError(f"object source {self.name!r} has neither a recipe nor a path")
        path = Path(self.path)
        try:
            data = path.read_bytes()
        except OSError as err:
            raise MeshError(f"{path}: cannot read the file ({err}); check that it exists and is readable") from err
        if path.suffix.lower() == ".gltf":  # external buffers are part of the mesh
            try:
                for buf in json.loads(data).get("buffers", []):
                    uri = buf.get("uri", "")
                    if uri and not uri.startswith("data:") and (path.parent / uri).is_file():
                        data += (path.parent / uri).read_bytes()
            except (ValueError, AttributeError):
                pass  # unreadable JSON: the reader reports it
        return data

    def key(self, basis_digest: str) -> str:
        """Cache key (hex sha256)."""
        h = hashlib.sha256()
        settings = {} if self.recipe is not None else self.cfg.to_dict()
        head = {"v": PIPELINE_VERSION, "bps": basis_digest, "name": self.name, "family": self.family, "cfg": settings}
        h.update(json.dumps(head, sort_keys=True).encode())
        h.update(bytes.fromhex(self.content_digest()))
        return h.hexdigest()

    def content_digest(self) -> str:
        """sha256 (hex) of the source content; reads the file only when :attr:`digest` is unknown."""
        return self.digest or hashlib.sha256(self.content()).hexdigest()

    def build(self) -> ObjectAsset:
        """Process the source into an asset (no shape code): may take seconds (CoACD)."""
        if self.recipe is not None:
            return self.recipe.build()
        asset = asset_from_file(self.path, name=self.name, family=self.family, cfg=self.cfg)
        return asset


@dataclass(kw_only=True)
class BuildReport:
    """What :func:`build_objects` did."""

    assets: list[ObjectAsset | None]
    """One per source, in order (None where it failed)."""
    cached: int = 0
    """Sources loaded from the cache."""
    built: int = 0
    """Sources processed now."""
    failures: dict[str, str] = field(default_factory=dict)
    """Source name -> error message."""
    seconds: float = 0.0
    """Wall time [s]."""
    build_seconds: dict[str, float] = field(default_factory=dict)
    """Source name -> processing time of the ones built now [s]."""


def objects_cache_dir() -> Path:
    """Folder of processed objects: ``cache_dir()/objects``."""
    path = cache_dir() / "objects"
    path.mkdir(parents=True, exist_ok=True)
    return path


def cache_path(source: ObjectSource, digest: str | None = None) -> Path:
    """Where the processed form of ``source`` lives (whether or not it exists yet)."""
    return objects_cache_dir() / f"{source.key(digest or bps_basis_digest())}.npz"


def save_asset(path: Path, asset: ObjectAsset) -> None:
    """Write an asset as a pickle-free ``.npz`` (atomically: a temporary file, then a rename)."""
    counts = np.array([len(h) for h in asset.hulls], dtype=np.int32)
    info = {"name": asset.name, "family": asset.family, "density": asset.density, "friction": asset.friction, "meta": asset.meta}
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
    with open(tmp, "wb") as fh:
        np.savez(
            fh,
            hull_vertices=np.concatenate(asset.hulls).astype(np.float32),
            hull_counts=counts,
            vertices=np.asarray(asset.vertices, np.float32),
            faces=np.asarray(asset.faces, np.int32),
            bps=np.asarray(asset.bps, np.float32),
            info=np.frombuffer(json.dumps(info).encode(), dtype=np.uint8),
        )
    os.replace(tmp, path)


def load_asset(path: Path) -> ObjectAsset:
    """Read an asset written by :func:`save_asset`."""
    with np.load(path, allow_pickle=False) as z:
        info = json.loads(z["info"].tobytes().decode())
        splits = np.cumsum(z["hull_counts"])[:-1]
        hulls = list(np.split(z["hull_vertices"], splits))
        return ObjectAsset(
            name=info["name"],
            family=info["family"],
            hulls=hulls,
            vertices=z["vertices"],
            faces=z["faces"],
            density=float(info["density"]),
            friction=float(info["friction"]),
            bps=z["bps"],
            meta=info["meta"],
        )


def build_objects(
    sources: Sequence[ObjectSource],
    *,
    device: str = "cpu",
    workers: int | None = None,
    progress: bool | None = None,
    use_cache: bool = True,
    desc: str = "objects",
) -> BuildReport:
    """Load each source from the cache, processing (in parallel) and caching the ones not there yet.

    Args:
        sources: what to build.
        device: Warp device of the shape-code kernel.
        workers: processes for the build (None: one per CPU core; 1: in this process).
        progress: show a tqdm bar (None: when 8 or more objects need processing).
        use_cache: False processes everything again (and overwrites the entries).
        desc: label of the progress bar.
    """
    start = time.perf_counter()
    digest = bps_basis_digest()
    report = BuildReport(assets=[None] * len(sources))
    paths: list[Path | None] = [None] * len(sources)
    todo = []
    for k, src in enumerate(sources):
        try:
            paths[k] = cache_path(src, digest)
        except MeshError as err:
            report.failures[src.name] = str(err)
            continue
        if use_cache and paths[k].is_file():
            try:
                report.assets[k] = load_asset(paths[k])
                report.cached += 1
                continue
            except (OSError, ValueError, KeyError) as err:  # a damaged entry: rebuild it
                warnings.warn(f"cache entry {paths[k]} is unreadable ({err}); rebuilding", MeshWarning, stacklevel=2)
        todo.append(k)
    if todo:
        results = _run(sources, todo, workers=workers, progress=progress, desc=desc)
        built = []
        for k, (asset, error, caught, seconds) in zip(todo, results):
            for msg in caught:
                warnings.warn(msg, MeshWarning, stacklevel=2)
            if error is not None:
                report.failures[sources[k].name] = error
                continue
            asset.meta["warnings"] = caught
            report.assets[k] = asset
            report.build_seconds[sources[k].name] = seconds
            built.append(k)
        if built:
            codes = compute_bps([report.assets[k] for k in built], device=device)
            for k, code in zip(built, codes):
                report.assets[k].bps = code
                save_asset(paths[k], report.assets[k])
        report.built = len(built)
    report.seconds = time.perf_counter() - start
    return report


def _build_one(source: ObjectSource) -> tuple[ObjectAsset | None, str | None, list[str], float]:
    """Worker: (asset, error message, warning messages, seconds)."""
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MeshWarning)
        try:
            asset = source.build()
            error = None
        except MeshError as err:
            asset, error = None, str(err)
        except Exception as err:  # a reader or CoACD failure on odd input: report it, keep building the rest
            asset, error = None, f"{source.path or source.name}: processing failed ({type(err).__name__}: {err})"
    msgs = [str(w.message) for w in caught if issubclass(w.category, MeshWarning)]
    return asset, error, msgs, time.perf_counter() - t0


def _run(sources, todo, *, workers, progress, desc):
    """Build ``sources[k]`` for each k in ``todo`` (in worker processes when there are several), with a tqdm bar
    over the files that names the one being processed and ticks its clock while a long one runs."""
    from tqdm import tqdm

    workers = min(os.cpu_count() or 1, len(todo)) if workers is None else max(1, min(workers, len(todo)))
    show = len(todo) >= 8 if progress is None else progress
    results: list = [None] * len(todo)
    with tqdm(total=len(todo), desc=desc, unit="obj", disable=not show) as bar, _ticking(bar):
        if workers == 1 or len(todo) < 4 or not spawn_is_safe():
            for i, k in enumerate(todo):
                bar.set_postfix_str(_label(sources[k]))
                results[i] = _build_one(sources[k])
                bar.update()
            return results
        # spawn: workers import only numpy/trimesh/coacd, never a parent's Warp/torch/OpenMP state
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), initializer=_worker_init) as pool:
            # longest first (CoACD sources, then many-part ones) keeps the cores busy to the end
            order = sorted(range(len(todo)), key=lambda i: -_cost(sources[todo[i]]))
            futures = {pool.submit(_build_one, sources[todo[i]]): i for i in order}
            pending = list(futures)  # in submission order: the first one not done has run the longest
            try:
                while pending:
                    bar.set_postfix_str(_label(sources[todo[futures[pending[0]]]]))
                    done, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in done:
                        results[futures[fut]] = fut.result()
                        bar.update()
                    pending = [f for f in pending if f not in done]
            except BrokenProcessPool as err:
                raise ObjectSetError(
                    f"the object build workers died before finishing ({err}). Where this runs from a script, "
                    "put the script's code under `if __name__ == \"__main__\":` (workers are spawned and import the "
                    "script again), or pass workers=1; objects built so far stay in the cache"
                ) from err
        bar.set_postfix_str("")
    return results


def _label(source: ObjectSource) -> str:
    """The name a progress bar shows for a source: its file's name, or the procedural object's."""
    return Path(source.path).name if source.path else source.name


@contextmanager
def _ticking(bar, interval: float = 1.0):
    """Refresh ``bar`` every ``interval`` seconds while the block runs, so that its clock moves during a file
    that takes minutes (CoACD) instead of standing still until the file is done."""
    stop = threading.Event()

    def tick():
        while not stop.wait(interval):
            bar.refresh()

    thread = threading.Thread(target=tick, daemon=True)
    if not bar.disable:
        thread.start()
    try:
        yield
    finally:
        stop.set()
        if thread.is_alive():
            thread.join()


def _worker_init() -> None:
    """One OpenMP thread per worker: CoACD's threads would otherwise oversubscribe the cores."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def _cost(source: ObjectSource) -> float:
    """Rough relative build cost, for scheduling."""
    if source.recipe is None or source.recipe.decomposed:
        return 100.0
    return float(source.recipe.part_count() or 1)
