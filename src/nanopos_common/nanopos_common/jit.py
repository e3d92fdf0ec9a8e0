"""One place for the numba settings of the per-sample code (control laws, the rig's loop, the
estimators' inner loops).

Compiled functions are cached on disk. numba keys a cached function by its own source file
only, so a change in a function it calls from another file would not invalidate it; the cache
folder is therefore keyed by a hash of every module of the project's packages that holds
compiled code (those that mention numba or ``jit``), and of no other: an edit of a node or a
settings module keeps the cache, which takes tens of seconds to rebuild. The packages are
found by name, without importing them.
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import pathlib

import numba

__all__ = ["jit", "cache_dir"]

# the packages with compiled code; one cache key over all of them, since they call each other
COMPILED_PACKAGES = ("nanopos_common", "nanopos_plant", "nanopos_controller",
                     "nanopos_estimator", "nanopos_rig")


def _package_folder(name: str) -> pathlib.Path | None:
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        return None
    return pathlib.Path(list(spec.submodule_search_locations)[0]).resolve()


def _sources_hash() -> str:
    digest = hashlib.sha256()
    for name in COMPILED_PACKAGES:
        folder = _package_folder(name)
        if folder is None:
            continue
        for path in sorted(folder.glob("*.py")):
            text = path.read_bytes()
            if b"jit" in text or b"numba" in text:
                digest.update(f"{name}/{path.name}".encode())
                digest.update(text)
    return digest.hexdigest()[:16]


def cache_dir() -> str:
    base = os.environ.get("NANOPOS_NUMBA_CACHE",
                          os.path.join(os.path.expanduser("~"), ".cache", "nanopos-numba"))
    return os.path.join(base, _sources_hash())


numba.config.CACHE_DIR = cache_dir()


def jit(function=None, *, error_model: str = "python"):
    """Compile a per-sample function with numba (no Python objects, cached on disk, GIL
    released). ``error_model="numpy"`` lets a division by zero give inf/NaN instead of
    raising, as the estimators' inner loops need; use as ``@jit`` or
    ``@jit(error_model="numpy")``."""
    def compile_(f):
        return numba.njit(cache=True, nogil=True, error_model=error_model)(f)

    return compile_ if function is None else compile_(function)
