"""CUDA device twins of the CPU kernels' njit functions: one source for both targets.

:func:`device` takes a Numba ``njit`` dispatcher (e.g. :func:`..contact.normal_force`) and
returns ``numba.cuda.jit(device=True)`` compiled from the very same Python function. Any njit
function it calls is retargeted the same way (recursively), by giving the clone a copy of its
module's globals in which those callees are replaced by their device twins. So the contact law
of :mod:`graindrag.kernels.contact`, the outline geometry of :mod:`graindrag.kernels.geometry`
and the body-contact helper of :mod:`graindrag.kernels.engine` are written once and compiled for
the CPU and for the GPU (or run by the CUDA simulator under ``NUMBA_ENABLE_CUDASIM=1``).
"""

from __future__ import annotations

import types
from typing import Any

from numba import cuda
from numba.core.dispatcher import Dispatcher

_TWINS: dict[int, Any] = {}


def device(fn: Dispatcher) -> Any:
    """The CUDA device function compiled from ``fn.py_func`` (memoised, callees retargeted)."""
    key = id(fn)
    if key in _TWINS:
        return _TWINS[key]
    py = fn.py_func
    scope = dict(py.__globals__)
    for name in py.__code__.co_names:
        obj = scope.get(name)
        if isinstance(obj, Dispatcher):
            scope[name] = device(obj)
    clone = types.FunctionType(py.__code__, scope, py.__name__, py.__defaults__, py.__closure__)
    clone.__doc__ = py.__doc__
    twin = cuda.jit(device=True)(clone)
    _TWINS[key] = twin
    return twin
