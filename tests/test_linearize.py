"""flexarm.linearize: the rest-state linearisation (A, B, C, D) of the arm against the
core's own modal analysis, finite differences of the nonlinear dynamics, Rayleigh
damping, the static (DC) relations and python-control."""

import math

import numpy as np
import pytest

import flexarm
from flexarm import ArmModel, ArmParams, linearize
from flexarm import scenarios as sc
from flexarm.model.linearization import friction_slope, signal_names

REDUCTIONS = ["paper", "modal(2,2)"]
L1 = L2 = 0.5


def _split_eigs(A, zero_tol=1e-6):
    """(eigenvalues with |λ| > zero_tol·max|λ| sorted by imaginary part, count of ~zero ones)."""
    ev = np.linalg.eigvals(A)
    scale = np.abs(ev).max()
    small = np.abs(ev) <= zero_tol * scale
    return ev[~small], int(small.sum())


@pytest.mark.parametrize("reduction", REDUCTIONS)
def test_undamped_eigenvalues_are_the_free_frequencies(reduction):
    """friction=False, no damping: eig(A) = ±jω_i (ω = linear_frequencies(joints_locked=False))
    plus the two rigid-body double zeros (θ1, θ2)."""
    m = ArmModel(ArmParams(), reduction)
    A, B, C, D = linearize(m, friction=False)
    n = m.ndof
    assert A.shape == (2 * n, 2 * n) and B.shape == (2 * n, 2) and C.shape == (4, 2 * n) and D.shape == (4, 2)
    ev, nzero = _split_eigs(A)
    assert nzero == 4
    w = np.asarray(m.linear_frequencies(joints_locked=False))
    assert len(w) == n - 2
    assert np.max(np.abs(ev.real)) < 1e-9 * w.max()
    np.testing.assert_allclose(np.sort(ev.imag[ev.imag > 0]), w, rtol=1e-9)
    np.testing.assert_allclose(np.sort(-ev.imag[ev.imag < 0]), w, rtol=1e-9)
    # the joint-angle columns of A are exactly zero (K has no joint columns, M is constant)
    assert np.all(A[:, :2] == 0.0)


@pytest.mark.parametrize("reduction", REDUCTIONS)
def test_stiffness_proportional_rayleigh_damping(reduction):
    """C = βK (Rayleigh with α = 0): each mode gets λ = −βω²/2 ± jω·sqrt(1 − (βω/2)²).

    Only the β part is checked: the core's α term is α·(beam mass of each link), not
    α·M(q) of the coupled arm (hub, payload and link-2 inertia are not in it), so the
    coupled modes are not mass-proportionally damped by −α/2."""
    beta = 1e-4
    m0 = ArmModel(ArmParams(), reduction)
    m = ArmModel(ArmParams(rayleigh_damping=(0.0, beta)), reduction)
    np.testing.assert_allclose(m.damping(), beta * m.stiffness(), rtol=1e-12, atol=1e-12)
    A, *_ = linearize(m, friction=False)
    ev, nzero = _split_eigs(A)
    assert nzero == 4  # rigid modes stay undamped (C has no joint rows)
    w = np.asarray(m0.linear_frequencies(joints_locked=False))
    upper = ev[ev.imag > 0]
    upper = upper[np.argsort(upper.imag)]
    np.testing.assert_allclose(upper.real, -beta * w**2 / 2, rtol=1e-8)
    np.testing.assert_allclose(upper.imag, w * np.sqrt(1 - (beta * w / 2) ** 2), rtol=1e-9)


@pytest.mark.parametrize("at", [(0.0, 0.0), (math.pi / 2, -math.pi / 2), (0.3, 1.1)])
def test_matches_finite_differences_of_the_nonlinear_dynamics(at):
    """A, B equal central differences of model.accel (friction, C_f = 0.07 with ε = 1e-6,
    and Rayleigh damping on) about (q*, 0, τ = 0)."""
    m = ArmModel(ArmParams(rayleigh_damping=(0.5, 2e-5)), "paper")
    n = m.ndof
    A, B, C, D = linearize(m, at)
    q = np.zeros(n)
    q[:2] = at
    z = np.zeros(n)
    assert np.abs(m.accel(q, z, [0.0, 0.0])).max() < 1e-12  # an equilibrium
    fd = np.zeros((n, 2 * n))
    for j in range(n):
        h = 1e-6
        e = np.zeros(n)
        e[j] = h
        fd[:, j] = (np.asarray(m.accel(q + e, z, [0, 0])) - np.asarray(m.accel(q - e, z, [0, 0]))) / (2 * h)
        hv = 1e-10 if j < 2 else 1e-6  # joint rates: well inside the smooth sign's width ε = 1e-6
        e = np.zeros(n)
        e[j] = hv
        fd[:, n + j] = (np.asarray(m.accel(q, e, [0, 0])) - np.asarray(m.accel(q, -e, [0, 0]))) / (2 * hv)
    for j in range(2 * n):
        np.testing.assert_allclose(A[n:, j], fd[:, j], rtol=1e-5, atol=1e-7 * max(1.0, np.abs(fd[:, j]).max()))
    for j in range(2):
        u = np.zeros(2)
        u[j] = 1e-3
        col = (np.asarray(m.accel(q, z, u)) - np.asarray(m.accel(q, z, -u))) / 2e-3
        np.testing.assert_allclose(B[n:, j], col, rtol=1e-9, atol=1e-12 * np.abs(col).max())
    assert np.all(B[:n] == 0.0)
    # the friction slope is the documented one
    p = m.params
    assert friction_slope(p) == pytest.approx(p.viscous_friction + p.coulomb_friction * 2 / (math.pi * p.friction_epsilon))
    assert friction_slope(p) == pytest.approx(44563.0, rel=1e-4)


@pytest.mark.parametrize("at", [(0.0, 0.0), (math.pi / 2, -math.pi / 2), (0.3, 1.1)])
def test_output_rows(at):
    """C selects θ and linearises the tip: its joint columns are the rigid two-link
    Jacobian (flexible part zero); D = 0; no output depends on the rates."""
    m = ArmModel(ArmParams(), "paper")
    n = m.ndof
    _, _, C, D = linearize(m, at)
    assert np.all(D == 0.0) and np.all(C[:, n:] == 0.0)
    np.testing.assert_array_equal(C[:2, :2], np.eye(2))
    t1, t12 = at[0], at[0] + at[1]
    J = np.array([[-L1 * math.sin(t1) - L2 * math.sin(t12), -L2 * math.sin(t12)],
                  [L1 * math.cos(t1) + L2 * math.cos(t12), L2 * math.cos(t12)]])
    np.testing.assert_allclose(C[2:, :2], J, atol=1e-9)


def test_tip_rows_of_the_flexible_coordinates():
    """At q = 0: tip_y = u_e + L2·v_e + w2(L2), tip_x unchanged, with u_e, v_e, w2(L2) the
    end rows of the link bases (SPEC 1.3 small-deflection kinematics)."""
    m = ArmModel(ArmParams(), "paper")
    _, _, C, _ = linearize(m)
    T1, T2 = np.asarray(m.basis(1)), np.asarray(m.basis(2))
    r1, r2 = T1.shape[1], T2.shape[1]
    expect_y = np.concatenate([T1[-2] + L2 * T1[-1], T2[-2]])
    np.testing.assert_allclose(C[3, 2 : 2 + r1 + r2], expect_y, atol=1e-9)
    np.testing.assert_allclose(C[2, 2 : 2 + r1 + r2], 0.0, atol=1e-9)


@pytest.mark.parametrize("coulomb", [0.0, 0.07])
def test_dc_rate_gain_is_the_inverse_friction_slope(coulomb):
    """Constant torque u: the rigid coordinates drift at θ̇ = u / f'(0) with no static
    deflection (K q_f = 0, the inertia terms vanish at constant rate). Solved on the
    state without the θ integrators, where A is nonsingular."""
    m = ArmModel(ArmParams(coulomb_friction=coulomb), "paper")
    n = m.ndof
    A, B, *_ = linearize(m)
    keep = np.r_[2:2 * n]
    u = np.array([0.3, -0.2])
    zs = np.linalg.solve(A[np.ix_(keep, keep)], -B[keep] @ u)
    qf, rates = zs[: n - 2], zs[n - 2 :]
    f0 = friction_slope(m.params)
    np.testing.assert_allclose(rates[:2], u / f0, rtol=1e-6)
    assert np.abs(rates[2:]).max() < 1e-9 * np.abs(u / f0).max()
    assert np.abs(qf).max() < 1e-9 * np.abs(u / f0).max()


def test_dc_gain_of_a_joint_pd_loop():
    """u = Kp(θ* − θ) − Kd θ̇ around the plant: DC gain from θ* to y is C's joint columns
    ([I; rigid tip Jacobian]) — the B/C consistency of the linear model."""
    m = ArmModel(ArmParams(), "paper")
    A, B, C, D = linearize(m, friction=False)
    n = m.ndof
    Kp, Kd = 20.0, 2.0
    S = np.zeros((2, 2 * n))
    S[:, :2] = np.eye(2)
    R = np.zeros((2, 2 * n))
    R[:, n : n + 2] = np.eye(2)
    Acl = A - B @ (Kp * S + Kd * R)
    assert np.linalg.eigvals(Acl).real.max() < 0  # the PD loop damps every mode a little
    G = -C @ np.linalg.solve(Acl, B * Kp)
    np.testing.assert_allclose(G, C[:, :2], rtol=1e-8, atol=1e-10)


def test_scenario_input_and_errors():
    s = sc.nonadaptive()
    lin = linearize(s)
    m = ArmModel(ArmParams(**{k: v for k, v in s.plant.to_dict().items() if k != "reduction"}), s.plant.reduction)
    ref = linearize(m, s.reference.target)
    for a, b in zip(lin, ref):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(linearize("adaptive-case1"), linearize(sc.adaptive_case1())):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(TypeError, match="closed"):
        linearize(s, closed=True)  # not a parameter: closed-loop linearisation is not provided
    with pytest.raises(flexarm.ParameterError, match="at"):
        linearize(m, at=[0.0, 0.0, 0.0])
    with pytest.raises(flexarm.ParameterError, match="flexible"):
        linearize(m, at=[0.0, 0.0, 0.01, 0.0, 0.0])
    with pytest.raises(TypeError, match="model_or_scenario"):
        linearize(42)
    states, inputs, outputs = signal_names(m)
    assert states[:2] == ["theta1", "theta2"] and states[n_ := m.ndof] == "theta1_dot" and len(states) == 2 * n_
    assert inputs == ["tau1", "tau2"] and outputs == ["theta1", "theta2", "tip_x", "tip_y"]


@pytest.mark.parametrize("reduction", REDUCTIONS)
def test_to_control_has_the_same_poles(reduction):
    control = pytest.importorskip("control")
    m = ArmModel(ArmParams(rayleigh_damping=(0.0, 1e-4)), reduction)
    lin = linearize(m, friction=False)
    sys = flexarm.to_control(*lin, names=signal_names(m))
    assert isinstance(sys, control.StateSpace)
    poles = sys.poles() if hasattr(sys, "poles") else sys.pole()
    ev = np.linalg.eigvals(lin.A)
    def key(z):
        return (round(z.imag, 6), round(z.real, 6))

    np.testing.assert_allclose(sorted(poles, key=key), sorted(ev, key=key), rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(sys.A, lin.A)
    assert list(sys.output_labels) == ["theta1", "theta2", "tip_x", "tip_y"]
