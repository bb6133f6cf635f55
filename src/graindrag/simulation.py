"""One system and its documented step loop, with observers called on a step schedule.

A :class:`Simulation` owns a :class:`~graindrag.state.GrainState`, the contact law, the
container walls and an optional rigid intruder moving with a prescribed velocity. Each step
is, in this order (see :mod:`graindrag.kernels.engine`):

1. half kick and drift of the grains; the intruder moves with its prescribed velocity;
2. neighbour lists rebuilt on the displacement criterion (grains re-sorted by cell);
3. contact forces: grain-grain, walls, intruder (its measurements are accumulated here);
4. second half kick and the blow-up check;
5. observers due at this step, in the order they were attached.

Observers are plain callables ``f(sim)`` attached with an interval in steps; all observers
due on a step see the same state.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numba
import numpy as np

from .backend import engine_for
from .config import Contact, Numerics
from .kernels import contact as law
from .kernels import engine
from .kernels.diagnostics import contact_counts, elastic_energy, max_overlap_ratio
from .kernels.layout import (
    BODY_CONTACT,
    D_I,
    D_J,
    D_VALUE,
    I_ANCHOR_X,
    I_ANCHOR_Y,
    I_ANGLE,
    I_OMEGA,
    I_VX,
    I_VY,
    I_X,
    I_Y,
    N_ACC,
    N_DIAG,
    N_FRC,
    N_FZ,
    N_G,
    N_IST,
    N_PROF,
    N_STATS,
    OK,
    OVERLAP_BLOWUP,
    S_FREEZES,
    S_MOVING_SUM,
    S_NM,
    S_STEPS,
    S_WAKE_REBUILDS,
    S_WAKES,
    X,
    Y,
)
from .kernels.motion import MP_ANGLE0
from .kernels.system import SystemArrays
from .motion import Motion
from .physics import default_tangential_stiffness, hertz_contact_time, mindlin_ratio
from .state import GrainState

if TYPE_CHECKING:
    from .intruder import Outline

Observer = Callable[["Simulation"], None]

#: The tangential and rolling models by name (kernels/contact.py).
_LAWS = {"coulomb": law.COULOMB, "regularized": law.REGULARIZED, "spring": law.SPRING}
_ROLLING = {"none": law.ROLL_NONE, "sds": law.ROLL_SDS, "constant": law.ROLL_CONSTANT}
#: The spring law's contact history (canonical form, kernels/spring.py).
_HISTORY = ("hkey", "hval", "hoff", "bhist")
#: What the step loop changes of the further bodies (kernels/bodies.py).
_BODY_STATE = ("bist", "bmpar", "bacc", "bfaces", "bprof")


class SimulationBlowup(RuntimeError):
    """The integration became unphysical; the message names the step, grains and value."""


def available_threads() -> int:
    """Cores Numba may use (its configured maximum)."""
    return int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]  # set at import


def resolve_threads(threads: int | None) -> int:
    """Validated thread count: ``None`` means all cores."""
    most = available_threads()
    if threads is None:
        return most
    if not 1 <= threads <= most:
        raise ValueError(f"threads must be between 1 and {most} (cores available), got {threads}")
    return int(threads)


def auto_dt(m_small: float, kappa: float, speed: float, fraction: float) -> float:
    """``t_c / fraction`` for two small grains colliding at ``speed`` (shortest contact)."""
    return hertz_contact_time(0.5 * m_small, kappa, speed) / fraction


def check_dt(dt: float, m_small: float, kappa: float, speed: float) -> None:
    """Refuse a step above t_c/10 (t_c: two of the lightest grains meeting at ``speed``)."""
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite time > 0 s, got {dt}")
    t_c = hertz_contact_time(0.5 * m_small, kappa, speed)
    if dt > t_c / 10.0:
        raise ValueError(
            f"dt={dt:.3g} s is above t_c/10 = {t_c / 10:.3g} s (Hertz contact time of two of "
            f"the lightest grains at {speed:.3g} m/s); use a smaller dt or dt='auto'"
        )


@dataclass
class Body:
    """A further rigid body of a :class:`Simulation` (after the intruder, the first body):
    its outline, where it starts, and how it moves (:class:`~graindrag.motion.Motion`;
    default: carried at ``velocity``). Bodies touch grains, never each other."""

    outline: Outline
    position: tuple[float, float]
    velocity: tuple[float, float] = (0.0, 0.0)
    angle: float = 0.0
    spin: float = 0.0
    motion: Motion | None = None
    name: str = ""


@dataclass
class _Scheduled:
    callback: Observer
    every: int
    next_step: int


class Simulation:
    """Grains + walls + optional intruder, advanced by the Numba engine."""

    def __init__(
        self,
        state: GrainState,
        *,
        dt: float,
        contact: Contact | None = None,
        gravity: float = 9.81,
        width: float | None = None,
        intruder: Outline | None = None,
        intruder_position: tuple[float, float] = (0.0, 0.0),
        intruder_velocity: tuple[float, float] = (0.0, 0.0),
        numerics: Numerics | None = None,
        profile_bins: int = 36,
        motion: Motion | None = None,
        dt_speed: float | None = None,
        intruder_angle: float = 0.0,
        intruder_spin: float = 0.0,
        grain_mass: float | None = None,
        bodies: Sequence[Body] = (),
    ) -> None:
        contact = contact or Contact()
        numerics = numerics or Numerics()
        self.state = state
        self.contact = contact
        self.numerics = numerics
        self.width = width
        self.intruder = intruder
        self.threads = resolve_threads(numerics.threads)
        if not (math.isfinite(gravity) and gravity >= 0):
            raise ValueError(f"gravity must be >= 0 m/s^2, got {gravity}")
        m_min = float(state.mass.min())
        # the guard takes t_c at the speed the step rule used (experiment.dt_speed), so the two
        # agree; a bare Simulation falls back to numerics.dt_speed or 1 m/s
        self.dt_speed = dt_speed or numerics.dt_speed or 1.0
        check_dt(dt, m_min, contact.kappa, self.dt_speed)
        if contact.law == "regularized":
            # the slip of two equal disks relaxes as u <- u (1 - gamma_t dt k) with
            # k = 2/m + 2 r^2/I = 6/m; the explicit update is monotone only for gamma_t dt k < 1
            ratio = 6.0 * contact.gamma_t * dt / m_min
            if ratio >= 1.0:
                raise ValueError(
                    f"contact.gamma_t={contact.gamma_t:g} N s/m is unstable with dt={dt:.3g} s: "
                    f"6*gamma_t*dt/m must be < 1, so gamma_t < {m_min / (6 * dt):.3g} N s/m"
                )
        if contact.law == "spring":
            self._check_spring(contact, numerics, dt, m_min)
            if not np.array_equal(np.sort(state.ids), np.arange(state.n)):
                raise ValueError(  # the contact history is indexed by grain number
                    "contact.tangential='spring' needs grain ids 0..n-1 (GrainState.subset "
                    "renumbers a subset)"
                )
        self._check_inside(state, width)
        self.dt = float(dt)
        self.gravity = float(gravity)
        self.step = 0
        self.time = 0.0
        n = state.n
        self.frc = np.zeros((N_FRC, n))
        self.rows = np.zeros((n, N_G))  # the engine's per-grain working copy (not state)
        self.fz = np.zeros((n, N_FZ))  # frozen-far-field rows, in the rows' order
        self.ref = np.zeros((2, n))
        self.pairs = np.zeros((2, 6 * max(n, 1)), dtype=np.int32)  # flat half list (i, j)
        self.seg = np.zeros((self.threads, 2), dtype=np.int64)  # each chunk's pair range
        self.buf = np.zeros((self.threads, N_FRC, n))  # per-chunk halo buffers, kept zero
        self.stats = np.zeros(N_STATS, dtype=np.int64)
        self.stats[S_NM] = n
        self.diag = np.zeros(N_DIAG)
        self.acc = np.zeros(N_ACC)
        if intruder is not None:
            self.prims = np.ascontiguousarray(intruder.prims, dtype=np.float64)
            nfaces = int(self.prims[:, 7].max()) + 1
        else:
            self.prims = np.zeros((0, 8))
            nfaces = 1
        self.faces = np.zeros((nfaces, N_PROF))
        self.prof = np.zeros((profile_bins, N_PROF))
        self.ist = np.zeros(N_IST)
        self.ist[I_X], self.ist[I_Y] = intruder_position
        self.ist[I_VX], self.ist[I_VY] = intruder_velocity
        self.ist[I_ANGLE] = intruder_angle
        self.ist[I_OMEGA] = intruder_spin
        self.motion = motion if motion is not None else Motion()
        self.mpar = self.motion.vector()
        self.ist[I_ANCHOR_X], self.ist[I_ANCHOR_Y] = intruder_position
        # the mean grain mass a contact.restitution refers to (RunConfig: grains.m_mean)
        self.grain_mass = float(state.mass.mean() if grain_mass is None else grain_mass)
        self.cp = self._contact_table(contact, self.grain_mass, m_min)
        self.opt = np.zeros(engine.N_OPT, dtype=np.int64)
        self.opt[engine.OPT_CLAMP] = int(contact.clamp_attractive)
        self.opt[engine.OPT_FRICTION] = _LAWS[contact.law]
        self.opt[engine.OPT_ROLLING] = _ROLLING[contact.rolling]
        # contact history of the spring law (kernels/spring.py); empty for the other laws
        spring = contact.law == "spring"
        cap = 4 * n + 64 if spring else 0  # > 3 n: a 2D disk contact network is planar
        self.hkey = np.zeros(cap, dtype=np.int64)
        self.hval = np.zeros((cap, law.N_HIST))
        self.hoff = np.zeros(n + 1 if spring else 1, dtype=np.int64)
        self.bhist = np.zeros((n if spring else 0, 4 * law.N_HIST))
        self.opt[engine.OPT_WALLS] = int(width is not None)
        self.opt[engine.OPT_INTRUDER] = int(intruder is not None)
        self.opt[engine.OPT_FROZEN] = int(numerics.far_field == "frozen")
        self.par = np.zeros(engine.N_PAR)
        self.par[engine.PAR_DT] = self.dt
        self.par[engine.PAR_G] = self.gravity
        self.par[engine.PAR_WIDTH] = width if width is not None else 0.0
        self.par[engine.PAR_SKIN] = numerics.skin
        self.par[engine.PAR_ISKIN] = numerics.intruder_skin
        self.par[engine.PAR_R_MAX] = float(state.radius.max())
        self.par[engine.PAR_IREACH] = intruder.bounding_radius if intruder is not None else 0.0
        self.par[engine.PAR_MAX_OVERLAP] = numerics.max_overlap
        self.par[engine.PAR_MAX_SPEED] = numerics.max_speed
        self.par[engine.PAR_FZ_RADIUS] = numerics.frozen_radius
        self.par[engine.PAR_FZ_SPEED] = numerics.freeze_speed
        self.par[engine.PAR_FZ_WAKE] = numerics.wake_fraction
        self.par[engine.PAR_FZ_EVERY] = max(round(numerics.freeze_interval / self.dt), 1)
        if numerics.far_field == "frozen":
            self._check_frozen(numerics, contact)
        self._set_bodies(list(bodies))
        self._observers: list[_Scheduled] = []
        self._fresh = True
        self._engine_advance = engine_for(numerics, contact)

    # ----------------------------------------------------------------- set-up helpers
    def _set_bodies(self, bodies: list[Body]) -> None:
        """The arrays of the bodies after the first (:mod:`graindrag.kernels.bodies`)."""
        if bodies:
            self._check_bodies(bodies)
        self.bodies = bodies
        nb = len(bodies)
        prims = [np.ascontiguousarray(b.outline.prims, dtype=np.float64) for b in bodies]
        self.bprims = np.concatenate(prims) if prims else np.zeros((0, 8))
        self.boff = np.concatenate([[0], np.cumsum([p.shape[0] for p in prims])]).astype(np.int64)
        nfaces = max([int(p[:, 7].max()) + 1 for p in prims], default=1)
        self.bist = np.zeros((nb, N_IST))
        self.bacc = np.zeros((nb, N_ACC))
        self.bfaces = np.zeros((nb, nfaces, N_PROF))
        self.bprof = np.zeros((nb, self.prof.shape[0], N_PROF))
        self.breach = np.array([b.outline.bounding_radius for b in bodies], dtype=np.float64)
        self.body_motions = [b.motion if b.motion is not None else Motion() for b in bodies]
        self.bmpar = np.zeros((nb, 0))
        for k, b in enumerate(bodies):
            row = self.bist[k]
            row[I_X], row[I_Y] = b.position
            row[I_VX], row[I_VY] = b.velocity
            row[I_ANGLE] = b.angle
            row[I_OMEGA] = b.spin
            row[I_ANCHOR_X], row[I_ANCHOR_Y] = b.position
        self._pack_body_motions()

    def _check_bodies(self, bodies: list[Body]) -> None:
        """Further bodies need a first one, the CPU engine, the live far field and a tangential
        law without per-grain intruder history."""
        if self.intruder is None:
            raise ValueError("body: further bodies need an intruder (the first body)")
        if self.numerics.backend != "cpu":
            raise ValueError(
                f"body: several bodies run on numerics.backend='cpu' only, got "
                f"{self.numerics.backend!r}"
            )
        if self.numerics.far_field == "frozen":
            raise ValueError(
                "body: several bodies need numerics.far_field='live' (the frozen far field "
                "keeps one body's neighbourhood awake)"
            )
        if self.contact.law == "spring":
            raise ValueError(
                "body: several bodies are not available with contact.tangential='spring' "
                "(its history keeps one slot per grain for one body); use coulomb or regularized"
            )

    def _pack_body_motions(self, vectors: list[np.ndarray] | None = None) -> None:
        """``bmpar``: each further body's motion vector (default: fresh from its motion), rows
        padded to the longest."""
        if vectors is None:
            vectors = [m.vector() for m in self.body_motions]
        width = max([v.size for v in vectors], default=0)
        self.bmpar = np.zeros((len(vectors), width))
        for k, v in enumerate(vectors):
            self.bmpar[k, : v.size] = v

    @staticmethod
    def _contact_table(c: Contact, grain_mass: float, m_small: float) -> np.ndarray:
        """One row of contact parameters per interaction type (kernels/contact.py); the
        sigmas from :meth:`Contact.row_damping` (restitutions solved for grains of
        ``grain_mass``), the spring's default stiffness from the lightest grain ``m_small``."""
        cp = np.zeros((3, law.N_CONTACT_PARAMS))
        sigma, sigma_wall, sigma_intruder = c.row_damping(grain_mass)
        rows = {
            law.GRAIN_GRAIN: (c.kappa, sigma, c.mu_grain),
            law.GRAIN_WALL: (
                c.kappa_wall if c.kappa_wall is not None else c.kappa,
                sigma_wall,
                c.mu_wall if c.mu_wall is not None else c.mu_grain,
            ),
            law.GRAIN_INTRUDER: (c.kappa, sigma_intruder, c.mu_intruder),
        }
        for row, (kappa, sigma, mu) in rows.items():
            cp[row, law.KAPPA] = kappa
            cp[row, law.SIGMA] = sigma
            cp[row, law.MU] = mu
            cp[row, law.GAMMA_T] = c.gamma_t
            if c.law != "spring":
                continue
            k_lin = default_tangential_stiffness(c.kappa, m_small)
            if c.k_t_model == "mindlin":  # k_t = ratio * 1.5 kappa sqrt(delta)
                cp[row, law.K_T1] = mindlin_ratio(c.poisson) * 1.5 * kappa
            else:
                cp[row, law.K_T0] = c.k_t if c.k_t is not None else k_lin
            cp[row, law.XGAMMA_T] = c.gamma_t_ratio
            if c.rolling != "none":
                cp[row, law.MU_R] = c.mu_r if c.mu_r is not None else 0.0
                cp[row, law.K_R] = c.k_r if c.k_r is not None else k_lin
                if c.gamma_r is not None:
                    cp[row, law.GAMMA_R0] = c.gamma_r
                else:
                    cp[row, law.GAMMA_R1] = c.gamma_t_ratio
        return cp

    @staticmethod
    def _check_spring(contact: Contact, numerics: Numerics, dt: float, m_min: float) -> None:
        """The spring law needs the list-based CPU engine and a step that resolves it."""
        if numerics.far_field == "frozen":
            raise ValueError(
                "contact.tangential='spring' is not available with numerics.far_field="
                "'frozen' (frozen grains would need their tangential springs held); use "
                "numerics.far_field='live'"
            )
        # tangential oscillation of two of the lightest disks: 1/m_t = 2/m + 2 r^2/I = 6/m
        k_ref = default_tangential_stiffness(contact.kappa, m_min)
        if contact.k_t_model == "mindlin":
            k_t = mindlin_ratio(contact.poisson) / (2.0 / 7.0) * k_ref
            name = "the Mindlin k_t at the reference overlap (contact.poisson)"
        else:
            k_t = contact.k_t if contact.k_t is not None else k_ref
            name = f"contact.k_t={k_t:.4g} N/m"
        omega_dt = math.sqrt(6.0 * k_t / m_min) * dt
        if omega_dt >= 1.0:
            raise ValueError(
                f"{name} is too stiff for dt={dt:.3g} s: the tangential oscillation needs "
                f"sqrt(6 k_t / m) dt < 1 (m = lightest grain), so k_t < "
                f"{m_min / (6.0 * dt * dt):.4g} N/m; lower k_t or dt"
            )

    def _check_frozen(self, numerics: Numerics, contact: Contact) -> None:
        """The frozen far field's parameters must keep frozen grains off the intruder and
        above the friction chatter (see kernels/farfield.py)."""
        least = (
            self.par[engine.PAR_IREACH]
            + numerics.intruder_skin
            + 4 * self.par[engine.PAR_R_MAX]
            + numerics.skin
        )
        if numerics.frozen_radius < least:
            raise ValueError(
                f"numerics.frozen_radius={numerics.frozen_radius:g} m must be >= {least:.3g} m "
                "(intruder reach + numerics.intruder_skin + two grain diameters + skin)"
            )
        mu = max(contact.mu_grain, contact.mu_wall or 0.0)
        if numerics.wake_fraction <= 2 * mu:
            raise ValueError(
                f"numerics.wake_fraction={numerics.wake_fraction:g} must be > 2 mu = {2 * mu:g}:"
                " resting Coulomb contacts chatter by up to 2 mu F_n and would wake every grain"
            )

    @staticmethod
    def _check_inside(state: GrainState, width: float | None) -> None:
        if width is None:
            return
        x = state.dyn[X]
        y = state.dyn[Y]
        outside = (x < 0) | (x > width) | (y < 0)
        if np.any(outside):
            k = int(np.flatnonzero(outside)[0])
            raise ValueError(
                f"grain {int(state.ids[k])} at ({x[k]:.4g}, {y[k]:.4g}) m is outside the box: "
                f"centres must satisfy 0 <= x <= width={width:g} m and y >= 0"
            )

    def copy(
        self, *, threads: int | None = None, intruder_velocity: tuple[float, float] | None = None
    ) -> Simulation:
        """A fresh Simulation of the same system from the current state (observers not kept).

        ``threads`` and ``intruder_velocity`` may be changed (benchmarks time one state on
        several thread counts).
        """
        numerics = self.numerics
        if threads is not None:
            numerics = type(numerics).model_validate({**numerics.model_dump(), "threads": threads})
        velocity = (float(self.ist[I_VX]), float(self.ist[I_VY]))
        twin = Simulation(
            self.state.copy(), dt=self.dt, contact=self.contact, gravity=self.gravity,
            width=self.width, intruder=self.intruder, intruder_position=self.intruder_position,
            intruder_velocity=intruder_velocity if intruder_velocity is not None else velocity,
            numerics=numerics, profile_bins=self.prof.shape[0], motion=self.motion,
            intruder_angle=float(self.ist[I_ANGLE]), intruder_spin=float(self.ist[I_OMEGA]),
            dt_speed=self.dt_speed, grain_mass=self.grain_mass, bodies=self._current_bodies(),
        )  # fmt: skip
        for name in _HISTORY:  # the spring law's contact history goes with the grains (ids)
            setattr(twin, name, getattr(self, name).copy())
        return twin

    def _current_bodies(self) -> list[Body]:
        """The further bodies where they are now, with their motions (for :meth:`copy`)."""
        out = []
        for k, b in enumerate(self.bodies):
            x, y, angle, vx, vy, omega = self.body_pose(k + 1)
            out.append(
                Body(b.outline, (x, y), (vx, vy), angle, omega, self.body_motions[k], b.name)
            )
        return out

    def invalidate(self) -> None:
        """Call after changing the state from outside: lists and forces are redone."""
        self._fresh = True

    # ----------------------------------------------------------------- observers and running
    def attach(self, callback: Observer, every: int, origin: int | None = None) -> None:
        """Call ``callback(sim)`` at steps ``origin + k*every`` after now (origin: now).

        A resumed run passes the original origin so its observers keep their schedule.
        """
        if every < 1:
            raise ValueError(f"observer interval must be >= 1 step, got {every}")
        start = self.step if origin is None else int(origin)
        k = max((self.step - start) // every + 1, 1)
        self._observers.append(_Scheduled(callback, int(every), start + k * int(every)))

    def detach_all(self) -> None:
        self._observers.clear()

    def run(self, steps: int) -> None:
        """Advance ``steps`` steps, calling observers when due."""
        if steps < 0:
            raise ValueError(f"steps must be >= 0, got {steps}")
        end = self.step + int(steps)
        while self.step < end:
            target = end
            for obs in self._observers:
                target = min(target, obs.next_step)
            self._advance(target - self.step)
            for obs in self._observers:
                if obs.next_step == self.step:
                    obs.callback(self)
                    obs.next_step += obs.every

    def arrays(self) -> SystemArrays:
        """The engine's view of this system: the arrays it owns, in one named tuple.

        The fields are the simulation's own arrays (no copies): the engines update them in
        place.
        """
        s = self.state
        return SystemArrays(
            s.dyn, s.prop, self.rows, self.fz, self.frc, s.ids, self.ref, self.pairs, self.seg,
            self.buf, self.prims, self.ist, self.cp, self.opt, self.par, self.acc, self.faces,
            self.prof, self.stats, self.diag, self.mpar, self.hkey, self.hval, self.hoff,
            self.bhist, self.bprims, self.boff, self.bist, self.bmpar, self.bacc, self.bfaces,
            self.bprof, self.breach,
        )  # fmt: skip

    def _advance(self, nsteps: int) -> None:
        numba.set_num_threads(self.threads)
        init = self._fresh
        self._fresh = False
        status, done, self.pairs = self._engine_advance(self.arrays(), nsteps, init)
        self.step += done
        self.time = self.step * self.dt  # not a running sum: independent of how runs split
        if status != OK:
            raise SimulationBlowup(self._describe_failure(status))

    def _describe_failure(self, status: int) -> str:
        step = self.step
        i = int(self.diag[D_I])
        j = int(self.diag[D_J])
        value = self.diag[D_VALUE]
        if status == BODY_CONTACT:
            reach = [self.par[engine.PAR_IREACH], *self.breach]
            return (
                f"bodies {i} and {j} met at step {step} (t = {self.time:.6g} s): their "
                f"centres are {value:.4g} m apart, within their bounding radii "
                f"{reach[i]:.4g} + {reach[j]:.4g} m. Contacts between bodies are not modelled: "
                "place or move the bodies further apart."
            )
        other = {-1: "a wall", -2: "the intruder"}.get(j, f"grain {j}")
        if j <= -3:
            other = f"body {-2 - j}"
        if status == OVERLAP_BLOWUP:
            what = (
                f"grain {i} overlaps {other} by {value:.3g} of its radius "
                f"(limit numerics.max_overlap={self.numerics.max_overlap:g})"
            )
        else:
            what = (
                f"grain {i} has a non-finite or runaway speed {value:.3g} m/s "
                f"(limit numerics.max_speed={self.numerics.max_speed:g} m/s)"
            )
        return (
            f"simulation blew up at step {step} (t = {self.time:.6g} s, dt = {self.dt:.3g} s): "
            f"{what}. Reduce dt (numerics.dt_fraction) or check the input."
        )

    # ----------------------------------------------------------------- exact checkpoints
    _STATE_ARRAYS = (
        "frc", "fz", "ref", "pairs", "seg", "buf", "stats", "acc", "faces", "prof", "ist",
        "mpar", *_HISTORY, *_BODY_STATE,
    )  # fmt: skip

    def get_state(self) -> dict[str, object]:
        """Everything the step loop depends on, for a bitwise-exact continuation."""
        out: dict[str, object] = {name: getattr(self, name).copy() for name in self._STATE_ARRAYS}
        out.update(
            dyn=self.state.dyn.copy(),
            prop=self.state.prop.copy(),
            ids=self.state.ids.copy(),
            step=self.step,
            fresh=self._fresh,
            threads=self.threads,
        )
        return out

    def set_state(self, saved: dict[str, Any]) -> None:
        """Restore :meth:`get_state` output (same configuration and thread count)."""
        if saved["threads"] != self.threads:
            raise ValueError(
                f"checkpoint was written with {saved['threads']} threads, this run has "
                f"{self.threads}: bitwise continuation needs the same numerics.threads"
            )
        for name in self._STATE_ARRAYS:
            if name in ("mpar", *_HISTORY, *_BODY_STATE) and name not in saved:
                continue  # checkpoint from before the motion modes (prescribed velocity),
                # the contact history (none) or several bodies (one)
            setattr(self, name, np.array(saved[name], copy=True))
        if self.ist.size < N_IST:  # idem: the appended rigid-body fields start at zero
            self.ist = np.concatenate([self.ist, np.zeros(N_IST - self.ist.size)])
        self.state.dyn = np.array(saved["dyn"], copy=True)
        self.state.prop = np.array(saved["prop"], copy=True)
        self.state.ids = np.array(saved["ids"], copy=True)
        self.step = int(saved["step"])
        self.time = self.step * self.dt
        self._fresh = bool(saved["fresh"])

    # ----------------------------------------------------------------- measurements
    @property
    def intruder_position(self) -> tuple[float, float]:
        return float(self.ist[I_X]), float(self.ist[I_Y])

    def set_intruder_velocity(self, vx: float, vy: float) -> None:
        self.ist[I_VX] = vx
        self.ist[I_VY] = vy

    def set_motion(
        self, motion: Motion, velocity: tuple[float, float] | None = None, spin: float = 0.0
    ) -> None:
        """Switch the intruder's motion mode from now on (e.g. after the bed relaxation).

        The spring's far end starts at the intruder's reference point (zero initial load);
        ``velocity`` and ``spin`` are the initial (free dofs) or prescribed (locked) values.
        """
        self.motion = motion
        self.mpar = _start_motion(self.ist, motion, velocity, spin)

    def set_body_motion(
        self,
        body: int,
        motion: Motion,
        velocity: tuple[float, float] | None = None,
        spin: float = 0.0,
    ) -> None:
        """:meth:`set_motion` for body ``body`` (0 the intruder, 1... the further bodies)."""
        if body == 0:
            self.set_motion(motion, velocity, spin)
            return
        k = self._body_row(body)
        self.body_motions[k] = motion
        sizes = [m.vector().size for m in self.body_motions]
        vectors = [self.bmpar[j, : sizes[j]] for j in range(len(sizes))]  # clocks kept
        vectors[k] = _start_motion(self.bist[k], motion, velocity, spin)
        self._pack_body_motions(vectors)

    def _body_row(self, body: int) -> int:
        if not 1 <= body <= len(self.bodies):
            raise ValueError(f"body must be in 0..{len(self.bodies)}, got {body}")
        return body - 1

    @property
    def body_count(self) -> int:
        """Bodies in the bed: the intruder and the further ones (0 without an intruder)."""
        return (self.intruder is not None) + len(self.bodies)

    def body_pose(self, body: int) -> tuple[float, float, float, float, float, float]:
        """``(x, y, angle, vx, vy, omega)`` of body ``body`` (0 the intruder)."""
        ist = self.ist if body == 0 else self.bist[self._body_row(body)]
        return (
            float(ist[I_X]), float(ist[I_Y]), float(ist[I_ANGLE]),
            float(ist[I_VX]), float(ist[I_VY]), float(ist[I_OMEGA]),
        )  # fmt: skip

    def take_body_sums(self, body: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`take_intruder_sums` of body ``body`` (0 the intruder)."""
        if body == 0:
            return self.take_intruder_sums()
        k = self._body_row(body)
        out = (self.bacc[k].copy(), self.bfaces[k].copy(), self.bprof[k].copy())
        self.bacc[k] = 0.0
        self.bfaces[k] = 0.0
        self.bprof[k] = 0.0
        return out

    @property
    def intruder_angle(self) -> float:
        return float(self.ist[I_ANGLE])

    @property
    def intruder_velocity(self) -> tuple[float, float, float]:
        """(vx, vy, omega) of the intruder, synchronised with the positions."""
        return float(self.ist[I_VX]), float(self.ist[I_VY]), float(self.ist[I_OMEGA])

    def take_intruder_sums(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of the intruder accumulators (totals, faces, angular bins); then zeroed."""
        out = (self.acc.copy(), self.faces.copy(), self.prof.copy())
        self.acc[:] = 0.0
        self.faces[:] = 0.0
        self.prof[:] = 0.0
        return out

    def _ensure_lists(self) -> None:
        if self._fresh:
            self._advance(0)
        if self.numerics.backend != "cpu":  # that engine keeps its own list: make a CPU one
            from .backend import cpu_lists

            self.pairs, self.seg = cpu_lists(self)

    def potential_energy(self) -> float:
        """Gravity plus Hertz energy in grain and wall contacts (intruder contacts excluded)."""
        self._ensure_lists()
        s = self.state
        kappa_wall = self.cp[law.GRAIN_WALL, law.KAPPA]
        e_el = elastic_energy(
            s.dyn,
            s.prop,
            self.pairs,
            self.seg,
            self.contact.kappa,
            kappa_wall,
            self.width if self.width is not None else 0.0,
            self.width is not None,
        )
        return float(e_el + self.gravity * np.sum(s.mass * s.dyn[Y]))

    def total_energy(self) -> float:
        return self.state.kinetic_energy() + self.potential_energy()

    def contact_numbers(self) -> np.ndarray:
        """Grain-grain contacts per grain, in memory order."""
        self._ensure_lists()
        return contact_counts(self.state.dyn, self.state.prop, self.pairs, self.seg)

    def max_overlap_ratio(self) -> float:
        """Largest grain-grain overlap divided by the smaller radius (from the pair list)."""
        self._ensure_lists()
        return float(max_overlap_ratio(self.state.dyn, self.state.prop, self.pairs, self.seg))

    @property
    def rebuilds(self) -> int:
        return int(self.stats[0])

    @property
    def moving(self) -> int:
        """Grains integrated now (all of them unless the far field is frozen)."""
        return int(self.stats[S_NM])

    def far_field_counters(self) -> list[int]:
        """Raw counters (steps, moving-grain steps, freezes, wakes, wake rebuilds), to
        measure a phase with :meth:`far_field_stats`."""
        st = self.stats
        return [int(st[k]) for k in (S_STEPS, S_MOVING_SUM, S_FREEZES, S_WAKES, S_WAKE_REBUILDS)]

    def far_field_stats(self, since: list[int] | None = None) -> dict[str, float]:
        """Moving fraction averaged over the steps (since ``since``, a
        :meth:`far_field_counters` snapshot), grains frozen and woken."""
        now = self.far_field_counters()
        if since is not None:
            now = [a - b for a, b in zip(now, since, strict=True)]
        steps, moving, frozen, woken, rebuilds = now
        return {
            "moving_fraction_mean": float(moving) / (max(steps, 1) * self.state.n),
            "frozen_events": frozen,
            "wake_events": woken,
            "wake_rebuilds": rebuilds,
        }

    def frozen_mask(self) -> np.ndarray:
        """True for the frozen grains, in the state's (memory) order."""
        return self.fz[:, 0] != 0.0


def _start_motion(
    ist: np.ndarray, motion: Motion, velocity: tuple[float, float] | None, spin: float
) -> np.ndarray:
    """Start ``motion`` on the body state ``ist`` now; returns its motion vector.

    The spring's far end starts at the reference point (zero initial load); ``velocity`` and
    ``spin`` are the initial (free dofs) or prescribed (locked) values; a path starts here,
    now, at its own rates.
    """
    mpar = motion.vector()
    if velocity is not None:
        ist[I_VX], ist[I_VY] = velocity
    ist[I_OMEGA] = spin
    ist[I_ANCHOR_X], ist[I_ANCHOR_Y] = ist[I_X], ist[I_Y]
    if motion.path is not None:
        mpar[MP_ANGLE0] = ist[I_ANGLE]  # the clock starts at 0 in the vector
        vx, vy, omega = motion.path_start()
        locks = motion.locks
        ist[I_VX] = vx if "x" in locks else ist[I_VX]
        ist[I_VY] = vy if "y" in locks else ist[I_VY]
        ist[I_OMEGA] = omega if "rotation" in locks else spin
    return mpar


def default_threads_env() -> int | None:
    """Threads requested through ``GRAINDRAG_THREADS`` (used by the CLI), if any."""
    value = os.environ.get("GRAINDRAG_THREADS")
    return int(value) if value else None
