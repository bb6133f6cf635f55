"""graindrag vs LAMMPS (GRANULAR package) on the same drag job, side by side (a script).

Builds the paper's speed-study system once in graindrag (settled bidisperse bed, cached;
circle intruder 3.75 cm deep, about to move at 1.03 m/s), writes the same state as a LAMMPS
data file and input (``pair_style granular`` hertz + viscoelastic damping + the tangential
model matching ``--tangential``: ``linear_nohistory`` for the paper's pure Coulomb friction,
``linear_history`` or ``mindlin_rescale`` for the Cundall-Strack spring; ``fix wall/gran``
walls with the same law, the intruder as one atom of infinite mass moved by ``fix move``, or
with ``--lammps-intruder region`` a moving ``fix wall/gran/region`` cylinder; the mapping is
in ``docs/vs_lammps.md``, every mismatch in ``docs/vs_lammps_mismatches.md``), checks that
both codes give the same contact forces on that state and 20 steps after it, then runs the
same warm-up and the same number of timed drag steps with the same dt in both codes:

* graindrag at 1 and 2 Numba threads;
* LAMMPS at 1 MPI rank and, where ``mpirun`` exists, 2 MPI ranks (``processors 2 1 1``), and
  with OpenMP threads (``-sf omp -pk omp 2``) where the binary has the OPENMP package (the
  PyPI wheel's ``lmp`` has OpenMP and no MPI); the faster 2-core figure is reported. LAMMPS
  is timed by its own "Loop time" of the timed ``run``.

Each measurement is repeated ``--repeat`` times (default 3), the codes taking turns round
by round so that a slow spell of a shared machine hits both; the figures are the medians
(every repeat is in the ``*_all`` lists of the JSON). The same timed runs record the
intruder's force and contact count every 100 steps; ``--replicas`` adds independent 1-core
drags (the bed's velocities perturbed) for the statistics of the comparison.

It prints particle-steps per second and the ratios; ``--json`` prints one line with
``graindrag_1thread``, ``graindrag_2threads``, ``lammps_1core``, ``lammps_2cores``
(particle-steps/s), ``ratio_1core``, ``ratio_2cores`` (graindrag / LAMMPS),
``tangential``, ``lammps_tangential``, ``lammps_version``, ``steps``, ``dt``, ``grains``,
``lammps_2cores_mode``, ``load_average`` (1-minute load at the start; other work on the
machine skews 2-core figures most), the intruder's ``drag_*``, ``lift_*`` and
``contacts_*`` in each code with their errors and relative differences, and the force
checks (``force_check_*`` on the stirred state, ``force_check_run_*`` after the steps).

    python benchmarks/vs_lammps.py [--grains 31276] [--width 1.0] [--steps 2000] [--repeat 3]
                                   [--tangential coulomb|spring] [--replicas 1] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from graindrag.config import Contact, RunConfig
from graindrag.experiment import DragExperiment
from graindrag.kernels.contact import (
    GRAIN_GRAIN,
    GRAIN_INTRUDER,
    GRAIN_WALL,
    K_T0,
    K_T1,
    KAPPA,
    MU,
    SIGMA,
    XGAMMA_T,
)
from graindrag.kernels.layout import A_FX, A_FY, A_N, A_STEPS, FX, FY, TQ, VX, VY, W, X, Y
from graindrag.simulation import Simulation

SPEED = 1.03  # m/s, the paper's speed-study drag speed
DEPTH = 0.0375  # m
# x_gamma_t of linear_nohistory: gamma_t = X_GAMMA_T * sigma * sqrt(delta); large enough that
# gamma_t |v_t| > mu F_N for any slip above ~1e-9 m/s, i.e. pure Coulomb as in graindrag
X_GAMMA_T = 1.0e10
# LAMMPS 2021 (fix wall/gran/region, cylinder exterior) takes R_eff = r R_w / (r + R_w) with
# R_w = 2 x the cylinder radius (as its zcylinder wall does): measured by the force check
CYLINDER_RWALL = 2.0
INTRUDER_MASS = 1.0e20  # kg: m_eff = m_grain to double precision
CHECK_SPEED = 0.05  # m/s, rms velocity added to the bed for the force check
PERTURB = 1.0e-3  # m/s, rms velocity added to the bed for each replica after the first
SERIES_EVERY = 100  # steps per sample of the intruder series (force: mean of every step)
CONTACT_EVERY = 10  # LAMMPS counts the intruder's contacts every this many steps
LOOP_RE = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps")


# ---------------------------------------------------------------------- graindrag side
def prepare(grains: int, width: float, threads: int = 2) -> Simulation:
    """The carved bed with the intruder placed and relaxed (bed cached on disk).

    ``threads`` is part of the bed's cache key (settling is deterministic per thread count).
    """
    cfg = RunConfig.model_validate(
        {
            "bed": {"grains": grains, "seed": 0},
            "container": {"width": width},
            "drag": {"speed": SPEED, "depth": DEPTH, "travel": min(0.81, 0.6 * width)},
            "numerics": {"threads": threads, "dt_fraction": 50.0},  # the recorded case
        }
    )
    last = [0.0]

    def progress(done: float, total: float, what: str) -> None:
        now = time.perf_counter()
        if now - last[0] > 30.0:  # settling a full bed takes minutes: a line on stderr
            last[0] = now
            print(f"  {what}: {done:.3g} of at most {total:.3g} s", file=sys.stderr, flush=True)

    sim, _, _ = DragExperiment(cfg, progress=progress).prepare()
    return sim


def drag_sim(sim0: Simulation, threads: int, velocity: float = SPEED) -> Simulation:
    """A fresh drag simulation from sim0's state (as ``time_drag`` builds it)."""
    return sim0.copy(threads=threads, intruder_velocity=(velocity, 0.0))


def with_law(sim: Simulation, tangential: str, k_t_model: str = "linear") -> Simulation:
    """sim's state and system under another tangential law, contacts without history.

    The bed is settled and the intruder placed with the paper's law (the cached bed); the
    comparison of another law starts from that same state in both codes, every spring at
    zero (as graindrag's drag after a settled bed does).
    """
    if tangential == sim.contact.law:
        return sim
    fields = {k: v for k, v in sim.contact.model_dump().items() if k != "friction"}
    fields["tangential"] = tangential
    if tangential == "spring":
        fields["k_t_model"] = k_t_model
    contact = Contact.model_validate(fields)
    return Simulation(
        sim.state.copy(), dt=sim.dt, contact=contact, gravity=sim.gravity, width=sim.width,
        intruder=sim.intruder, intruder_position=sim.intruder_position, numerics=sim.numerics,
        profile_bins=sim.prof.shape[0], motion=sim.motion, dt_speed=sim.dt_speed,
        grain_mass=sim.grain_mass,
    )  # fmt: skip


@dataclass
class GraindragRun:
    """One timed graindrag drag run and its intruder series."""

    rate: float  # particle-steps/s
    rebuilds: int
    series: np.ndarray  # (samples, 3): drag force x, y (N) and contacts, SERIES_EVERY steps


def graindrag_run(sim0: Simulation, threads: int, steps: int, warmup: int) -> GraindragRun:
    """``warmup`` drag steps, then ``steps`` timed ones in chunks of ``SERIES_EVERY``, each
    chunk's mean force of the grains on the intruder and mean contact count recorded.

    The chunking costs one engine call and a copy of the small accumulators per chunk
    (well under 1% of a chunk's time), so the timing and the series come from one run.
    """
    sim = drag_sim(sim0, threads)
    sim.run(warmup)  # compiles (first time) and builds the lists
    sim.take_intruder_sums()
    r0 = sim.rebuilds
    rows = []
    t0 = time.perf_counter()
    for _ in range(steps // SERIES_EVERY):
        sim.run(SERIES_EVERY)
        acc = sim.take_intruder_sums()[0]
        rows.append(acc[[A_FX, A_FY, A_N]] / acc[A_STEPS])
    wall = time.perf_counter() - t0
    return GraindragRun(sim.state.n * steps / wall, sim.rebuilds - r0, np.asarray(rows))


def graindrag_forces(sim0: Simulation, steps: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Contact forces and torques (3, N) and positions (2, N), original order, intruder at
    rest: at sim0's state (``steps = 0``; the springs are not advanced, as in LAMMPS' setup)
    or after ``steps`` steps from it."""
    sim = drag_sim(sim0, 1, velocity=0.0)
    if steps:
        sim.run(steps)
    else:
        sim.contact_numbers()  # builds the lists and computes the forces at the current state
    out = np.empty_like(sim.frc)
    out[:, sim.state.ids] = sim.frc
    pos = np.empty((2, sim.state.n))
    pos[:, sim.state.ids] = sim.state.dyn[[X, Y]]
    return out, pos


def stirred(sim0: Simulation, speed: float, seed: int = 1, spins: bool = True) -> Simulation:
    """sim0 with random velocities (rms ``speed``) and spins (rms ``speed / r``, unless not
    ``spins``) added.

    Used for the force check: at rest the slip velocities are so small that the two codes'
    slightly different lever arms flip the sign of many Coulomb forces; stirred, every term
    of the law (damping, its clamp, friction) is exercised with a well-defined sign.
    """
    rng = np.random.default_rng(seed)
    state = sim0.state.copy()
    n = state.n
    state.dyn[VX] += speed * rng.standard_normal(n)
    state.dyn[VY] += speed * rng.standard_normal(n)
    if spins:
        state.dyn[W] += speed / state.radius * rng.standard_normal(n)
    sim = drag_sim(sim0, 1, velocity=0.0)
    sim.state = state
    sim.invalidate()
    return sim


# ---------------------------------------------------------------------- LAMMPS side
@dataclass
class Species:
    """One LAMMPS atom type: a grain radius and mass."""

    radius: float
    mass: float


def species_of(sim: Simulation) -> tuple[list[Species], np.ndarray]:
    """Atom types (one per distinct radius and mass) and each grain's type (1-based)."""
    pairs = np.column_stack([sim.state.radius, sim.state.mass])
    uniq, inverse = np.unique(pairs, axis=0, return_inverse=True)
    if len(uniq) > 8:
        raise ValueError(f"{len(uniq)} distinct grain species; this mapping expects a few")
    return [Species(float(r), float(m)) for r, m in uniq], inverse.reshape(-1) + 1


def tangential_coeffs(sim: Simulation, row: int, reff: float) -> str:
    """The ``tangential`` sub-model matching graindrag's law of contact row ``row``.

    ``coulomb``: ``linear_nohistory`` with a huge damping ratio (the Coulomb branch always
    wins); ``spring`` with a linear k_t: ``linear_history k_t x_gamma_t mu``; with the
    Mindlin k_t = K_T1 sqrt(delta): ``mindlin_rescale`` with k = K_T1 / sqrt(R_eff), since
    LAMMPS scales its k by the contact radius a = sqrt(R_eff delta).
    """
    cp = sim.cp
    mu = float(cp[row, MU])
    law = sim.contact.law
    if sim.contact.rolling != "none":
        raise ValueError(f"contact.rolling={sim.contact.rolling!r} is not mapped to LAMMPS")
    if law == "coulomb":
        return f"tangential linear_nohistory {X_GAMMA_T:.6g} {mu:.17g}"
    if law != "spring":
        raise ValueError(f"contact.tangential={law!r} is not mapped to LAMMPS")
    xg = float(cp[row, XGAMMA_T])
    if cp[row, K_T1] > 0.0:
        k = float(cp[row, K_T1]) / math.sqrt(reff)
        return f"tangential mindlin_rescale {k:.17g} {xg:.17g} {mu:.17g}"
    return f"tangential linear_history {float(cp[row, K_T0]):.17g} {xg:.17g} {mu:.17g}"


def granular_coeffs(
    sim: Simulation, row: int, reff: float, meff: float, sigma: float | None = None
) -> str:
    """``hertz ... limit_damping`` coefficients giving graindrag's law of row ``row`` for one
    R_eff, m_eff (``sigma``: the row's damping unless given).

    LAMMPS hertz: F = k_n a delta with a = sqrt(R_eff delta), so k_n = kappa / sqrt(R_eff);
    viscoelastic damping: eta_n0 a m_eff v_n, so eta_n0 = sigma / (sqrt(R_eff) m_eff), and
    its damping prefactor eta_n0 a m_eff = sigma sqrt(delta) is what x_gamma_t multiplies.
    """
    kappa = float(sim.cp[row, KAPPA])
    sg = float(sim.cp[row, SIGMA]) if sigma is None else sigma
    kn = kappa / math.sqrt(reff)
    eta = sg / (math.sqrt(reff) * meff)
    return (
        f"hertz {kn:.17g} {eta:.17g} damping viscoelastic "
        f"{tangential_coeffs(sim, row, reff)} limit_damping"
    )


def write_data(
    path: Path,
    sim: Simulation,
    types: np.ndarray,
    nspecies: int,
    intruder: str,
    intruder_speed: float,
) -> None:
    """LAMMPS data file (atom_style sphere) of sim's grains in their original order.

    With ``intruder="atom"`` the intruder is one more atom (id N+1, type nspecies+1) moving
    at ``intruder_speed`` along x.
    """
    s = sim.state
    order = np.argsort(s.ids)
    dyn = s.dyn[:, order]
    rad = s.radius[order]
    n = s.n
    ids = np.arange(1, n + 1)
    z = np.zeros(n)
    # id type diameter density x y z; masses are set exactly by `set type` afterwards
    atoms = np.column_stack([ids, types[order], 2.0 * rad, np.ones(n), dyn[X], dyn[Y], z])
    vel = np.column_stack([ids, dyn[VX], dyn[VY], z, z, z, dyn[W]])
    ntypes = nspecies
    if intruder == "atom":
        ntypes += 1
        ix, iy = sim.intruder_position
        d_in = 2.0 * float(sim.intruder.bounding_radius)
        atoms = np.vstack([atoms, [n + 1, ntypes, d_in, 1.0, ix, iy, 0.0]])
        vel = np.vstack([vel, [n + 1, intruder_speed, 0.0, 0.0, 0.0, 0.0, 0.0]])
    width = float(sim.width)
    rmax = float(rad.max())
    top = float(dyn[Y].max()) + 0.5 * width
    with open(path, "w") as fh:
        fh.write("graindrag bed for LAMMPS\n\n")
        fh.write(f"{len(atoms)} atoms\n{ntypes} atom types\n\n")
        fh.write(f"{-4 * rmax:.17g} {width + 4 * rmax:.17g} xlo xhi\n")
        fh.write(f"{-4 * rmax:.17g} {top:.17g} ylo yhi\n")
        fh.write(f"{-rmax:.17g} {rmax:.17g} zlo zhi\n\n")
        fh.write("Atoms # sphere\n\n")
        np.savetxt(fh, atoms, fmt=["%d", "%d", "%.17g", "%.17g", "%.17g", "%.17g", "%.1f"])
        fh.write("\nVelocities\n\n")
        np.savetxt(fh, vel, fmt=["%d"] + ["%.17g"] * 6)


def write_input(
    path: Path,
    sim: Simulation,
    species: list[Species],
    procs: int,
    warmup: int,
    steps: int,
    intruder: str,
    data: str = "bed.data",
    check: int | None = None,
) -> None:
    """LAMMPS input: the same contact law, walls, gravity, integrator and moving intruder.

    ``intruder="atom"``: a big atom of (numerically) infinite mass moved by ``fix move``,
    interacting through ``pair granular`` (``neighbor multi``); ``"region"``: a moving
    ``region cylinder`` with ``fix wall/gran/region`` per species. ``check``: the intruder
    at rest, ``check`` steps run and the forces dumped (``forces.dump``); otherwise
    ``warmup`` steps, then ``steps`` with the intruder series written to ``iforce.series``
    (mean force of every ``SERIES_EVERY`` steps) and ``icontact.series`` (contacts).
    """
    ix, iy = sim.intruder_position
    rin = float(sim.intruder.bounding_radius)
    width = float(sim.width)
    nsp = len(species)
    it = nsp + 1  # intruder atom type
    atom = intruder == "atom"
    lines = [
        "units si",
        "dimension 2",
        "atom_style sphere",
        "boundary f fm p",
        "newton on",
        f"processors {procs} 1 1",
        "atom_modify map array",  # x[id] of the intruder atom in the contact count
        f"read_data {data}",
    ]
    for t, sp in enumerate(species, 1):
        lines += [f"set type {t} mass {sp.mass:.17g}", f"group g{t} type {t}"]
    lines.append(f"group grains type 1:{nsp}")
    if atom:
        lines += [f"set type {it} mass {INTRUDER_MASS:.6g}", f"group intr type {it}"]
    lines.append("pair_style granular")
    for a, sa in enumerate(species, 1):
        for b, sb in enumerate(species, 1):
            if b < a:
                continue
            reff = sa.radius * sb.radius / (sa.radius + sb.radius)
            meff = sa.mass * sb.mass / (sa.mass + sb.mass)
            coeffs = granular_coeffs(sim, GRAIN_GRAIN, reff, meff)
            lines.append(f"pair_coeff {a} {b} {coeffs}")
    if atom:
        for t, sp in enumerate(species, 1):
            # grain-intruder: R_eff = r R / (r + R); m_eff = m (intruder mass ~ infinite)
            reff = sp.radius * rin / (sp.radius + rin)
            coeffs = granular_coeffs(sim, GRAIN_INTRUDER, reff, sp.mass)
            lines.append(f"pair_coeff {t} {it} {coeffs}")
        # never evaluated (excluded from the list); any valid coefficients
        lines.append(f"pair_coeff {it} {it} {granular_coeffs(sim, GRAIN_INTRUDER, rin, 1.0)}")
    skin = sim.numerics.skin
    if atom:  # per-type bins and ghost cutoffs: the big atom must not set the grains' bins
        lines += [
            f"neighbor {skin:.17g} multi",
            f"neigh_modify delay 0 every 1 check yes exclude type {it} {it}",
            "comm_modify vel yes mode multi",
        ]
    else:
        lines += [
            f"neighbor {skin:.17g} bin",
            "neigh_modify delay 0 every 1 check yes",
            "comm_modify vel yes",
        ]
    lines += [
        f"timestep {sim.dt:.17g}",
        f"fix grav grains gravity {sim.gravity:.17g} vector 0 -1 0",
        "fix integ grains nve/sphere disc",
        "fix twod all enforce2d",
    ]
    for t, sp in enumerate(species, 1):
        # flat walls: R_eff = r, m_eff = m (infinite wall); one fix per species for exact k_n
        wall = granular_coeffs(sim, GRAIN_WALL, sp.radius, sp.mass)
        lines += [
            f"fix wx{t} g{t} wall/gran granular {wall} xplane 0.0 {width:.17g}",
            f"fix wy{t} g{t} wall/gran granular {wall} yplane 0.0 NULL",
        ]
    if atom:
        if check is None:
            lines.append(f"fix move intr move linear {SPEED:.17g} 0 0")
        lines.append("compute ifrc intr reduce sum fx fy")
        fx, fy = "c_ifrc[1]", "c_ifrc[2]"
        centre = f"x[{len(sim.state.radius) + 1}]"
    else:
        # the intruder: a z cylinder displaced by V dt step along x (step 0 = drag start)
        speed = 0.0 if check is not None else SPEED
        lines += [
            f"variable ix equal {speed * sim.dt:.17g}*step",
            f"region intr cylinder z {ix:.17g} {iy:.17g} {rin:.17g} INF INF side out "
            "move v_ix NULL NULL units box",
        ]
        # LAMMPS's R_eff for the cylinder uses CYLINDER_RWALL x its radius
        rw = CYLINDER_RWALL * rin
        parts = []
        for t, sp in enumerate(species, 1):
            reff = sp.radius * rw / (sp.radius + rw)
            coeffs = granular_coeffs(sim, GRAIN_INTRUDER, reff, sp.mass)
            lines.append(f"fix wi{t} g{t} wall/gran/region granular {coeffs} region intr contacts")
            parts += [f"f_wi{t}[2]", f"f_wi{t}[3]"]
        # contacts hold the force on each grain: the intruder feels minus their sum
        lines.append(f"compute ifrc all reduce sum {' '.join(parts)}")
        fx = "-(" + " + ".join(f"c_ifrc[{k}]" for k in range(1, len(parts), 2)) + ")"
        fy = "-(" + " + ".join(f"c_ifrc[{k}]" for k in range(2, len(parts) + 1, 2)) + ")"
        centre = f"({ix:.17g} + v_ix)"
    lines += [
        f'variable ifx equal "{fx}"',
        f'variable ify equal "{fy}"',
        # grains touching the intruder (centre distance < r + R), graindrag's contact count
        f'variable touch atom "(x - {centre})^2 + (y - {iy:.17g})^2 < (radius + {rin:.17g})^2"',
        "compute ncont grains reduce sum v_touch",
        "thermo_style custom step atoms ke",
        "thermo_modify lost error norm no",
    ]
    if check is not None:
        lines += [
            "thermo 1",
            f"run {check}",
            "write_dump grains custom forces.dump id type mass radius x y fx fy tqz "
            "modify sort id format float %.17g",
        ]
    else:
        total = warmup + steps
        k, c = SERIES_EVERY, CONTACT_EVERY
        lines += [
            f"thermo {total}",
            f"run {warmup}",
            # the series start with the timed run: every block of k steps, its mean force
            # (every step) and mean contact count (every c steps)
            f'fix iser all ave/time 1 {k} {k} v_ifx v_ify file iforce.series format " %.17g"',
            f"fix cser all ave/time {c} {k // c} {k} c_ncont file icontact.series",
            f"run {steps}",
        ]
    path.write_text("\n".join(lines) + "\n")


def lammps_version(lmp: str) -> str:
    """The version line of ``lmp -h`` (e.g. '29 Sep 2021 - Update 2')."""
    out = subprocess.run([lmp, "-h"], capture_output=True, text=True, check=False).stdout
    m = re.search(r"Simulator - (.+)", out)
    return m.group(1).strip() if m else "unknown"


def lammps_has_package(lmp: str, package: str) -> bool:
    """Whether ``lmp -h`` lists ``package`` among the installed packages."""
    out = subprocess.run([lmp, "-h"], capture_output=True, text=True, check=False).stdout
    m = re.search(r"Installed packages:\s*\n(.*?)\n\s*\n", out, re.S)
    return bool(m) and package in m.group(1).split()


def mpi_command(mpirun: str | None, ranks: int) -> list[str]:
    """The launcher prefix for ``ranks`` MPI ranks (none for a plain single process)."""
    if mpirun is None:
        if ranks > 1:
            raise RuntimeError("mpirun not found: cannot run LAMMPS on more than one rank")
        return []
    cmd = [mpirun, "-np", str(ranks), "--oversubscribe"]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        cmd.insert(1, "--allow-run-as-root")
    return cmd


@dataclass
class LammpsRun:
    """One timed LAMMPS run and its intruder series."""

    loop_time: float
    procs: int
    steps: int
    neighbor_builds: int
    series: np.ndarray  # (samples, 3): force x, y (N) and contacts, SERIES_EVERY steps each


def run_lammps(
    lmp: str,
    workdir: Path,
    launcher: list[str],
    extra: list[str],
    label: str,
    script: str = "in.lmp",
) -> subprocess.CompletedProcess[str]:
    """Run ``script`` in workdir; log to log.<label>; raises with the tail on failure."""
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    cmd = [*launcher, lmp, "-in", script, "-log", f"log.{label}", "-nocite", *extra]
    proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, env=env, check=False)
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).splitlines()[-25:])
        raise RuntimeError(f"LAMMPS failed ({' '.join(cmd)}):\n{tail}")
    return proc


def time_lammps(
    lmp: str, workdir: Path, launcher: list[str], extra: list[str], label: str
) -> LammpsRun:
    """Loop time of the last ``run`` (the timed one) and the intruder series it wrote."""
    out = run_lammps(lmp, workdir, launcher, extra, label).stdout
    loops = LOOP_RE.findall(out)
    if not loops:
        raise RuntimeError(f"no 'Loop time' line in the LAMMPS output ({label})")
    loop, procs, steps = loops[-1]
    force = np.loadtxt(workdir / "iforce.series", comments="#", ndmin=2)
    contacts = np.loadtxt(workdir / "icontact.series", comments="#", ndmin=2)
    if not np.array_equal(force[:, 0], contacts[:, 0]):
        raise RuntimeError(f"the LAMMPS series disagree on their steps ({label})")
    series = np.column_stack([force[:, 1], force[:, 2], contacts[:, 1]])
    builds = re.findall(r"Neighbor list builds = (\d+)", out)
    nb_builds = int(builds[-1]) if builds else -1
    return LammpsRun(float(loop), int(procs), int(steps), nb_builds, series)


def force_check(
    lmp: str,
    workdir: Path,
    sim0: Simulation,
    species: list[Species],
    types: np.ndarray,
    intruder: str,
    steps: int = 0,
) -> dict[str, float | int | bool]:
    """Contact forces and torques of both codes on sim0's state, stirred (see ``stirred``),
    or ``steps`` steps after it (the springs loaded by both codes from zero).

    Relative errors are per grain, against the largest contact force (torque) of the state.
    The keys are ``force_check_*`` (``steps = 0``) or ``force_check_run_*``.
    """
    sim = stirred(sim0, CHECK_SPEED)
    write_data(workdir / "check.data", sim, types, len(species), intruder, 0.0)
    write_input(
        workdir / "in.check", sim, species, 1, 0, 0, intruder, data="check.data", check=steps
    )
    run_lammps(lmp, workdir, [], [], f"check{steps}", script="in.check")
    dump = np.loadtxt(workdir / "forces.dump", skiprows=9)
    dump = dump[np.argsort(dump[:, 0])]
    order = np.argsort(sim.state.ids)
    mass = sim.state.mass[order]
    rad = sim.state.radius[order]
    got = np.vstack([dump[:, 6], dump[:, 7] + mass * sim.gravity, dump[:, 8]])
    ref, pos = graindrag_forces(sim, steps)
    dforce = np.hypot(got[0] - ref[FX], got[1] - ref[FY]) / np.abs(ref[:2]).max()
    dtorque = np.abs(got[2] - ref[TQ]) / np.abs(ref[2]).max()
    ix, iy = sim.intruder_position
    rin = float(sim.intruder.bounding_radius)
    touch = np.hypot(pos[0] - ix, pos[1] - iy) < rin + rad
    walls = (pos[1] < rad) | (pos[0] < rad) | (pos[0] > float(sim.width) - rad)
    key = "force_check_" if steps == 0 else "force_check_run_"
    out: dict[str, float | int | bool] = {
        key + "types_ok": bool(np.all(dump[:, 1].astype(int) == types[order])),
        key + "mass_rel": float(np.max(np.abs(dump[:, 2] / mass - 1.0))),
        key + "max_rel": float(dforce.max()),
        key + "median_rel": float(np.median(dforce)),
        key + "p99_rel": float(np.quantile(dforce, 0.99)),
        key + "frac_above_1e-6": float(np.mean(dforce > 1e-6)),
        key + "frac_above_1e-3": float(np.mean(dforce > 1e-3)),
        key + "intruder_grains": int(touch.sum()),
        key + "intruder_max_rel": float(dforce[touch].max()) if touch.any() else 0.0,
        key + "wall_grains": int(walls.sum()),
        key + "wall_max_rel": float(dforce[walls].max()) if walls.any() else 0.0,
        key + "torque_max_rel": float(dtorque.max()),
        key + "torque_median_rel": float(np.median(dtorque)),
    }
    if steps:
        # how far the two trajectories are apart after the steps, relative to the radius
        dpos = np.hypot(dump[:, 4] - pos[0], dump[:, 5] - pos[1]) / rad
        out[key + "steps"] = steps
        out[key + "position_max_rel"] = float(dpos.max())
    return out


# ---------------------------------------------------------------------- main
def block_stats(series: np.ndarray, blocks: int) -> tuple[np.ndarray, np.ndarray]:
    """Means of the columns of ``series`` over the run and their standard errors from
    ``blocks`` consecutive blocks of equal length (std of the block means / sqrt(blocks))."""
    per = series.shape[0] // blocks
    means = series[: per * blocks].reshape(blocks, per, -1).mean(axis=1)
    return means.mean(axis=0), means.std(axis=0, ddof=1) / math.sqrt(blocks)


def dynamics(gd: list[np.ndarray], lmp: list[np.ndarray], blocks: int) -> dict[str, float]:
    """Drag (-F_x), lift (F_y) and contact count of the intruder in both codes over the
    replicas (one series each), with standard errors, and the relative difference
    graindrag / LAMMPS - 1 with its error (the two sides' errors in quadrature).

    ``*_se``: from the block errors of each run (``blocks`` blocks), combined over the
    replicas; ``*_se_replicas``: the scatter of the replicas' means (two or more replicas).
    """
    out: dict[str, float] = {}
    sign = np.array([-1.0, 1.0, 1.0])  # drag is minus the force along the motion
    mean, se, rep = {}, {}, {}
    for code, runs in (("graindrag", gd), ("lammps", lmp)):
        stats = [block_stats(s, blocks) for s in runs]
        means = np.array([m for m, _ in stats])
        mean[code] = sign * means.mean(axis=0)
        se[code] = np.sqrt(np.sum([e**2 for _, e in stats], axis=0)) / len(runs)
        # the replicas' scatter (zero with a single replica: then not reported)
        rep[code] = means.std(axis=0, ddof=1) / math.sqrt(len(runs)) if len(runs) > 1 else None
    for k, name in enumerate(("drag", "lift", "contacts")):
        g, lv = float(mean["graindrag"][k]), float(mean["lammps"][k])
        gs, ls = float(se["graindrag"][k]), float(se["lammps"][k])
        out |= {
            f"{name}_graindrag": g,
            f"{name}_graindrag_se": gs,
            f"{name}_lammps": lv,
            f"{name}_lammps_se": ls,
            f"{name}_rel_diff": g / lv - 1.0,
            f"{name}_rel_diff_se": abs(g / lv) * math.hypot(gs / g, ls / lv),
        }
        grep, lrep = rep["graindrag"], rep["lammps"]
        if grep is not None and lrep is not None:
            gr, lr = float(grep[k]), float(lrep[k])
            out |= {
                f"{name}_graindrag_se_replicas": gr,
                f"{name}_lammps_se_replicas": lr,
                f"{name}_rel_diff_se_replicas": abs(g / lv) * math.hypot(gr / g, lr / lv),
            }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grains", type=int, default=31276)
    ap.add_argument("--width", type=float, default=1.0, help="container width (m)")
    ap.add_argument("--steps", type=int, default=2000, help="timed drag steps")
    ap.add_argument("--warmup", type=int, default=200, help="drag steps before the timing")
    ap.add_argument(
        "--tangential",
        choices=("coulomb", "spring"),
        default="coulomb",
        help="graindrag's contact.tangential (default: the paper's coulomb) and its LAMMPS "
        "match (linear_nohistory / linear_history or mindlin_rescale)",
    )
    ap.add_argument(
        "--k-t-model",
        choices=("linear", "mindlin"),
        default="linear",
        help="contact.k_t_model of the spring law (--tangential spring)",
    )
    ap.add_argument(
        "--blocks", type=int, default=10, help="blocks of the timed run for the standard errors"
    )
    ap.add_argument(
        "--replicas",
        type=int,
        default=1,
        help="independent drags (the bed's velocities perturbed by 1 mm/s rms after the "
        "first), each run by both codes on 1 core; the 2-core runs take the first --repeat",
    )
    ap.add_argument(
        "--check-steps",
        type=int,
        default=20,
        help="steps from the stirred state for the second force check (springs loaded)",
    )
    ap.add_argument("--lmp", default=os.environ.get("LAMMPS_EXE") or shutil.which("lmp"))
    ap.add_argument("--mpirun", default=shutil.which("mpirun"))
    ap.add_argument(
        "--prepare-threads",
        type=int,
        default=2,
        help="threads for settling and placing (part of the bed cache key; default 2)",
    )
    ap.add_argument(
        "--lammps-intruder",
        choices=("atom", "region"),
        default="atom",
        help="intruder as a moving atom (default, faster) or a wall/gran/region cylinder",
    )
    ap.add_argument(
        "--repeat",
        type=int,
        default=3,
        help="rounds with the 1- and 2-core runs; medians are reported (0: 1-core replicas only)",
    )
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--keep", action="store_true", help="keep the LAMMPS work directory")
    args = ap.parse_args(argv)
    if not args.lmp:
        ap.error("no LAMMPS binary: install it (pip install lammps, or apt-get install "
                 "lammps) or pass --lmp")  # fmt: skip
    for name in ("steps", "warmup"):
        if getattr(args, name) % SERIES_EVERY or getattr(args, name) <= 0:
            ap.error(f"--{name} must be a positive multiple of {SERIES_EVERY}")
    if args.blocks < 2 or args.steps // SERIES_EVERY < args.blocks:
        ap.error(f"--blocks must be >= 2 and at most --steps / {SERIES_EVERY}")
    if args.k_t_model != "linear" and args.tangential != "spring":
        ap.error("--k-t-model belongs to --tangential spring")
    if args.replicas < 1:
        ap.error("--replicas must be >= 1")
    if args.repeat < 0:
        ap.error("--repeat must be >= 0 (0: the 1-core replicas only)")
    if args.check_steps < 1:
        ap.error("--check-steps must be >= 1")
    load = os.getloadavg()
    log = (lambda *a: None) if args.json else (lambda *a: print(*a, flush=True))

    t0 = time.perf_counter()
    bed = prepare(args.grains, args.width, args.prepare_threads)
    sim0 = with_law(bed, args.tangential, args.k_t_model)
    log(f"prepared {sim0.state.n} grains in {time.perf_counter() - t0:.1f} s, dt {sim0.dt:.4g} s")
    species, types = species_of(sim0)
    version = lammps_version(args.lmp)

    workdir = Path(tempfile.mkdtemp(prefix="vs_lammps_"))
    mode = args.lammps_intruder
    try:
        write_data(workdir / "bed.data", sim0, types, len(species), mode, SPEED)
        check = force_check(args.lmp, workdir, sim0, species, types, mode)
        log(f"force check on the stirred state: {check}")
        check |= force_check(args.lmp, workdir, sim0, species, types, mode, args.check_steps)
        log(f"force check {args.check_steps} steps after it: {check}")

        def timed(ranks: int, procs: int, extra: list[str], label: str) -> LammpsRun:
            write_input(workdir / "in.lmp", sim0, species, procs, args.warmup, args.steps, mode)
            run = time_lammps(args.lmp, workdir, mpi_command(args.mpirun, ranks), extra, label)
            log(f"LAMMPS {label}: loop {run.loop_time:.2f} s for {run.steps} steps")
            return run

        has_omp = lammps_has_package(args.lmp, "OPENMP")
        runs: dict[str, list] = {"mpi1": [], "mpi2": [], "omp2": [], "gd1": [], "gd2": []}
        repeat = max(0, args.repeat)
        for rnd in range(max(repeat, args.replicas)):
            # round r < replicas: replica r (r = 0 the bed as placed); later rounds repeat it
            rep = rnd if rnd < args.replicas else 0
            simr = sim0 if rep == 0 else stirred(sim0, PERTURB, seed=100 + rep, spins=False)
            write_data(workdir / "bed.data", simr, types, len(species), mode, SPEED)
            runs["mpi1"].append(timed(1, 1, [], f"mpi1_{rnd}"))
            if rnd < repeat and args.mpirun:
                runs["mpi2"].append(timed(2, 2, [], f"mpi2_{rnd}"))
            if rnd < repeat and has_omp:
                runs["omp2"].append(timed(1, 1, ["-sf", "omp", "-pk", "omp", "2"], f"omp2_{rnd}"))
            for threads in (1, 2) if rnd < repeat else (1,):
                run = graindrag_run(simr, threads, args.steps, args.warmup)
                runs[f"gd{threads}"].append(run)
                log(f"graindrag {threads} thread(s): {run.rate:.3e} particle-steps/s")
    finally:
        if args.keep:
            where = sys.stderr if args.json else sys.stdout
            print(f"LAMMPS work directory kept: {workdir}", file=where, flush=True)
        else:
            shutil.rmtree(workdir, ignore_errors=True)

    n = sim0.state.n

    def rates(key: str) -> list[float]:
        if key.startswith("gd"):
            return [r.rate for r in runs[key]]
        return [n * r.steps / r.loop_time for r in runs[key]]

    # the 2-core LAMMPS figure: the faster of MPI and OpenMP where both ran
    modes2 = [m for m in ("mpi", "omp") if runs[m + "2"]]
    mode2 = max(modes2, key=lambda m: np.median(rates(m + "2"))) if modes2 else "none"
    gd = {t: float(np.median(rates(f"gd{t}"))) if runs[f"gd{t}"] else math.nan for t in (1, 2)}
    two = bool(runs["gd2"])
    rate1 = float(np.median(rates("mpi1")))
    rate2 = float(np.median(rates(mode2 + "2"))) if modes2 else math.nan
    lmp1 = runs["mpi1"][0]
    gd1 = runs["gd1"][0]  # 1 thread: deterministic, the same series every round
    nrep = args.replicas
    dyn = dynamics(
        [r.series for r in runs["gd1"][:nrep]],
        [r.series for r in runs["mpi1"][:nrep]],
        args.blocks,
    )
    out = {
        "tangential": sim0.contact.law,
        "k_t_model": sim0.contact.k_t_model if sim0.contact.law == "spring" else None,
        "lammps_tangential": tangential_coeffs(sim0, GRAIN_GRAIN, 1.0).split()[1],
        "graindrag_1thread": gd[1],
        "graindrag_2threads": gd[2] if two else None,
        "lammps_1core": rate1,
        "lammps_2cores": rate2 if modes2 else None,
        "ratio_1core": gd[1] / rate1,
        "ratio_2cores": gd[2] / rate2 if modes2 and two else None,
        "lammps_version": version,
        "lammps_2cores_mode": mode2,
        "lammps_intruder": mode,
        "steps": args.steps,
        "warmup": args.warmup,
        "blocks": args.blocks,
        "replicas": args.replicas,
        "replica_perturbation": PERTURB,
        # each replica's means over its timed run: F_x, F_y (N), contacts
        "replica_means_graindrag": [r.series.mean(axis=0).tolist() for r in runs["gd1"][:nrep]],
        "replica_means_lammps": [r.series.mean(axis=0).tolist() for r in runs["mpi1"][:nrep]],
        "repeat": max(0, args.repeat),
        "graindrag_1thread_all": rates("gd1"),
        "graindrag_2threads_all": rates("gd2"),
        "lammps_1core_all": rates("mpi1"),
        "lammps_2cores_all": rates(mode2 + "2") if modes2 else [],
        "lammps_mpi2_all": rates("mpi2"),
        "lammps_omp2_all": rates("omp2"),
        "dt": sim0.dt,
        "grains": n,
        "load_average": load[0],
        "load_average_1_5_15": list(load),
        "load_average_end": os.getloadavg()[0],
        "numba_threading_layer": numba.threading_layer(),
        "graindrag_rebuilds": gd1.rebuilds,
        "lammps_neighbor_builds": lmp1.neighbor_builds,
        "intruder_force_graindrag": gd1.series[:, :2].mean(axis=0).tolist(),
        "intruder_force_lammps": lmp1.series[:, :2].mean(axis=0).tolist(),
        "intruder_force_graindrag_2threads": (
            runs["gd2"][0].series[:, :2].mean(axis=0).tolist() if two else []
        ),
        "intruder_force_lammps_2cores": (
            runs[mode2 + "2"][0].series[:, :2].mean(axis=0).tolist() if modes2 else []
        ),
        **dyn,
        **check,
    }
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"\n{n} grains, dt {sim0.dt:.4g} s, {args.steps} timed drag steps after {args.warmup}")
    print(f"tangential {out['tangential']} (LAMMPS {out['lammps_tangential']})")
    print(f"medians of {out['repeat']} rounds")
    print(f"LAMMPS {version}; load average at start {load[0]:.2f} (1 min)")
    print(f"{'':24s}{'1 core':>14s}{'2 cores':>14s}   (particle-steps/s)")
    print(f"{'graindrag':24s}{gd[1]:14.3e}{gd[2]:14.3e}")
    print(f"{'LAMMPS (2: ' + mode2 + ')':24s}{rate1:14.3e}{rate2:14.3e}")
    r2 = out["ratio_2cores"] if modes2 else math.nan
    print(f"{'graindrag / LAMMPS':24s}{out['ratio_1core']:14.2f}{r2:14.2f}")
    print(f"intruder over the timed steps ({args.blocks}-block standard errors):")
    for name in ("drag", "lift", "contacts"):
        print(
            f"  {name:9s} graindrag {dyn[name + '_graindrag']:.4g} +- "
            f"{dyn[name + '_graindrag_se']:.2g}, LAMMPS {dyn[name + '_lammps']:.4g} +- "
            f"{dyn[name + '_lammps_se']:.2g}: {100 * dyn[name + '_rel_diff']:+.1f} +- "
            f"{100 * dyn[name + '_rel_diff_se']:.1f} %"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
