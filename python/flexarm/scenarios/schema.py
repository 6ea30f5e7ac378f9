"""The scenario schema: plain, editable dataclasses for plant, payload, controller,
reference, disturbance and the run (SPEC 4.1; Tables I/II: SPEC 1.1, 1.6, 3, 3.4;
integration settings: SPEC 4.2), every default read from the core
(``flexarm._core.scenario_defaults()``), and TOML files. See :mod:`flexarm.scenarios`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from .._core import scenario_defaults
from .section import Section, drop_none

__all__ = ["Plant", "PayloadSchedule", "Reference", "Observer", "InternalModel", "Sim", "StateSpace", "Controller",
           "Disturbance", "Scenario"]

_CORE_DEFAULTS = scenario_defaults()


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
class Plant(Section):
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
class PayloadSchedule(Section):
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
class Reference(Section):
    """Joint reference (SPEC 3.1): ``kind`` "step" (θd applied at t = 0) or "quintic"
    (minimum-jerk transition from ``start`` to ``target`` [rad] over ``duration`` [s]).
    ``start=None`` means the initial joint angles.
    """

    kind: str = _d("reference.kind")
    target: tuple[float, float] = _d("reference.target")
    duration: float = _d("reference.duration")
    start: Optional[tuple[float, float]] = _d("reference.start")


@dataclass
class Observer(Section):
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
class InternalModel(Section):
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
class Sim(Section):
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
class StateSpace(Section):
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
class Controller(Section):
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
class Disturbance(Section):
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
class Scenario(Section):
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

    def to_toml(self, path=None) -> Optional[str]:
        """The scenario as TOML (``tomli_w``; ``None`` fields are left out): written to
        ``path``, or returned as a string when ``path`` is None."""
        import tomli_w

        data = drop_none(self.to_dict())
        if path is None:
            return tomli_w.dumps(data)
        with open(path, "wb") as fh:
            tomli_w.dump(data, fh)
        return None

    @classmethod
    def from_toml(cls, path) -> "Scenario":
        """Read a TOML file written by :meth:`to_toml` or by hand (stdlib ``tomllib``)."""
        try:
            import tomllib
        except ModuleNotFoundError:  # Python 3.10
            import tomli as tomllib

        with open(path, "rb") as fh:
            return cls.from_dict(tomllib.load(fh))
