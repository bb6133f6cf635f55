"""Exact checkpoints of a run in progress: atomic, checksummed, same-machine continuation.

A checkpoint holds the full state of the step loop (positions, velocities, spins, forces,
neighbour list, intruder, accumulators, step), the measurements recorded so far and the
configuration it belongs to. It is written to a temporary file, fsynced and renamed, so a
kill at any moment leaves the previous checkpoint intact. A SHA-256 of the payload detects
truncation or corruption. The payload is a pickle: checkpoints are for continuing a run
with the same graindrag version, not for exchange (result files are NetCDF).
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from pathlib import Path
from typing import Any

from . import __version__

MAGIC = b"GRAINDRAG-CHECKPOINT 1\n"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used (missing, corrupt, other version or configuration)."""


def checkpoint_path(result: str | os.PathLike) -> Path:
    """The checkpoint beside a result file: ``run.nc`` -> ``run.nc.ckpt``."""
    p = Path(result)
    return p.with_name(p.name + ".ckpt")


def save_checkpoint(path: str | os.PathLike, payload: dict[str, Any]) -> Path:
    """Write ``payload`` atomically (temp file, fsync, rename, fsync directory)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = pickle.dumps({"graindrag_version": __version__, **payload}, protocol=5)
    digest = hashlib.sha256(data).hexdigest().encode()
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".partial")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(MAGIC + digest + b"\n" + data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)
    return path


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Read and verify a checkpoint; :class:`CheckpointError` says what is wrong."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(f"checkpoint {path} does not exist") from None
    if not raw.startswith(MAGIC):
        raise CheckpointError(f"{path} is not a graindrag checkpoint")
    rest = raw[len(MAGIC) :]
    digest, _, data = rest.partition(b"\n")
    if hashlib.sha256(data).hexdigest().encode() != digest:
        raise CheckpointError(f"checkpoint {path} is truncated or corrupt (checksum mismatch)")
    payload = pickle.loads(data)
    if payload.get("graindrag_version") != __version__:
        raise CheckpointError(
            f"checkpoint {path} was written by graindrag {payload.get('graindrag_version')}; "
            f"this is {__version__}: exact continuation needs the same version"
        )
    return payload
