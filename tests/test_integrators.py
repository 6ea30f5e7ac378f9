"""The open-loop ``interp=`` and ``method=`` surface (integrators and inputs in Rust)."""

import numpy as np
import pytest

import flexarm as fa
from flexarm.errors import ParameterError

PAPER = fa.ArmModel(fa.ArmParams(coulomb_friction=0.0), reduction="paper")


def _theta(t, tau, interp):
    r = fa.simulate_open_loop(PAPER, t, tau, interp=interp, rtol=1e-10, atol=1e-12)
    assert r.status == "ok"
    return r.t, r.theta


def _agree_on_common_times(interp, f):
    """Runs the same input sampled on a coarse and on a fine grid (coarse ⊂ fine)."""
    coarse = np.linspace(0.0, 1.0, 11)
    fine = np.linspace(0.0, 1.0, 41)
    ta, tha = _theta(coarse, f(coarse), interp)
    tb, thb = _theta(fine, f(fine), interp)
    return np.max(np.abs(tha - thb[::4]))


def test_cubic_interpolant_is_exact_for_a_cubic_input():
    def f(t):
        return np.column_stack([0.05 * t - 0.08 * t**3, 0.02 * t**2])

    # Both grids carry the same cubic exactly: only integrator error remains.
    assert _agree_on_common_times("cubic", f) < 1e-8
    # Linear interpolation of the same samples is a different input on each grid.
    assert _agree_on_common_times("linear", f) > 1e-6


def test_hold_reproduces_a_piecewise_constant_input_with_breakpoints():
    def f(t):
        return np.column_stack([np.where(t < 0.5 - 1e-12, 0.05, -0.02), np.where(t < 0.3 - 1e-12, 0.0, 0.01)])

    assert _agree_on_common_times("previous", f) < 1e-8
    assert _agree_on_common_times("linear", f) > 1e-6


def test_explicit_dopri5_on_the_stiff_full_model_stops_with_status_stiff():
    full = fa.ArmModel(fa.ArmParams(coulomb_friction=0.0), reduction="full")
    t = np.linspace(0.0, 0.2, 21)
    tau = np.column_stack([0.3 * np.sin(2 * np.pi * t), 0.1 * np.sin(3 * np.pi * t)])
    r = fa.simulate_open_loop(full, t, tau, method="dopri5", rtol=1e-6, atol=1e-9)
    assert r.status == "stiff" and r.t_fail < 0.2
    assert "method='auto'" in r.message
    # Stability alone would need ω_max·0.2 s/3.3 ≈ 5.3e3 steps; the run stopped well before.
    w_max = full.linear_frequencies(joints_locked=False)[-1]
    assert r.stats["steps"] < 0.7 * w_max * 0.2 / 3.3
    a = fa.simulate_open_loop(full, t, tau, rtol=1e-6, atol=1e-9)  # method="auto"
    assert a.status == "ok" and a.message is None
    assert a.stats["stiff_switches"] == 1 and 0.0 < a.stats["switch_time"] < r.t_fail + 1e-12
    # Up to the stop, both runs are the same explicit steps.
    k = len(r.t)
    np.testing.assert_array_equal(r.q, a.q[:k])


@pytest.mark.parametrize("kw, field", [({"interp": "nearest"}, "interp"), ({"method": "rk45"}, "method")])
def test_bad_names_raise_parameter_error_naming_the_argument(kw, field):
    t = np.linspace(0.0, 0.1, 3)
    with pytest.raises(ParameterError, match=field):
        fa.simulate_open_loop(PAPER, t, np.zeros((3, 2)), **kw)
