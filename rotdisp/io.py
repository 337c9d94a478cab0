"""Files: provenance attributes, the one atomic writer, and the checks of paths before work.

Every file rotdisp writes -- NetCDF (:func:`write_netcdf`), PNG figures (:func:`save_figure`),
``.npz`` trajectory parts and checkpoints (:func:`save_npz`) -- goes through
:func:`atomic_write`: the content is written to a temporary file ``.<name>.<8 hex>.tmp`` in
the destination directory, given the mode a new file gets under the user's umask, fsynced,
renamed over the destination (atomic on POSIX) and the directory fsynced. A run killed at
any moment leaves either the old file or the new one under the final name, never a
truncated one; its temporary file is removed (:func:`remove_temporary_files`) by the next
write of the same path, and commands remove them as soon as their checks have passed. A write
that fails (a full disk: ``ENOSPC``, or netCDF's "HDF error"; a quota; an I/O error) is one
:class:`WriteFailed` line naming the file, the cause and the free space, and the old file stays;
``rotdisp`` exits with status 1 on it; :func:`check_room_for_copies` is the same line before work
where copies of files must fit first. :func:`memory_limit` is the most memory the process may
use (physical memory, ``ulimit -v``, the cgroup's limit), for checks before work and for
:func:`out_of_memory`, the one line of a ``MemoryError``. :class:`JobLog` is a workflow job's log
that sends what a full disk refuses to the job's stderr, so that its one line is still seen.

Commands check their paths before any work: :func:`check_output` (the directory exists and
takes new files, the path is no directory and none of the inputs), :func:`check_output_dir`,
:func:`check_input_file`; :func:`open_netcdf` turns an unreadable file into a one-line
``ValueError``.
"""

from __future__ import annotations

import io
import json
import os
import re
import secrets
import sys
from collections.abc import Callable, Iterable
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any

import rotdisp

CONVENTIONS = "CF-1.8"
#: suffix and random part of the temporary names (mkstemp's alphabet too, for older files)
_TEMP_RE = r"\.{name}\.[a-z0-9_]{{8}}\.tmp"
#: fsync, a module attribute so that tests can kill a process inside a write (before the rename)
_sync = os.fsync


def provenance(params: Any = None, **extra: Any) -> dict[str, Any]:
    """Global attributes that make an output file self-describing.

    ``params`` (a dataclass or mapping) is stored both as individual
    attributes (numbers and strings only) and as one JSON string
    ``parameters``; ``extra`` entries are added as they are.
    """
    attrs: dict[str, Any] = {"Conventions": CONVENTIONS, "rotdisp_version": rotdisp.__version__}
    if params is not None:
        mapping = asdict(params) if is_dataclass(params) else dict(params)
        attrs["parameters"] = json.dumps(mapping, sort_keys=True, default=str)
        for key, value in mapping.items():
            if isinstance(value, bool):
                attrs[key] = int(value)
            elif isinstance(value, (int, float, str)):
                attrs[key] = value
    attrs.update(extra)
    return attrs


# ---------------------------------------------------------------- the atomic writer
def umask() -> int:
    """The process's umask (read without changing it where Linux allows)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """Mode of a new regular file under the user's umask (0666 & ~umask)."""
    return 0o666 & ~umask()


def temporary_name(path: str | os.PathLike) -> Path:
    """A fresh temporary name for ``path``: ``.<name>.<8 hex>.tmp`` in the same directory."""
    path = Path(path)
    return path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")


def temporary_files(path: str | os.PathLike, name_pattern: str | None = None) -> list[Path]:
    """Temporary files of writes of ``path`` that did not finish (a killed process), in name order.

    ``name_pattern``: a regular expression for the final names instead of ``path``'s own name
    (the temporary files of any of them in ``path``'s directory)."""
    path = Path(path)
    name = re.escape(path.name) if name_pattern is None else f"(?:{name_pattern})"
    pattern = re.compile(_TEMP_RE.format(name=name))
    parent = path.parent
    if not parent.is_dir():
        return []
    return sorted(q for q in parent.iterdir() if pattern.fullmatch(q.name) and q.is_file())


def remove_temporary_files(path: str | os.PathLike, name_pattern: str | None = None) -> list[Path]:
    """Delete the :func:`temporary_files` of ``path``; returns what was removed."""
    found = temporary_files(path, name_pattern)
    for q in found:
        q.unlink(missing_ok=True)
    return found


def _fsync_path(path: Path, directory: bool = False) -> None:
    fd = os.open(path, os.O_RDONLY | (os.O_DIRECTORY if directory else 0))
    try:
        _sync(fd)
    finally:
        os.close(fd)


class WriteFailed(OSError):
    """A file could not be written (full disk, quota, I/O error, a read-only file system); its
    previous version, if any, is intact. The message is one line naming the file and the cause."""


def _free_bytes(directory: Path) -> int | None:
    try:
        st = os.statvfs(directory)
    except OSError:
        return None
    return st.f_bavail * st.f_frsize


def _write_failed(path: Path, err: BaseException, free: int | None) -> WriteFailed:
    reason = " ".join(str(err).split())[:200] or type(err).__name__
    room = "" if free is None else f"; {free} bytes free on its file system when it failed"
    kept = "its previous version is kept" if path.exists() else "nothing was written"
    return WriteFailed(f"could not write {str(path)!r} ({reason}{room}): {kept}")


#: what a copy of a file may take beyond its allocated size: a block for its directory entry and the
#: rounding of its length to whole blocks
_BLOCK = 4096


def copies_bytes(paths: Iterable[str | os.PathLike]) -> int:
    """Bytes that copies of the existing files among ``paths`` take: each file's allocated size or its
    length rounded up to whole 4 KiB blocks, whichever is more, and a block for its directory entry."""
    total = 0
    for p in map(Path, paths):
        try:
            st = p.stat()
        except FileNotFoundError:
            continue
        total += max(st.st_blocks * 512, -(-st.st_size // _BLOCK) * _BLOCK) + _BLOCK
    return total


def check_room_for_copies(paths: Iterable[str | os.PathLike], directory: str | os.PathLike, purpose: str) -> int:
    """The :func:`copies_bytes` of ``paths`` if the file system of ``directory`` (or of its nearest
    existing parent) has that much free, else :class:`WriteFailed`: one line naming the first file
    (and how many more), both numbers and ``purpose``, before anything is copied, so the files stay.
    A check before work, as Snakemake's backup of ``update()`` outputs wants (a copy of every old
    output to ``.snakemake/backups/`` before the job, which a full disk ends in a traceback)."""
    paths = [Path(p) for p in paths]
    need = copies_bytes(paths)
    if need == 0:
        return 0
    where = Path(directory)
    probe = where
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    free = _free_bytes(probe)
    if free is not None and free < need:
        existing = [p for p in paths if p.exists()]
        names = repr(str(existing[0])) + (f" and {len(existing) - 1} more" if len(existing) > 1 else "")
        raise WriteFailed(
            f"no room to {purpose}: copies of {names} take {need} bytes in {str(where)!r}, whose file "
            f"system has {free} bytes free; nothing was changed, the old files are kept (free some space "
            "and run again)"
        )
    return need


def atomic_write(path: str | os.PathLike, write: Callable[[Path], Any]) -> Path:
    """Write ``path`` atomically: ``write(tmp)`` fills the temporary file ``tmp`` (which exists, empty),
    then it gets the umask's mode, is fsynced and renamed over ``path``. On any exception the
    temporary file is removed and ``path`` is untouched; an ``OSError`` or ``RuntimeError`` (what
    netCDF/HDF5 raise on a full disk: "NetCDF: HDF error") becomes :class:`WriteFailed`, one line
    naming the file, the cause and the free space. The parent directory is created if missing;
    temporary files that killed writes of ``path`` left are removed first (one writer per path at
    a time, as in a workflow)."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_temporary_files(path)
        while True:
            tmp = temporary_name(path)
            try:
                os.close(os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600))
                break
            except FileExistsError:  # pragma: no cover (2^-32 chance)
                continue
    except OSError as err:
        raise _write_failed(path, err, None) from err
    try:
        write(tmp)
        os.chmod(tmp, file_mode())
        _fsync_path(tmp)
        os.replace(tmp, path)
    except BaseException as err:
        free = _free_bytes(path.parent) if isinstance(err, (OSError, RuntimeError)) else None
        tmp.unlink(missing_ok=True)
        if isinstance(err, (OSError, RuntimeError)) and not isinstance(err, WriteFailed):
            raise _write_failed(path, err, free) from err
        raise
    _fsync_path(path.parent, directory=True)
    return path


def write_netcdf(ds, path: str | os.PathLike, **to_netcdf_kwargs: Any) -> Path:
    """Write the ``xarray.Dataset`` ``ds`` to ``path`` atomically (:func:`atomic_write`)."""
    return atomic_write(path, lambda tmp: ds.to_netcdf(tmp, **to_netcdf_kwargs))


def save_figure(fig, path: str | os.PathLike, dpi: float) -> Path:
    """Write the matplotlib ``Figure`` ``fig`` as PNG to ``path`` atomically (:func:`atomic_write`)."""
    return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))


def save_npz(path: str | os.PathLike, **arrays) -> Path:
    """Write ``arrays`` as an uncompressed ``.npz`` file to ``path`` atomically (:func:`atomic_write`)."""
    import numpy as np

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    return atomic_write(path, write)


# ---------------------------------------------------------------- a job's log
class JobLog(io.TextIOBase):
    """A text stream into the log file ``path`` (created with the umask's mode, unbuffered) for a
    workflow job's messages; what the log cannot take (a full disk: the line saying so would be lost)
    goes to ``fallback`` (the process's stderr, which Snakemake shows) instead."""

    def __init__(self, path: str | os.PathLike, fallback=None):
        self.path = Path(path)
        self.fallback = sys.stderr if fallback is None else fallback
        try:
            self.fd: int | None = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        except OSError:
            self.fd = None

    def writable(self) -> bool:
        """Always: a line goes to the log or to the fallback."""
        return True

    def write(self, text: str) -> int:
        """Write ``text`` to the log; what it refuses, to the fallback stream."""
        data = text.encode("utf-8", errors="backslashreplace")
        while data and self.fd is not None:
            try:
                data = data[os.write(self.fd, data) :]
            except OSError:
                break
        if data:
            self.fallback.write(data.decode("utf-8", errors="replace"))
            self.fallback.flush()
        return len(text)

    def close(self) -> None:
        """Close the log file (the fallback stays open)."""
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
        super().close()


# ---------------------------------------------------------------- memory
def memory_limit() -> tuple[int, str] | None:
    """The most memory this process may use [bytes] and what sets it: the physical memory, the
    address-space limit (ulimit -v) or the cgroup's memory.max (a container, a Slurm job), whichever
    is least; None where none is known."""
    found = []
    try:
        found.append((os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"), "physical memory"))
    except (ValueError, OSError, AttributeError):
        pass
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY:
            found.append((soft, "ulimit -v"))
    except (ImportError, OSError, ValueError):
        pass
    try:
        with open("/proc/self/cgroup") as fh:
            lines = [line.strip().split(":", 2) for line in fh if line.count(":") >= 2]
    except OSError:
        lines = []
    for _, controllers, rel in lines:  # cgroup v2 ("0::/path") and v1's memory controller
        if controllers == "":
            candidate = Path("/sys/fs/cgroup", rel.lstrip("/"), "memory.max")
        elif "memory" in controllers.split(","):
            candidate = Path("/sys/fs/cgroup/memory", rel.lstrip("/"), "memory.limit_in_bytes")
        else:
            continue
        try:
            text = candidate.read_text().strip()
            if text != "max":
                found.append((int(text), "the cgroup's memory limit"))
        except (OSError, ValueError):
            pass
    return min(found) if found else None


def gib(n: float) -> str:
    """``n`` bytes as GiB, for messages."""
    return f"{n / 2**30:.3g} GiB"


def out_of_memory(err: MemoryError) -> str:
    """One line for a ``MemoryError``: numpy's own message (how much it asked for) and the limit, where known."""
    reason = " ".join(str(err).split())[:200] or "an allocation failed"
    limit = memory_limit()
    return f"out of memory ({reason})" + (
        "" if limit is None else f"; this process may use at most {gib(limit[0])} ({limit[1]})"
    )


# ---------------------------------------------------------------- paths checked before work
def _probe(directory: Path, name: str, what: str) -> None:
    """Create and remove a temporary file in ``directory``: the only sure test that it takes new files."""
    probe = temporary_name(directory / Path(name).name)
    try:
        os.close(os.open(probe, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600))
    except OSError as err:
        raise ValueError(f"{what}: cannot create files in directory {str(directory)!r} ({err.strerror})") from None
    probe.unlink(missing_ok=True)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return (a.exists() and b.exists() and os.path.samefile(a, b)) or a.resolve() == b.resolve()
    except OSError:
        return False


def check_output(path: str | os.PathLike, name: str = "output", inputs: Iterable[str | os.PathLike] = ()) -> Path:
    """``path`` as a Path if a file can be written there, else ``ValueError`` naming ``name`` and the path.

    Checked: not empty, not an existing directory or other non-regular file, not a read-only file
    (no write bit: protected by its owner), not the same file as any of ``inputs``, its directory
    exists and new files can be created in it.
    Nothing is left behind.
    """
    text = os.fspath(path)
    what = f"{name} = {text!r}"
    if not text.strip():
        raise ValueError(f"{what}: an empty path is no file name")
    p = Path(text)
    if p.is_dir():
        raise ValueError(f"{what} is a directory; give a file name")
    if p.exists() and not p.is_file():
        raise ValueError(f"{what} exists and is not a regular file")
    if p.is_file() and not p.stat().st_mode & 0o222:  # by its mode bits, which root's access() ignores
        raise ValueError(
            f"{what} is read-only (mode {p.stat().st_mode & 0o777:04o}): it is not replaced; make it "
            "writable (chmod u+w) or give another name"
        )
    for q in inputs:
        if _same_file(p, Path(q)):
            raise ValueError(f"{what} is also an input ({str(q)!r}); writing it would destroy that input")
    parent = p.parent
    if not parent.is_dir():
        problem = "is not a directory" if parent.exists() else "does not exist"
        raise ValueError(f"{what}: directory {str(parent)!r} {problem}")
    _probe(parent, p.name, what)
    return p


def check_output_dir(
    path: str | os.PathLike, name: str, files: Iterable[str] = (), inputs: Iterable[str | os.PathLike] = ()
) -> Path:
    """A directory that will receive ``files``: it exists as a directory or can be made in an existing
    writable one, and none of ``path/file`` is a directory or one of ``inputs``; else ``ValueError``."""
    text = os.fspath(path)
    what = f"{name} = {text!r}"
    if not text.strip():
        raise ValueError(f"{what}: an empty path is no directory name")
    p = Path(text)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{what} exists and is not a directory")
    if not p.exists():
        if not p.parent.is_dir():
            raise ValueError(f"{what}: directory {str(p.parent)!r} does not exist")
        _probe(p.parent, p.name, what)
        return p
    _probe(p, name, what)
    for f in files:
        check_output(p / f, f"{name} file", inputs)
    return p


def check_input_file(path: str | os.PathLike, name: str) -> Path:
    """``path`` if it is an existing, readable, non-empty regular file, else ``ValueError`` naming it."""
    text = os.fspath(path)
    what = f"{name} = {text!r}"
    p = Path(text)
    if not text.strip():
        raise ValueError(f"{what}: an empty path is no file name")
    if p.is_dir():
        raise ValueError(f"{what} is a directory, not a file")
    if not p.is_file():
        raise ValueError(f"{what} is not an existing file")
    if not os.access(p, os.R_OK):
        raise ValueError(f"{what} is not readable")
    if p.stat().st_size == 0:
        raise ValueError(f"{what} is empty (0 bytes)")
    return p


def open_netcdf(path: str | os.PathLike, name: str, **open_kwargs: Any):
    """``xarray.open_dataset(path)`` (lazy) after :func:`check_input_file`; a file that is not readable
    NetCDF (truncated, corrupt, another format) is a one-line ``ValueError`` naming it."""
    import xarray as xr

    p = check_input_file(path, name)
    try:
        return xr.open_dataset(p, engine="netcdf4", **open_kwargs)
    except (OSError, ValueError, RuntimeError, KeyError) as err:
        reason = " ".join(str(err).split())[:200] or type(err).__name__
        raise ValueError(f"{name} = {str(path)!r} is not a readable NetCDF file ({reason})") from None
