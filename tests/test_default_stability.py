"""Every controller kind's default controller on the default scenario, and every paper
factory, checked against a bound derived independently of the simulation (the exact
error dynamics, the linear loop's poles and frequency response, the friction band)."""

import numpy as np
import pytest

import flexarm
from flexarm import scenarios as sc


def _nominal_loop(c):
    """Per-joint adaptive loop under exact feedback linearisation, internal model off:
    m ë = −Kc1 ê − Kc2 ė̂ + w, with the high-gain observer ê = (a s + b)/(s² + a s + b) e,
    ė̂ = b s/(s² + a s + b) e (a = g c1, b = g² c0, m = 1 + ka). Returns the closed-loop
    polynomial and the transfer function w → e."""
    o = c.observer
    a, b, m = o.g * o.c1, o.g**2 * o.c0, 1.0 + c.ka
    obs = np.array([1.0, a, b])
    den = np.polyadd(m * np.polymul([1.0, 0.0, 0.0], obs), [c.kc1 * a + c.kc2 * b, c.kc1 * b])
    return den, lambda s: np.polyval(obs, s) / np.polyval(den, s)


def _final_error(r):
    return np.abs(r.error[-1])


def test_default_nonadaptive_converges_at_the_exact_model_rate():
    """Constant nominal payload: the controller's model is the plant, so the joint error
    obeys (1 + ka) ë + Kd ė + Kp e = 0 exactly, decaying as exp(−Kd t / (2 (1 + ka)))
    = exp(−15 t): after 10 s nothing of the π/2 step is left beyond the integrator's
    tolerance."""
    s = sc.Scenario()
    r = flexarm.simulate(s)
    c = s.controller
    assert r.status == "ok" and c.kind == "nonadaptive"
    rate = c.kd / (2 * (1 + c.ka))
    assert np.pi / 2 * np.exp(-rate * s.t_end) < 1e-60
    assert _final_error(r).max() < 1e-6


def test_default_adaptive_converges_at_its_slowest_linear_mode():
    """No disturbance: the error decays like the slowest mode of the nominal loop (Routh-
    stable with the default 50/10) or of F (poles −1 … −4), whichever is slower; the
    final error stays below e(0) times that decay over t_end."""
    s = sc.Scenario(controller=sc.Controller(kind="adaptive"))
    r = flexarm.simulate(s)
    assert r.status == "ok"
    den, _ = _nominal_loop(s.controller)
    slowest = max(np.roots(den).real.max(), max(s.controller.internal_model.f_poles))
    assert slowest < 0
    bound = np.pi / 2 * np.exp(slowest * s.t_end)
    assert _final_error(r).max() < bound


def test_default_pd_settles_inside_the_coulomb_friction_band():
    """The PD has no friction compensation: at rest the joint torque Kp' |e| must be held
    by friction, at most C_f, so the error settles inside C_f / Kp' (3.5 mrad).
    The uncompensated smooth sign (ε = 1e-6 rad/s: ∂f/∂θ̇ = 2 C_f/(π ε) ≈ 4.5e4 N m s)
    makes this loop stiff, so it runs with radau5 (dopri5 spends its 2e6-step budget
    before 2 s)."""
    s = sc.Scenario(controller=sc.Controller(kind="pd"), method="radau5", rtol=1e-6, atol=1e-9)
    r = flexarm.simulate(s)
    assert r.status == "ok"
    band = s.plant.coulomb_friction / s.controller.pd_kp
    assert _final_error(r).max() < band
    assert np.abs(r.qd[-1, :2]).max() < 1e-2  # at rest, not passing through the band


def test_default_none_keeps_the_arm_at_its_equilibrium():
    """Zero torque from the zero state with no disturbance: the zero state is an
    equilibrium of the arm (no gravity in the plane), so nothing moves."""
    r = flexarm.simulate(sc.Scenario(controller=sc.Controller(kind="none")))
    assert r.status == "ok"
    assert np.abs(r.q).max() == 0.0 and np.abs(r.energy).max() == 0.0


def test_default_statespace_is_the_empty_controller():
    """The default state-space section has no states, inputs or outputs: zero torque,
    the same run as "none" bit for bit (the arm stays at its equilibrium)."""
    r = flexarm.simulate(sc.Scenario(controller=sc.Controller(kind="statespace")))
    none = flexarm.simulate(sc.Scenario(controller=sc.Controller(kind="none")))
    assert r.status == "ok" and r.controller == "statespace"
    np.testing.assert_array_equal(r.q, none.q)
    assert np.abs(r.q).max() == 0.0 and np.abs(r.tau).max() == 0.0


@pytest.mark.parametrize("factory", [sc.nonadaptive, sc.nonadaptive_smooth])
def test_nonadaptive_factories_follow_the_exact_dynamics_until_the_payload_changes(factory):
    """Before the first payload switch (1 s) the plant carries the model's 0.2 kg, so the
    error is the exact solution of 2ë + 60ė + 800e = 0 from e(0) = −θd, ė(0) = 0 (step)
    or zero (quintic from rest). After the switch to 1.2 kg the paper's single
    controller is not robust (see the README's findings), so no bound is claimed there."""
    s = factory()
    r = flexarm.simulate(s)
    assert r.status == "ok"
    c = s.controller
    m = r.t < s.payload.times[0]
    t = r.t[m]
    if s.reference.kind == "step":
        sigma = c.kd / (2 * (1 + c.ka))
        w = np.sqrt(c.kp / (1 + c.ka) - sigma**2)
        shape = np.exp(-sigma * t) * (np.cos(w * t) + sigma / w * np.sin(w * t))
        want = -np.asarray(s.reference.target)[None, :] * shape[:, None]
    else:
        want = np.zeros((t.size, 2))
    assert np.abs(r.error[m] - want).max() < 1e-6


@pytest.mark.parametrize("factory", [sc.adaptive_case1, sc.large_exosystem])
def test_adaptive_factories_match_the_linear_loop_response(factory):
    """The exosystem is a sinusoid of amplitude |w0| at σ entering as joint acceleration.
    With the internal model's K = 0.001 (no adaptation to speak of) the steady error is
    |w0| |G(jσ)| of the nominal loop: σ = 2 rad/s lies far below the arm's flexible
    modes, so the rigid-joint loop model holds to 2 %."""
    s = factory().replace(t_end=20.0)
    r = flexarm.simulate(s)
    assert r.status == "ok"
    _, g = _nominal_loop(s.controller)
    amp = np.hypot(*s.disturbance.w0) * abs(g(1j * s.disturbance.sigma_values[-1]))
    peak = np.abs(r.error[r.t >= r.t[-1] - 2.0]).max(axis=0)
    np.testing.assert_allclose(peak, amp, rtol=0.02)


def test_adaptive_case2_reaches_a_periodic_steady_state():
    """At σ = 40 rad/s the link flexibility adds to the rigid-joint prediction, so the
    criterion is the one that defines stability under a sinusoidal input: the response
    does not grow (the peak of the last 2 s is not above that of the 2 s before, 9 s
    after the switch at 7 s), and it has the size the linear loop predicts (within a
    factor 2)."""
    s = sc.adaptive_case2().replace(t_end=20.0)
    r = flexarm.simulate(s)
    assert r.status == "ok"
    peaks = [np.abs(r.error[(r.t >= a) & (r.t < a + 2.0)]).max(axis=0) for a in (16.0, 18.0)]
    assert np.all(peaks[1] <= peaks[0])
    _, g = _nominal_loop(s.controller)
    amp = np.hypot(*s.disturbance.w0) * abs(g(40j))
    assert np.all(peaks[1] > amp / 2) and np.all(peaks[1] < 2 * amp)
