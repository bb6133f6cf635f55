"""Crash-safe NetCDF4 result files: one run's :class:`xarray.Dataset` on disk.

A result file either exists complete at its final path or not at all: it is written to a
hidden temporary file (``.<name>.<random>.partial``) in the same directory, carries the attr
``complete = 1``, is fsynced, and only then renamed over the final path (``os.replace`` is
atomic on POSIX and Windows), after which the directory is fsynced so the rename survives a
power cut. A killed writer leaves at most a ``.partial`` file, which never counts as a result.

Files are written with xarray's h5netcdf engine, or with the netCDF4 engine where h5py (which
h5netcdf needs for writing) is not installed; both read each other's files.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import Literal

import numpy as np
import xarray as xr

from . import __version__

__all__ = [
    "FORMAT_VERSION",
    "ResultFileError",
    "is_complete",
    "list_results",
    "read_result",
    "result_attrs",
    "write_result",
]

#: Layout version of result files written and read by this graindrag.
FORMAT_VERSION = 1
#: Float variables with more elements than this are zlib-compressed (level 4).
COMPRESS_MIN_SIZE = 10_000
COMPRESS_LEVEL = 4
PARTIAL_SUFFIX = ".partial"


def _default_engine() -> Literal["h5netcdf", "netcdf4"]:
    """h5netcdf (needs h5py to write); the netCDF4 library writes the same HDF5-based format."""
    return "h5netcdf" if importlib.util.find_spec("h5py") is not None else "netcdf4"


#: xarray engine used to write and read result files (both give NetCDF4/HDF5 files).
ENGINE = _default_engine()


class ResultFileError(ValueError):
    """A path is not a complete, readable result file of the supported format."""


def _netcdf_attr(key: str, value: object) -> object:
    """An attr value netCDF can store: bools become ints (netCDF has no bool), None is refused."""
    if value is None:
        raise ValueError(f"attr {key!r} is None, which netCDF cannot store")
    if isinstance(value, bool | np.bool_):
        return int(value)
    return value


def _encoding(ds: xr.Dataset) -> dict[str, dict[str, object]]:
    """zlib level 4 for large float variables: fields and snapshots dominate the file size."""
    return {
        str(name): {"zlib": True, "complevel": COMPRESS_LEVEL}
        for name, v in ds.variables.items()
        if np.issubdtype(v.dtype, np.floating) and v.size > COMPRESS_MIN_SIZE
    }


def _fsync_path(path: Path, *, directory: bool = False) -> None:
    """Flush a file's (or a directory's) data to the disk; directories only where supported."""
    if directory and os.name == "nt":  # Windows cannot open directories; renames are durable
        return
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def local_write_locks() -> Iterator[None]:
    """Make xarray guard NetCDF writes with a process-local lock (the data are in memory).

    Inside a Dask worker xarray would otherwise take a cluster-wide ``distributed.Lock`` per
    file, a round trip to the scheduler for a file no other task writes; a stalled
    scheduler connection then stalls the worker.
    """
    import dask  # here, not at the top: most uses of graindrag never need it

    with dask.config.set(scheduler="synchronous"):
        yield


def write_result(ds: xr.Dataset, path: str | os.PathLike[str]) -> Path:
    """Write ``ds`` as NetCDF4 to ``path`` atomically; return the final path.

    ``format_version`` and ``graindrag_version`` are filled in when absent, ``complete = 1``
    is set inside the file, and missing parent directories are created. Encodings carried
    over from a file ``ds`` was read from are dropped, so only the rules here decide the
    layout. An existing file at ``path`` is replaced only once the new one is fully on disk;
    on any error the temporary file is removed and ``path`` is left as it was.
    """
    final = Path(path)
    out = ds.drop_encoding()
    out.attrs = {k: _netcdf_attr(k, v) for k, v in ds.attrs.items()}
    out.attrs.setdefault("graindrag_version", __version__)
    out.attrs.setdefault("format_version", FORMAT_VERSION)
    out.attrs["complete"] = 1
    final.parent.mkdir(parents=True, exist_ok=True)
    # a fresh unique name (not mkstemp: its 0600 mode would stick to the result file)
    tmp = final.parent / f".{final.name}.{os.getpid()}-{secrets.token_hex(4)}{PARTIAL_SUFFIX}"
    try:
        with local_write_locks():
            out.to_netcdf(tmp, engine=ENGINE, encoding=_encoding(out))
        _fsync_path(tmp)
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_path(final.parent, directory=True)
    return final


def _check_path(path: Path) -> None:
    if path.name.endswith(PARTIAL_SUFFIX):
        raise ResultFileError(f"{path} is an unfinished temporary file, not a result")
    if not path.is_file():
        raise ResultFileError(f"result file {path} does not exist")


@contextlib.contextmanager
def _opened(path: Path) -> Iterator[xr.Dataset]:
    """Open a result file lazily, turning every failure to open into a ResultFileError."""
    _check_path(path)
    try:
        ds = xr.open_dataset(path, engine=ENGINE, decode_times=False, decode_timedelta=False)
    except Exception as exc:  # h5py/h5netcdf raise OSError, KeyError, ValueError, ...
        raise ResultFileError(
            f"{path} cannot be opened as a result file (truncated or corrupt?): {exc}"
        ) from exc
    try:
        yield ds
    finally:
        ds.close()


def _check_attrs(path: Path, attrs: dict[str, object]) -> None:
    """Refuse files without ``complete == 1`` or of another format version."""
    if attrs.get("complete") != 1:
        raise ResultFileError(f"{path} is not marked complete (attr complete != 1)")
    fmt = attrs.get("format_version")
    if fmt != FORMAT_VERSION:
        writer = attrs.get("graindrag_version", "unknown")
        raise ResultFileError(
            f"{path} was written by graindrag {writer} with format {fmt}; "
            f"this graindrag reads format {FORMAT_VERSION}"
        )


def read_result(path: str | os.PathLike[str]) -> xr.Dataset:
    """Load a complete result file fully into memory (the file is closed on return)."""
    p = Path(path)
    with _opened(p) as ds:
        _check_attrs(p, dict(ds.attrs))
        try:
            return ds.load()
        except Exception as exc:  # data blocks beyond a truncation point fail only on read
            raise ResultFileError(f"{p} is truncated or corrupt: {exc}") from exc


def result_attrs(path: str | os.PathLike[str], *, complete: bool = True) -> dict[str, object]:
    """The global attributes of a result file, as :func:`read_result` gives them, read
    without its variables: a sweep checks every file of its study when it starts, and
    opening one as a dataset costs ~10x more (~0.1-0.2 s at paper scale).
    :class:`ResultFileError` where it cannot be opened, or (``complete``) where it is not a
    complete file of the supported format."""
    p = Path(path)
    if ENGINE != "h5netcdf":
        with _opened(p) as ds:
            attrs = dict(ds.attrs)
    else:
        import h5netcdf

        _check_path(p)
        try:
            with h5netcdf.File(p, "r") as fh:
                raw = dict(fh.attrs)
        except Exception as exc:  # h5py raises OSError on truncation, ...
            raise ResultFileError(
                f"{p} cannot be opened as a result file (truncated or corrupt?): {exc}"
            ) from exc
        # bytes decoded as xarray's h5netcdf backend does, so the two read the same attrs
        attrs = {
            k: v.decode("utf-8", "replace") if isinstance(v, bytes) else v for k, v in raw.items()
        }
    if complete:
        _check_attrs(p, attrs)
    return attrs


def is_complete(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a complete result file of the supported format; never raises."""
    try:
        result_attrs(path)
    except Exception:
        return False
    return True


def list_results(directory: str | os.PathLike[str], pattern: str = "*.nc") -> list[Path]:
    """Complete result files in ``directory`` matching ``pattern``, sorted; skips partials."""
    return sorted(
        p
        for p in Path(directory).glob(pattern)
        if not p.name.endswith(PARTIAL_SUFFIX) and is_complete(p)
    )
