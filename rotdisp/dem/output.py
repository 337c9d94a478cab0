"""Trajectory output: frames buffered in parts on disk, assembled into one chunked NetCDF file.

While a run goes on, frames (x, y, unwrapped z of every particle) are kept in memory only
until the next checkpoint, when they are written as one atomic ``.npz`` part in
``<output>.parts/``; so memory is O(N) (times the frames per checkpoint), independent of
the simulated time, and a run killed at any point loses nothing that its last checkpoint
does not describe. At the end the parts are streamed, one at a time, into the final
NetCDF4 file (temporary name in the same directory, then renamed: atomic), and removed.

File layout (the DEM trajectory contract):

- dims ``time``, ``particle``; ``time`` [s] simulated time since the rotation started
  (first frame at t = warmup), ``particle`` index [1];
- ``x``, ``y``, ``z`` (time, particle) [m], float32, chunked along time; z is unwrapped
  across the periodic boundary (true displacement);
- ``diameter`` (particle) [m];
- global attributes: every input parameter, n_particles, t_col, restitution,
  fill_measured, roughener_phase0, ... (:func:`rotdisp.io.provenance`).
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

#: storage type of positions: float32 resolves 1 um up to |z| = 16 m
POSITION_DTYPE = np.float32
#: target size of one NetCDF chunk [bytes]
CHUNK_BYTES = 4 << 20

VARIABLES = {
    "x": ("m", "horizontal coordinate across the axis (float32)"),
    "y": ("m", "coordinate across the axis, gravity's transverse component along -y (float32)"),
    "z": ("m", "axial coordinate, downhill (bulk flow) positive, unwrapped across the periodic boundary (float32)"),
}


def parts_dir(output: str | os.PathLike) -> Path:
    """Directory of the parts of ``output``."""
    output = Path(output)
    return output.with_name(output.name + ".parts")


def _atomic_save(path: Path, **arrays: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class FrameBuffer:
    """Frames since the last checkpoint; :meth:`flush` writes them as one part."""

    def __init__(self, output: str | os.PathLike, first_frame: int = 0) -> None:
        self.dir = parts_dir(output)
        self.first = first_frame
        self.times: list[float] = []
        self.frames: list[np.ndarray] = []

    @property
    def n_written(self) -> int:
        """Frames already on disk in parts."""
        return self.first

    def add(self, time: float, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> None:
        self.times.append(float(time))
        self.frames.append(np.stack([x, y, z]).astype(POSITION_DTYPE))

    def flush(self) -> int:
        """Write buffered frames as ``part_<first frame>.npz``; returns frames on disk."""
        if self.frames:
            path = self.dir / f"part_{self.first:08d}.npz"
            _atomic_save(path, time=np.asarray(self.times), xyz=np.stack(self.frames, axis=1))
            self.first += len(self.frames)
            self.times, self.frames = [], []
        return self.first

    def discard_after(self, n_frames: int) -> None:
        """Remove parts that start at or after frame ``n_frames`` (written after the last checkpoint)."""
        if self.dir.is_dir():
            for part in self.dir.glob("part_*.npz"):
                if int(part.stem.split("_")[1]) >= n_frames:
                    part.unlink()


def assemble(output: str | os.PathLike, n_frames: int, diameter: np.ndarray, attrs: dict[str, Any]) -> Path:
    """Stream the parts into the final NetCDF file ``output`` (atomic); the parts stay (see
    :func:`remove_parts`), so a run killed right after this can still be resumed."""
    import netCDF4

    output = Path(output)
    pdir = parts_dir(output)
    parts = sorted(pdir.glob("part_*.npz"), key=lambda q: int(q.stem.split("_")[1]))
    n = diameter.shape[0]
    chunk_t = int(max(1, min(n_frames, CHUNK_BYTES // (4 * n))))
    fd, tmp = tempfile.mkstemp(prefix=f".{output.name}.", suffix=".tmp", dir=output.parent)
    os.close(fd)
    try:
        with netCDF4.Dataset(tmp, "w", format="NETCDF4") as nc:
            nc.createDimension("time", n_frames)
            nc.createDimension("particle", n)
            t = nc.createVariable("time", "f8", ("time",))
            t.units = "s"
            t.long_name = "simulated time since the rotation started"
            t.standard_name = "time"
            pv = nc.createVariable("particle", "i8", ("particle",))
            pv.units = "1"
            pv.long_name = "particle index"
            pv[:] = np.arange(n)
            dv = nc.createVariable("diameter", "f8", ("particle",))
            dv.units = "m"
            dv.long_name = "particle diameter"
            dv[:] = diameter
            vs = {}
            for name, (units, long_name) in VARIABLES.items():
                v = nc.createVariable(name, "f4", ("time", "particle"), chunksizes=(chunk_t, n))
                v.units = units
                v.long_name = long_name
                vs[name] = v
            for key, value in attrs.items():
                nc.setncattr(key, value)
            pos = 0
            for part in parts:
                with np.load(part) as z:
                    times, xyz = z["time"], z["xyz"]
                k = len(times)
                if int(part.stem.split("_")[1]) != pos or pos + k > n_frames:
                    raise RuntimeError(f"trajectory parts in {pdir} are not contiguous at frame {pos}")
                t[pos:pos + k] = times
                for q, name in enumerate(VARIABLES):
                    vs[name][pos:pos + k, :] = xyz[q]
                pos += k
            if pos != n_frames:
                raise RuntimeError(f"trajectory parts in {pdir} hold {pos} frames, expected {n_frames}")
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # the usual mode, not mkstemp's 0600
        os.replace(tmp, output)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return output


def remove_parts(output: str | os.PathLike) -> None:
    """Delete the parts of ``output`` (after :func:`assemble` and the checkpoint's removal)."""
    shutil.rmtree(parts_dir(output), ignore_errors=True)
