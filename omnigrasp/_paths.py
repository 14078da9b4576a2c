"""Where the package finds its shipped data and where it caches what it computes."""

from __future__ import annotations

import os
from pathlib import Path

_PKG = Path(__file__).resolve().parent


def assets_dir() -> Path:
    """The folder of shipped data: ``assets/`` of a source checkout, or its copy inside the wheel."""
    for candidate in (_PKG.parent / "assets", _PKG / "_assets"):
        if (candidate / "smplx_humanoid.yaml").is_file():
            return candidate
    raise FileNotFoundError(
        f"omnigrasp's assets folder is missing (looked in {_PKG.parent / 'assets'} and {_PKG / '_assets'}); "
        "reinstall the package (pip install -e . from the source checkout)."
    )


def shipped_prior_path() -> Path:
    """The motion prior shipped with the package: ``assets/priors/pulsex_small.pt``."""
    return assets_dir() / "priors" / "pulsex_small.pt"


def shipped_policy_path() -> Path:
    """The grasp policy shipped with the package: ``assets/policies/grasp_lift.pt`` (its record beside it)."""
    return assets_dir() / "policies" / "grasp_lift.pt"


def cache_dir() -> Path:
    """Root of the on-disk cache (processed objects, ...): ``$OMNIGRASP_CACHE`` or ``~/.cache/omnigrasp``."""
    root = os.environ.get("OMNIGRASP_CACHE")
    path = Path(root) if root else Path.home() / ".cache" / "omnigrasp"
    path.mkdir(parents=True, exist_ok=True)
    return path


def repo_root() -> Path | None:
    """The source checkout holding this package, if it runs from one (editable install)."""
    root = _PKG.parent
    return root if (root / "pyproject.toml").is_file() and (root / "benchmarks").is_dir() else None
