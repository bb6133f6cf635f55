"""Compile every kernel of the CUDA backend to PTX without a GPU (a script, not a test).

The CUDA simulator runs the kernels as Python, so it cannot tell whether numba-cuda can
compile them for a real device. This script can, on a machine with no GPU and no driver,
given NVVM: ``pip install --target DIR "cuda-toolkit[nvvm,nvrtc,cudart,cccl]==13.*"`` (~450
MB; matching the installed cuda-bindings 13), then

    LD_LIBRARY_PATH=DIR/nvidia/cu13/lib CUDA_HOME=DIR/nvidia/cu13 PYTHONPATH=src:DIR \\
        python benchmarks/cuda_ptx_check.py [--cc 9.0]

Device functions called by a kernel are compiled for the current device's compute capability;
with no driver that lookup is replaced by ``--cc`` (default 9.0, an H100). The argument types
are those :class:`graindrag.kernels.cuda.BatchEngine` passes. Prints one line per kernel and
exits 1 if any fails.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ["NUMBA_ENABLE_CUDASIM"] = "0"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cc", default="9.0", help="compute capability, e.g. 8.0 or 9.0")
    args = ap.parse_args(argv)
    cc = tuple(int(v) for v in args.cc.split("."))

    import numba.cuda.dispatcher as dispatcher
    from numba import types
    from numba.cuda import compile_ptx

    class _Device:
        compute_capability = cc

    dispatcher.get_current_device = lambda: _Device()  # no driver: the device callees' cc

    from graindrag.kernels.cuda import kernels

    f64, i64, i32, i8 = types.float64, types.int64, types.int32, types.int8

    def a(dtype, ndim):
        return types.Array(dtype, ndim, "C")

    g, f2, m = a(f64, 2), a(f64, 2), a(i32, 1)
    forces = (g, f2, m, m, a(i32, 2), m, f2, a(i64, 2), a(f64, 3), f2, f2, a(i64, 1), a(f64, 1),
              a(i64, 1), a(i8, 1), f2)  # fmt: skip
    sums = (a(i64, 1), m, a(i64, 2), a(i8, 1), f2, a(i64, 1), a(f64, 1), a(i64, 1), f2,
            a(i64, 1), a(i64, 1), a(i64, 1), f2, f2, f2, f2, f2)  # fmt: skip
    sigs = {
        "k_kick": (g, f2, f2, m, m, f2, a(f64, 1), a(i8, 1)),
        "k_undo": (g, f2, m, m, f2),
        "k_scan": (g, a(i64, 1), m, a(f64, 1), a(i8, 1), f2, f2, f2),
        "k_bbox": (g, a(i64, 1), m, f2),
        "k_zero": (m,),
        "k_bin": (g, m, m, f2, a(i64, 1), m, a(i32, 2), m),
        "k_neighbors": (g, m, m, f2, a(i64, 1), m, a(i32, 2), f2, a(i32, 2), m, f2, m),
        "k_forces": forces,
        "k_sums": sums,
    }
    failed = 0
    for name, sig in sigs.items():
        t0 = time.perf_counter()
        try:
            ptx, _ = compile_ptx(getattr(kernels, name).py_func, sig, cc=cc)
        except Exception as exc:
            failed += 1
            print(f"{name}: FAILED {type(exc).__name__}: {exc}")
            continue
        print(f"{name}: ok, {len(ptx)} bytes of PTX, {time.perf_counter() - t0:.1f} s")
    print("all kernels compile" if not failed else f"{failed} kernels fail")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
