"""A run task that kills its own worker process on its first attempt (shipped by value).

The marker file makes the kill happen once: the rescheduled attempt finds it and runs.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from graindrag.study.sweep import run_task


def die_once(cfg_data: dict[str, Any], path: str, cache: str, bed_key: str | None = None):
    """``os._exit`` (a hard kill: no cleanup, no reply to the scheduler) the first time."""
    marker = Path(path).parent.parent / "killed-once"
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return run_task(cfg_data, path, cache, bed_key)
    os.write(fd, f"{os.getpid()} {Path(path).name}\n".encode())
    os.close(fd)
    os._exit(1)


def write_lock_modules() -> tuple[str, str]:
    """Module of xarray's NetCDF write lock in this process: as is, and as write_result writes."""
    from xarray.backends.locks import get_write_lock

    from graindrag.io import local_write_locks

    plain = type(get_write_lock("probe")).__module__
    with local_write_locks():
        local = type(get_write_lock("probe")).__module__
    return plain, local
