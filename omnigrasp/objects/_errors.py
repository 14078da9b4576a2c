"""Errors and warnings of the object pipeline."""

from __future__ import annotations


class MeshError(ValueError):
    """A mesh file that cannot become a simulated object; the message names the file and the fix."""


class MeshWarning(UserWarning):
    """A mesh that was accepted with a caveat (not watertight, decimated, hull simplified, ...)."""


class ObjectSetError(ValueError):
    """An unknown, duplicate or malformed object set, split or registry entry."""
