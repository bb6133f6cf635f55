"""Exact checkpoints of a run in progress: atomic, checksummed, same-machine continuation.

A checkpoint holds the full state of the step loop (whatever
:meth:`~graindrag.simulation.Simulation.get_state` returns, stored by name), the recorders'
state, the plan and the configuration it belongs to. It is written to a temporary file,
fsynced and renamed, so a kill at any moment leaves the previous checkpoint intact. A SHA-256
of the payload detects truncation or corruption.

Format (version 2): a header line ``GRAINDRAG-CHECKPOINT 2``, the hex SHA-256 of the rest,
then an ``.npz`` archive read with ``allow_pickle=False``. The payload's tree of dicts, lists,
strings and numbers is JSON (entry ``__meta__``); each numpy array in it is an archive entry
of its own, referenced from the JSON as ``{"__array__": "a<k>"}``. Nothing in a checkpoint is
ever unpickled or imported, so a crafted file can only fail to load (:class:`CheckpointError`).
Checkpoints are for continuing a run with the same graindrag version; result files (NetCDF)
are for exchange.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__

FORMAT = 2
MAGIC = f"GRAINDRAG-CHECKPOINT {FORMAT}\n".encode()
_OLD_MAGIC = b"GRAINDRAG-CHECKPOINT 1\n"  # pickles: refused, never loaded
_META = "__meta__"
_ARRAY = "__array__"
_TUPLE = "__tuple__"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used (missing, corrupt, other version or configuration)."""


def checkpoint_path(result: str | os.PathLike[str]) -> Path:
    """The checkpoint beside a result file: ``run.nc`` -> ``run.nc.ckpt``."""
    p = Path(result)
    return p.with_name(p.name + ".ckpt")


def _encode(value: Any, arrays: dict[str, np.ndarray], where: str) -> Any:
    """JSON-able tree of ``value`` with arrays moved into ``arrays``."""
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise TypeError(f"checkpoint value {where} is an object array; store plain arrays")
        name = f"a{len(arrays)}"
        arrays[name] = value
        return {_ARRAY: name}
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str) or k in (_ARRAY, _TUPLE):
                raise TypeError(f"checkpoint key {k!r} in {where} must be a plain string")
            out[k] = _encode(v, arrays, f"{where}.{k}")
        return out
    if isinstance(value, tuple):
        return {_TUPLE: [_encode(v, arrays, f"{where}[{i}]") for i, v in enumerate(value)]}
    if isinstance(value, list):
        return [_encode(v, arrays, f"{where}[{i}]") for i, v in enumerate(value)]
    raise TypeError(
        f"checkpoint value {where} has type {type(value).__name__}: only arrays, numbers, "
        "strings, None, lists, tuples and dicts with string keys can be stored"
    )


def _decode(value: Any, arrays: Any, path: Path) -> Any:
    if isinstance(value, dict):
        if set(value) == {_ARRAY}:
            name = value[_ARRAY]
            if not isinstance(name, str) or name == _META or name not in arrays:
                raise CheckpointError(f"checkpoint {path} refers to a missing array {name!r}")
            return arrays[name]
        if set(value) == {_TUPLE}:
            return tuple(_decode(v, arrays, path) for v in value[_TUPLE])
        return {k: _decode(v, arrays, path) for k, v in value.items()}
    if isinstance(value, list):
        return [_decode(v, arrays, path) for v in value]
    return value


def _serialise(payload: dict[str, Any]) -> bytes:
    arrays: dict[str, np.ndarray] = {}
    tree = _encode({"graindrag_version": __version__, **payload}, arrays, "payload")
    meta = json.dumps(tree, allow_nan=True).encode()
    entries: dict[str, Any] = {_META: np.frombuffer(meta, dtype=np.uint8), **arrays}
    buf = io.BytesIO()
    np.savez(buf, **entries)
    return buf.getvalue()


def save_checkpoint(path: str | os.PathLike[str], payload: dict[str, Any]) -> Path:
    """Write ``payload`` (arrays, numbers, strings, lists, tuples, string-keyed dicts)
    atomically: temp file, fsync, rename, fsync directory."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = _serialise(payload)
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


def _parse(path: Path, data: bytes) -> dict[str, Any]:
    """The payload of a verified archive; never unpickles (``allow_pickle=False``)."""
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as archive:
            arrays = {name: archive[name] for name in archive.files}
    except (ValueError, OSError, zipfile.BadZipFile, EOFError, KeyError) as exc:
        raise CheckpointError(
            f"checkpoint {path} holds something other than plain arrays ({exc}); refused"
        ) from None
    meta = arrays.pop(_META, None)
    if meta is None or meta.dtype != np.uint8 or meta.ndim != 1:
        raise CheckpointError(f"checkpoint {path} has no metadata entry; refused")
    try:
        tree = json.loads(meta.tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"checkpoint {path} has unreadable metadata ({exc})") from None
    if not isinstance(tree, dict):
        raise CheckpointError(f"checkpoint {path} metadata is not a mapping; refused")
    return _decode(tree, arrays, path)


def load_checkpoint(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and verify a checkpoint; :class:`CheckpointError` says what is wrong."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(f"checkpoint {path} does not exist") from None
    if raw.startswith(_OLD_MAGIC):
        raise CheckpointError(
            f"checkpoint {path} is in the old pickle format, which is never loaded (it could "
            "run code); delete it and start the run again"
        )
    if not raw.startswith(MAGIC):
        raise CheckpointError(f"{path} is not a graindrag checkpoint")
    rest = raw[len(MAGIC) :]
    digest, _, data = rest.partition(b"\n")
    if hashlib.sha256(data).hexdigest().encode() != digest:
        raise CheckpointError(f"checkpoint {path} is truncated or corrupt (checksum mismatch)")
    payload = _parse(path, data)
    if payload.get("graindrag_version") != __version__:
        raise CheckpointError(
            f"checkpoint {path} was written by graindrag {payload.get('graindrag_version')}; "
            f"this is {__version__}: exact continuation needs the same version"
        )
    return payload
