"""Validated, unit-aware parameters: the one place that knows every default and range.

All values are SI inside. Any numeric field also accepts a string with a unit
(``speed="103 cm/s"``). Unknown names are errors. Defaults are the paper's
(Potiguar & Ding, PRE 88, 012204 (2013)); where the paper leaves a choice open the option
is named here and its default documented:

* ``Numerics.dt``: the paper's "time step of 0.001" has no stated unit. ``"auto"`` (default)
  takes ``t_c / dt_fraction`` with the Hertz collision time ``t_c`` of two small grains at the
  run's largest expected relative speed (``dt_speed``, default max(2 V, 1 m/s)).
  ``dt_fraction = 25`` (default) is measured, not assumed (``benchmarks/dt_convergence.py``,
  ``docs/timestep.md``): over 2 shapes x 3 speeds (10.3-309 cm/s) x 2 depths x 3 seeds, the
  systematic shift of drag, lift, top/bottom lift and contacts from ``dt_fraction = 100``,
  fitted as ``c (100/f)^2`` over f = 10 ... 100, stays within 3% of each case's scale at
  f >= 25 (largest: +2.7 +- 1.2% in the contacts of the half circle at 309 cm/s) and exceeds
  it at f = 20 (+4.3 +- 2.0%). That is twice the step of the former default t_c/50. The
  paper's "0.001", read in units of sqrt(d/g), is 1.75e-5 s, about t_c/20 at 1 m/s: a step
  this study finds a few percent too coarse for the contacts at the highest speeds.
* ``Bed.settle_ke``: the paper's "1e-4 J per disk" would be a speed of ~2 m/s, so it cannot be
  literal; the default criterion is the mean kinetic energy per disk divided by
  ``m g d`` (mean grain) below ``1e-4``, an rms speed of ~2.5 mm/s, 2.5% of the slowest drag
  speed. Pure Coulomb friction has no static part (zero slip, zero force), so a bed never
  stops creeping: the energy falls fast to a floor that grows with the bed's pressure
  (measured: ~5e-6 m g d for a 10 cm deep bed, ~4e-5 for the paper's 30 cm deep,
  31,276-grain bed) and then barely decreases.
  Pure Coulomb friction also makes resting grains chatter by ~mu F_N dt / m per step, a
  floor that grows with pressure and dt; so by default (``settle_measure="coarse"``) the
  energy is that of each grain's mean velocity over the check interval ``settle_check``
  (5 ms), which the chatter does not reach.
* ``Contact.wall_*``: the wall law defaults to the grain-grain law against a flat wall of
  infinite mass.
* ``Contact.clamp_attractive``: an attractive normal force (damping while separating) is
  clamped at zero by default.
* ``Contact.tangential`` (or its former name ``friction``): ``"coulomb"`` (the paper's pure
  Coulomb, the default), ``"regularized"`` or ``"spring"`` (Cundall-Strack with contact
  history, optional rolling resistance ``Contact.rolling``; docs/contact-models.md).
* ``Contact.sigma``: None is the paper's 7.28e-2; ``Contact.restitution`` instead sets each
  row's sigma from a restitution at ``restitution_speed`` (:mod:`graindrag.restitution`).
* ``Contact.material``: a named material of :mod:`graindrag.materials` fills the contact and
  grains values the input leaves out (``paper``, the default, fills nothing).
* ``Grains``: two species (the paper's), any number of ``species``, or a
  ``size_distribution``; masses not given come from a 3D-equivalent ``density``.
* ``Numerics.backend``: ``"cpu"`` (default) or ``"cuda"``, the experimental batched GPU engine
  of :mod:`graindrag.kernels.cuda` (same step order and contact law; forces agree with the
  CPU engine to rounding, trajectories only statistically).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any, Literal, get_args

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    GetCoreSchemaHandler,
    GetJsonSchemaHandler,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import core_schema

from .backend import BackendName, refused_contact
from .backend import describe as describe_backends
from .units import to_si

if TYPE_CHECKING:
    from .shapes import ShapeSpec


def _unit(unit: str) -> BeforeValidator:
    return BeforeValidator(lambda v: to_si(v, unit))


Length = Annotated[float, _unit("m")]
Mass = Annotated[float, _unit("kg")]
Speed = Annotated[float, _unit("m/s")]
Time = Annotated[float, _unit("s")]
Accel = Annotated[float, _unit("m/s^2")]
Angle = Annotated[float, _unit("radian")]
Stiffness = Annotated[float, _unit("N/m^1.5")]
Damping = Annotated[float, _unit("N*s/m^1.5")]
LinearDamping = Annotated[float, _unit("N*s/m")]
Force = Annotated[float, _unit("N")]
SpringStiffness = Annotated[float, _unit("N/m")]
Density = Annotated[float, _unit("kg/m^3")]
Inertia = Annotated[float, _unit("kg*m^2")]
AngularSpeed = Annotated[float, _unit("radian/s")]
Frequency = Annotated[float, _unit("Hz")]


def _vector(value: Any) -> Any:
    """A 2-vector from a scalar (along +x), a pair, or a string ``"0.3 N"`` / ``"0.3 N, 0 N"``."""
    if isinstance(value, str):
        parts = [p.strip() for p in value.split(",")]
        return (parts[0], "0") if len(parts) == 1 else tuple(parts)
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return (value, 0.0)
    return value


def _lock_list(value: Any) -> Any:
    """``"y,rotation"`` -> ``["y", "rotation"]``; ``"none"`` or ``""`` -> ``[]``."""
    if isinstance(value, str):
        parts = [p.strip() for p in value.split(",") if p.strip()]
        return [] if parts == ["none"] else parts
    return value


ForceVector = Annotated[tuple[Force, Force], BeforeValidator(_vector)]
VelocityVector = Annotated[tuple[Speed, Speed], BeforeValidator(_vector)]
Dof = Literal["x", "y", "rotation"]

#: Most configurations one result file stores (``measure.snapshots``, ``snapshot_every``).
MAX_SNAPSHOTS = 1000


@dataclass(frozen=True)
class Registered:
    """Annotation of a ``str`` option whose allowed values are the names in a registry.

    ``names`` is called at validation time, so an entry registered later at runtime is
    accepted, and this module imports no registry (nor the Numba kernels behind the motion
    modes) when it is imported. The JSON schema lists the names registered when it is made.
    """

    what: str  # "shape", "motion mode"
    names: Callable[[], tuple[str, ...]]
    adder: str  # the function that registers a new one

    def allowed(self) -> tuple[str, ...]:
        """The names registered now."""
        return self.names()

    def check(self, value: str) -> str:
        allowed = self.allowed()
        if value not in allowed:
            raise ValueError(
                f"{value!r} is not a registered {self.what}; allowed: {', '.join(allowed)} "
                f"(add one with {self.adder})"
            )
        return value

    def __get_pydantic_core_schema__(
        self, source: Any, handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        return core_schema.no_info_after_validator_function(self.check, handler(source))

    def __get_pydantic_json_schema__(
        self, schema: core_schema.CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        out = handler(schema)
        out["enum"] = list(self.allowed())
        return out


def _shape_names() -> tuple[str, ...]:
    from .shapes import shape_names

    return shape_names()


def _mode_names() -> tuple[str, ...]:
    from .motion import mode_names

    return mode_names()


#: An intruder shape: a name in the registry :mod:`graindrag.shapes`.
Shape = Annotated[str, Registered("shape", _shape_names, "graindrag.shapes.register_shape")]
#: A motion mode: a name in the registry :data:`graindrag.motion.MODES`.
MotionMode = Annotated[
    str, Registered("motion mode", _mode_names, "graindrag.motion.register_mode")
]


def __getattr__(name: str) -> tuple[str, ...]:
    """``SHAPES``: the names of every registered shape (read from the registry each time)."""
    if name == "SHAPES":
        return _shape_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class Section(BaseModel):
    """Base of every config section: strict names, no NaN/inf, validated on assignment."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_assignment=True)

    @field_validator("*", mode="before")
    @classmethod
    def _no_booleans_for_numbers(cls, value: Any, info: ValidationInfo) -> Any:
        """pydantic would read ``true`` as 1.0 for a number: refuse it (found by fuzzing)."""
        if isinstance(value, bool) and info.field_name is not None:
            annotation = cls.model_fields[info.field_name].annotation
            if bool not in (annotation, *get_args(annotation)):
                raise ValueError(f"expected a number, got the boolean {value!r}")
        return value


class Species(Section):
    """One grain species of ``grains.species``: a diameter, a mass (or the density's) and
    its number fraction."""

    diameter: Length = Field(gt=0.0, le=1.0, description="disk diameter")
    mass: Mass | None = Field(
        None, gt=0.0, description="default: grains.density * pi diameter^3 / 6 (a sphere's)"
    )
    fraction: float = Field(gt=0.0, le=1.0, description="number fraction of the bed")


#: The two-species form's defaults (the paper's grains); the other forms leave them alone.
_PAPER_GRAINS = {"diameters": (0.0030, 0.0034), "masses": (34.9e-6, 50.8e-6), "fraction_small": 0.5}
#: Tolerance on the sum of the species' number fractions.
FRACTION_TOLERANCE = 1e-6
#: Default cut-off of a lognormal size distribution: this many sigma of ln d either side.
LOGNORMAL_CUTOFF = 3.0


class Grains(Section):
    """The grain species. Three forms, one at a time:

    * two species (the default, the paper's: 0.30/0.34 cm, 34.9/50.8 mg, 50-50):
      ``diameters``, ``masses``, ``fraction_small``;
    * any number of species: ``species = [{diameter, mass or none, fraction}, ...]``
      (number fractions summing to 1);
    * a continuous distribution of diameters, ``size_distribution = "uniform"`` on
      [``d_min``, ``d_max``] or ``"lognormal"`` (``d_median``, ``d_sigma`` of ln d, cut off at
      ``d_min``/``d_max``, default 3 ``d_sigma`` either side of the median).

    Masses not given come from ``density``, 3D-equivalent: a disk has the mass of a sphere of
    its diameter, ``density pi d^3 / 6`` (the paper's grains are glass spheres of 2470
    kg/m^3).
    """

    diameters: tuple[Length, Length] = _PAPER_GRAINS["diameters"]  # type: ignore[assignment]
    masses: tuple[Mass, Mass] = _PAPER_GRAINS["masses"]  # type: ignore[assignment]
    fraction_small: float = Field(0.5, ge=0.0, le=1.0)
    species: list[Species] | None = Field(
        None,
        min_length=1,
        max_length=1000,
        description="any number of species (replaces diameters, masses, fraction_small)",
    )
    size_distribution: Literal["uniform", "lognormal"] | None = Field(
        None, description="continuous diameters (replaces diameters, masses, fraction_small)"
    )
    d_min: Length | None = Field(
        None, gt=0.0, le=1.0, description="smallest diameter (cut-off) of size_distribution"
    )
    d_max: Length | None = Field(
        None, gt=0.0, le=1.0, description="largest diameter (cut-off) of size_distribution"
    )
    d_median: Length | None = Field(None, gt=0.0, le=1.0, description="lognormal: median diameter")
    d_sigma: float | None = Field(
        None, gt=0.0, le=2.0, description="lognormal: standard deviation of ln d"
    )
    density: Density = Field(
        2470.0,
        gt=0.0,
        le=1e5,
        description="3D-equivalent (sphere) density for masses not given: m = rho pi d^3/6",
    )

    @model_validator(mode="after")
    def _positive(self) -> Grains:
        for name, values in (("diameters", self.diameters), ("masses", self.masses)):
            for v in values:
                if not v > 0.0:
                    raise ValueError(f"grains.{name} must be > 0, got {values}")
        return self

    @model_validator(mode="after")
    def _one_form(self) -> Grains:
        """One form at a time, each complete (see the class doc)."""
        form = self.form
        if self.species is not None and self.size_distribution is not None:
            raise ValueError("give grains.species or grains.size_distribution, not both")
        if form != "two":
            for name, default in _PAPER_GRAINS.items():
                if getattr(self, name) != default:
                    raise ValueError(
                        f"grains.{name} belongs to the two-species form; with grains."
                        f"{'species' if form == 'species' else 'size_distribution'} leave it out"
                    )
        cut = {k: getattr(self, k) for k in ("d_min", "d_max", "d_median", "d_sigma")}
        if form != "distribution":
            given = [k for k, v in cut.items() if v is not None]
            if given:
                raise ValueError(
                    f"grains.{given[0]} needs grains.size_distribution (uniform or lognormal)"
                )
        if form == "species":
            assert self.species is not None
            total = sum(s.fraction for s in self.species)
            if abs(total - 1.0) > FRACTION_TOLERANCE:
                raise ValueError(
                    f"grains.species fractions must sum to 1 (tolerance {FRACTION_TOLERANCE:g}),"
                    f" got {total:.9g}"
                )
        if self.size_distribution == "uniform":
            for k in ("d_median", "d_sigma"):
                if cut[k] is not None:
                    raise ValueError(
                        f"grains.{k} is a lognormal parameter; uniform takes d_min, d_max"
                    )
            if cut["d_min"] is None or cut["d_max"] is None:
                raise ValueError(
                    "grains.size_distribution = 'uniform' needs grains.d_min and d_max"
                )
        if self.size_distribution == "lognormal" and (
            cut["d_median"] is None or cut["d_sigma"] is None
        ):
            raise ValueError(
                "grains.size_distribution = 'lognormal' needs grains.d_median and d_sigma"
            )
        if form == "distribution":
            lo, hi = self.cutoffs
            if not lo < hi:
                raise ValueError(f"grains.d_min={lo:g} m must be < grains.d_max={hi:g} m")
            if self.size_distribution == "lognormal":
                assert self.d_median is not None
                if not lo < self.d_median < hi:
                    raise ValueError(
                        f"grains.d_median={self.d_median:g} m must lie inside the cut-offs "
                        f"({lo:g}, {hi:g}) m"
                    )
        return self

    # ------------------------------------------------------------------ derived values
    @property
    def form(self) -> Literal["two", "species", "distribution"]:
        """Which form defines the grains (class doc)."""
        if self.species is not None:
            return "species"
        if self.size_distribution is not None:
            return "distribution"
        return "two"

    @property
    def cutoffs(self) -> tuple[float, float]:
        """(d_min, d_max) of the size distribution, defaults resolved."""
        if self.size_distribution == "lognormal":
            assert self.d_median is not None and self.d_sigma is not None
            spread = math.exp(LOGNORMAL_CUTOFF * self.d_sigma)
            lo = self.d_min if self.d_min is not None else self.d_median / spread
            hi = self.d_max if self.d_max is not None else self.d_median * spread
            return lo, hi
        if self.d_min is None or self.d_max is None:
            raise ValueError("grains has no size distribution")
        return self.d_min, self.d_max

    def sphere_mass(self, d: Any) -> Any:
        """Mass of a disk of diameter ``d`` at ``density`` (a sphere's: rho pi d^3 / 6)."""
        return self.density * math.pi / 6.0 * d**3

    def species_table(self) -> tuple[list[float], list[float], list[float]]:
        """Diameters, masses and number fractions of the discrete forms."""
        if self.form == "two":
            f = self.fraction_small
            return list(self.diameters), list(self.masses), [f, 1.0 - f]
        if self.species is None:
            raise ValueError("a size distribution has no species table")
        d = [s.diameter for s in self.species]
        m = [s.mass if s.mass is not None else self.sphere_mass(s.diameter) for s in self.species]
        return d, m, [s.fraction for s in self.species]

    def _moment(self, k: float) -> float:
        """Number-weighted mean of d^k of the size distribution."""
        lo, hi = self.cutoffs
        if self.size_distribution == "uniform":
            return (hi ** (k + 1) - lo ** (k + 1)) / ((k + 1) * (hi - lo))
        from scipy.special import ndtr

        assert self.d_median is not None and self.d_sigma is not None
        mu, s = math.log(self.d_median), self.d_sigma
        a, b = (math.log(lo) - mu) / s, (math.log(hi) - mu) / s
        inside = float(ndtr(b) - ndtr(a))
        return (
            math.exp(k * mu + 0.5 * (k * s) ** 2)
            * float(ndtr(b - k * s) - ndtr(a - k * s))
            / inside
        )

    @property
    def d_small(self) -> float:
        """The smallest diameter (the lower cut-off of a distribution)."""
        if self.form == "distribution":
            return self.cutoffs[0]
        return min(self.species_table()[0])

    @property
    def largest_diameter(self) -> float:
        """The largest diameter (the upper cut-off of a distribution)."""
        if self.form == "distribution":
            return self.cutoffs[1]
        return max(self.species_table()[0])

    @property
    def lightest_mass(self) -> float:
        """The smallest grain mass: the step rule's t_c is that of two such grains."""
        if self.form == "distribution":
            return float(self.sphere_mass(self.cutoffs[0]))
        return min(self.species_table()[1])

    @property
    def d_mean(self) -> float:
        """Number-weighted mean diameter."""
        if self.form == "two":
            f = self.fraction_small
            return f * self.diameters[0] + (1.0 - f) * self.diameters[1]
        if self.form == "distribution":
            return self._moment(1.0)
        d, _, frac = self.species_table()
        return sum(x * f for x, f in zip(d, frac, strict=True))

    @property
    def m_mean(self) -> float:
        """Number-weighted mean mass."""
        if self.form == "two":
            f = self.fraction_small
            return f * self.masses[0] + (1.0 - f) * self.masses[1]
        if self.form == "distribution":
            return float(self.sphere_mass(1.0)) * self._moment(3.0)
        _, m, frac = self.species_table()
        return sum(x * f for x, f in zip(m, frac, strict=True))

    def sample(self, n: int, rng: Any) -> tuple[Any, Any]:
        """Radii and masses of ``n`` grains drawn with the numpy Generator ``rng``.

        Discrete species get exact counts (largest remainders), in random order; the two
        species' form is the paper's draw, unchanged. A distribution draws each diameter by
        the inverse of its (truncated) distribution function.
        """
        import numpy as np

        if self.form == "two":
            n_small = int(round(self.fraction_small * n))
            kind = np.zeros(n, dtype=np.int64)
            kind[n_small:] = 1
            rng.shuffle(kind)
            return 0.5 * np.asarray(self.diameters)[kind], np.asarray(self.masses)[kind]
        if self.form == "species":
            d, m, frac = self.species_table()
            exact = np.asarray(frac) * n
            counts = np.floor(exact).astype(np.int64)
            order = np.argsort(-(exact - counts), kind="stable")
            counts[order[: n - int(counts.sum())]] += 1
            kind = np.repeat(np.arange(len(d)), counts)
            rng.shuffle(kind)
            return 0.5 * np.asarray(d)[kind], np.asarray(m)[kind]
        lo, hi = self.cutoffs
        u = rng.random(n)
        if self.size_distribution == "uniform":
            diam = lo + u * (hi - lo)
        else:
            from scipy.special import ndtr, ndtri

            assert self.d_median is not None and self.d_sigma is not None
            mu, s = math.log(self.d_median), self.d_sigma
            pa, pb = ndtr((math.log(lo) - mu) / s), ndtr((math.log(hi) - mu) / s)
            diam = np.clip(np.exp(mu + s * ndtri(pa + u * (pb - pa))), lo, hi)
        return 0.5 * diam, self.sphere_mass(diam)


def _material_names() -> tuple[str, ...]:
    from .materials import material_names

    return material_names()


#: A named material of the table :mod:`graindrag.materials`.
MaterialName = Annotated[
    str, Registered("material", _material_names, "graindrag.materials.register_material")
]
#: The paper's normal damping (N s/m^1.5): sigma when neither it nor a restitution is given.
PAPER_SIGMA = 7.28e-2


def _material_fill(data: Any, section: str) -> Any:
    """The input of a section with the values of its material filled in where it leaves them
    out (:mod:`graindrag.materials`). ``section``: "contact" or "grains" (then ``data`` is the
    RunConfig input, whose ``contact`` names the material)."""
    from .materials import MATERIALS, SIZE_KEYS

    if not isinstance(data, dict):
        return data
    if section == "contact":
        name = data.get("material", "paper")
        material = MATERIALS.get(name) if isinstance(name, str) else None
        if material is None or not material.contact:
            return data  # an unknown name is refused by the field's own check
        fill = dict(material.contact)
        if "sigma" in data or "restitution" in data:  # the input chooses the damping
            fill.pop("sigma", None)
            fill.pop("restitution", None)
        return {**fill, **data}
    contact = data.get("contact")
    if isinstance(contact, Contact):
        name = contact.material
    elif isinstance(contact, dict):
        name = contact.get("material", "paper")
    else:
        return data
    material = MATERIALS.get(name) if isinstance(name, str) else None
    grains = data.get("grains", {})
    if material is None or not material.grains or not isinstance(grains, dict):
        return data
    if any(key in grains for key in SIZE_KEYS):  # the input defines the sizes itself
        return data
    return {**data, "grains": {**material.grains, **grains}}


class Contact(Section):
    """Contact law, Eqs. (1)-(2) of the paper, and the named choices it leaves open.

    The damping of each interaction row is ``sigma`` (default the paper's), or the sigma
    that gives a head-on collision the normal restitution ``restitution`` at
    ``restitution_speed`` (:mod:`graindrag.restitution`): two grains of the mean mass
    (``grains.m_mean``, effective mass m/2); a grain of the mean mass against a flat wall or
    the intruder, both of infinite mass (effective mass m).
    """

    material: MaterialName = Field(
        "paper",
        frozen=True,  # applied when the section is built: assigning it would refill nothing
        description=(
            "a material of graindrag.materials (graindrag materials): fills the contact and "
            "grains values the input leaves out"
        ),
    )
    kappa: Stiffness = Field(1.04e5, gt=0.0, description="Hertz hardness, N/m^1.5")
    sigma: Damping | None = Field(
        None,
        ge=0.0,
        description="normal damping, N s/m^1.5; default: the paper's 7.28e-2, or from restitution",
    )
    restitution: float | None = Field(
        None,
        gt=0.0,
        le=1.0,
        description=(
            "normal restitution of two mean grains meeting at restitution_speed; sets sigma "
            "(give one of the two)"
        ),
    )
    restitution_speed: Speed = Field(
        1.0,
        gt=0.0,
        le=100.0,
        description="impact speed at which the restitutions hold (e falls as v^(1/5) grows)",
    )
    restitution_wall: float | None = Field(
        None,
        gt=0.0,
        le=1.0,
        description="grain-wall restitution (infinite-mass wall); default: restitution",
    )
    restitution_intruder: float | None = Field(
        None,
        gt=0.0,
        le=1.0,
        description="grain-intruder restitution (infinite mass); default: restitution",
    )
    mu_grain: float = Field(0.10, ge=0.0, le=10.0, description="grain-grain friction")
    mu_intruder: float = Field(0.27, ge=0.0, le=10.0, description="grain-intruder friction")
    mu_wall: float | None = Field(None, ge=0.0, le=10.0, description="default: mu_grain")
    kappa_wall: Stiffness | None = Field(None, gt=0.0, description="default: kappa")
    sigma_wall: Damping | None = Field(
        None, ge=0.0, description="default: sigma (or from restitution_wall)"
    )
    clamp_attractive: bool = True
    friction: Literal["coulomb", "regularized"] = Field(
        "coulomb", description="the tangential law's former name; contact.tangential wins"
    )
    tangential: Literal["coulomb", "regularized", "spring"] | None = Field(
        None,
        description=(
            "tangential law: coulomb (the paper's pure sliding friction), regularized, or "
            "spring (Cundall-Strack with contact history); default: contact.friction"
        ),
    )
    gamma_t: LinearDamping = Field(
        0.5, gt=0.0, description="slope of the regularized friction law, N s/m"
    )
    k_t_model: Literal["linear", "mindlin"] = Field(
        "linear",
        description=(
            "spring stiffness: linear (contact.k_t) or mindlin, k_t = 2(1-nu)/(2-nu) "
            "dF_n/d delta, proportional to the contact radius"
        ),
    )
    k_t: SpringStiffness | None = Field(
        None,
        gt=0.0,
        description=(
            "linear tangential stiffness, N/m; default 2/7 of the Hertz dF_n/d delta at the "
            "overlap of two small grains meeting at 1 m/s"
        ),
    )
    poisson: float = Field(
        0.3, ge=0.0, lt=0.5, description="Poisson ratio nu of the Mindlin stiffness"
    )
    gamma_t_ratio: float = Field(
        1.0,
        ge=0.0,
        le=100.0,
        description=(
            "spring's tangential damping over the normal one: gamma_t = ratio sigma "
            "sqrt(delta) (LAMMPS xgammat)"
        ),
    )
    rolling: Literal["none", "sds", "constant"] = Field(
        "none",
        description=(
            "rolling resistance (with tangential='spring'): sds spring-dashpot-slider or "
            "constant torque mu_r R_eff F_n"
        ),
    )
    mu_r: float | None = Field(
        None, ge=0.0, le=10.0, description="rolling friction coefficient; needs contact.rolling"
    )
    k_r: SpringStiffness | None = Field(
        None, gt=0.0, description="rolling spring (sds), N/m; default the linear k_t's default"
    )
    gamma_r: LinearDamping | None = Field(
        None,
        ge=0.0,
        description="rolling damping (sds), N s/m; default gamma_t_ratio sigma sqrt(delta)",
    )

    @property
    def law(self) -> str:
        """The tangential law in force: ``tangential``, or ``friction`` when it is unset."""
        return self.tangential if self.tangential is not None else self.friction

    @model_validator(mode="after")
    def _sub_models(self) -> Contact:
        """The tangential and rolling options must belong to the models chosen."""
        law = self.law
        if (
            self.tangential is not None
            and "friction" in self.model_fields_set
            and self.friction != self.tangential
        ):
            raise ValueError(
                f"contact.friction={self.friction!r} and contact.tangential="
                f"{self.tangential!r} disagree: set only contact.tangential"
            )
        # set to other than their defaults (a model_dump round trip sets every field)
        spring_only = [
            n
            for n in ("k_t_model", "poisson", "gamma_t_ratio")
            if n in self.model_fields_set
            and getattr(self, n) != type(self).model_fields[n].default
        ]
        if spring_only and law != "spring":
            raise ValueError(
                f"contact.{spring_only[0]} belongs to tangential='spring', got tangential={law!r}"
            )
        if self.k_t is not None and (law != "spring" or self.k_t_model != "linear"):
            raise ValueError(
                f"contact.k_t applies to tangential='spring' with k_t_model='linear' only, "
                f"got tangential={law!r}, k_t_model={self.k_t_model!r}"
            )
        given = [n for n in ("mu_r", "k_r", "gamma_r") if getattr(self, n) is not None]
        if self.rolling == "none":
            if given:
                raise ValueError(
                    f"contact.{given[0]} needs rolling resistance: set contact.rolling to "
                    "'sds' or 'constant' (it is 'none')"
                )
            return self
        if law != "spring":
            raise ValueError(
                f"contact.rolling={self.rolling!r} needs contact.tangential='spring', got {law!r}"
            )
        if self.mu_r is None:
            raise ValueError(
                f"contact.rolling={self.rolling!r} needs contact.mu_r (>= 0), the rolling "
                "friction coefficient"
            )
        if self.rolling == "constant" and (self.k_r is not None or self.gamma_r is not None):
            raise ValueError(
                "contact.k_r and contact.gamma_r belong to rolling='sds'; the constant-torque "
                "law has mu_r only"
            )
        return self

    @model_validator(mode="before")
    @classmethod
    def _material(cls, data: Any) -> Any:
        return _material_fill(data, "contact")

    @model_validator(mode="after")
    def _one_damping(self) -> Contact:
        for sigma, e in (("sigma", "restitution"), ("sigma_wall", "restitution_wall")):
            if getattr(self, sigma) is not None and getattr(self, e) is not None:
                raise ValueError(
                    f"give contact.{sigma} or contact.{e}, not both: the restitution sets sigma"
                )
        return self

    def row_damping(self, m_grain: float) -> tuple[float, float, float]:
        """sigma of the grain-grain, grain-wall and grain-intruder rows (N s/m^1.5) for grains
        of mean mass ``m_grain`` (kg); see the class doc. Without restitutions: (sigma,
        sigma_wall or sigma, sigma), the paper's values by default."""
        from .restitution import RestitutionError, sigma_for

        def solved(option: str, kappa: float, m_eff: float) -> float:
            e = getattr(self, option)
            try:
                return sigma_for(e, kappa, m_eff, self.restitution_speed, self.clamp_attractive)
            except RestitutionError as exc:
                raise RestitutionError(f"contact.{option}={e:g}: {exc}") from None

        kappa_wall = self.kappa_wall if self.kappa_wall is not None else self.kappa
        if self.restitution is not None:
            grain = solved("restitution", self.kappa, 0.5 * m_grain)
        else:
            grain = self.sigma if self.sigma is not None else PAPER_SIGMA
        if self.restitution_wall is not None:
            wall = solved("restitution_wall", kappa_wall, m_grain)
        elif self.sigma_wall is not None:
            wall = self.sigma_wall
        elif self.restitution is not None:
            wall = solved("restitution", kappa_wall, m_grain)
        else:
            wall = grain
        if self.restitution_intruder is not None:
            intruder = solved("restitution_intruder", self.kappa, m_grain)
        elif self.restitution is not None:
            intruder = solved("restitution", self.kappa, m_grain)
        else:
            intruder = grain
        return grain, wall, intruder


class Container(Section):
    """Flat walls at x = 0 and x = width and a floor at y = 0; no lid."""

    width: Length = Field(1.0, gt=0.0, le=100.0)
    gravity: Accel = Field(9.81, ge=0.0, le=1000.0)


class Intruder(Section):
    """The intruder's shape; the drag speed and depth are in :class:`Drag`."""

    shape: Shape = Field(
        "circle", description="a shape of the registry graindrag.shapes (see Extending)"
    )
    diameter: Length = Field(0.0254, gt=0.0, le=10.0)
    semi_major: Length | None = Field(None, gt=0.0, description="ellipse; default diameter/2")
    semi_minor: Length | None = Field(None, gt=0.0, description="ellipse; default diameter/4")
    angle_of_attack: Angle = Field(0.0, ge=-math.pi, le=math.pi)
    vertices: list[tuple[Length, Length]] | None = Field(
        None, description="polygon vertices about the reference point (m)"
    )
    length: Length | None = Field(
        None, gt=0.0, le=10.0, description="plate end-to-end length; default diameter"
    )
    thickness: Length | None = Field(
        None, gt=0.0, le=10.0, description="plate thickness; default diameter/8"
    )
    grousers: int = Field(0, ge=0, le=360, description="wheel: number of grousers (lugs)")
    grouser_height: Length | None = Field(
        None, gt=0.0, le=10.0, description="wheel: grouser height beyond the rim (<= d/2)"
    )
    grouser_thickness: Length | None = Field(
        None, gt=0.0, le=10.0, description="wheel: grouser thickness (< 2 (d/2) sin(pi/n))"
    )

    @model_validator(mode="after")
    def _shape_params(self) -> Intruder:
        """The shape's own check of the options it reads (its registry entry)."""
        check = self.spec().check
        if check is not None:
            check(self)
        return self

    def spec(self) -> ShapeSpec:
        """This shape's entry in the registry :mod:`graindrag.shapes`."""
        from .shapes import get_shape

        return get_shape(self.shape, "intruder.shape")

    @property
    def plate_length(self) -> float:
        """The plate's end-to-end length (default: ``diameter``)."""
        return self.length if self.length is not None else self.diameter

    @property
    def plate_thickness(self) -> float:
        """The plate's thickness (default: ``diameter / 8``)."""
        return self.thickness if self.thickness is not None else 0.125 * self.diameter

    @property
    def extent(self) -> float:
        """Size used by the wall checks: ``diameter``, or what the shape's entry says (a
        longer plate's length)."""
        extent = self.spec().extent
        return float(extent(self)) if extent is not None else self.diameter


class Bed(Section):
    """Random generation and settling of the bed."""

    grains: int = Field(31276, ge=1, le=50_000_000, description="number of grains")
    seed: int = Field(0, ge=0, le=2**63 - 1)
    fill_fraction: float = Field(
        0.40, gt=0.0, le=0.6, description="area fraction of the random generation region"
    )
    settle_ke: float = Field(
        1e-4, gt=0.0, le=1.0, description="at rest when mean KE per disk < settle_ke*m*g*d"
    )
    settle_measure: Literal["coarse", "instantaneous"] = Field(
        "coarse",
        description=(
            "coarse: KE of each grain's mean velocity over settle_check (filters the "
            "step-to-step chatter of pure Coulomb friction); instantaneous: KE incl. spin"
        ),
    )
    settle_check: Time = Field(0.005, gt=0.0, description="interval between settling checks")
    settle_max_time: Time = Field(20.0, gt=0.0, description="give up settling after this")
    settle_min_time: Time = Field(0.05, ge=0.0, description="settle at least this long")
    insertion: Literal["carve", "settle_with"] = Field(
        "carve",
        description=(
            "carve: settle without intruder (one bed per seed for every shape and depth), "
            "remove the grains the outline overlaps, relax; settle_with: the paper's way, "
            "generate around the intruder's bounding circle and settle with it in place"
        ),
    )
    relax_time: Time = Field(0.02, ge=0.0, description="relaxation after the intruder is placed")
    settle_dt_fraction: float | None = Field(
        None,
        ge=10.0,
        le=1e6,
        description="settling step t_c/settle_dt_fraction; default numerics.dt_fraction",
    )
    surface_column: Length = Field(
        0.02, gt=0.0, description="column width for the free-surface height"
    )


#: The kinds of a prescribed path's phases (graindrag.trajectory).
PhaseKind = Literal["table", "penetrate", "drag", "oscillate", "rotate", "hold"]
#: The columns a path table may hold: time, positions, and their rates (SI, angles in rad).
TABLE_COLUMNS = ("t", "x", "y", "angle", "vx", "vy", "omega")


class PathPhase(Section):
    """One phase of a prescribed path (``drag.motion = "path"``; graindrag.trajectory).

    Each phase starts where and when the one before it ended; positions are relative to
    that start. ``kind`` picks which of the other fields it reads (the rest must stay unset).
    """

    kind: PhaseKind = Field(description="table, penetrate, drag, oscillate, rotate or hold")
    speed: Speed | None = Field(
        None, ge=0.0, description="penetrate, drag: speed; oscillate, rotate: mean translation"
    )
    direction: Angle = Field(
        0.0, ge=-math.pi, le=math.pi, description="drag, oscillate, rotate: of the translation"
    )
    depth: Length | None = Field(
        None, gt=0.0, description="penetrate: final depth of the reference point (m)"
    )
    distance: Length | None = Field(None, gt=0.0, description="drag: length of the phase")
    duration: Time | None = Field(
        None, gt=0.0, description="drag (or distance), oscillate, rotate, hold"
    )
    amplitude: Length = Field(0.0, ge=0.0, description="oscillate: amplitude along axis (m)")
    axis: Angle = Field(
        math.pi / 2, ge=-math.pi, le=math.pi, description="oscillate: direction of oscillation"
    )
    angle_amplitude: Angle = Field(0.0, ge=0.0, description="oscillate: of the angle (rad)")
    frequency: Frequency | None = Field(None, gt=0.0, description="oscillate (Hz)")
    omega: AngularSpeed | None = Field(None, ge=-1e4, le=1e4, description="rotate (rad/s)")
    point: tuple[Length, Length] = Field(
        (0.0, 0.0), description="rotate: the pivot, from the reference point at the start (m)"
    )
    file: str | None = Field(None, description="table: a CSV or TOML file of the columns")
    table: dict[str, list[float]] | None = Field(
        None, description="table: the columns inline (t and x, y, angle or vx, vy, omega)"
    )

    @model_validator(mode="after")
    def _fields_of_kind(self) -> PathPhase:
        """Each kind's required fields are set; fields of other kinds are not."""
        need = {
            "table": (), "penetrate": ("speed", "depth"), "drag": ("speed",),
            "oscillate": ("frequency", "duration"), "rotate": ("omega", "duration"),
            "hold": ("duration",),
        }[self.kind]  # fmt: skip
        for name in need:
            if getattr(self, name) is None:
                raise ValueError(f"{name} is required for a {self.kind!r} phase")
        allowed = {
            "table": {"file", "table"}, "penetrate": {"speed", "depth"},
            "drag": {"speed", "direction", "distance", "duration"},
            "oscillate": {"speed", "direction", "amplitude", "axis", "angle_amplitude",
                          "frequency", "duration"},
            "rotate": {"speed", "direction", "omega", "point", "duration"},
            "hold": {"duration"},
        }[self.kind]  # fmt: skip
        for name in self.model_fields_set - allowed - {"kind"}:
            raise ValueError(
                f"{name} does not apply to a {self.kind!r} phase (it reads "
                f"{', '.join(sorted(allowed))})"
            )
        if self.kind == "penetrate" and self.speed == 0.0:
            raise ValueError("speed of a 'penetrate' phase must be > 0 m/s")
        if self.kind == "drag":
            if (self.distance is None) == (self.duration is None):
                raise ValueError("a 'drag' phase needs exactly one of distance and duration")
            if self.distance is not None and self.speed == 0.0:
                raise ValueError("speed of a 'drag' phase with a distance must be > 0 m/s")
        if self.kind == "table":
            if (self.file is None) == (self.table is None):
                raise ValueError("a 'table' phase needs exactly one of file and table")
            if self.table is not None:
                from .trajectory import check_columns

                check_columns(self.table, "table")
        return self


class Drag(Section):
    """The drag phase: constant speed at depth below the settled free surface.

    ``direction`` gamma: the velocity is ``speed * (cos gamma, sin gamma)``, CCW from +x
    (0: along +x, the paper's horizontal drag; -pi/2: straight down). ``depth`` is that of
    the reference point at the start.
    """

    speed: Speed = Field(1.03, gt=0.0, le=100.0)
    depth: Length = Field(0.0375, gt=0.0)
    direction: Angle = Field(0.0, ge=-math.pi, le=math.pi, description="gamma, CCW from +x")
    travel: Length | None = Field(None, gt=0.0, description="default 270 d_small")
    start_x: Length | None = Field(None, gt=0.0, description="default 1.5 intruder diameters")
    # motion modes (graindrag.motion); speed is the spring end's speed in spring mode and
    # the expected speed (for dt and the default duration) in force and free modes
    motion: MotionMode = Field(
        "velocity", description="a mode of the registry graindrag.motion.MODES (see there)"
    )
    force: ForceVector = Field(
        (0.0, 0.0), description="applied force (N): force mode; path mode, on the free dofs"
    )
    spring_k: SpringStiffness | None = Field(None, gt=0.0, description="spring mode (N/m)")
    launch_velocity: VelocityVector = Field((0.0, 0.0), description="free mode, m/s")
    spin: AngularSpeed = Field(
        0.0, ge=-1e4, le=1e4, description="prescribed (velocity) or initial angular velocity"
    )
    gravity_on_intruder: bool = True
    lock: Annotated[list[Dof] | None, BeforeValidator(_lock_list)] = Field(
        None, description="locked dofs; default: the mode's own (graindrag.motion.mode_table)"
    )
    intruder_density: Density = Field(7850.0, gt=0.0, le=1e5, description="default steel")
    intruder_thickness: Length | None = Field(
        None, gt=0.0, description="mass = density*thickness*area; default 2/3 mean grain d"
    )
    intruder_mass: Mass | None = Field(None, gt=0.0, description="overrides density (kg)")
    intruder_inertia: Inertia | None = Field(
        None, gt=0.0, description="about the reference point; default from the outline"
    )
    duration: Time | None = Field(
        None, gt=0.0, description="spring: default travel/speed; force, free: twice that"
    )
    stop_speed: Speed = Field(
        0.005, gt=0.0, description="free mode: at rest below this speed (stop_time)"
    )
    slip: float | None = Field(
        None, ge=-10.0, lt=1.0, description="wheel mode: slip s = 1 - V/(omega R), R = d/2"
    )
    path: list[PathPhase] = Field(
        default_factory=list,
        description="path mode: the phases of the prescribed motion, in order ([[drag.path]])",
    )


class Measure(Section):
    """What is recorded during the drag and how often."""

    sample_interval: Time | None = Field(
        None, gt=0.0, description="time between samples; default 1 mm of travel"
    )
    transient: Length | None = Field(
        None, ge=0.0, description="travel excluded from averages; default 4 intruder diameters"
    )
    profile_bins: int = Field(36, ge=2, le=3600)
    field_window: tuple[Length, Length] = (0.30, 0.30)
    field_cell: Length = Field(0.005, gt=0.0)
    snapshots: int = Field(
        4, ge=0, le=MAX_SNAPSHOTS, description="configurations stored in the result"
    )
    snapshot_every: Length | None = Field(
        None,
        gt=0.0,
        description=(
            "travel between stored configurations (at the nearest sample), e.g. for a movie; "
            "default: measure.snapshots evenly spaced"
        ),
    )
    block_count: int = Field(10, ge=2, le=1000, description="blocks for the standard error")
    wall_bin: Length = Field(
        0.005, gt=0.0, le=1.0, description="bin length of the load profiles along the walls"
    )
    cg: bool = Field(
        True, description="coarse-grained stress and flow fields around the intruder (cg_*)"
    )
    cg_window: tuple[Length, Length] = Field(
        (0.16, 0.12), description="x and y extent of the CG grid, centred on the intruder"
    )
    cg_cell: Length = Field(0.002, gt=0.0, description="CG grid spacing (node distance)")
    cg_width: Length | None = Field(
        None, gt=0.0, description="CG width w (Lucy cut-off 2w); default one mean grain diameter"
    )
    cg_kernel: Literal["lucy", "gauss"] = Field(
        "lucy", description="CG function: Lucy quartic (cut at 2w) or Gaussian (sd w, cut at 3w)"
    )
    cg_every: int = Field(
        2, ge=1, le=100000, description="samples between CG snapshots (after the transient)"
    )
    cg_frame: Literal["intruder", "lab"] = Field(
        "intruder",
        description="grid centred on the intruder at every snapshot, or fixed where it starts",
    )
    cg_surface: bool = Field(
        True, description="free-surface profile cg_surface_height along the CG grid's x"
    )

    @model_validator(mode="after")
    def _cg_grid(self) -> Measure:
        if self.cg_width is not None and self.cg_cell > self.cg_width:
            raise ValueError(
                f"measure.cg_cell ({self.cg_cell:g} m) must be <= measure.cg_width "
                f"({self.cg_width:g} m)"
            )
        for extent in self.cg_window:
            if not extent > 0 or extent / self.cg_cell > 4000:
                raise ValueError(
                    f"measure.cg_window {self.cg_window} must be > 0 and at most 4000 cells of "
                    f"measure.cg_cell ({self.cg_cell:g} m) per side"
                )
        return self


class Numerics(Section):
    """Time step, neighbour lists, threads and blow-up thresholds."""

    dt: Literal["auto"] | Time = "auto"
    dt_fraction: float = Field(
        25.0, ge=10.0, le=1e6, description="dt = t_c / dt_fraction (measured: docs/timestep.md)"
    )
    dt_speed: Speed | None = Field(
        None, gt=0.0, description="relative speed for t_c; default max(2 V, 1 m/s)"
    )
    skin: Length = Field(3.0e-4, gt=0.0, description="Verlet skin")
    intruder_skin: Length = Field(3.0e-3, gt=0.0, description="skin of intruder candidates")
    threads: int | None = Field(None, ge=1, le=1024, description="default: all cores")
    max_overlap: float = Field(0.6, gt=0.0, le=2.0, description="blow-up: overlap/radius")
    max_speed: Speed = Field(100.0, gt=0.0, description="blow-up: grain speed")
    far_field: Literal["live", "frozen"] = Field(
        "live",
        description=(
            "frozen: quiescent grains far from the intruder are held in place and woken when "
            "the force on them changes (kernels/farfield.py); live: every grain is integrated"
        ),
    )
    frozen_radius: Length = Field(
        0.10, gt=0.0, le=100.0, description="no frozen grain within this distance of the intruder"
    )
    freeze_speed: Speed = Field(
        5e-3, gt=0.0, le=10.0, description="a grain freezes below this speed (and spin speed r w)"
    )
    wake_fraction: float = Field(
        0.25,
        gt=0.0,
        le=10.0,
        description="wake when the net contact force departs by this fraction of the load scale",
    )
    freeze_interval: Time = Field(1e-3, gt=0.0, le=10.0, description="time between freeze checks")
    backend: BackendName = Field("cpu", description=describe_backends())


#: The [drag] fields a further body may set ([[body]] drag = {...}); the others (travel,
#: duration, stop_speed) are the run's.
BODY_DRAG_FIELDS = (
    "speed", "depth", "direction", "start_x", "motion", "force", "spring_k", "launch_velocity",
    "spin", "gravity_on_intruder", "lock", "intruder_density", "intruder_thickness",
    "intruder_mass", "intruder_inertia", "slip", "path",
)  # fmt: skip
#: Fields of one motion mode: a body with another mode than [drag]'s does not inherit them.
_MODE_FIELDS = ("force", "spring_k", "launch_velocity", "lock", "slip", "path")


class BodySpec(Section):
    """A further rigid body (``[[body]]``): its shape, placement and motion.

    ``intruder`` and ``drag`` are tables of ``[intruder]`` and ``[drag]`` fields for this
    body; what they leave out the body takes from ``[intruder]`` and ``[drag]`` (nothing
    from ``[intruder]`` if it names another shape, no mode fields from ``[drag]`` if it
    names another motion). Its ``drag.depth`` is below the settled surface, as the first
    body's. ``fixed`` holds it in place (an obstacle).
    """

    name: str | None = Field(None, description="label in the result file; default body1 ...")
    intruder: dict[str, Any] = Field(
        default_factory=dict, description="its [intruder] fields (shape, diameter ...)"
    )
    drag: dict[str, Any] = Field(
        default_factory=dict,
        description="its placement and motion: [drag] fields " + ", ".join(BODY_DRAG_FIELDS),
    )
    fixed: bool = Field(False, description="held in place, not moving at all (an obstacle)")


class RunConfig(Section):
    """Everything one drag run needs."""

    grains: Grains = Grains()
    contact: Contact = Contact()
    container: Container = Container()
    intruder: Intruder = Intruder()
    bed: Bed = Bed()
    drag: Drag = Drag()
    measure: Measure = Measure()
    numerics: Numerics = Numerics()
    body: list[BodySpec] = Field(
        default_factory=list,
        description="further bodies after the intruder ([[body]] tables; docs/bodies.md)",
    )

    @model_validator(mode="before")
    @classmethod
    def _material(cls, data: Any) -> Any:
        """The material's grains where ``[grains]`` gives no sizes (graindrag.materials)."""
        return _material_fill(data, "grains")

    @model_validator(mode="after")
    def _backend_models(self) -> RunConfig:
        """The GPU engine and the frozen far field have the paper's and the regularized law
        only: refuse the others when the configuration is read."""
        why = refused_contact(self.numerics.backend, self.contact)
        if why is not None:
            raise ValueError(why)
        if self.numerics.far_field == "frozen" and self.contact.law == "spring":
            raise ValueError(
                "contact.tangential='spring' is not available with numerics.far_field="
                "'frozen' (frozen grains would need their tangential springs held); use "
                "numerics.far_field='live'"
            )
        return self

    @model_validator(mode="after")
    def _bodies(self) -> RunConfig:
        """Each further body's own configuration must be valid and need no finer step."""
        if not self.body:
            return self
        if self.bed.insertion != "carve":
            raise ValueError(
                f"[[body]] needs bed.insertion='carve' (the bed is settled once, then every "
                f"body carved out of it), got {self.bed.insertion!r}"
            )
        if self.numerics.far_field != "live" or self.numerics.backend != "cpu":
            raise ValueError(
                "[[body]]: several bodies need numerics.far_field='live' and "
                "numerics.backend='cpu'"
            )
        if self.contact.law == "spring":
            raise ValueError(
                "[[body]]: several bodies are not available with contact.tangential='spring' "
                "(its history keeps one intruder slot per grain); use coulomb or regularized"
            )
        for k in range(len(self.body)):
            self.body_config(k + 1)
        return self

    def body_name(self, body: int) -> str:
        """The label of body ``body`` (0 the intruder, k the k-th ``[[body]]``)."""
        if body == 0:
            return "intruder"
        return self.body[body - 1].name or f"body{body}"

    def body_config(self, body: int) -> RunConfig:
        """The run as body ``body`` (1 the first ``[[body]]``) sees it: this configuration
        with its ``[intruder]`` and ``[drag]`` merged as :class:`BodySpec` says. Refuses a
        bad body with a ValueError naming it and the field."""
        spec = self.body[body - 1]
        label = f"[[body]] {body} ({self.body_name(body)})"
        unknown = sorted(set(spec.drag) - set(BODY_DRAG_FIELDS))
        if unknown:
            raise ValueError(
                f"{label}: drag.{unknown[0]} is the run's, not a body's; a body may set "
                + ", ".join(BODY_DRAG_FIELDS)
            )
        intruder = self.intruder.model_dump(exclude_unset=True)
        if spec.intruder.get("shape", self.intruder.shape) != self.intruder.shape:
            intruder = {}
        drag = {
            k: v for k, v in self.drag.model_dump(exclude_unset=True).items()
            if k in BODY_DRAG_FIELDS
        }  # fmt: skip
        if spec.fixed or spec.drag.get("motion", self.drag.motion) != self.drag.motion:
            drag = {k: v for k, v in drag.items() if k not in (*_MODE_FIELDS, "motion", "spin")}
        drag.update(spec.drag)
        if spec.fixed:
            if spec.drag.keys() - {"start_x", "depth"}:
                raise ValueError(f"{label}: a fixed body takes drag.start_x and drag.depth only")
            drag["motion"] = "velocity"
        drag.update(
            {k: getattr(self.drag, k) for k in ("travel", "duration", "stop_speed")
             if getattr(self.drag, k) is not None}
        )  # fmt: skip
        data = {
            **self.model_dump(exclude={"intruder", "drag", "body"}),
            "intruder": {**intruder, **spec.intruder},
            "drag": drag,
        }
        try:
            cfg = RunConfig.model_validate(data)
        except ValidationError as exc:
            raise ValueError(f"{label}: {validation_message(exc)}") from None
        if not spec.fixed and dt_speed_of(cfg) > dt_speed_of(self) * (1 + 1e-12):
            raise ValueError(
                f"{label}: drag.speed={cfg.drag.speed:g} m/s needs a step made for "
                f"{dt_speed_of(cfg):g} m/s, the run's is made for {dt_speed_of(self):g} m/s "
                "(the intruder's drag.speed): set numerics.dt_speed >= "
                f"{dt_speed_of(cfg):g} m/s"
            )
        return cfg

    def resolved_travel(self) -> float:
        return self.drag.travel if self.drag.travel is not None else 270 * self.grains.d_small

    def resolved_start_x(self) -> float:
        """drag.start_x, or 1.5 intruder diameters from the wall the motion leaves."""
        if self.drag.start_x is not None:
            return self.drag.start_x
        if math.cos(self.drag.direction) < 0.0:
            return self.container.width - 1.5 * self.intruder.extent
        return 1.5 * self.intruder.extent

    def resolved_transient(self) -> float:
        if self.measure.transient is not None:
            return self.measure.transient
        return min(4.0 * self.intruder.diameter, 0.5 * self.resolved_travel())

    def resolved_sample_interval(self) -> float:
        if self.measure.sample_interval is not None:
            return self.measure.sample_interval
        return 1e-3 / self.drag.speed

    @model_validator(mode="after")
    def _geometry(self) -> RunConfig:
        """What every protocol needs: a direction only for a prescribed velocity, and an
        explicit ``drag.start_x`` inside the box. The drag path's own checks (travel,
        snapshots, transient) are :meth:`check_drag_path`, which the drag protocol calls."""
        from .motion import get_mode  # the mode registry (loaded by drag.motion's check too)

        if self.drag.direction != 0.0 and not get_mode(self.drag.motion).prescribed:
            raise ValueError(
                f"drag.direction={self.drag.direction:g} rad applies to drag.motion='velocity' "
                f"only (the prescribed velocity's direction), got drag.motion="
                f"{self.drag.motion!r}: leave drag.direction at 0"
            )
        if self.drag.path and self.drag.motion != "path":
            raise ValueError(
                f"drag.path applies to drag.motion='path' only, got drag.motion="
                f"{self.drag.motion!r}: set drag.motion = 'path' or leave drag.path out"
            )
        if self.drag.slip is not None and self.drag.motion != "wheel":
            raise ValueError(
                f"drag.slip applies to drag.motion='wheel' only, got drag.motion="
                f"{self.drag.motion!r}"
            )
        if self.drag.start_x is not None:
            self._check_start(self.drag.start_x)
        largest = self.grains.largest_diameter
        if largest >= self.container.width:
            raise ValueError(
                f"the largest grain ({largest:g} m, grains) does not fit container.width="
                f"{self.container.width:g} m: the box must be wider than the largest grain"
            )
        return self

    def _check_start(self, start: float) -> None:
        width = self.container.width
        half = 0.5 * self.intruder.extent
        if start - half <= 0.0:
            raise ValueError(
                f"drag.start_x={start:g} m puts the intruder into the left wall: it must be "
                f"> {half:g} m (half of intruder.diameter={2 * half:g} m)"
            )
        if start + half >= width:
            raise ValueError(
                f"drag.start_x={start:g} m puts the intruder into the right wall: it must be "
                f"< {width - half:g} m for container.width={width:g} m and intruder.diameter="
                f"{2 * half:g} m"
            )

    def check_drag_path(self) -> None:
        """Refuse a drag path that leaves the box or the travel (ValueError naming the
        parameter and its allowed range): the start and the travel within the walls, the
        snapshot spacing and the transient within the travel. A drag run calls it before any
        simulation; other protocols (an impact never travels) do not."""
        start = self.resolved_start_x()
        travel = self.resolved_travel()
        half = 0.5 * self.intruder.extent
        self._check_start(start)
        from .motion import get_mode

        spec = get_mode(self.drag.motion)
        if spec.check is not None:
            spec.check(self)
        if spec.duration is None:  # a mode with its own duration checks its own path
            self._check_travel(start, travel, half)
        self._check_sampling(travel)

    def _check_travel(self, start: float, travel: float, half: float) -> None:
        """The straight drag of ``travel`` from ``start`` stays between the walls."""
        width = self.container.width
        step = travel * math.cos(self.drag.direction)  # == travel for direction 0
        auto = " (1.5 x intruder.diameter)" if self.drag.start_x is None else ""
        default = " (270 x the smaller grains.diameters)" if self.drag.travel is None else ""
        if start + step + half >= width:
            raise ValueError(
                f"drag.travel={travel:g} m{default} from drag.start_x={start:g} m{auto} runs "
                f"into the right wall: travel must be < "
                f"{(width - start - half) / (step / travel):g} m for container.width={width:g} m, "
                f"intruder.diameter={2 * half:g} m and "
                f"drag.direction={self.drag.direction:g} rad"
            )
        if start + step - half <= 0.0:
            raise ValueError(
                f"drag.travel={travel:g} m from drag.start_x={start:g} m{auto} runs into the "
                f"left wall: travel must be < {(start - half) / (-step / travel):g} m for "
                f"intruder.diameter={2 * half:g} m and drag.direction={self.drag.direction:g} rad"
            )

    def _check_sampling(self, travel: float) -> None:
        """Snapshot spacing and transient within the travel."""
        every = self.measure.snapshot_every
        if every is not None:
            sample_travel = self.resolved_sample_interval() * self.drag.speed
            if not sample_travel * (1 - 1e-9) <= every <= travel * (1 + 1e-9):
                raise ValueError(
                    f"measure.snapshot_every={every:g} m must be in [{sample_travel:g}, "
                    f"{travel:g}] m: snapshots are taken at samples (one per {sample_travel:g} "
                    f"m of travel) and within the travel {travel:g} m"
                )
            if travel / every > MAX_SNAPSHOTS * (1 + 1e-9):
                raise ValueError(
                    f"measure.snapshot_every={every:g} m stores {int(travel / every)} "
                    f"configurations over the travel {travel:g} m; at most {MAX_SNAPSHOTS}: "
                    f"it must be >= {travel / MAX_SNAPSHOTS:g} m"
                )
        if self.resolved_transient() >= travel:
            raise ValueError(
                f"measure.transient={self.resolved_transient():g} m must be < the travel "
                f"{travel:g} m"
            )


def dt_speed_of(cfg: RunConfig) -> float:
    """Relative speed at which a run's step t_c is taken: ``numerics.dt_speed`` or
    max(2 V, 1 m/s) (see graindrag.experiment.planning.dt_speed)."""
    return cfg.numerics.dt_speed or max(2.0 * cfg.drag.speed, 1.0)


def validation_message(exc: ValidationError) -> str:
    """One line per problem of a pydantic error, each starting with the field's dotted name."""
    lines = []
    for e in exc.errors():
        loc = ".".join(str(p) for p in e["loc"])
        msg = e["msg"].removeprefix("Value error, ")
        lines.append(f"{loc}: {msg}" if loc else msg)
    return "; ".join(lines)


def flatten_for_attrs(cfg: BaseModel, prefix: str = "") -> dict[str, Any]:
    """Flat ``section.name -> value`` mapping for NetCDF attributes (None as 'default')."""
    out: dict[str, Any] = {}
    for name, value in cfg:
        key = f"{prefix}{name}"
        if key == "body" and not value:
            continue  # one body: the file of a run without [[body]] stays as it was
        if isinstance(value, BaseModel):
            out.update(flatten_for_attrs(value, key + "."))
        elif value is None:
            out[key] = "default"
        elif isinstance(value, bool):
            out[key] = int(value)
        elif isinstance(value, list) and value and isinstance(value[0], BaseModel):
            out[key] = json.dumps([v.model_dump() for v in value])  # grains.species
        elif isinstance(value, (tuple, list)):
            out[key] = str(list(value))
        else:
            out[key] = value
    return out
