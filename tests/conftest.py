"""Shared test setup: quiet Warp, CPU device, a private cache folder."""

import os

import pytest
import warp as wp

from omnigrasp._warp import quiet_warp

quiet_warp()
wp.init()


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory):
    """Keep the object cache of tests away from the user's (unless OMNIGRASP_CACHE is set)."""
    if "OMNIGRASP_CACHE" not in os.environ:
        os.environ["OMNIGRASP_CACHE"] = str(tmp_path_factory.mktemp("omnigrasp_cache"))
    yield
