"""The geometrically exact plant from Python (issue 13): construction, its link to the
small-deflection `full` model, open-loop runs and errors."""

import numpy as np
import pytest

import flexarm as fa


def test_degree_two_has_the_linearisation_of_the_full_model():
    # C0 quadratic tangent angles span exactly the cubic Hermite deflections.
    p = fa.ArmParams(elements=(4, 4))
    ex = fa.ExactArmModel(p, degree=2)
    full = fa.ArmModel(p, reduction="full")
    assert ex.ndof == full.ndof == 18
    np.testing.assert_allclose(ex.linear_frequencies(False), full.linear_frequencies(False), rtol=1e-9)
    assert ex.coordinate_names[:3] == ["theta1", "theta2", "phi1_1"]


def test_spinning_straight_arm_keeps_its_kinetic_energy():
    # Released straight and spinning at ω with θ2 = 0, no friction: the energy is the
    # rigid ½ω²(I0 + ρA(L1 + L2)³/3 + m_P(L1 + L2)²) and stays constant.
    p = fa.ArmParams(elements=(1, 1), viscous_friction=0.0, coulomb_friction=0.0)
    m = fa.ExactArmModel(p, degree=3)
    omega, length = 2.0, sum(p.link_lengths)
    qd0 = np.zeros(m.ndof)
    qd0[0] = omega
    t = np.linspace(0.0, 0.5, 51)
    r = fa.simulate_open_loop(m, t, np.zeros((t.size, 2)), qd0=qd0, rtol=1e-11, atol=1e-13)
    e_rigid = 0.5 * omega**2 * (p.hub_inertia + p.rho_a * length**3 / 3 + p.payload_mass * length**2)
    assert r.status == "ok" and r.reduction == "exact(p=3,g=7)"
    assert abs(r.energy[0] - e_rigid) < 1e-12 * e_rigid
    assert np.max(np.abs(r.energy - e_rigid)) < 1e-9 * e_rigid
    # The centrifugal load bends nothing (a straight spinning arm is an equilibrium
    # shape up to the hub's angular acceleration, which is zero here): tip on the circle.
    np.testing.assert_allclose(np.hypot(r.tip[:, 0], r.tip[:, 1]), length, rtol=1e-9)


def test_deflection_gives_the_arm_shape():
    m = fa.ExactArmModel(fa.ArmParams(elements=(2, 2)), degree=2)
    q = np.zeros(m.ndof)
    q[1] = np.pi / 2
    d = m.deflection(q)
    np.testing.assert_allclose(d["nodes"][[0, 2, 4]], [[0, 0], [0.5, 0], [0.5, 0.5]], atol=1e-15)
    np.testing.assert_allclose(d["max_slope"], 0.0)


def test_bad_arguments_are_named():
    with pytest.raises(fa.ParameterError, match="degree"):
        fa.ExactArmModel(degree=0)
    with pytest.raises(fa.ParameterError, match="gauss"):
        fa.ExactArmModel(degree=4, gauss=3)
    with pytest.raises(TypeError, match="ExactArmModel"):
        fa.simulate_open_loop("model", np.linspace(0, 1, 3), np.zeros((3, 2)))
    m = fa.ExactArmModel(fa.ArmParams(elements=(1, 1)))
    with pytest.raises(fa.ShapeError, match="q0"):
        fa.simulate_open_loop(m, np.linspace(0, 1, 3), np.zeros((3, 2)), q0=np.zeros(3))
