"""Shared test setup: quiet Warp, CPU device, a private cache folder."""

import os

import pytest
import warp as wp

from omnigrasp.warp_setup import quiet_warp

quiet_warp()
wp.init()


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory):
    """Keep the object cache of tests away from the user's (unless OMNIGRASP_CACHE is set)."""
    if "OMNIGRASP_CACHE" not in os.environ:
        os.environ["OMNIGRASP_CACHE"] = str(tmp_path_factory.mktemp("omnigrasp_cache"))
    yield


@pytest.fixture
def unlimited_humanoid_table(tmp_path):
    """The shipped humanoid table with ``effort_limit: null`` (unlimited PD torques), as a file path."""
    from omnigrasp.sim import load_humanoid_spec

    table = load_humanoid_spec()
    text = table.source.read_text()
    limit = f"effort_limit: {table.effort_limit}"
    assert limit in text
    path = tmp_path / "unlimited.yaml"
    path.write_text(text.replace(limit, "effort_limit: null"))
    return path
