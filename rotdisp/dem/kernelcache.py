"""Numba on-disk cache that is invalidated when *any* DEM kernel module changes.

Numba's ``cache=True`` keys a function's cached machine code on its own source file only,
but a cached kernel that calls kernels from other files (``run_block`` calls
``compute_forces``, which calls ``wall_forces`` and ``contact_force``) embeds their code:
after editing ``walls.py`` alone, a stale ``run_block`` would run the old wall law (or,
with changed array shapes, write out of bounds). This module registers cache locators for
the files of :mod:`rotdisp.dem` whose source stamp combines the hashes of all kernel
modules, so that editing one of them recompiles every DEM kernel once.

Every kernel module imports this module before defining its ``@njit(cache=True)``
functions (locators are chosen when the decorator runs). If numba's (private) locator
registry is not found, numba's default per-file invalidation applies.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

#: the modules whose compiled code ends up inside other modules' kernels
KERNEL_MODULES = ("contact", "walls", "neighbour", "forces", "integrate", "engine")
_DIR = Path(__file__).resolve().parent


def kernels_stamp() -> str:
    """SHA-256 over the sources of :data:`KERNEL_MODULES` (and this file)."""
    h = hashlib.sha256()
    for name in (*KERNEL_MODULES, "kernelcache"):
        path = _DIR / f"{name}.py"
        h.update(name.encode())
        h.update(path.read_bytes() if path.exists() else b"")
    return h.hexdigest()


def _wrap(base):
    class DEMKernelLocator(base):
        @classmethod
        def from_function(cls, py_func, py_file):
            try:
                if Path(py_file).resolve().parent != _DIR:
                    return None
            except OSError:
                return None
            return super().from_function(py_func, py_file)

        def get_source_stamp(self):
            return (super().get_source_stamp(), kernels_stamp())

    DEMKernelLocator.__name__ = f"DEMKernel{base.__name__}"
    return DEMKernelLocator


def _install() -> bool:
    try:
        from numba.core import caching

        classes = caching.CacheImpl._locator_classes
        bases = (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator, caching.UserWideCacheLocator)
    except (ImportError, AttributeError):  # another numba layout: default invalidation
        return False
    if not any(getattr(c, "__name__", "").startswith("DEMKernel") for c in classes):
        classes[:0] = [_wrap(b) for b in bases]
    return True


INSTALLED = _install()
