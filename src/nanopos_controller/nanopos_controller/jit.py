"""One place for numba settings of the per-sample code (control kernels and the rig's loop).

Compiled functions are cached on disk. numba keys a cached function by its own source file
only, so a change in a kernel it calls from another file would not invalidate it; the cache
folder is therefore keyed by a hash of every module of the two packages that holds compiled
code (those that use numba), and of no other: an edit of a node or a settings module keeps
the cache, which takes tens of seconds to rebuild.
"""
from __future__ import annotations

import hashlib
import os
import pathlib

import numba

__all__ = ["jit", "cache_dir"]

_HERE = pathlib.Path(__file__).resolve().parent


def _sources_hash() -> str:
    import nanopos_plant  # the rig's loop calls these kernels; both packages key the cache

    files = sorted(_HERE.glob("*.py")) + sorted(
        pathlib.Path(nanopos_plant.__file__).resolve().parent.glob("*.py"))
    digest = hashlib.sha256()
    for path in files:
        text = path.read_bytes()
        if b"jit" in text or b"numba" in text:
            digest.update(path.name.encode())
            digest.update(text)
    return digest.hexdigest()[:16]


def cache_dir() -> str:
    base = os.environ.get("NANOPOS_NUMBA_CACHE",
                          os.path.join(os.path.expanduser("~"), ".cache", "nanopos-numba"))
    return os.path.join(base, _sources_hash())


numba.config.CACHE_DIR = cache_dir()


def jit(function):
    """Compile a per-sample function with numba (no Python objects, cached on disk)."""
    return numba.njit(cache=True, nogil=True)(function)
