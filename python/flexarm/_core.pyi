"""Types of the compiled core ``flexarm._core`` (pyo3). Checked against the module by
``tests/test_core_stub.py``; after changing the bindings run ``python tools/core_stub.py``
(``--append`` adds skeletons for new names). Section numbers refer to the shipped
``flexarm/docs/SPEC.md``; units in brackets."""

from typing import Any, Callable, Optional, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str

_Array = NDArray[np.float64]
_Params = Union["ArmParams", dict[str, Any], None]

class ArmParams:
    """Physical parameters of the arm (SPEC 1.1, defaults paper Table I). Keywords:
    link_lengths (L1, L2) [m], youngs_modulus E [Pa], density ρ [kg/m³], area A [m²],
    area_moment I_a [m⁴], hub_inertia I0 [kg m²], payload_mass m_P [kg],
    payload_inertia I_P [kg m²], joint2_mass m_J [kg], joint2_stator_inertia I11
    [kg m²], joint2_rotor_inertia I12 [kg m²], viscous_friction V_f [N m s],
    coulomb_friction C_f [N m], friction_epsilon ε [rad/s], elements (n1, n2),
    geometric_stiffening, modal_damping ζ [-], rayleigh_damping (α [1/s], β [s])."""

    def __init__(self, **kwargs: Any) -> None: ...
    def replace(self, **kwargs: Any) -> "ArmParams": ...
    def to_dict(self) -> dict[str, Any]: ...
    @property
    def link_lengths(self) -> tuple[float, float]: ...  # [m]
    @property
    def youngs_modulus(self) -> float: ...  # [Pa]
    @property
    def density(self) -> float: ...  # [kg/m³]
    @property
    def area(self) -> float: ...  # [m²]
    @property
    def area_moment(self) -> float: ...  # [m⁴]
    @property
    def hub_inertia(self) -> float: ...  # [kg m²]
    @property
    def payload_mass(self) -> float: ...  # [kg]
    @property
    def payload_inertia(self) -> float: ...  # [kg m²]
    @property
    def joint2_mass(self) -> float: ...  # [kg]
    @property
    def joint2_stator_inertia(self) -> float: ...  # [kg m²]
    @property
    def joint2_rotor_inertia(self) -> float: ...  # [kg m²]
    @property
    def viscous_friction(self) -> float: ...  # [N m s]
    @property
    def coulomb_friction(self) -> float: ...  # [N m]
    @property
    def friction_epsilon(self) -> float: ...  # [rad/s]
    @property
    def elements(self) -> tuple[int, int]: ...
    @property
    def geometric_stiffening(self) -> bool: ...
    @property
    def modal_damping(self) -> float: ...  # ζ [-]
    @property
    def rayleigh_damping(self) -> tuple[float, float]: ...  # (α [1/s], β [s])
    @property
    def ei(self) -> float: ...  # flexural rigidity E I_a [N m²]
    @property
    def rho_a(self) -> float: ...  # mass per length ρ A [kg/m]

class ArmModel:
    """The nonlinear flexible arm in one reduction (SPEC 1.5): "paper", "full",
    "modal(m1,m2)" or "cb(m1,m2)"; q = (θ1 [rad], θ2 [rad], η1, η2)."""

    def __init__(self, params: _Params = None, reduction: str = "paper") -> None: ...
    @property
    def ndof(self) -> int: ...
    @property
    def coordinate_names(self) -> list[str]: ...
    @property
    def reduction(self) -> str: ...
    @property
    def params(self) -> ArmParams: ...
    def mass_matrix(self, q: ArrayLike) -> _Array: ...  # M(q) (n, n), SPEC 1.4
    def bias(self, q: ArrayLike, qd: ArrayLike) -> _Array: ...  # h(q, q̇) (n,)
    def stiffness(self) -> _Array: ...  # K (n, n)
    def damping(self) -> _Array: ...  # C (n, n)
    def input_matrix(self) -> _Array: ...  # B (n, 2)
    def accel(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> _Array: ...  # q̈ for τ [N m] (n,)
    def energy(self, q: ArrayLike, qd: ArrayLike) -> float: ...  # T + V [J]
    def tip_position(self, q: ArrayLike) -> _Array: ...  # [m] (2,)
    def linear_frequencies(self, joints_locked: bool = True) -> _Array: ...  # [rad/s]
    def basis(self, link: int) -> _Array: ...  # T_k (2 n_k, r_k)
    def deflection(self, q: ArrayLike) -> dict[str, Any]: ...  # SPEC 1.7

class ExactArmModel:
    """The geometrically exact arm (issue 13): each link an inextensible elastica, its
    tangent angle φ of ``degree`` per element; q = (θ1, θ2, φ1 nodes, φ2 nodes) [rad]."""

    def __init__(self, params: _Params = None, degree: int = 2, gauss: Optional[int] = None) -> None: ...
    @property
    def ndof(self) -> int: ...
    @property
    def coordinate_names(self) -> list[str]: ...
    @property
    def degree(self) -> int: ...
    @property
    def gauss(self) -> int: ...
    @property
    def reduction(self) -> str: ...  # "exact(p=…,g=…)"
    @property
    def params(self) -> ArmParams: ...
    def mass_matrix(self, q: ArrayLike) -> _Array: ...  # M(q) (n, n)
    def bias(self, q: ArrayLike, qd: ArrayLike) -> _Array: ...  # h(q, q̇) (n,)
    def stiffness(self) -> _Array: ...  # K (n, n)
    def accel(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> _Array: ...  # q̈ for τ [N m] (n,)
    def energy(self, q: ArrayLike, qd: ArrayLike) -> float: ...  # T + V [J]
    def tip_position(self, q: ArrayLike) -> _Array: ...  # [m] (2,)
    def linear_frequencies(self, joints_locked: bool = True) -> _Array: ...  # [rad/s]
    def deflection(self, q: ArrayLike) -> dict[str, Any]: ...  # peaks and node positions

class BbbcState:
    """BB-BC as an ask/tell state (SPEC 5); see ``flexarm.optimize.BBBC``."""

    def __init__(
        self,
        lower: Sequence[float],
        upper: Sequence[float],
        population: int = 50,
        alpha: float = 1.0,
        max_iterations: int = 200,
        max_evaluations: Optional[int] = None,
        crunch: str = "centre",
        elitism: bool = True,
        tol: Optional[float] = None,
        seed: int = 0,
        penalty: float = 1e30,
        shift_epsilon: float = 0.1,
        x0: Optional[Sequence[float]] = None,
    ) -> None: ...
    def ask(self) -> _Array: ...  # (n, d)
    def tell(self, costs: Sequence[float]) -> dict[str, Any]: ...
    @property
    def stop_reason(self) -> Optional[str]: ...
    @property
    def iteration(self) -> int: ...
    def result(self) -> dict[str, Any]: ...

def link_frequencies(params: _Params, link: int, count: int = 3) -> _Array: ...  # [rad/s]
def clamped_free_frequencies_analytic(
    length: float, ei: float, rho_a: float, tip_mass: float = 0.0, count: int = 3
) -> _Array: ...  # length [m], ei [N m²], rho_a [kg/m], tip_mass [kg] → [rad/s]
def simulate_open_loop(
    model: ArmModel | ExactArmModel,
    t: ArrayLike,
    tau: ArrayLike,
    q0: Optional[ArrayLike] = None,
    qd0: Optional[ArrayLike] = None,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    method: str = "dopri5",
    max_steps: int = 2000000,
    state_bound: float = 1e8,
    envelope: Optional[tuple[float, float]] = None,
    h_max: float = ...,
    h_init: Optional[float] = None,
    interp: Optional[str] = None,
) -> dict[str, Any]: ...  # t [s] (N,), tau [N m] (N, 2)
def simulate_scenario(
    scenario: dict[str, Any], controller: Optional[dict[str, Any]] = None, record: Any = None
) -> dict[str, Any]: ...
def run_metrics() -> list[tuple[str, str]]: ...
def simulate_scenarios(
    scenarios: Sequence[dict[str, Any]],
    threads: Optional[int] = None,
    record: Any = None,
    metrics: Optional[Sequence[str]] = None,
    arrays: bool = True,
    base: Optional[dict[str, Any]] = None,  # then each entry of scenarios: dotted path -> value edits of base
) -> list[dict[str, Any]]: ...
def controller_gains(scenario: dict[str, Any]) -> list[dict[str, Any]]: ...
def signal_names(scenario: dict[str, Any]) -> list[str]: ...
def bbbc_minimize(
    fun: Callable[[_Array], Any],
    lower: Sequence[float],
    upper: Sequence[float],
    population: int = 50,
    alpha: float = 1.0,
    max_iterations: int = 200,
    max_evaluations: Optional[int] = None,
    crunch: str = "centre",
    elitism: bool = True,
    tol: Optional[float] = None,
    seed: int = 0,
    callback: Optional[Callable[[dict[str, Any]], Any]] = None,
    penalty: float = 1e30,
    shift_epsilon: float = 0.1,
    x0: Optional[Sequence[float]] = None,
    vectorized: bool = False,
) -> dict[str, Any]: ...
def tune_scenario(
    scenario: dict[str, Any],
    params: Sequence[str],
    lower: Sequence[float],
    upper: Sequence[float],
    population: int = 20,
    iterations: int = 15,
    alpha: float = 1.0,
    seed: int = 0,
    crunch: str = "centre",
    weights: Optional[dict[str, Any]] = None,
    threads: Optional[int] = None,
    callback: Optional[Callable[[dict[str, Any]], Any]] = None,
    max_steps: Optional[int] = None,
) -> dict[str, Any]: ...
def tune_cost(
    t: _Array,
    q: _Array,
    theta_ref: _Array,
    tau: _Array,
    status: str,
    t_fail: Optional[float] = None,
    weights: Optional[dict[str, Any]] = None,
    sigma: Optional[_Array] = None,
    adapted_frequency: Optional[_Array] = None,
) -> dict[str, Any]: ...


# Kinematics (SPEC 1.3) and metrics (one implementation, trapezoid rule) of the core.
def arm_kinematics(model: ArmModel | ExactArmModel, q: ArrayLike, points_per_element: int = ...) -> dict[str, Any]: ...  # [m], [rad]
def rigid_joint_positions(link_lengths: tuple[float, float], theta: ArrayLike) -> _Array: ...  # [m] (3, 2)/(M, 3, 2)
def metric_control_energy(t: ArrayLike, tau: ArrayLike) -> float: ...  # ∫ Σ τ² dt [N² m² s]
def metric_decay_rate(t: ArrayLike, y: ArrayLike, min_peaks: int, tol: float) -> list[float]: ...  # [1/s]
def metric_entry_time(t: ArrayLike, dev: ArrayLike, bound: float) -> float: ...  # [s]
def metric_half_peak_to_peak(y: ArrayLike) -> list[float]: ...
def metric_ise(t: ArrayLike, e: ArrayLike) -> list[float]: ...  # ∫ e² dt
def metric_itae(t: ArrayLike, e: ArrayLike, t0: float) -> list[float]: ...  # ∫ (t − t0)|e| dt
def metric_overshoot(y: ArrayLike, target: ArrayLike, start: ArrayLike) -> list[float]: ...  # [%]
def metric_peak_abs(y: ArrayLike) -> list[float]: ...
def metric_rise_time(t: ArrayLike, y: ArrayLike, target: ArrayLike, start: ArrayLike, lo: float, hi: float) -> list[float]: ...
def metric_rms_about_mean(t: ArrayLike, y: ArrayLike) -> list[float]: ...
def metric_settling_time(t: ArrayLike, y: ArrayLike, target: ArrayLike, start: ArrayLike, band: float) -> list[float]: ...
def metric_steady_state_error(t: ArrayLike, y: ArrayLike, target: ArrayLike, window: float) -> list[float]: ...

def scenario_defaults() -> dict[str, Any]: ...  # the complete default scenario as a nested dict


class DerivedOutputs:  # a run's plant and controller, in its result dict as "derived" (not constructible)
    def adapted_frequency(self, controller_state: ArrayLike) -> Optional[np.ndarray]: ...  # (M, 4), None without internal model
    def energy(self, q: ArrayLike, qd: ArrayLike, payload: ArrayLike) -> np.ndarray: ...  # (M,)
    def loop_outputs(self, t: ArrayLike, q: ArrayLike, qd: ArrayLike, controller_state: ArrayLike,
                     exosystem_state: ArrayLike, payload: ArrayLike) -> dict[str, np.ndarray]: ...  # tau, tau_net, tau_d, theta_ddot (M, 2)
    def tip(self, q: ArrayLike) -> np.ndarray: ...  # (M, 2)
