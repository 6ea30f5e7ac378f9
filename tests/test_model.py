"""The arm model through the Python surface: FEM frequencies against the analytic
frequency equation and the SPEC 1.5 anchors, M(q) SPD, energy and power balance,
the rigid limit against an independent rigid two-link arm, error mapping, divergence
and the released GIL (SPEC 1.5, 4.2, 4.3)."""

import math
import pickle
import threading
import time

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import flexarm
from flexarm import ArmModel, ArmParams, clamped_free_frequencies_analytic, link_frequencies, simulate_open_loop

P0 = ArmParams()
EI, RHO_A, L = P0.ei, P0.rho_a, 0.5
NO_FRICTION = dict(viscous_friction=0.0, coulomb_friction=0.0)


def sin2_pulse(t, amp, width=1.0):
    """amp·sin²(πt/width) on [0, width], 0 after."""
    t = np.asarray(t, dtype=float)
    return np.where(t <= width, amp * np.sin(np.pi * t / width) ** 2, 0.0)


# --------------------------------------------------------------------------------------
# parameters


def test_params_defaults_come_from_rust_and_round_trip():
    d = P0.to_dict()
    assert d["youngs_modulus"] == 200e9 and d["density"] == 7800.0 and d["area"] == 9e-5
    assert d["payload_mass"] == 0.2 and d["coulomb_friction"] == 0.07 and d["friction_epsilon"] == 1e-6
    assert d["elements"] == (10, 10) and d["link_lengths"] == (0.5, 0.5)
    assert d["modal_damping"] == 0.0 and d["rayleigh_damping"] == (0.0, 0.0)
    assert P0.ei == pytest.approx(9.4, rel=1e-14) and P0.rho_a == pytest.approx(0.702, rel=1e-14)
    p = ArmParams(payload_mass=1.2, elements=(4, 6), rayleigh_damping=(0.1, 1e-4))
    assert ArmParams(**p.to_dict()) == p
    assert p != P0 and p.replace(payload_mass=0.2) != P0
    assert p.replace(payload_mass=0.2, elements=(10, 10), rayleigh_damping=(0, 0)) == P0
    assert repr(P0) == "ArmParams()"
    assert repr(p) == "ArmParams(payload_mass=1.2, elements=(4, 6), rayleigh_damping=(0.1, 0.0001))"
    assert pickle.loads(pickle.dumps(p)) == p
    m = pickle.loads(pickle.dumps(ArmModel(p, "modal(2,3)")))
    assert m.reduction == "modal(2,3)" and m.params == p and m.ndof == 7


def test_params_bad_inputs():
    with pytest.raises(ValueError, match="density") as e:
        ArmParams(density=-1)
    assert isinstance(e.value, flexarm.ParameterError)
    with pytest.raises(TypeError, match="stiffnes"):
        ArmParams(stiffnes=3.0)
    with pytest.raises(TypeError, match="density"):
        ArmParams(density="steel")
    with pytest.raises(TypeError, match="geometric_stiffening"):
        ArmParams(geometric_stiffening=1)
    with pytest.raises(ValueError, match=r"elements\[1\]"):
        ArmParams(elements=(10, 0))
    with pytest.raises(flexarm.ShapeError, match="link_lengths"):
        ArmParams(link_lengths=(0.5, 0.5, 0.5))
    with pytest.raises(flexarm.ParameterError, match="modal_damping"):
        ArmParams(modal_damping=-0.1)
    with pytest.raises(flexarm.ParameterError, match="modal_damping"):
        ArmParams(modal_damping=float("nan"))
    with pytest.raises(flexarm.ParameterError, match="not both"):
        ArmParams(modal_damping=0.01, rayleigh_damping=(0.1, 0.0))
    with pytest.raises(flexarm.ParameterError, match="youngs_modulus"):
        P0.replace(youngs_modulus=float("inf"))
    # `reduction` belongs to a scenario's plant, not to ArmParams.
    with pytest.raises(TypeError, match="reduction"):
        ArmParams(reduction="paper")


def test_damping_reaches_the_model():
    m = ArmModel(ArmParams(modal_damping=0.02), "paper")
    c, k = m.damping(), m.stiffness()
    assert np.all(c[:2] == 0) and np.all(c[:, :2] == 0) and np.abs(c[2:, 2:]).max() > 0
    assert np.all(ArmModel(P0).damping() == 0)
    alpha, beta = 0.0, 1e-3
    m = ArmModel(ArmParams(rayleigh_damping=(alpha, beta)), "paper")
    np.testing.assert_allclose(m.damping(), beta * m.stiffness(), rtol=1e-12, atol=1e-15)
    del k


# --------------------------------------------------------------------------------------
# frequencies


@pytest.mark.parametrize("payload", [0.0, 0.2, 1.2])
def test_link_frequencies_match_the_analytic_equation(payload):
    fem = link_frequencies(ArmParams(payload_mass=payload), link=2, count=3)
    exact = clamped_free_frequencies_analytic(L, EI, RHO_A, payload, 3)
    assert isinstance(fem, np.ndarray) and fem.dtype == np.float64 and fem.shape == (3,)
    rel = fem / exact - 1.0
    assert np.all(np.abs(rel[:2]) < 1e-4), rel
    assert np.all(rel > -1e-8), "consistent-mass FEM bounds the frequencies from above"


def test_analytic_bare_roots_are_the_classical_ones():
    lam = np.sqrt(clamped_free_frequencies_analytic(L, EI, RHO_A, 0.0, 3) / math.sqrt(EI / (RHO_A * L**4)))
    np.testing.assert_allclose(lam, [1.875104069, 4.694091133, 7.854757438], atol=1e-8)
    assert math.sqrt(EI / (RHO_A * L**4)) == pytest.approx(14.637, abs=1e-3)
    with pytest.raises(flexarm.ParameterError, match="length"):
        clamped_free_frequencies_analytic(float("nan"), EI, RHO_A, 0.0, 3)
    with pytest.raises(flexarm.ParameterError, match="count"):
        clamped_free_frequencies_analytic(L, EI, RHO_A, 0.0, 0)


@pytest.mark.parametrize("payload", [0.0, 0.2])
def test_link_frequencies_converge_with_elements(payload):
    exact = clamped_free_frequencies_analytic(L, EI, RHO_A, payload, 3)
    errors = []
    for n in (4, 8, 16, 32):
        fem = link_frequencies(ArmParams(payload_mass=payload, elements=(n, n)), link=2, count=3)
        errors.append(fem / exact - 1.0)
    errors = np.array(errors)  # rows: n; columns: modes
    assert np.all(errors[:, 1:] > 0)
    # Cubic Hermite elements: eigenvalue error ~ h⁴, so ≥ 10× per halving of h.
    ratios = errors[:-1, 1:] / errors[1:, 1:]
    assert np.all(ratios > 10), ratios


def test_spec_link_anchors():
    w2 = link_frequencies(P0, link=2, count=2)  # link 2 with the nominal 0.2 kg
    assert w2[0] == pytest.approx(28.2, abs=0.1) and w2[1] == pytest.approx(245.3, abs=0.1)
    w1 = link_frequencies(P0, link=1, count=2)  # bare link 1 (no joint-2 motor mass)
    assert w1[0] == pytest.approx(51.46, abs=0.01) and w1[1] == pytest.approx(322.5, abs=0.1)
    with pytest.raises(flexarm.ParameterError, match="link"):
        link_frequencies(P0, link=3)


def test_spec_full_model_anchors():
    m = ArmModel(P0, "full")
    free = m.linear_frequencies(joints_locked=False)[:3]
    locked = m.linear_frequencies(joints_locked=True)[:3]
    for got, want, unit in zip(free, [64.257, 188.66, 298.24], [1e-3, 1e-2, 1e-2]):
        assert abs(got - want) <= unit, (got, want)
    for got, want, unit in zip(locked, [8.758, 64.594, 192.94], [1e-3, 1e-3, 1e-2]):
        assert abs(got - want) <= unit, (got, want)


# --------------------------------------------------------------------------------------
# model evaluation


def test_model_surface():
    m = ArmModel(P0)
    assert m.reduction == "paper" and m.ndof == 5
    assert m.coordinate_names == ["theta1", "theta2", "q3", "v_e", "q5"]
    assert m.params == P0 and "paper" in repr(m)
    b = m.input_matrix()
    assert b.shape == (5, 2) and b[0, 0] == 1 and b[1, 1] == 1 and b.sum() == 2
    t1, t2 = m.basis(1), m.basis(2)
    assert t1.shape == (20, 2) and t2.shape == (20, 1)
    assert t1[18, 0] == pytest.approx(1.0) and t1[19, 1] == 1.0 and t2[18, 0] == pytest.approx(1.0)
    # Straight rigid arm: the tip is at (L1 + L2, 0); rotated by θ1 = π/2 it is at (0, 1).
    np.testing.assert_allclose(m.tip_position([0, 0, 0, 0, 0]), [1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(m.tip_position([math.pi / 2, 0, 0, 0, 0]), [0.0, 1.0], atol=1e-15)
    # Unit-end-deflection shapes: q3 = 1 mm moves joint 2 by 1 mm, q5 the tip by 1 mm.
    np.testing.assert_allclose(m.tip_position([0, 0, 0, 0, 1e-3]), [1.0, 1e-3], atol=1e-15)
    d = m.deflection([0, 0, 1e-3, 0, 2e-3])
    assert d["w1"][-1] == pytest.approx(1e-3) and d["w2"][-1] == pytest.approx(2e-3)
    np.testing.assert_allclose(d["max_deflection_ratio"], [2e-3, 4e-3], rtol=1e-9)
    assert d["x1"].shape == (11,) and d["x1"][-1] == pytest.approx(0.5)
    # Energy = ½ q̇ᵀMq̇ + ½ qᵀKq, accel solves M q̈ = B(τ − f) − h − Kq.
    rng = np.random.default_rng(0)
    q = rng.normal(size=5) * [1, 1, 1e-3, 1e-2, 1e-3]
    qd = rng.normal(size=5) * [1, 1, 1e-2, 1e-1, 1e-2]
    M, K, h = m.mass_matrix(q), m.stiffness(), m.bias(q, qd)
    assert m.energy(q, qd) == pytest.approx(0.5 * qd @ M @ qd + 0.5 * q @ K @ q, rel=1e-13)
    p = P0
    tau = np.array([0.3, -0.2])
    f = p.viscous_friction * qd[:2] + p.coulomb_friction * (2 / np.pi) * np.arctan(qd[:2] / p.friction_epsilon)
    rhs = b @ (tau - f) - h - K @ q
    np.testing.assert_allclose(M @ m.accel(q, qd, tau), rhs, rtol=1e-10, atol=1e-12)
    # Array-likes of any numeric dtype are accepted.
    np.testing.assert_allclose(m.mass_matrix(list(q)), M)
    assert m.mass_matrix(np.zeros(5, dtype=np.int32)).dtype == np.float64


@pytest.mark.parametrize("reduction", ["paper", "modal(2,2)", "full"])
def test_mass_matrix_positive_definite(reduction):
    m = ArmModel(P0, reduction)
    n = m.ndof
    rng = np.random.default_rng(42)
    for _ in range(25):
        q = np.concatenate([rng.uniform(-math.pi, math.pi, 2), rng.normal(scale=0.01, size=n - 2)])
        M = m.mass_matrix(q)
        assert M.shape == (n, n)
        eig = np.linalg.eigvalsh(M)
        assert eig.min() > 1e-12 * eig.max() > 0


def test_mass_matrix_parts_equal_independent_kinetic_energies():
    """Parts of M computed without the model's assembly: in the ``full`` model (basis
    independent of the payload) M(m_P + 1) − M(m_P) = JᵀJ, J = ∂p_tip/∂q by central
    differences of tip_position (the payload's kinetic energy ½ m |ṗ_tip|²), and
    M(I0 + ΔI) − M(I0) = ΔI e1 e1ᵀ (the hub's ½ I0 θ̇1²). Value and symmetry of both."""
    p = ArmParams(elements=(3, 4))
    light, heavy = ArmModel(p, "full"), ArmModel(p.replace(payload_mass=p.payload_mass + 1.0), "full")
    hub = ArmModel(p.replace(hub_inertia=p.hub_inertia + 0.5), "full")
    n = light.ndof
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = np.concatenate([rng.uniform(-math.pi, math.pi, 2), rng.normal(scale=1e-3, size=n - 2)])
        J = np.empty((2, n))
        for k in range(n):
            dq = np.zeros(n)
            dq[k] = 1e-6
            J[:, k] = (light.tip_position(q + dq) - light.tip_position(q - dq)) / 2e-6
        gram = J.T @ J
        D = heavy.mass_matrix(q) - light.mass_matrix(q)
        assert np.abs(D - gram).max() < 1e-7 * np.abs(gram).max()
        E = np.zeros((n, n))
        E[0, 0] = 0.5
        np.testing.assert_allclose(hub.mass_matrix(q) - light.mass_matrix(q), E, rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------
# simulation physics


def test_energy_is_conserved_without_friction_and_input():
    m = ArmModel(ArmParams(**NO_FRICTION), "paper")
    t = np.linspace(0.0, 2.0, 401)
    q0 = [0.0, 0.0, 2e-3, 5e-3, 3e-3]  # deflected start
    qd0 = [0.5, -0.3, 0.0, 0.0, 0.0]
    r = simulate_open_loop(m, t, np.zeros((t.size, 2)), q0=q0, qd0=qd0, rtol=1e-10, atol=1e-13)
    assert r.ok and r.t.shape == (401,) and r.q.shape == (401, 5)
    assert r.energy[0] == pytest.approx(m.energy(q0, qd0), rel=1e-14)
    drift = np.abs(r.energy / r.energy[0] - 1.0).max()
    assert drift < 1e-7, drift
    # Something happened: the links vibrate and the arm turns.
    assert np.ptp(r.q_of("q5")) > 1e-3 and np.ptp(r.q_of("theta1")) > 0.1


def test_power_balance_with_input_and_friction():
    p = ArmParams(viscous_friction=0.01, coulomb_friction=0.005, friction_epsilon=0.05)
    m = ArmModel(p, "paper")
    t = np.linspace(0.0, 1.5, 15001)
    tau = np.column_stack([sin2_pulse(t, 0.05), sin2_pulse(t, -0.03, 0.6)])
    r = simulate_open_loop(m, t, tau, rtol=1e-11, atol=1e-14)
    assert r.ok
    thd = r.qd[:, :2]
    friction = p.viscous_friction * thd + p.coulomb_friction * (2 / np.pi) * np.arctan(thd / p.friction_epsilon)
    power = np.sum((tau - friction) * thd, axis=1)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    de = r.energy - r.energy[0]
    input_work = np.concatenate([[0.0], np.cumsum(np.abs(np.sum(tau * thd, axis=1))[1:] * np.diff(t))])
    friction_work = np.sum(friction * thd, axis=1)
    assert friction_work.max() > 0 and de.max() > 1e-4
    residual = np.abs(de - work).max()
    assert residual < 1e-6 * input_work[-1], (residual, input_work[-1])


def rigid_two_link(p, t, tau_fn):
    """Classical rigid two-link planar arm: uniform rods m_k = ρA L_k, point payload at the
    tip, hub inertia on joint 1; θ2 relative to link 1; viscous joint friction only."""
    L1, L2 = p.link_lengths
    m1, m2, mp = p.rho_a * L1, p.rho_a * L2, p.payload_mass
    c2_coef = m2 * L1 * L2 / 2 + mp * L1 * L2
    a11 = p.hub_inertia + m1 * L1**2 / 3 + m2 * (L1**2 + L2**2 / 3) + mp * (L1**2 + L2**2)
    a22 = m2 * L2**2 / 3 + mp * L2**2

    def f(ti, x):
        th2, w1, w2 = x[1], x[2], x[3]
        c, s = math.cos(th2), math.sin(th2)
        M = np.array([[a11 + 2 * c2_coef * c, a22 + c2_coef * c], [a22 + c2_coef * c, a22]])
        h = np.array([-c2_coef * s * (2 * w1 * w2 + w2**2), c2_coef * s * w1**2])
        tau = tau_fn(ti) - p.viscous_friction * np.array([w1, w2])
        return np.concatenate([[w1, w2], np.linalg.solve(M, tau - h)])

    sol = solve_ivp(f, (t[0], t[-1]), np.zeros(4), t_eval=t, method="DOP853", rtol=1e-12, atol=1e-14)
    assert sol.success
    return sol.y[:2].T


def test_rigid_limit():
    p = ArmParams(youngs_modulus=200e9 * 1e3, coulomb_friction=0.0)
    t = np.linspace(0.0, 2.0, 201)

    def tau_fn(ti):
        return np.array([sin2_pulse(ti, 0.05), sin2_pulse(ti, -0.02)])

    tau = np.array([tau_fn(ti) for ti in t])
    r = simulate_open_loop(ArmModel(p, "paper"), t, tau, rtol=1e-10, atol=1e-13)
    assert r.ok
    rigid = rigid_two_link(p, t, tau_fn)
    scale = np.abs(rigid).max(axis=0)
    assert np.all(scale > 0.01)
    err = (np.abs(r.theta - rigid).max(axis=0)) / scale
    assert np.all(err < 2e-4), err
    # Sanity of the comparison: the nominal (flexible) arm differs far more.
    r_flex = simulate_open_loop(ArmModel(p.replace(youngs_modulus=200e9), "paper"), t, tau, rtol=1e-10, atol=1e-13)
    assert np.abs(r_flex.theta - rigid).max() > 10 * np.abs(r.theta - rigid).max()


# --------------------------------------------------------------------------------------
# errors, divergence, GIL


def test_bad_model_inputs():
    m = ArmModel(P0)
    with pytest.raises(ValueError, match=r"`q`.*\(3,\).*\(5,\)") as e:
        m.mass_matrix([0.0, 0.0, 0.0])
    assert isinstance(e.value, flexarm.ShapeError)
    with pytest.raises(flexarm.ShapeError, match="qd"):
        m.bias(np.zeros(5), np.zeros((5, 1)))
    with pytest.raises(flexarm.ShapeError, match="tau"):
        m.accel(np.zeros(5), np.zeros(5), [1.0, 2.0, 3.0])
    with pytest.raises(flexarm.ParameterError, match=r"q\[2\]"):
        m.energy([0, 0, float("nan"), 0, 0], np.zeros(5))
    with pytest.raises(TypeError, match="q"):
        m.tip_position("abc")
    with pytest.raises(ValueError, match="reduction"):
        ArmModel(P0, reduction="modal(0,1)")
    with pytest.raises(flexarm.ParameterError, match="link"):
        m.basis(0)


def test_bad_simulation_inputs():
    m = ArmModel(P0)
    t = np.linspace(0, 0.1, 11)
    with pytest.raises(ValueError, match="method"):
        simulate_open_loop(m, t, np.zeros((11, 2)), method="rk4")
    with pytest.raises(flexarm.ShapeError, match=r"tau.*\(11, 2\)"):
        simulate_open_loop(m, t, np.zeros((10, 2)))
    with pytest.raises(flexarm.ShapeError, match="tau"):
        simulate_open_loop(m, t, np.zeros(11))
    with pytest.raises(flexarm.ShapeError, match="q0"):
        simulate_open_loop(m, t, np.zeros((11, 2)), q0=np.zeros(4))
    with pytest.raises(flexarm.ParameterError, match="rtol"):
        simulate_open_loop(m, t, np.zeros((11, 2)), rtol=0.0)
    with pytest.raises(flexarm.ParameterError, match="t"):
        simulate_open_loop(m, t[::-1], np.zeros((11, 2)))
    full = ArmModel(ArmParams(**NO_FRICTION), "full")
    t5 = np.linspace(0, 5, 51)
    with pytest.raises(flexarm.UnsupportedError, match="radau5"):
        simulate_open_loop(full, t5, np.zeros((51, 2)))


def test_full_model_runs_with_radau5():
    full = ArmModel(ArmParams(**NO_FRICTION), "full")
    paper = ArmModel(ArmParams(**NO_FRICTION), "paper")
    t = np.linspace(0, 0.5, 51)
    tau = np.column_stack([sin2_pulse(t, 0.05, 0.5), np.zeros_like(t)])
    rf = simulate_open_loop(full, t, tau, method="radau5", rtol=1e-7, atol=1e-10)
    rp = simulate_open_loop(paper, t, tau, rtol=1e-9)
    assert rf.ok and rf.stats["jacobian_evals"] > 0 and rf.stats["factorizations"] > 0
    # Slow manoeuvre: the reductions agree on the joint angles (SPEC 4.3).
    assert np.abs(rf.theta - rp.theta).max() < 0.02 * np.abs(rp.theta).max()


def test_diverging_run_returns_partial_trajectory():
    m = ArmModel(ArmParams(**NO_FRICTION), "paper")
    t = np.linspace(0.0, 2.0, 201)
    r = simulate_open_loop(m, t, np.full((201, 2), 1e3), state_bound=1e4)
    assert r.status == "diverged" and not r.ok
    assert r.t_fail is not None and 0.0 < r.t_fail < 2.0
    k = r.t.size
    assert 10 <= k < 201 and r.t[-1] <= r.t_fail
    assert r.q.shape == (k, 5) and r.qd.shape == (k, 5) and r.tip.shape == (k, 2) and r.energy.shape == (k,)
    assert np.all(np.isfinite(r.q)) and np.abs(np.concatenate([r.q, r.qd], axis=1)).max() <= 1e4
    assert not r.within_envelope


def test_result_fields():
    m = ArmModel(P0.replace(coulomb_friction=0.0))
    t = np.linspace(0, 0.2, 21)
    r = simulate_open_loop(m, t, np.column_stack([sin2_pulse(t, 0.05, 0.2), np.zeros(21)]))
    assert isinstance(r, flexarm.OpenLoopResult)
    assert r.coordinate_names == ("theta1", "theta2", "q3", "v_e", "q5") and r.reduction == "paper"
    np.testing.assert_array_equal(r.theta, r.q[:, :2])
    np.testing.assert_array_equal(r.q_of("v_e"), r.q[:, 3])
    np.testing.assert_array_equal(r.qd_of("theta1"), r.qd[:, 0])
    with pytest.raises(KeyError, match="nope"):
        r.q_of("nope")
    assert set(r.stats) == {"steps", "rejected", "rhs_evals", "jacobian_evals", "factorizations"}
    assert r.stats["steps"] > 0 and r.stats["rhs_evals"] >= 6 * r.stats["steps"]
    assert set(r.validity) == {"peak_slope", "peak_deflection_ratio", "peak_rate_ratio", "within_envelope"}
    assert r.validity["peak_slope"].shape == (2,) and r.within_envelope
    for k in range(0, 21, 5):
        np.testing.assert_allclose(r.tip[k], m.tip_position(r.q[k]), rtol=1e-14)


def test_gil_is_released_during_a_run():
    """Another Python thread keeps running throughout a run: the largest gap between its
    clock stamps inside the run's window is a small fraction of the window. (With the GIL
    held it could not run at all between entering and leaving the call, so its largest
    gap would cover nearly the whole window, however fast the machine.)"""
    m = ArmModel(ArmParams(**NO_FRICTION), "paper")
    t = np.linspace(0.0, 40.0, 4001)
    tau = np.column_stack([sin2_pulse(t, 0.05), np.zeros_like(t)])
    window = {}
    done = threading.Event()

    def run():
        window["start"] = time.perf_counter()
        window["r"] = simulate_open_loop(m, t, tau, q0=[0, 0, 1e-3, 1e-3, 1e-3], rtol=1e-10, atol=1e-13)
        window["end"] = time.perf_counter()
        done.set()

    th = threading.Thread(target=run)
    stamps = []
    th.start()
    while not done.is_set():
        stamps.append(time.perf_counter())
        time.sleep(0.0005)
    th.join()
    assert window["r"].ok
    a, b = window["start"], window["end"]
    inside = np.array([a] + [s for s in stamps if a < s < b] + [b])
    assert np.diff(inside).max() < 0.25 * (b - a), (np.diff(inside).max(), b - a)


def test_demo_runs_and_writes_png(tmp_path, capsys):
    from flexarm import demo

    assert demo.main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "status ok" in out and "344" in out and "245" in out
    png = tmp_path / "open_loop_demo.png"
    assert png.stat().st_size > 20_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
