"""Scenario descriptions: plant, payload, controller, reference, disturbance (SPEC 4.1, 6).

Plain, editable dataclasses holding every parameter of SPEC Tables I/II (SPEC 1.1,
1.6, 3, 3.4) plus the integration settings (SPEC 4.2). Nothing here simulates: the
nested dict from :meth:`Scenario.to_dict` is what the Rust binding parses into the
core's scenario schema (``flexarm_core::schema``), so the field names below are a
contract. Every default is the core's: the dataclasses read them from
``flexarm._core.scenario_defaults()``, and a dict missing keys gives the same
scenario here and in ``_core.simulate_scenario``. Types and ranges are validated in
Rust; this module only checks structure (unknown keys raise ``ValueError`` naming
the key).

Defaults worth knowing: no payload schedule means a constant payload equal to
``plant.payload_mass`` (the paper's 0.2/1.2/0.5 kg schedule is
:meth:`PayloadSchedule.paper`, chosen by the paper's factories below); the adaptive
stabiliser gains default to the Routh-stable pair ``kc1 = 50``, ``kc2 = 10``.

Editing::

    s = get("adaptive-case1")
    s2 = s.with_values({"plant.payload_mass": 1.0, "controller.kc1": 300})
    s3 = s.replace(t_end=20.0)
    s.to_toml("case1.toml"); assert Scenario.from_toml("case1.toml") == s

``None`` means "derive it" (see the individual fields); TOML has no null, so
``None`` fields are omitted from the file and restored as ``None`` on reading.
Keys missing from a dict or TOML file take their defaults.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional, Union

from . import _core

__all__ = [
    "Plant",
    "PayloadSchedule",
    "Reference",
    "Observer",
    "InternalModel",
    "Sim",
    "StateSpace",
    "Controller",
    "Disturbance",
    "Scenario",
    "nonadaptive",
    "nonadaptive_smooth",
    "adaptive_case1",
    "adaptive_case2",
    "large_exosystem",
    "sim_case1",
    "sim_case2",
    "sim_g10",
    "sim_harmonic",
    "SCENARIOS",
    "get",
]


# --------------------------------------------------------------------------------------
# generic (de)serialisation driven by the type annotations


def _is_node(tp) -> bool:
    return isinstance(tp, type) and issubclass(tp, _Node)


def _optional_inner(tp):
    """``Optional[X]`` → X, anything else → None."""
    origin = typing.get_origin(tp)
    if origin is Union or (hasattr(types, "UnionType") and origin is types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return None


def _convert(tp, value, path: str):
    """Bring ``value`` (plain python, e.g. from TOML) to the shape annotated by ``tp``."""
    inner = _optional_inner(tp)
    if inner is not None:
        return None if value is None else _convert(inner, value, path)
    if _is_node(tp):
        if isinstance(value, tp):
            return value
        if isinstance(value, Mapping):
            return tp._from_mapping(value, path)
        raise ValueError(f"{path}: expected a table/dict for {tp.__name__}, got {type(value).__name__}")
    origin = typing.get_origin(tp)
    if origin in (tuple, list):
        if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__iter__"):
            raise ValueError(f"{path}: expected a sequence, got {type(value).__name__}")
        args = typing.get_args(tp)
        elem = args[0] if args else Any
        items = [_convert(elem, v, f"{path}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if tp is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if hasattr(value, "item") and not isinstance(value, (list, tuple)):  # numpy scalar
        try:
            return _convert(tp, value.item(), path)
        except (TypeError, ValueError):
            pass
    return value  # type/range checks happen in Rust


_SCALARS = (float, int, str, bool, type(None))
_FIELD_NAMES: dict = {}


def _plain(value, memo: Optional[dict] = None):
    """Nested plain python types: dataclasses → dict, tuples → lists, numpy → python.
    (Sweeps convert every scenario: scalars return first, field names are cached.)
    With ``memo`` (see :func:`_wire_dicts`) a section object met before gives the dict
    made for it then, the same object."""
    if type(value) in _SCALARS:
        return value
    if isinstance(value, _Node):
        if memo is not None:
            hit = memo.get(id(value))
            if hit is not None:
                return hit[1]
        out = {k: _plain(getattr(value, k), memo) for k in _field_names(type(value))}
        if memo is not None:
            memo[id(value)] = (value, out)  # holds value, so its id is not reused meanwhile
        return out
    if isinstance(value, (list, tuple)):
        return [_plain(v, memo) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v, memo) for k, v in value.items()}
    if hasattr(value, "tolist"):  # numpy array or scalar
        return _plain(value.tolist())
    return value


def _wire_dicts(scenarios) -> list:
    """``[s.to_dict() for s in scenarios]`` for the core, where a section object shared
    by several scenarios (``with_values`` keeps the untouched ones) is converted once and
    its dict shared between theirs: read-only input, 4× faster for a sweep's batch."""
    memo: dict = {}
    return [_plain(s, memo) for s in scenarios]


def _field_names(cls) -> tuple:
    names = _FIELD_NAMES.get(cls)
    if names is None:
        names = _FIELD_NAMES[cls] = tuple(f.name for f in dataclasses.fields(cls))
    return names


def _finite(value) -> bool:
    """Whether every number in a plain value is finite (JSON has no NaN or ±inf)."""
    if type(value) is float:
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, list):
        return all(_finite(v) for v in value)
    return True


def _edits_of(base, s, prefix: str, out: dict) -> None:
    """The dotted edits turning section ``base`` into ``s`` (same class) into ``out``:
    a field that is the same object or an equal scalar is skipped, a section of the
    same class is compared field by field, anything else is set whole (plain)."""
    for name in _field_names(type(s)):
        a, b = getattr(base, name), getattr(s, name)
        if a is b:
            continue
        if isinstance(b, _Node) and type(a) is type(b):
            _edits_of(a, b, f"{prefix}{name}.", out)
        elif type(b) not in _SCALARS or type(a) is not type(b) or a != b:
            out[prefix + name] = _plain(b)


def _wire_edits(scenarios) -> Optional[tuple]:
    """A batch for the core as ``(base, edits)``: the first scenario's dict and, per
    scenario, the dotted paths → values that turn it into that scenario
    (``_core.simulate_scenarios(edits, base=base)``). ``with_values`` and ``replace``
    keep the untouched sections and values, so a sweep's scenarios differ from the
    first by identity in the few swept paths, found without converting the rest.
    None when a number is not finite (JSON carries the edits in the core): the
    batch then goes as whole dicts (:func:`_wire_dicts`)."""
    first = scenarios[0]
    base = first.to_dict()
    if not _finite(base):
        return None
    edits = []
    for s in scenarios:
        e: dict = {}
        _edits_of(first, s, "", e)
        if not _finite(e):
            return None
        edits.append(e)
    return base, edits


def _drop_none(value):
    if isinstance(value, dict):
        return {k: _drop_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        if any(v is None for v in value):
            raise ValueError("TOML cannot store None inside a list")
        return [_drop_none(v) for v in value]
    return value


class _Node:
    """Shared behaviour of every scenario dataclass."""

    @classmethod
    def _hints(cls) -> dict:
        # Resolving annotations is the costly part of from_dict: once per class.
        cached = cls.__dict__.get("_hints_cache")
        if cached is None:
            cached = typing.get_type_hints(cls)
            cls._hints_cache = cached
        return cached

    @classmethod
    def _from_mapping(cls, data: Mapping, path: str = ""):
        names = {f.name for f in dataclasses.fields(cls)}
        hints = cls._hints()
        kwargs = {}
        for key, value in data.items():
            full = f"{path}.{key}" if path else str(key)
            if key not in names:
                raise ValueError(f"unknown key {full!r} for {cls.__name__}")
            kwargs[key] = _convert(hints[key], value, full)
        return cls(**kwargs)

    @classmethod
    def from_dict(cls, data: Mapping):
        """Build from a nested dict (inverse of :meth:`to_dict`); missing keys take defaults."""
        if not isinstance(data, Mapping):
            raise ValueError(f"data: expected a dict, got {type(data).__name__}")
        return cls._from_mapping(data)

    def to_dict(self) -> dict:
        """Nested plain python (dict, list, float, int, bool, str, None); the binding's input."""
        return _plain(self)

    def replace(self, **changes):
        """A copy with the given top-level fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def with_values(self, values: Mapping[str, Any]):
        """A copy with fields set by dotted path, e.g. ``{"controller.observer.g": 20}``.

        Values are converted like :meth:`from_dict` input (lists → tuples where the
        field is a tuple, dicts → dataclasses). An unknown path raises ``ValueError``
        naming it; a path through a ``None`` sub-object (e.g. ``controller.model.*``
        while ``model`` is ``None``) raises too — set the sub-object first.
        """
        out = self
        for dotted, value in values.items():
            out = out._set_path(str(dotted).split("."), value, str(dotted))
        return out

    def _set_path(self, parts: list, value, dotted: str):
        name = parts[0]
        names = {f.name for f in dataclasses.fields(self)}
        if name not in names:
            raise ValueError(f"unknown key {dotted!r}: {type(self).__name__} has no field {name!r}")
        if len(parts) == 1:
            return dataclasses.replace(self, **{name: _convert(self._hints()[name], value, dotted)})
        child = getattr(self, name)
        if child is None:
            raise ValueError(f"{dotted!r}: section {name!r} is None; assign it first "
                             f"(e.g. a Plant for controller.model), then set its fields")
        if not isinstance(child, _Node):
            raise ValueError(f"unknown key {dotted!r}: {name!r} is not a nested section")
        return dataclasses.replace(self, **{name: child._set_path(parts[1:], value, dotted)})


# --------------------------------------------------------------------------------------
# the schema; every default comes from the core

_CORE_DEFAULTS = _core.scenario_defaults()


def _d(path: str):
    """The core's default of the dotted ``path`` as a dataclass default (lists get a
    fresh copy per instance)."""
    v = _CORE_DEFAULTS
    for part in path.split("."):
        v = v[part]
    if isinstance(v, list):
        return field(default_factory=lambda v=tuple(v): list(v))
    return v


@dataclass
class Plant(_Node):
    """Two-link flexible arm (SPEC 1.1 Table I, 1.2 discretisation, 1.4 damping, 1.5, 1.7).

    ``link_lengths`` [m]; ``youngs_modulus`` E [Pa]; ``density`` ρ [kg/m³]; ``area``
    A [m²]; ``area_moment`` I_a [m⁴]; ``hub_inertia`` I0 [kg m²]; ``payload_mass`` m_P
    [kg] (nominal, also the mass the link-2 mode shape is built with, SPEC 1.5);
    ``payload_inertia`` I_P [kg m²]; ``joint2_mass`` m_J [kg]; ``joint2_stator_inertia``
    I11 [kg m²]; ``joint2_rotor_inertia`` I12 [kg m²]; ``viscous_friction`` V_f
    [N m s]; ``coulomb_friction`` C_f [N m]; ``friction_epsilon`` ε of sgn_ε [rad/s];
    ``elements`` (n1, n2); ``geometric_stiffening`` (SPEC 1.7); ``modal_damping`` ζ
    [-] per retained mode; ``rayleigh_damping`` (α [1/s], β [s]) on flexible DOFs;
    ``reduction``: basis name as understood by the core (SPEC 1.5: paper, full,
    modal(m1, m2), cb(m1, m2)), or ``"exact"``: the geometrically exact plant (issue 13,
    :class:`flexarm.ExactArmModel`) with ``exact_elements`` elements of degree
    ``exact_degree`` and ``exact_gauss`` Gauss nodes per link; ``elements`` then only
    shapes the controller's model, which defaults to ``paper`` on the same parameters.
    The [interp] defaults of SPEC 1.1 are the zeros and n = 10.
    """

    link_lengths: tuple[float, float] = _d("plant.link_lengths")
    youngs_modulus: float = _d("plant.youngs_modulus")
    density: float = _d("plant.density")
    area: float = _d("plant.area")
    area_moment: float = _d("plant.area_moment")
    hub_inertia: float = _d("plant.hub_inertia")
    payload_mass: float = _d("plant.payload_mass")
    payload_inertia: float = _d("plant.payload_inertia")
    joint2_mass: float = _d("plant.joint2_mass")
    joint2_stator_inertia: float = _d("plant.joint2_stator_inertia")
    joint2_rotor_inertia: float = _d("plant.joint2_rotor_inertia")
    viscous_friction: float = _d("plant.viscous_friction")
    coulomb_friction: float = _d("plant.coulomb_friction")
    friction_epsilon: float = _d("plant.friction_epsilon")
    elements: tuple[int, int] = _d("plant.elements")
    geometric_stiffening: bool = _d("plant.geometric_stiffening")
    modal_damping: float = _d("plant.modal_damping")
    rayleigh_damping: tuple[float, float] = _d("plant.rayleigh_damping")
    reduction: str = _d("plant.reduction")
    exact_elements: tuple[int, int] = _d("plant.exact_elements")
    exact_degree: int = _d("plant.exact_degree")
    exact_gauss: int = _d("plant.exact_gauss")


@dataclass
class PayloadSchedule(_Node):
    """Piecewise-constant payload mass (SPEC 1.6): ``masses[0]`` on [0, times[0]),
    ``masses[i]`` on [times[i-1], times[i]), the last after ``times[-1]`` (times [s],
    masses [kg]);
    ``len(masses) == len(times) + 1``. Empty ``times`` and ``masses`` (the default) mean
    a constant payload equal to ``plant.payload_mass`` (what a payload sweep over
    ``plant.payload_mass`` needs); :meth:`paper` is the paper's schedule.
    """

    times: list[float] = _d("payload.times")
    masses: list[float] = _d("payload.masses")

    @classmethod
    def constant(cls, mass: Optional[float] = None) -> "PayloadSchedule":
        """A payload that never changes: ``mass``, or ``plant.payload_mass`` if None."""
        return cls(times=[], masses=[] if mass is None else [float(mass)])

    @classmethod
    def paper(cls) -> "PayloadSchedule":
        """The [interp] schedule of the paper's Fig. 3 (SPEC 1.6): 0.2 kg, 1.2 kg from
        1 s, 0.5 kg from 2 s (the paper gives the masses, not the switch times)."""
        return cls(times=[1.0, 2.0], masses=[0.2, 1.2, 0.5])


@dataclass
class Reference(_Node):
    """Joint reference (SPEC 3.1): ``kind`` "step" (θd applied at t = 0) or "quintic"
    (minimum-jerk transition from ``start`` to ``target`` [rad] over ``duration`` [s]).
    ``start=None`` means the initial joint angles.
    """

    kind: str = _d("reference.kind")
    target: tuple[float, float] = _d("reference.target")
    duration: float = _d("reference.duration")
    start: Optional[tuple[float, float]] = _d("reference.start")


@dataclass
class Observer(_Node):
    """High-gain observer per joint (SPEC 3.2): gain ``g`` [1/s], coefficients ``c0``,
    ``c1`` [-]; ``sat_e`` [rad], ``sat_edot`` [rad/s] are the saturation bounds on ê and
    ė̂ (not in the paper).
    ``init`` [interp]: "error" starts the observer at (e(0), 0), "zero" at (0, 0).
    """

    g: float = _d("controller.observer.g")
    c0: float = _d("controller.observer.c0")
    c1: float = _d("controller.observer.c1")
    sat_e: float = _d("controller.observer.sat_e")
    sat_edot: float = _d("controller.observer.sat_edot")
    init: str = _d("controller.observer.init")


@dataclass
class InternalModel(_Node):
    """Adaptive internal model per joint (SPEC 3.3): ``k`` [1/s] in ϑ̂ = ė̂ + kê, ``K``
    [-] the ζ input gain, ``gamma`` [-] the adaptation gain, ``sat_level`` l [rad/s] of
    sat(l, ·), adaptation on for t ≥ ``t_adapt`` [s], initial σ0 = ``sigma0`` [rad/s],
    ``f_poles`` [1/s] the poles of F ([interp]).
    """

    k: float = _d("controller.internal_model.k")
    K: float = _d("controller.internal_model.K")
    gamma: float = _d("controller.internal_model.gamma")
    sat_level: float = _d("controller.internal_model.sat_level")
    t_adapt: float = _d("controller.internal_model.t_adapt")
    sigma0: float = _d("controller.internal_model.sigma0")
    f_poles: tuple[float, float, float, float] = _d("controller.internal_model.f_poles")


@dataclass
class Sim(_Node):
    """Serrani–Isidori–Marconi adaptive internal model per joint (issue 10; core
    ``control::sim_model``): ζ̇ = (F + GΨ̂)ζ − ``k_s`` G s, ν = Ψ̂ζ − ``k_s`` s,
    s = sat(``sat_level``, ė̂ + ``k`` ê), Ψ̂̇ = −``gamma`` s Wζ/(``mu`` + ζᵀWζ)
    (``normalised``) or −``gamma`` s Wζ/``mu``; two states per frequency σ0·h for h in
    ``harmonics``; ``f_poles``: groups (re, 0) = a real pole, (re, im > 0) = the pair
    re ± j im; ``weights``: diag W (``[]`` = all 1); ``tol_scale_*``: absolute-
    tolerance scales of the ζ and Ψ̂ − Ψ0 states. ``ka`` and the observer come from the
    :class:`Controller`.
    """

    harmonics: list[float] = _d("controller.sim.harmonics")
    f_poles: list[tuple[float, float]] = _d("controller.sim.f_poles")
    k: float = _d("controller.sim.k")
    k_s: float = _d("controller.sim.k_s")
    sat_level: float = _d("controller.sim.sat_level")
    gamma: float = _d("controller.sim.gamma")
    normalised: bool = _d("controller.sim.normalised")
    mu: float = _d("controller.sim.mu")
    weights: list[float] = _d("controller.sim.weights")
    t_adapt: float = _d("controller.sim.t_adapt")
    sigma0: float = _d("controller.sim.sigma0")
    tol_scale_zeta: float = _d("controller.sim.tol_scale_zeta")
    tol_scale_psi: float = _d("controller.sim.tol_scale_psi")


@dataclass
class StateSpace(_Node):
    """A linear controller run in Rust (``controller.kind = "statespace"``; core
    ``schema::StateSpace``): ẋ = A x + B u, y = ``gain`` (C x + D u), or, with ``dt`` > 0
    [s], x[k+1] = A x[k] + B u[k] held between samples (``dt`` 0 = continuous time).
    ``inputs``: signal names of the controller model (groups such as ``e`` expand to
    their channels, m in all; see :mod:`flexarm.controllers`); ``output`` "tau" (the
    rows of C, D are τ1, τ2 [N m]) or "nu" (ν1, ν2 [rad/s²] through the inner loop).
    Matrices are lists of rows: A n × n, B n × m, C 2 × n, D 2 × m (``[]`` for one
    without entries); ``x0`` (``[]`` = zeros) and ``states`` (``[]`` = x1, x2, …) of
    length n. :func:`flexarm.controllers.statespace` builds one from arrays or
    python-control systems; the default is the empty controller (zero torque).
    """

    A: list[list[float]] = _d("controller.statespace.A")
    B: list[list[float]] = _d("controller.statespace.B")
    C: list[list[float]] = _d("controller.statespace.C")
    D: list[list[float]] = _d("controller.statespace.D")
    dt: float = _d("controller.statespace.dt")
    inputs: list[str] = _d("controller.statespace.inputs")
    output: str = _d("controller.statespace.output")
    x0: list[float] = _d("controller.statespace.x0")
    states: list[str] = _d("controller.statespace.states")
    gain: float = _d("controller.statespace.gain")


@dataclass
class Controller(_Node):
    """Controller choice and gains (SPEC 2, 3).

    ``kind``: "nonadaptive" (SPEC 3.1, ν = −kp e − kd ė − ka θ̈: ``kp`` [1/s²], ``kd``
    [1/s], ``ka`` [-]), "adaptive" (SPEC 3.3, v_s = −kc1 ê − kc2 ė̂ − ka θ̈: stabiliser
    ``kc1`` [1/s²], ``kc2`` [1/s] tuned by BB-BC, plus ``ka``, ``observer``,
    ``internal_model``), "sim" (the Serrani–Isidori–Marconi structure: ``sim``, ``ka``,
    ``observer``), "pd" (SPEC 3.5 baseline τ = −pd_kp e − pd_kd ė: ``pd_kp``
    [N m/rad], ``pd_kd`` [N m s/rad]), "statespace" (a linear controller, the
    :class:`StateSpace` section ``statespace``) or "none". ν is a joint acceleration [rad/s²].
    ``vibration_gains``: K_f as 2 × n_flex row-major over the controller model's
    flexible rates, empty = off; only "nonadaptive", "adaptive" (subtracted from ν)
    and "pd" (from τ) use it, any other kind refuses it.
    ``friction_compensation``: include f̂(θ̇) in eq. (3). ``model``: the controller's
    own model (SPEC 2); ``None`` = the plant's structure with nominal parameters
    (resolved by the core), a :class:`Plant` otherwise. ``sample_period``: run the
    controller sampled with zero-order hold at this period [s] (None = continuous
    time; see :mod:`flexarm.controllers` for what sampled means).
    """

    kind: str = _d("controller.kind")
    kp: float = _d("controller.kp")
    kd: float = _d("controller.kd")
    ka: float = _d("controller.ka")
    kc1: float = _d("controller.kc1")
    kc2: float = _d("controller.kc2")
    pd_kp: float = _d("controller.pd_kp")
    pd_kd: float = _d("controller.pd_kd")
    vibration_gains: list[float] = _d("controller.vibration_gains")
    friction_compensation: bool = _d("controller.friction_compensation")
    sample_period: Optional[float] = _d("controller.sample_period")
    model: Optional[Plant] = _d("controller.model")
    observer: Observer = field(default_factory=Observer)
    internal_model: InternalModel = field(default_factory=InternalModel)
    sim: Sim = field(default_factory=Sim)
    statespace: StateSpace = field(default_factory=StateSpace)


@dataclass
class Disturbance(_Node):
    """Exosystem disturbance (SPEC 3.4, Table II): ``kind`` "none" or "exosystem";
    ẇ = S(σ)w from ``w0`` ([rad/s²] with entry "acceleration", [N m] with "torque");
    σ [rad/s] = ``sigma_values[0]`` before ``sigma_times[0]`` [s] and so on
    (``len(sigma_values) == len(sigma_times) + 1``).

    ``entry`` [interp] says where w enters: "acceleration" (default) adds w to the
    joint accelerations, the paper's error dynamics (6) ė = ξ(v) + ρ(w); "torque" is
    SPEC 3.4's reading τ_d = w. Under feedback linearisation a torque disturbance is
    amplified by D_r = [M⁻¹B]_θθ (≈ 7.7e3 (kg m²)⁻¹ on joint 2 of the paper model), so
    π/20 N m means ~600 rad/s² and the paper's loop cannot hold the set-point.

    ``harmonic_amplitude`` a > 0 (beyond the paper) adds a harmonic of order
    ``harmonic_order`` n: ρ_i(w) = w_i + a |w| T_n(w_i/|w|) = w_i + a |w| cos(n(σt + φ_i)).
    """

    kind: str = _d("disturbance.kind")
    entry: str = _d("disturbance.entry")
    w0: tuple[float, float] = _d("disturbance.w0")
    sigma_times: list[float] = _d("disturbance.sigma_times")
    sigma_values: list[float] = _d("disturbance.sigma_values")
    harmonic_order: int = _d("disturbance.harmonic_order")
    harmonic_amplitude: float = _d("disturbance.harmonic_amplitude")


@dataclass
class Scenario(_Node):
    """One closed-loop run (SPEC 4.1): plant, payload schedule, controller, reference,
    disturbance, initial state ``q0``/``qd0`` over the reduced coordinates (``None`` =
    zeros), horizon ``t_end`` s, output step ``dt_out`` s, integrator ``rtol``/``atol``,
    ``method`` "dopri5" or "radau5" (SPEC 4.2), the step budget ``max_steps`` and the
    divergence bound ``state_bound`` on max|x| (a run past either ends with a status).
    """

    name: str = _d("name")
    plant: Plant = field(default_factory=Plant)
    payload: PayloadSchedule = field(default_factory=PayloadSchedule)
    controller: Controller = field(default_factory=Controller)
    reference: Reference = field(default_factory=Reference)
    disturbance: Disturbance = field(default_factory=Disturbance)
    t_end: float = _d("t_end")
    dt_out: float = _d("dt_out")
    q0: Optional[list[float]] = _d("q0")
    qd0: Optional[list[float]] = _d("qd0")
    rtol: float = _d("rtol")
    atol: float = _d("atol")
    method: str = _d("method")
    max_steps: int = _d("max_steps")
    state_bound: float = _d("state_bound")

    def to_toml(self, path) -> None:
        """Write as TOML (``tomli_w``); ``None`` fields are left out."""
        import tomli_w

        with open(path, "wb") as fh:
            tomli_w.dump(_drop_none(self.to_dict()), fh)

    @classmethod
    def from_toml(cls, path) -> "Scenario":
        """Read a TOML file written by :meth:`to_toml` or by hand (stdlib ``tomllib``)."""
        try:
            import tomllib
        except ModuleNotFoundError:  # Python 3.10
            import tomli as tomllib

        with open(path, "rb") as fh:
            return cls.from_dict(tomllib.load(fh))


# --------------------------------------------------------------------------------------
# the paper's scenarios (SPEC 6)


def nonadaptive() -> Scenario:
    """SPEC 6 "nonadaptive" (Figs. 3-5): C_f = 0.07, payload schedule 0.2/1.2/0.5 kg,
    Kp = 800, Kd = 60, ka = 1, step to θd = (π/2, −π/2), no disturbance, 5 s.
    """
    return Scenario(
        name="nonadaptive",
        plant=Plant(coulomb_friction=0.07),
        payload=PayloadSchedule.paper(),
        controller=Controller(kind="nonadaptive", kp=800.0, kd=60.0, ka=1.0),
        reference=Reference(kind="step", target=(math.pi / 2, -math.pi / 2)),
        disturbance=Disturbance(kind="none"),
        t_end=5.0,
    )


def nonadaptive_smooth() -> Scenario:
    """SPEC 6 "nonadaptive-smooth": as :func:`nonadaptive` with the quintic reference
    over T_move = 1.5 s (SPEC 3.1, keeps the arm inside the model's validity, 1.7).
    """
    s = nonadaptive()
    return s.replace(name="nonadaptive-smooth",
                     reference=s.reference.replace(kind="quintic", duration=1.5))


def adaptive_case1() -> Scenario:
    """SPEC 6 "adaptive-case1" (Figs. 6-9, Table II): C_f = 0, exosystem from
    w0 = (π/20, −π/20) with σ 1 → 2 at 7 s, adaptation on at 4 s (σ0 = 1), step to θd,
    12 s.

    [interp] The payload is held constant at the nominal 0.2 kg: the paper's adaptive
    runs use the Table I model and say nothing of the tip-mass schedule, which belongs
    to the non-adaptive robustness test (Fig. 3). Switch it on with
    ``with_values({"payload": PayloadSchedule.paper()})``.
    [interp] Kc1, Kc2 = (50, 10) (the core defaults) are a stable, untuned pair; the
    paper does not print its BB-BC-optimised values (``flexarm.optimize.tune``
    recomputes them), and the non-adaptive gains (800, 60) make this loop unstable with
    the g = 10 observer (the nominal characteristic polynomial fails the Routh test).
    """
    return Scenario(
        name="adaptive-case1",
        plant=Plant(coulomb_friction=0.0),
        payload=PayloadSchedule.constant(),
        controller=Controller(kind="adaptive", kc1=50.0, kc2=10.0, ka=1.0,
                              observer=Observer(g=10.0, c0=2.0, c1=3.0),
                              internal_model=InternalModel(k=0.5, K=0.001, t_adapt=4.0,
                                                           sigma0=1.0)),
        reference=Reference(kind="step", target=(math.pi / 2, -math.pi / 2)),
        disturbance=Disturbance(kind="exosystem", w0=(math.pi / 20, -math.pi / 20),
                                sigma_times=[7.0], sigma_values=[1.0, 2.0]),
        t_end=12.0,
    )


def adaptive_case2() -> Scenario:
    """SPEC 6 "adaptive-case2" (Figs. 10-13): as case 1 with σ 10 → 40 at 7 s
    (internal model still starts from σ0 = 1, SPEC 3.3).
    """
    s = adaptive_case1()
    return s.replace(name="adaptive-case2",
                     disturbance=s.disturbance.replace(sigma_values=[10.0, 40.0]))


def large_exosystem() -> Scenario:
    """SPEC 6 "large-exo": as case 1 with w0 = (π/3, −π/3) (claim 7)."""
    s = adaptive_case1()
    return s.replace(name="large-exo",
                     disturbance=s.disturbance.replace(w0=(math.pi / 3, -math.pi / 3)))


def sim_case1() -> Scenario:
    """Issue 10, SIM design for case 1: exact controller model, C_f = 0, quintic reference
    over 1.5 s, disturbance as joint acceleration, w0 = (π/20, −π/20), σ 1 → 2 at 7 s,
    20 s; observer g = 50, one frequency, F poles −3, −4, K_s = 20, k = 1, γ = 60
    (normalised, μ = 1e-6), adaptation from 4 s (benchmarks/results/adaptive_sim.md).
    """
    return Scenario(
        name="sim-case1",
        plant=Plant(coulomb_friction=0.0),
        payload=PayloadSchedule.constant(),
        controller=Controller(kind="sim", ka=1.0, observer=Observer(g=50.0), sim=Sim()),
        reference=Reference(kind="quintic", target=(math.pi / 2, -math.pi / 2), duration=1.5),
        disturbance=Disturbance(kind="exosystem", entry="acceleration", w0=(math.pi / 20, -math.pi / 20),
                                sigma_times=[7.0], sigma_values=[1.0, 2.0]),
        t_end=20.0,
        dt_out=0.01,
    )


def sim_case2() -> Scenario:
    """Issue 10, SIM design for case 2 (σ 10 → 40 at 7 s, 14 s): observer g = 100,
    σ0 = 10, F poles −10 ± 10j, K_s = 50, γ = 200, W = diag(1600, 1).
    """
    s = sim_case1()
    return s.replace(name="sim-case2", t_end=14.0,
                     controller=s.controller.replace(
                         observer=Observer(g=100.0),
                         sim=Sim(sigma0=10.0, f_poles=[(-10.0, 10.0)], k_s=50.0, gamma=200.0,
                                 weights=[1600.0, 1.0])),
                     disturbance=s.disturbance.replace(sigma_values=[10.0, 40.0]))


def sim_g10() -> Scenario:
    """Issue 10, SIM design for case 1 behind the paper's g = 10 observer: F poles
    −0.5 ± 1j, K_s = 20, γ = 30.
    """
    s = sim_case1()
    return s.replace(name="sim-g10",
                     controller=s.controller.replace(observer=Observer(g=10.0),
                                                     sim=Sim(f_poles=[(-0.5, 1.0)], gamma=30.0)))


def sim_harmonic() -> Scenario:
    """Issue 10, identifiability: σ 1 → 2 at 7 s and a 10σ harmonic of relative amplitude
    0.5 in ρ, 30 s; a (σ, 10σ) SIM model (``SimController::design_harmonic``): observer
    g = 100, harmonics [1, 10], F poles −5, −8, −10, −12, K_s = 80, k = 2, γ = 320,
    W = diag(1, 0.1, 0.025, 5e-5), μ = 1e-12. Both pairs converge, to σ and 10σ
    (benchmarks/results/adaptive_sim.md).
    """
    s = sim_case1()
    return s.replace(name="sim-harmonic", t_end=30.0,
                     controller=s.controller.replace(
                         observer=Observer(g=100.0),
                         sim=Sim(harmonics=[1.0, 10.0], f_poles=[(-5.0, 0.0), (-8.0, 0.0), (-10.0, 0.0), (-12.0, 0.0)],
                                 k=2.0, k_s=80.0, gamma=320.0, mu=1e-12, weights=[1.0, 0.1, 0.025, 5e-5])),
                     disturbance=s.disturbance.replace(harmonic_order=10, harmonic_amplitude=0.5))


SCENARIOS = {
    "nonadaptive": nonadaptive,
    "nonadaptive-smooth": nonadaptive_smooth,
    "adaptive-case1": adaptive_case1,
    "adaptive-case2": adaptive_case2,
    "large-exo": large_exosystem,
    "sim-case1": sim_case1,
    "sim-case2": sim_case2,
    "sim-g10": sim_g10,
    "sim-harmonic": sim_harmonic,
}


def get(name: str) -> Scenario:
    """A fresh scenario by SPEC 6 id; underscores are accepted for hyphens."""
    key = str(name).replace("_", "-")
    if key not in SCENARIOS:
        raise ValueError(f"name: unknown scenario {name!r}; known: {', '.join(SCENARIOS)}")
    return SCENARIOS[key]()
