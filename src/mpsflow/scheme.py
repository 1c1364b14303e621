"""The MPS scheme and run parameters as validated, typed objects.

``Scheme`` holds every numerical option of the method (operators, stabilisers, time-step factors,
linear solver); ``RunParams`` holds the physical case.  Both refuse unknown keys and bad values
with an error that names the key, the value and what is allowed (PySPH-style), before any compute.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, fields
from typing import Any


class ConfigError(ValueError):
    """A user-facing configuration error: names the key, the bad value and what is allowed.

    Messages start with the option they are about (``name=value ...``); ``key`` is that name
    ('' where a message starts otherwise)."""

    @property
    def key(self) -> str:
        head = str(self).split("=", 1)
        return head[0].strip() if len(head) == 2 and head[0].strip().isidentifier() else ""


def _choices(name, value, allowed):
    if value not in allowed:
        raise ConfigError(f"{name}={value!r} is not allowed; choose one of {list(allowed)}")


def _positive(name, value, allow_zero=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{name}={value!r} must be a finite number")
    if value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{name}={value!r} must be {bound}")


def _in_range(name, value, lo, hi, lo_open=True, hi_open=True):
    _positive(name, abs(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else value, allow_zero=True)
    ok_lo = value > lo if lo_open else value >= lo
    ok_hi = value < hi if hi_open else value <= hi
    if not (ok_lo and ok_hi):
        lb = "(" if lo_open else "["
        hb = ")" if hi_open else "]"
        raise ConfigError(f"{name}={value!r} must lie in {lb}{lo}, {hi}{hb}")


def _coerce(cls, name, raw):
    """Convert a string from the command line (``--set key=value``) to the field's type."""
    f = {f.name: f for f in fields(cls)}[name]
    typ = f.type if isinstance(f.type, str) else f.type.__name__
    if not isinstance(raw, str):
        return raw
    try:
        if typ == "bool":
            low = raw.lower()
            if low in ("1", "true", "yes", "on"):
                return True
            if low in ("0", "false", "no", "off"):
                return False
            raise ValueError
        if typ == "int":
            return int(raw)
        if typ == "float":
            return float(raw)
    except ValueError:
        raise ConfigError(f"{name}={raw!r} must be of type {typ}") from None
    return raw


class _Options:
    """Shared behaviour: construction from a mapping that refuses unknown keys."""

    @classmethod
    def option_names(cls):
        return [f.name for f in fields(cls)]

    @classmethod
    def from_dict(cls, values: dict[str, Any] | None = None):
        values = dict(values or {})
        names = cls.option_names()
        for key in values:
            if key not in names:
                close = difflib.get_close_matches(key, names, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise ConfigError(
                    f"unknown {cls._what} option {key!r}{hint}; allowed: {sorted(names)}"
                )
        kwargs = {k: _coerce(cls, k, v) for k, v in values.items()}
        if "clip_negative_pressure" in kwargs:
            v = kwargs["clip_negative_pressure"]
            key = v.lower() if isinstance(v, str) else v
            if isinstance(key, (bool, str)) and key in _CLIP_ALIASES:
                kwargs["clip_negative_pressure"] = _CLIP_ALIASES[key]
        for k, v in kwargs.items():
            typ = {f.name: f.type for f in fields(cls)}[k]
            typ = typ if isinstance(typ, str) else typ.__name__
            if typ == "float" and isinstance(v, int) and not isinstance(v, bool):
                kwargs[k] = float(v)
            elif typ == "float" and not isinstance(v, float):
                raise ConfigError(f"{k}={v!r} must be a number")
            elif typ == "int" and (isinstance(v, bool) or not isinstance(v, int)):
                raise ConfigError(f"{k}={v!r} must be an integer")
            elif typ == "bool" and not isinstance(v, bool):
                raise ConfigError(f"{k}={v!r} must be true or false")
            elif typ == "str" and not isinstance(v, str):
                raise ConfigError(f"{k}={v!r} must be a string")
        return cls(**kwargs)

    def to_dict(self):
        return dataclasses.asdict(self)

    def replace(self, **changes):
        merged = self.to_dict()
        merged.update(changes)
        return type(self).from_dict(merged)


#: The choices of the options the compiled kernels branch on, each with the integer that selects
#: it there: the one encoding of each option (``Scheme.code``; the kernels' named constants,
#: e.g. ``operators.GRAD_PMIN``, are read from these maps).
GRADIENTS = {"pmin": 0, "paper": 1, "corrected": 2}
LAPLACIANS = {"original": 0, "khayyer_gotoh": 1, "least_squares": 2}
WALL_VELOCITIES = {"zero": 0, "mirror": 1}
CLIPS = {"free_surface": 2, "never": 0, "always": 1}
#: ppe_initial_guess: the degree of the extrapolation in time (``ppe.guess_rows``)
PPE_GUESSES = {"previous": 0, "linear": 1, "quadratic": 2}
#: The options whose choice reaches the kernels as an integer, and their encodings.
CODES = {"gradient": GRADIENTS, "laplacian": LAPLACIANS, "wall_velocity": WALL_VELOCITIES,
         "clip_negative_pressure": CLIPS, "ppe_initial_guess": PPE_GUESSES}
#: Options the solver reads as a choice in Python (a flag or a code path), not as a code.
VISCOSITIES = ("explicit", "implicit")
SOURCES = ("pnd", "mixed")
PPE_SOLVERS = ("auto", "amg", "jacobi")
#: The most past corrections ``ppe_projection`` may keep (``projection.py``).
PROJECTION_MAX = 8
#: boolean spellings of clip_negative_pressure
_CLIP_ALIASES = {True: "always", False: "never", "true": "always", "false": "never"}


@dataclass(frozen=True)
class Scheme(_Options):
    """Numerical options of the MPS method (paper §2); defaults follow the paper's simulator lineage.

    Operators
      re_factor          effective radius r_e / l0 (paper: 2.1)
      gradient           pressure gradient: 'pmin' (P_j - P_min, Koshizuka), 'paper' (Eq. 5 as
                         printed, P_j - P_i), 'corrected' (renormalised, Khayyer & Gotoh 2009)
      laplacian          of the viscous term: 'original' (Eqs. 6-7), 'khayyer_gotoh' (higher-order,
                         2010) or 'least_squares' (LSMPS, Tamai & Koshizuka 2014: exact for
                         quadratic fields on any arrangement; Eq. 6 on the free surface; explicit
                         viscosity only).  The PPE always uses Eq. 6.
      viscosity          'explicit' (sub-stepped when the diffusion limit is below dt) or 'implicit'
      wall_velocity      velocity given to wall/dummy particles in the viscous term: 'zero' (paper)
                         or 'mirror' (antisymmetric image of the fluid, a no-slip extension)
    Pressure Poisson equation
      source             'pnd' (PND deviation, §2.3) or 'mixed' (Tanaka & Masunaga 2010)
      relaxation         gamma: the PND-deviation source is multiplied by it
      mixed_pnd_weight   gamma' of the mixed source's PND term, gamma' (n* - n0) / (n0 dt^2)
      mixed_pnd_time     if > 0 (s), gamma' = dt / mixed_pnd_time instead: the density error is
                         relaxed over a fixed physical time, so the PND term keeps its weight
                         against the divergence term (1 / dt) when dt changes (0: use
                         mixed_pnd_weight as it is)
      compressibility    alpha (1/Pa) on the matrix diagonal, alpha/dt^2 * P; it is the pressure
                         reference of the closed channel (no free surface): without it the PPE of a
                         closed periodic channel is singular
      clip_negative_pressure   set P < 0 to 0 after the solve (MPS-Basic lineage): 'always',
                         'never', or 'free_surface' (default): only in a step whose domain has a
                         free surface, the P = 0 reference that gives "negative" its meaning.
                         The closed channel's level floats with the mean PND error, and a clip
                         that catches it below zero erases the hydrostatic field of that step
                         (docs/damping.md §2a); true / false are read as 'always' / 'never'
      ppe_solver         CG preconditioned by 'amg' (Ruge-Stueben multigrid, reused across steps)
                         or 'jacobi' (the whole step then one compiled call); 'auto' (default):
                         jacobi below solver.AUTO_JACOBI_ROWS unknowns, amg above
      ppe_rtol, ppe_maxiter    CG: relative residual tolerance ||r|| <= rtol ||b||, iteration cap
      ppe_initial_guess  where CG starts: the last pressure ('previous') or its extrapolation in
                         time through the last two ('linear') or three ('quadratic', default)
                         steps of the same dt
      ppe_projection     that start moved by its projection onto the corrections the solves of
                         the last ppe_projection steps made (``projection.py``, Fischer 1998;
                         default 4, 0: the extrapolation alone, at most 8).  Both change the
                         iteration count, and the results only within what ppe_rtol leaves
                         (which a splashing flow, the dam break, amplifies: docs/cases.md)
    Free surface (§2.2.2, mixed criterion: both must hold)
      surface_beta_pnd   pnd < beta * n0 (paper 0.97)
      surface_beta_count neighbour count (Eq. 9 weight) < beta * N0 (paper 0.85)
    Stabilisers
      collision          particle collision model (Koshizuka) for pairs closer than
                         collision_distance * l0, restitution collision_restitution
    Time step (dt = min of the limits, fixed within each output interval)
      courant            dt <= courant * l0 / max|u|
      body_force_factor  dt <= body_force_factor * sqrt(l0 / |F|)
      dt_max             dt <= dt_max (s)
      step_retries       a step after which a particle moves more than one spacing or crosses a
                         wall is undone and redone, with the rest of its output interval, at half
                         the dt, up to this many times in an interval (0: stop at once)
      diffusion_factor   explicit viscosity sub-step <= diffusion_factor * l0^2 / nu, and below
                         the monotone limit 1 / (nu max_i diag_i) of the particles at the start of
                         each output interval, with a 10 % margin (0.347 l0^2 / nu on the lattice
                         at re = 2.1 l0, so the default 0.2 decides there)
    Neighbour search
      skin               Verlet-list skin as a fraction of l0; the list is rebuilt when two
                         particles may have moved half of it each relative to one another
                         (a drift common to all particles does not count).  When the list
                         is rebuilt changes no result (its rows are in index order); the skin
                         sets the search cells, so the particles' order in memory, and with it
                         the results at round-off level
    """

    _what = "scheme"

    re_factor: float = 2.1
    gradient: str = "pmin"
    laplacian: str = "original"
    viscosity: str = "explicit"
    wall_velocity: str = "zero"
    source: str = "pnd"
    relaxation: float = 0.2
    mixed_pnd_weight: float = 0.01
    mixed_pnd_time: float = 0.0
    compressibility: float = 1e-8
    clip_negative_pressure: str = "free_surface"
    ppe_solver: str = "auto"
    ppe_rtol: float = 1e-8
    ppe_maxiter: int = 2000
    ppe_initial_guess: str = "quadratic"
    ppe_projection: int = 4
    surface_beta_pnd: float = 0.97
    surface_beta_count: float = 0.85
    collision: bool = False
    collision_distance: float = 0.5
    collision_restitution: float = 0.2
    courant: float = 0.2
    body_force_factor: float = 0.25
    dt_max: float = 1e-4
    diffusion_factor: float = 0.2
    step_retries: int = 4
    skin: float = 0.3

    def __post_init__(self):
        _in_range("re_factor", self.re_factor, 1.0, 5.0)
        _choices("gradient", self.gradient, GRADIENTS)
        _choices("laplacian", self.laplacian, LAPLACIANS)
        _choices("viscosity", self.viscosity, VISCOSITIES)
        _choices("wall_velocity", self.wall_velocity, WALL_VELOCITIES)
        if self.laplacian == "least_squares" and self.viscosity == "implicit":
            raise ConfigError("laplacian='least_squares' needs viscosity='explicit': its "
                              "operator is not symmetric, and the implicit solve is a CG")
        _choices("source", self.source, SOURCES)
        _choices("clip_negative_pressure", self.clip_negative_pressure, CLIPS)
        _in_range("relaxation", self.relaxation, 0.0, 1.0, hi_open=False)
        _in_range("mixed_pnd_weight", self.mixed_pnd_weight, 0.0, 1.0, lo_open=False, hi_open=False)
        _positive("mixed_pnd_time", self.mixed_pnd_time, allow_zero=True)
        _positive("compressibility", self.compressibility, allow_zero=True)
        _choices("ppe_solver", self.ppe_solver, PPE_SOLVERS)
        _in_range("ppe_rtol", self.ppe_rtol, 0.0, 1.0)
        _choices("ppe_initial_guess", self.ppe_initial_guess, PPE_GUESSES)
        if self.ppe_maxiter < 1:
            raise ConfigError(f"ppe_maxiter={self.ppe_maxiter!r} must be >= 1")
        if isinstance(self.ppe_projection, bool) or not isinstance(self.ppe_projection, int) \
                or not 0 <= self.ppe_projection <= PROJECTION_MAX:
            raise ConfigError(f"ppe_projection={self.ppe_projection!r} must be an integer in "
                              f"0..{PROJECTION_MAX} (the past corrections the PPE's start is "
                              f"projected onto; 0: none)")
        _in_range("surface_beta_pnd", self.surface_beta_pnd, 0.0, 1.0, hi_open=False)
        _in_range("surface_beta_count", self.surface_beta_count, 0.0, 1.0, hi_open=False)
        _in_range("collision_distance", self.collision_distance, 0.0, 1.0, hi_open=False)
        _in_range("collision_restitution", self.collision_restitution, 0.0, 1.0, lo_open=False, hi_open=False)
        _in_range("courant", self.courant, 0.0, 1.0, hi_open=False)
        _positive("body_force_factor", self.body_force_factor)
        _positive("dt_max", self.dt_max)
        _in_range("diffusion_factor", self.diffusion_factor, 0.0, 0.5, hi_open=False)
        _in_range("skin", self.skin, 0.0, 1.0, lo_open=False, hi_open=False)
        if isinstance(self.step_retries, bool) or not isinstance(self.step_retries, int) or \
                not 0 <= self.step_retries <= 20:
            raise ConfigError(f"step_retries={self.step_retries!r} must be an integer in 0..20")

    def code(self, option: str) -> int:
        """The integer that selects this scheme's choice of ``option`` (a key of ``CODES``) in
        the compiled kernels."""
        return CODES[option][getattr(self, option)]


#: Named option sets.  'paper': the paper's simulator lineage (the defaults).  'consistent': the
#: scheme that does not damp (docs/damping.md): the renormalised gradient (exact for the
#: hydrostatic pressure on any arrangement), the mixed PPE source (no pressure pulses from the
#: sliding layers) with its PND term relaxed over 0.01 s (the same weight as 0.01 at dt = 1e-4 s,
#: and the same at any dt), the antisymmetric wall velocity (exact linear shear at the wall) and
#: the least-squares Laplacian in the viscous term (exact curvature on the sliding lattice).
PRESETS = {
    "paper": {},
    "consistent": {"gradient": "corrected", "source": "mixed", "wall_velocity": "mirror",
                   "laplacian": "least_squares", "mixed_pnd_time": 0.01},
}


def scheme_preset(name: str, **overrides) -> "Scheme":
    """The Scheme of a named preset, with ``overrides`` on top."""
    if name not in PRESETS:
        raise ConfigError(f"preset={name!r} is not allowed; choose one of {sorted(PRESETS)}")
    return Scheme.from_dict({**PRESETS[name], **overrides})


@dataclass(frozen=True)
class RunParams(_Options):
    """The physical run: a case of ``mpsflow.cases`` and its settings.

      case        a name of ``mpsflow.cases.CASES``: 'poiseuille' (§4.1, plates at y = 0 and
                  y = L), 'falling_film' (§4.2, plate at y = 0, free surface on top), and the
                  flows beyond the paper (docs/cases.md); the case checks the settings below
      angle       inclination theta in degrees, 0 < theta < 90 (the inclined cases); body force
                  (g sin theta, -normal_gravity_scale * g cos theta) reproduces Table 1
      spacing     initial particle distance l0 (m); must divide the case's lengths
      L           channel width / nominal film thickness (m).  The paper does not state it; the
                  default 0.012 m is the multiple of all four of its spacings (0.2, 0.5, 0.8,
                  1.0 mm; their LCM is 4 mm) nearest the suggested 0.01 m with the finer resolution
      periodic_length  length of the periodic box in x (m)
      nu, rho, g  kinematic viscosity (m2/s), density (kg/m3), gravity (m/s2)
      normal_gravity_scale  factor on F_y (1 = paper, 0 = no gravity across the flow)
      t_end, output_interval  simulated time and profile recording interval (s)
      perturbation  random initial displacement of fluid particles, fraction of l0 (0 = lattice)
      seed        seed of that displacement
      case_options  the case's own parameters ({name: value}, ``Case.parameters``; e.g. U of
                  'couette'); left out of ``to_dict`` when empty
    """

    _what = "run"

    case: str = "poiseuille"
    angle: float = 5.0
    spacing: float = 0.001
    L: float = 0.012
    periodic_length: float = 0.012
    nu: float = 1e-3
    rho: float = 1000.0
    g: float = 9.81
    normal_gravity_scale: float = 1.0
    t_end: float = 5.0
    output_interval: float = 0.01
    perturbation: float = 0.0
    seed: int = 0
    case_options: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        from .cases import get

        case = get(self.case)
        if not isinstance(self.case_options, dict):
            raise ConfigError(f"case_options={self.case_options!r} must be a mapping of the "
                              f"{self.case} parameters {case.parameter_names()}")
        for name in ("spacing", "L", "periodic_length", "nu", "rho", "t_end", "output_interval"):
            _positive(name, getattr(self, name))
        _positive("g", self.g, allow_zero=True)
        _positive("normal_gravity_scale", self.normal_gravity_scale, allow_zero=True)
        _in_range("perturbation", self.perturbation, 0.0, 0.25, lo_open=False, hi_open=False)
        if self.seed < 0:
            raise ConfigError(f"seed={self.seed!r} must be an integer >= 0")
        case.check(self)
        if self.output_interval > self.t_end:
            raise ConfigError(
                f"output_interval={self.output_interval!r} is longer than t_end={self.t_end!r}; "
                f"it must be <= t_end"
            )

    def to_dict(self):
        out = super().to_dict()
        if not out["case_options"]:
            del out["case_options"]
        return out

    @property
    def force(self):
        """Body force (F_x, F_y) in m/s2 of the case (``Case.force``): for the inclined plates
        g (sin theta, -s cos theta), Table 1 for s = 1."""
        from .cases import get

        return get(self.case).force(self)


def check_compatible(params: RunParams, scheme: Scheme) -> None:
    """Checks that need both objects: the periodic box must hold at least 3 neighbour-search cells
    (cell size (re_factor + skin) * spacing), as ``neighbours.grid_shape`` requires."""
    from .cases import get

    cutoff = scheme.re_factor * params.spacing + scheme.skin * params.spacing
    ncx = int(math.floor(get(params.case).box_length(params) / cutoff))
    if ncx < 3:
        raise ConfigError(
            f"periodic_length={params.periodic_length!r} is too short for spacing="
            f"{params.spacing!r}, re_factor={scheme.re_factor!r} and skin={scheme.skin!r}: it must "
            f"be at least 3 neighbour-search cells, i.e. >= 3 x (re_factor + skin) x spacing = "
            f"{3 * cutoff:.6g} m"
        )


def split_options(values: dict[str, Any]):
    """Split a flat ``{key: value}`` mapping (``--set`` pairs) into RunParams and Scheme parts."""
    run_keys, scheme_keys = set(RunParams.option_names()), set(Scheme.option_names())
    run, scheme = {}, {}
    for k, v in values.items():
        if k in run_keys:
            run[k] = v
        elif k in scheme_keys:
            scheme[k] = v
        else:
            names = sorted(run_keys | scheme_keys)
            close = difflib.get_close_matches(k, names, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(f"unknown option {k!r}{hint}; allowed: {names}")
    return run, scheme
