"""Host driver of the batched CUDA engine: B independent systems advanced in the same kernels.

Each step mirrors :func:`graindrag.kernels.engine.advance`:

1. half kick and drift (fused with the second half kick of the last step, same arithmetic);
   the intruder moves with its prescribed velocity; runaway speeds are caught here;
2. the full neighbour list of a system is rebuilt when its largest displacement since the
   last build exceeds skin/2 (one cell list per system; grains are not re-sorted);
3. forces per grain: grain-grain pairs in ascending partner order, walls, intruder; then one
   block per system sums the intruder's measurements in grain order and finds the worst
   overlap (blow-up check);
4. the second half kick at the end of the call.

Systems differ in everything (grains, outline, speed, dt, contact law, step count): a system
whose step count is reached, or that blew up, is left alone while the others go on. Results of
a system do not depend on the rest of the batch (bitwise). The host reads a few numbers per
system per step (displacement, blow-up flags) to decide rebuilds and failures.

Not supported (clear errors elsewhere): a frozen far field. The list of a system is rebuilt at
the start of each :meth:`BatchEngine.advance` call that moves it, which does not change results
(only ``stats``' rebuild count); no intruder candidate list is kept (every grain within the
outline's bounding radius is tested each step, a superset of the CPU's list).
"""

from __future__ import annotations

import numpy as np
from numba import cuda

from ..layout import (
    D_I,
    D_J,
    D_STEP,
    D_VALUE,
    N_DYN,
    N_FRC,
    N_G,
    N_OPT,
    N_PAR,
    NONFINITE,
    OK,
    OVERLAP_BLOWUP,
    PAR_MAX_OVERLAP,
    PAR_R_MAX,
    PAR_SKIN,
    S_CAPACITY,
    S_REBUILDS,
    S_STEPS,
)
from ..system import SystemArrays
from . import kernels as kern

# starting capacities; both grow on overflow (the build is then redone)
NEIGHBOR_CAPACITY = 16  # partners per grain (2D bidisperse disks within the skin: ~6-10)
CELL_CAPACITY = 16  # grains per cell


def _blocks(n: int) -> int:
    return max((n + kern.TPB - 1) // kern.TPB, 1)


class BatchEngine:
    """Device copies of B systems and the step loop over them.

    Each system is a :class:`~graindrag.kernels.system.SystemArrays`; its ``dyn, frc, ist,
    acc, faces, prof, stats, diag`` are updated in place by :meth:`download` (``gr``, ``fz``,
    ``ref`` and the CPU half list are not used).
    """

    def __init__(self, systems: list[SystemArrays]) -> None:
        if not systems:
            raise ValueError("a batch needs at least one system")
        self.systems = systems
        self.nsys = len(systems)
        counts = np.array([s.dyn.shape[1] for s in systems], dtype=np.int64)
        if np.any(counts < 1):
            raise ValueError("every system of a batch needs at least one grain")
        self.off = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.n = int(self.off[-1])
        for s in systems:
            if s.par.shape != (N_PAR,) or s.opt.shape != (N_OPT,):
                raise ValueError("system arrays do not match the engine layout (par/opt)")
        self.sysid = np.repeat(np.arange(self.nsys, dtype=np.int32), counts)
        self.par = np.stack([s.par for s in systems])
        self.opt = np.stack([s.opt for s in systems])
        self.cp = np.stack([s.cp for s in systems])
        self.poff = self._offsets([s.prims.shape[0] for s in systems])
        self.foff = self._offsets([s.faces.shape[0] for s in systems])
        self.qoff = self._offsets([s.prof.shape[0] for s in systems])
        prims = np.concatenate([s.prims for s in systems]) if self.poff[-1] else np.zeros((1, 8))
        self.d = {
            "sysid": cuda.to_device(self.sysid),
            "off": cuda.to_device(self.off),
            "par": cuda.to_device(self.par),
            "opt": cuda.to_device(self.opt),
            "cp": cuda.to_device(self.cp),
            "prims": cuda.to_device(np.ascontiguousarray(prims, dtype=np.float64)),
            "poff": cuda.to_device(self.poff),
            "foff": cuda.to_device(self.foff),
            "qoff": cuda.to_device(self.qoff),
            "ref": cuda.device_array((2, self.n)),
            "disp2": cuda.device_array(self.n),
            "bad": cuda.device_array(self.n, dtype=np.int8),
            "ovr": cuda.device_array(self.n),
            "ovj": cuda.device_array(self.n, dtype=np.int64),
            "flag": cuda.to_device(np.zeros(self.n, dtype=np.int8)),
            "rec": cuda.device_array((6, self.n)),
            "cidx": cuda.device_array(self.n, dtype=np.int64),
            "sst": cuda.to_device(np.zeros((self.nsys, kern.N_SST))),
            "bbox": cuda.device_array((self.nsys, 4)),
            "over": cuda.device_array(2, dtype=np.int32),
        }
        self.nbr_cap = NEIGHBOR_CAPACITY
        self.cell_cap = CELL_CAPACITY
        self.d["nbr"] = cuda.device_array((self.n, self.nbr_cap), dtype=np.int32)
        self.d["nnb"] = cuda.to_device(np.zeros(self.n, dtype=np.int32))
        self._cells = 0
        self._masks: dict[bytes, object] = {}
        self.upload()

    @staticmethod
    def _offsets(sizes: list[int]) -> np.ndarray:
        return np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)

    # ------------------------------------------------------------------ transfers
    def upload(self) -> None:
        """Copy the systems' host state (grains, forces, intruder, accumulators) to the device."""
        g = np.empty((N_G, self.n))
        frc = np.empty((N_FRC, self.n))
        for k, s in enumerate(self.systems):
            lo, hi = self.off[k], self.off[k + 1]
            g[:N_DYN, lo:hi] = s.dyn
            g[N_DYN:, lo:hi] = s.prop
            frc[:, lo:hi] = s.frc
        self.d["g"] = cuda.to_device(g)
        self.d["frc"] = cuda.to_device(frc)
        self.d["ist"] = cuda.to_device(np.stack([s.ist for s in self.systems]))
        self.d["acc"] = cuda.to_device(np.stack([s.acc for s in self.systems]))
        self.d["faces"] = cuda.to_device(np.concatenate([s.faces for s in self.systems]))
        self.d["prof"] = cuda.to_device(np.concatenate([s.prof for s in self.systems]))

    def download(self) -> None:
        """Copy the device state back into the systems' host arrays (in place)."""
        g = self.d["g"].copy_to_host()
        frc = self.d["frc"].copy_to_host()
        ist = self.d["ist"].copy_to_host()
        acc = self.d["acc"].copy_to_host()
        faces = self.d["faces"].copy_to_host()
        prof = self.d["prof"].copy_to_host()
        for k, s in enumerate(self.systems):
            lo, hi = self.off[k], self.off[k + 1]
            s.dyn[:] = g[:N_DYN, lo:hi]
            s.frc[:] = frc[:, lo:hi]
            s.ist[:] = ist[k]
            s.acc[:] = acc[k]
            s.faces[:] = faces[self.foff[k] : self.foff[k + 1]]
            s.prof[:] = prof[self.qoff[k] : self.qoff[k + 1]]

    # ------------------------------------------------------------------ kernels
    def _mask(self, values: np.ndarray) -> object:
        """Device copy of a per-system int32 mask (cached: the same few recur every step)."""
        host = np.ascontiguousarray(values, dtype=np.int32)
        key = host.tobytes()
        dev = self._masks.get(key)
        if dev is None:
            if len(self._masks) > 64:
                self._masks.clear()
            dev = self._masks[key] = cuda.to_device(host)
        return dev

    def _kick(self, mode: np.ndarray) -> np.ndarray:
        d = self.d
        dmode = self._mask(mode)
        kern.k_kick[_blocks(self.n), kern.TPB](
            d["g"], d["frc"], d["ref"], d["sysid"], dmode, d["par"], d["disp2"], d["bad"]
        )
        kern.k_scan[self.nsys, kern.TPB](
            d["g"], d["off"], dmode, d["disp2"], d["bad"], d["ist"], d["par"], d["sst"]
        )
        return d["sst"].copy_to_host()

    def _rebuild(self, mask: np.ndarray) -> None:
        """Cell lists and full neighbour lists of the systems with ``mask`` set."""
        d = self.d
        dmask = self._mask(mask)
        kern.k_bbox[self.nsys, kern.TPB](d["g"], d["off"], dmask, d["bbox"])
        bbox = d["bbox"].copy_to_host()
        grid = np.zeros((self.nsys, 6))
        ncell = np.zeros(self.nsys, dtype=np.int64)
        for s in np.flatnonzero(mask):
            # the same grid as neighbors.cell_grid
            cell_min = 2.0 * self.par[s, PAR_R_MAX] + self.par[s, PAR_SKIN]
            xmin, xmax, ymin, ymax = bbox[s]
            nx = max(1, int((xmax - xmin) / cell_min))
            ny = max(1, int((ymax - ymin) / cell_min))
            grid[s] = (
                xmin, ymin, max((xmax - xmin) / nx, cell_min), max((ymax - ymin) / ny, cell_min),
                nx, ny,
            )  # fmt: skip
            ncell[s] = nx * ny
        coff = self._offsets(list(ncell))
        total = int(coff[-1])
        dgrid = cuda.to_device(grid)
        dcoff = cuda.to_device(coff)
        while True:
            if total > self._cells or d.get("slots") is None:
                self._cells = max(total, 1)
                d["cnt"] = cuda.device_array(self._cells, dtype=np.int32)
                d["slots"] = cuda.device_array((self._cells, self.cell_cap), dtype=np.int32)
            d["over"].copy_to_device(np.zeros(2, dtype=np.int32))
            kern.k_zero[_blocks(self._cells), kern.TPB](d["cnt"])
            kern.k_bin[_blocks(self.n), kern.TPB](
                d["g"], d["sysid"], dmask, dgrid, dcoff, d["cnt"], d["slots"], d["over"]
            )
            kern.k_neighbors[_blocks(self.n), kern.TPB](
                d["g"], d["sysid"], dmask, dgrid, dcoff, d["cnt"], d["slots"], d["par"],
                d["nbr"], d["nnb"], d["ref"], d["over"],
            )  # fmt: skip
            over = d["over"].copy_to_host()
            if not over.any():
                break
            if over[0]:
                self.cell_cap *= 2
                d["slots"] = cuda.device_array((self._cells, self.cell_cap), dtype=np.int32)
            if over[1]:
                self.nbr_cap *= 2
                d["nbr"] = cuda.device_array((self.n, self.nbr_cap), dtype=np.int32)
        for s in np.flatnonzero(mask):
            self.systems[s].stats[S_REBUILDS] += 1

    def _forces(self, act: np.ndarray) -> np.ndarray:
        d = self.d
        dact = self._mask(act)
        kern.k_forces[_blocks(self.n), kern.TPB](
            d["g"], d["frc"], d["sysid"], dact, d["nbr"], d["nnb"], d["par"], d["opt"],
            d["cp"], d["ist"], d["prims"], d["poff"], d["ovr"], d["ovj"], d["flag"], d["rec"],
        )  # fmt: skip
        kern.k_sums[self.nsys, kern.TPB](
            d["off"], dact, d["opt"], d["flag"], d["rec"], d["cidx"], d["ovr"], d["ovj"],
            d["prims"], d["poff"], d["foff"], d["qoff"], d["ist"], d["acc"], d["faces"],
            d["prof"], d["sst"],
        )  # fmt: skip
        return d["sst"].copy_to_host()

    def _undo(self, mask: np.ndarray) -> None:
        d = self.d
        kern.k_undo[_blocks(self.n), kern.TPB](
            d["g"], d["frc"], d["sysid"], self._mask(mask), d["par"]
        )

    # ------------------------------------------------------------------ failures
    def _local(self, s: int, gidx: int) -> int:
        """Original id of a grain given by its global index (grains are never re-sorted)."""
        return int(self.systems[s].ids[gidx - self.off[s]])

    def _fail_speed(self, s: int, sst: np.ndarray, step: int) -> None:
        diag = self.systems[s].diag
        diag[D_STEP] = step
        diag[D_I] = self._local(s, int(sst[s, kern.SS_BAD]))
        diag[D_J] = -1
        diag[D_VALUE] = sst[s, kern.SS_BADV]

    def _fail_overlap(self, s: int, sst: np.ndarray, step: int) -> None:
        diag = self.systems[s].diag
        diag[D_STEP] = step
        diag[D_I] = self._local(s, int(sst[s, kern.SS_OVI]))
        j = int(sst[s, kern.SS_OVJ])
        diag[D_J] = self._local(s, j) if j >= 0 else j
        diag[D_VALUE] = sst[s, kern.SS_OV]

    # ------------------------------------------------------------------ the step loop
    def advance(self, nsteps: np.ndarray, init: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Run system s for ``nsteps[s]`` steps; ``init[s]``: compute its forces first.

        Returns ``(status, done)`` per system (layout.OK / OVERLAP_BLOWUP / NONFINITE and the
        steps done); on a failure the system's ``diag`` says where, as on the CPU. Call
        :meth:`download` afterwards to get the state back.
        """
        nsteps = np.asarray(nsteps, dtype=np.int64)
        init = np.asarray(init, dtype=bool)
        B = self.nsys
        status = np.full(B, OK, dtype=np.int64)
        done = np.zeros(B, dtype=np.int64)
        alive = np.ones(B, dtype=bool)
        limit = self.par[:, PAR_MAX_OVERLAP]
        skin = self.par[:, PAR_SKIN]
        self._rebuild((nsteps > 0) | init)
        if init.any():
            sst = self._forces(init)
            for s in np.flatnonzero(init & (sst[:, kern.SS_OV] > limit)).tolist():
                self._fail_overlap(s, sst, 0)
                status[s] = OVERLAP_BLOWUP
                alive[s] = False
        pending = np.zeros(B, dtype=bool)
        step = 0
        while True:
            start = alive & (step < nsteps)
            finish = alive & pending
            if not (start | finish).any():
                break
            mode = finish * kern.FINISH + start * kern.START
            sst = self._kick(mode)
            bad = finish & (sst[:, kern.SS_BAD] >= 0)
            if bad.any():
                undo = bad & start
                if undo.any():
                    self._undo(undo)
                for s in np.flatnonzero(bad).tolist():
                    self._fail_speed(s, sst, step)
                    status[s] = NONFINITE
                    done[s] = step
                    alive[s] = False
                start &= ~bad
            pending = start.copy()
            if start.any():
                maxdisp = np.sqrt(sst[:, kern.SS_DISP2])
                need = start & (2.0 * maxdisp > skin)
                if need.any():
                    self._rebuild(need)
                sst = self._forces(start)
                for s in np.flatnonzero(start).tolist():
                    self.systems[s].stats[S_STEPS] += 1
                over = start & (sst[:, kern.SS_OV] > limit)
                if over.any():
                    self._kick(over * kern.FINISH)
                    for s in np.flatnonzero(over).tolist():
                        self._fail_overlap(s, sst, step + 1)
                        status[s] = OVERLAP_BLOWUP
                        done[s] = step + 1
                        alive[s] = False
                    pending &= ~over
            step += 1
        done[alive] = nsteps[alive]
        for system in self.systems:
            system.stats[S_CAPACITY] = system.dyn.shape[1] * self.nbr_cap
        return status, done


def advance(st: SystemArrays, nsteps: int, init: bool) -> tuple[int, int, np.ndarray]:
    """:func:`graindrag.kernels.engine.advance` on the GPU, same arguments and results.

    The CPU's working rows ``gr``, its half list ``pairs``/``seg``/``buf`` and ``ref`` are not
    used (the device keeps its own full list, rebuilt at the start of each call); ``pairs`` is
    returned unchanged.
    """
    eng = BatchEngine([st])
    status, done = eng.advance(np.array([nsteps]), np.array([init]))
    eng.download()
    return int(status[0]), int(done[0]), st.pairs


__all__ = ["BatchEngine", "SystemArrays", "advance"]
