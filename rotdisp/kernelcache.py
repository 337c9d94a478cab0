"""Numba on-disk cache invalidated when *any* kernel module of a group changes.

Numba's ``cache=True`` keys a function's cached machine code on its own source file only,
but a cached kernel that calls kernels from other files embeds their code: the Monte Carlo
kernel inlines the random streams of ``rng.py``; the DEM's ``run_block`` calls
``compute_forces``, which calls ``wall_forces`` and ``contact_force``. After editing
``rng.py`` or ``walls.py`` alone, a stale kernel would run the old code (or, with changed
array shapes, write out of bounds). This module registers cache locators whose source stamp
combines the hashes of all kernel modules of the function's group (:data:`KERNEL_GROUPS`), so
that editing one of them recompiles every kernel of the group once.

Every kernel module imports this module before defining its ``@njit(cache=True)``
functions (locators are chosen when the decorator runs). If numba's (private) locator
registry is not found, numba's default per-file invalidation applies.
"""

from __future__ import annotations

import hashlib
from functools import cache
from pathlib import Path

_ROOT = Path(__file__).resolve().parent
#: the one home of the modules' roles, by sub-package: ``kernel``, the modules whose compiled code ends
#: up inside other modules' kernels (one cache group, :data:`KERNEL_GROUPS`); ``analysis``, the DEM's
#: trajectory analysis and plots (an edit reruns the analyses, not the runs: every other module of
#: ``dem`` is the run's code, :func:`rotdisp.sweep.dem.run_code`)
MODULE_ROLES = {
    "montecarlo": {"kernel": ("rng", "kernel")},
    "dem": {
        "kernel": ("contact", "walls", "neighbour", "forces", "integrate", "state", "drum", "engine"),
        "analysis": ("analysis", "analysis_cli", "rmsd", "surface", "passages", "cycles", "plots"),
    },
}
#: folder -> the modules whose compiled code ends up inside other modules' kernels
KERNEL_GROUPS = {_ROOT / package: roles["kernel"] for package, roles in MODULE_ROLES.items()}


def kernels_stamp(folder: Path) -> str:
    """SHA-256 over the sources of the kernel group in ``folder`` (and this file)."""
    h = hashlib.sha256(Path(__file__).read_bytes())
    for name in KERNEL_GROUPS[folder]:
        path = folder / f"{name}.py"
        h.update(name.encode())
        h.update(path.read_bytes() if path.exists() else b"")
    return h.hexdigest()


@cache
def _group_of(py_file: str) -> Path | None:
    try:
        folder = Path(py_file).resolve().parent
    except OSError:
        return None
    return folder if folder in KERNEL_GROUPS and Path(py_file).stem in KERNEL_GROUPS[folder] else None


def _wrap(base):
    class KernelGroupLocator(base):
        @classmethod
        def from_function(cls, py_func, py_file):
            if _group_of(py_file) is None:
                return None
            return super().from_function(py_func, py_file)

        def get_source_stamp(self):
            return (super().get_source_stamp(), kernels_stamp(_group_of(self._py_file)))

    KernelGroupLocator.__name__ = f"KernelGroup{base.__name__}"
    return KernelGroupLocator


def _install() -> bool:
    try:
        from numba.core import caching

        classes = caching.CacheImpl._locator_classes
        bases = (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator, caching.UserWideCacheLocator)
    except (ImportError, AttributeError):  # another numba layout: default invalidation
        return False
    if not any(getattr(c, "__name__", "").startswith("KernelGroup") for c in classes):
        classes[:0] = [_wrap(b) for b in bases]
    return True


INSTALLED = _install()


def sources_stamp(*names: str) -> str:
    """SHA-256 over the sources of the named parts of the package (module files such as
    ``"geometry.py"`` or sub-packages such as ``"montecarlo"``, relative to ``rotdisp/``).

    The workflow passes it to a rule as a parameter, so that editing the code a job runs reruns
    the job (Snakemake's params trigger), not only a version bump.
    """
    h = hashlib.sha256()
    for name in names:
        path = _ROOT / name
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        if not files or not all(f.is_file() for f in files):
            raise ValueError(f"sources_stamp: {name!r} is not a module or sub-package of rotdisp")
        for f in files:
            h.update(str(f.relative_to(_ROOT)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()
