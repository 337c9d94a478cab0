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
- with ``record`` velocities only (an output option: the positions mean the same either way):
  ``vx``, ``vy``, ``vz`` (time, particle) [m/s], float32, the particles' velocities at the frame's
  step (the flowing-layer analysis, :mod:`rotdisp.dem.passages`, needs them); a part then holds
  six rows per frame instead of three;
- ``diameter`` (particle) [m];
- global attributes: every input parameter, n_particles, t_col, restitution,
  fill_measured, roughener_phase0, ... (:func:`rotdisp.io.provenance`).
"""

from __future__ import annotations

import os
import re
import shutil
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from rotdisp.io import atomic_write, remove_temporary_files, save_npz

#: storage type of positions: float32 resolves 1 um up to |z| = 16 m
POSITION_DTYPE = np.float32
#: target size of one NetCDF chunk [bytes]
CHUNK_BYTES = 4 << 20
#: name of a part: its first frame, 8 digits
PART_RE = r"part_(\d{8})\.npz"

VARIABLES = {
    "x": ("m", "horizontal coordinate across the axis (float32)"),
    "y": ("m", "coordinate across the axis, gravity's transverse component along -y (float32)"),
    "z": ("m", "axial coordinate, downhill (bulk flow) positive, unwrapped across the periodic boundary (float32)"),
}
#: the velocities a frame holds with ``record`` velocities (DEMParams.record)
VELOCITY_VARIABLES = {
    "vx": ("m s-1", "velocity component along x (float32)"),
    "vy": ("m s-1", "velocity component along y (float32)"),
    "vz": ("m s-1", "velocity component along the axis z, downhill positive (float32)"),
}


def frame_variables(values: int) -> dict[str, tuple[str, str]]:
    """The trajectory variables of frames of ``values`` rows (3: positions, 6: and velocities)."""
    if values not in (3, 6):
        raise ValueError(f"values = {values!r} per particle and frame is not 3 (positions) or 6 (and velocities)")
    return {**VARIABLES, **(VELOCITY_VARIABLES if values == 6 else {})}


def parts_dir(output: str | os.PathLike) -> Path:
    """Directory of the parts of ``output``."""
    output = Path(output)
    return output.with_name(output.name + ".parts")


def part_files(output: str | os.PathLike) -> list[tuple[int, Path]]:
    """(first frame, path) of every part of ``output``, in frame order (other files are ignored)."""
    pdir = parts_dir(output)
    if not pdir.is_dir():
        return []
    found = []
    for q in pdir.iterdir():
        m = re.fullmatch(PART_RE, q.name)
        if m:
            found.append((int(m.group(1)), q))
    return sorted(found)


def remove_part_temporaries(output: str | os.PathLike) -> list[Path]:
    """Delete the temporary files of part writes that a killed run left in ``<output>.parts/``."""
    return remove_temporary_files(parts_dir(output) / "part", PART_RE)


class FrameBuffer:
    """Frames since the last checkpoint; :meth:`flush` writes them as one part."""

    def __init__(self, output: str | os.PathLike, first_frame: int = 0) -> None:
        self.output = Path(output)
        self.dir = parts_dir(output)
        self.first = first_frame
        self.times: list[float] = []
        self.frames: list[np.ndarray] = []

    @property
    def n_written(self) -> int:
        """Frames already on disk in parts."""
        return self.first

    def add(self, time: float, x: np.ndarray, y: np.ndarray, z: np.ndarray, *velocity: np.ndarray) -> None:
        """Buffer the frame at ``time`` [s] with positions ``x``, ``y``, ``z`` [m] and optionally the
        velocities ``vx``, ``vy``, ``vz`` [m/s] (all stored as float32)."""
        if len(velocity) not in (0, 3):
            raise ValueError(f"a frame holds 0 or 3 velocity components, not {len(velocity)}")
        self.times.append(float(time))
        self.frames.append(np.stack([x, y, z, *velocity]).astype(POSITION_DTYPE))

    def flush(self) -> int:
        """Write buffered frames as ``part_<first frame>.npz``; returns frames on disk."""
        if self.frames:
            save_npz(
                self.dir / f"part_{self.first:08d}.npz", time=np.asarray(self.times), xyz=np.stack(self.frames, axis=1)
            )
            self.first += len(self.frames)
            self.times, self.frames = [], []
        return self.first

    def discard_after(self, n_frames: int) -> None:
        """Remove parts that start at or after frame ``n_frames`` (written after the last checkpoint)."""
        for first, part in part_files(self.output):
            if first >= n_frames:
                part.unlink()


def _read_part(part: Path) -> tuple[np.ndarray, np.ndarray]:
    """(time, xyz) of a part; ``ValueError`` naming it if it is unreadable (truncated, corrupt)."""
    try:
        if not zipfile.is_zipfile(part):  # np.load would try a pickle and talk about it
            raise ValueError("not an .npz archive")
        with np.load(part, allow_pickle=False) as z:
            return np.asarray(z["time"]), np.asarray(z["xyz"])
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error) as err:
        reason = " ".join(str(err).split())[:120] or type(err).__name__
        raise ValueError(f"trajectory part {str(part)!r} is unreadable ({reason})") from None


def check_parts(
    output: str | os.PathLike,
    n_frames: int,
    n_particles: int,
    frame_time: Callable[[int], float],
    values: int = 3,
) -> None:
    """Check that the parts of ``output`` hold exactly frames 0 .. n_frames - 1 of ``n_particles``
    particles at the times ``frame_time(k)``, ``values`` rows per frame (3 positions, 6 with the
    velocities), every part readable to its end (CRC checked);
    parts starting at or after ``n_frames`` are not looked at. ``ValueError`` naming the part."""
    pos = 0
    for first, part in part_files(output):
        if first >= n_frames:
            continue
        if first != pos:
            raise ValueError(
                f"trajectory parts in {str(parts_dir(output))!r}: frames {pos} to {first - 1} "
                f"are missing (expected part_{pos:08d}.npz)"
            )
        times, xyz = _read_part(part)
        k = times.shape[0] if times.ndim == 1 else -1
        want = np.array([frame_time(j) for j in range(first, first + max(k, 0))])
        if (
            k < 1
            or first + k > n_frames
            or xyz.shape != (values, k, n_particles)
            or xyz.dtype != POSITION_DTYPE
            or not np.array_equal(times, want)
        ):
            raise ValueError(
                f"trajectory part {str(part)!r} does not hold frames {first}.. of {n_particles} "
                f"particles at the run's frame times (time {times.shape}, xyz {xyz.shape} {xyz.dtype})"
            )
        pos = first + k
    if pos != n_frames:
        raise ValueError(
            f"trajectory parts in {str(parts_dir(output))!r} hold {pos} frames, the checkpoint refers to {n_frames}"
        )


def assemble(
    output: str | os.PathLike, n_frames: int, diameter: np.ndarray, attrs: dict[str, Any], values: int = 3
) -> Path:
    """Stream the parts (``values`` rows per frame: :func:`frame_variables`) into the final NetCDF file
    ``output`` (atomic); the parts stay (see :func:`remove_parts`), so a run killed right after this
    can still be resumed."""
    variables = frame_variables(values)
    output = Path(output)
    pdir = parts_dir(output)
    parts = part_files(output)
    n = diameter.shape[0]
    chunk_t = int(max(1, min(n_frames, CHUNK_BYTES // (4 * n))))

    def write(tmp: Path) -> None:
        import netCDF4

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
            for name, (units, long_name) in variables.items():
                v = nc.createVariable(name, "f4", ("time", "particle"), chunksizes=(chunk_t, n))
                v.units = units
                v.long_name = long_name
                vs[name] = v
            for key, value in attrs.items():
                nc.setncattr(key, value)
            pos = 0
            for first, part in parts:
                times, xyz = _read_part(part)
                k = len(times)
                if first != pos or pos + k > n_frames:
                    raise RuntimeError(f"trajectory parts in {pdir} are not contiguous at frame {pos}")
                t[pos : pos + k] = times
                if xyz.shape[0] != len(variables):
                    raise RuntimeError(
                        f"trajectory part {part} holds {xyz.shape[0]} rows per frame, expected {len(variables)}"
                    )
                for q, name in enumerate(variables):
                    vs[name][pos : pos + k, :] = xyz[q]
                pos += k
            if pos != n_frames:
                raise RuntimeError(f"trajectory parts in {pdir} hold {pos} frames, expected {n_frames}")

    return atomic_write(output, write)


def remove_parts(output: str | os.PathLike) -> None:
    """Delete the parts of ``output`` (after :func:`assemble` and the checkpoint's removal)."""
    shutil.rmtree(parts_dir(output), ignore_errors=True)
