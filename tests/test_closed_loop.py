"""The closed loop through the Python API (SPEC 2-4, 6): the exact-model error
dynamics, the time events (payload, σ, adaptation), the PD baseline, divergence as a
status, scenario validation, batches, persistence and the paper's scenarios."""

import math

import numpy as np
import pytest

import flexarm
from flexarm import scenarios as sc
from flexarm.run import result as closed_loop

KP, KD, KA = 800.0, 60.0, 1.0


def _exact(s):
    """Plant payload constant at the nominal 0.2 kg: the controller's own model
    (controller.model = None → plant structure, nominal payload) equals the plant."""
    return s.replace(payload=sc.PayloadSchedule.constant())


@pytest.fixture(scope="module")
def step_exact():
    return flexarm.simulate(_exact(sc.nonadaptive()).replace(t_end=1.0))


@pytest.fixture(scope="module")
def case1():
    return flexarm.simulate(sc.adaptive_case1())


# ------------------------------------------------------------------ exact model


def test_exact_model_error_dynamics_at_every_sample(step_exact):
    """(1 + ka) θ̈ = −Kp e − Kd ė exactly (C_f = 0.07 compensated by the same model)."""
    r = step_exact
    assert r.ok and r.scenario.plant.coulomb_friction == 0.07
    rhs = -KP * r.error - KD * r.qd[:, :2]
    lhs = (1.0 + KA) * r.theta_ddot
    scale = np.abs(rhs).max()
    assert scale > 1e3
    assert np.abs(lhs - rhs).max() < 1e-9 * scale
    # the algebraic θ̈ loop at t = 0: θ̈ = Kp θd / (1 + ka)
    np.testing.assert_allclose(r.theta_ddot[0], KP * np.array(r.scenario.reference.target) / 2, rtol=1e-12)


def test_exact_model_step_follows_the_analytic_solution(step_exact):
    """ë + 30ė + 400e = 0, e(0) = −θd, ė(0) = 0: e = e0·exp(−15t)(cos ωt + 15/ω sin ωt)."""
    r = step_exact
    a, w = KD / (1 + KA) / 2, math.sqrt(KP / (1 + KA) - (KD / (1 + KA) / 2) ** 2)
    assert (a, w) == (15.0, math.sqrt(175.0))
    e0 = -np.array(r.scenario.reference.target)
    env = np.exp(-a * r.t) * (np.cos(w * r.t) + a / w * np.sin(w * r.t))
    assert np.abs(r.error - np.outer(env, e0)).max() < 1e-7


def test_validity_envelope_step_versus_quintic(step_exact):
    """The literal step leaves the small-deflection envelope (SPEC 1.7); the quintic does
    not, and with the exact model it tracks with e ≡ 0."""
    assert step_exact.within_envelope is False
    assert np.max(step_exact.validity["peak_slope"]) > 0.1
    smooth = flexarm.simulate(_exact(sc.nonadaptive_smooth()).replace(t_end=2.0))
    assert smooth.ok and smooth.within_envelope is True
    assert np.abs(smooth.error).max() < 1e-8


# ------------------------------------------------------------------ events


def test_payload_schedule_is_right_continuous():
    r = flexarm.simulate(sc.nonadaptive().replace(t_end=2.5))
    assert r.ok
    t, p = r.t, r.payload
    assert np.all(p[t < 1.0] == 0.2)
    assert np.all(p[(t >= 1.0) & (t < 2.0)] == 1.2)
    assert np.all(p[t >= 2.0] == 0.5)
    i1, i2 = np.flatnonzero(t == 1.0)[0], np.flatnonzero(t == 2.0)[0]
    assert p[i1] == 1.2 and p[i1 - 1] == 0.2 and p[i2] == 0.5
    # q and q̇ are continuous through the switch (no jump larger than one step's motion)
    dq = np.abs(np.diff(r.qd, axis=0))
    assert dq[i1 - 1].max() < 10 * np.median(dq[i1 - 20 : i1 - 1], axis=0).max() + 1e-6


def test_sigma_and_adaptation_events(case1):
    r = case1
    assert r.ok
    assert np.all(r.sigma[r.t < 7.0] == 1.0) and np.all(r.sigma[r.t >= 7.0] == 2.0)
    assert r.sigma[np.flatnonzero(r.t == 7.0)[0]] == 2.0
    for j in (1, 2):
        for i in (1, 2, 3, 4):
            psi = r.state_of(f"psi{j}_{i}")
            assert np.all(psi[r.t <= 4.0] == psi[0])
            assert np.ptp(psi[r.t > 4.0]) > 0.0
    psi11 = r.state_of("psi1_1")
    assert psi11[-1] != psi11[0]
    # Ψ̂(0) = last row of Φ(σ0 = 1) minus last row of F (poles −1..−4): (−76, 50, −66, 10)
    np.testing.assert_allclose([r.state_of(f"psi1_{i}")[0] for i in range(1, 5)], [-76, 50, -66, 10], atol=1e-12)
    np.testing.assert_allclose(r.adapted_frequency[0], [1.0, 10.0, 1.0, 10.0], atol=1e-8)


# ------------------------------------------------------------------ baseline, divergence


def test_pd_baseline_reaches_the_set_point():
    s = _exact(sc.nonadaptive()).with_values({"controller.kind": "pd", "plant.coulomb_friction": 0.0})
    r = flexarm.simulate(s)
    assert r.ok and r.controller == "pd" and r.controller_state.shape[1] == 0
    assert r.adapted_frequency is None
    assert np.abs(r.error[-1]).max() < 2e-3


def test_diverging_configuration_is_a_status_not_an_exception():
    """Adaptive loop with the non-adaptive gains 800/60 is unstable with the g = 10 observer."""
    s = sc.adaptive_case1().with_values({"controller.kc1": 800.0, "controller.kc2": 60.0})
    r = flexarm.simulate(s)
    n_grid = int(round(s.t_end / s.dt_out)) + 1
    # Routh-unstable: the state grows past state_bound (not a step-size or budget stop).
    assert r.status == "diverged"
    assert not r.ok
    assert len(r.t) < n_grid and r.t_fail is not None and r.t_fail < s.t_end
    assert r.q.shape[0] == len(r.t) == r.tau.shape[0]
    assert np.all(np.isfinite(r.q))


# ------------------------------------------------------------------ validation


def _bad(path, value):
    s = sc.nonadaptive().replace(t_end=0.01)
    if path.startswith("disturbance."):
        s = s.with_values({"disturbance.kind": "exosystem"})
    return s.with_values({path: value})


@pytest.mark.parametrize(
    "path,value,field",
    [
        ("plant.density", -7800.0, "density"),
        ("controller.kind", "foo", "controller.kind"),
        ("reference.kind", "ramp", "reference.kind"),
        ("disturbance.entry", "sideways", "disturbance.entry"),
        ("dt_out", 0.0, "dt_out"),
        ("method", "rk4", "method"),
        ("payload.masses", [0.2, -1.0, 0.5], "payload.masses"),
    ],
)
def test_bad_values_raise_parameter_error_naming_the_field(path, value, field):
    with pytest.raises(flexarm.ParameterError, match=field.replace(".", r"\.")) as ei:
        flexarm.simulate(_bad(path, value))
    assert isinstance(ei.value, ValueError)


def test_wrong_length_q0_raises_shape_error():
    """A wrong-length q0 is a ShapeError (a ValueError and a FlexarmError), naming q0."""
    with pytest.raises(flexarm.ShapeError, match="q0") as ei:
        flexarm.simulate(sc.nonadaptive().replace(t_end=0.01, q0=[0.0, 0.0, 0.0]))
    assert isinstance(ei.value, ValueError) and isinstance(ei.value, flexarm.FlexarmError)


def test_bad_disturbance_entry_is_rejected_without_exosystem():
    with pytest.raises(flexarm.ParameterError, match="disturbance.entry"):
        flexarm.simulate(sc.nonadaptive().replace(t_end=0.01).with_values({"disturbance.entry": "sideways"}))


@pytest.mark.parametrize(
    "path,value",
    [("plant.density", "heavy"), ("t_end", "x"), ("controller.kc1", [1.0, 2.0]), ("controller.observer.g", "ten")],
)
def test_wrong_types_raise_type_error(path, value):
    s = sc.adaptive_case1().replace(t_end=0.01).with_values({path: value})
    with pytest.raises(TypeError, match=path.split(".")[-1]):
        flexarm.simulate(s)


# ------------------------------------------------------------------ batches, persistence


def test_simulate_many_is_ordered_and_bit_identical():
    base = sc.nonadaptive_smooth().replace(t_end=1.0)
    ss = [base.with_values({"plant.payload_mass": m, "payload": sc.PayloadSchedule.constant()}) for m in (0.1, 0.5, 1.0)]
    many = flexarm.simulate_many(ss)
    serial = [flexarm.simulate(s) for s in ss]
    assert [r.payload[0] for r in many] == [0.1, 0.5, 1.0]
    for a, b in zip(many, serial):
        assert a.scenario == b.scenario and a.status == b.status == "ok"
        for key in ("t", "q", "qd", "tau", "theta_ddot", "energy", "tip"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
        assert a.stats == b.stats
    one, two = flexarm.simulate_many(ss, threads=1), flexarm.simulate_many(ss, threads=2)
    for a, b in zip(one, two):
        for key in ("q", "qd", "tau", "controller_state"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    assert flexarm.simulate_many([]) == []


def test_derived_outputs_are_computed_on_first_access():
    """Tip, energy and adapted frequencies come from the recorded states when read
    (issue 11): the same values as the run's plant gives sample by sample, kept once
    computed, and computed before pickling (a Dask worker's result)."""
    import pickle

    s = _exact(sc.adaptive_case1()).replace(t_end=0.3)
    r = flexarm.simulate(s)
    assert isinstance(r.__dict__["_energy"], closed_loop._Deferred)
    model = flexarm.ArmModel(flexarm.ArmParams(**{k: v for k, v in s.to_dict()["plant"].items()
                                                  if k in flexarm.ArmParams().to_dict()}), "paper")
    for i in (0, 150, 300):
        assert r.energy[i] == model.energy(r.q[i], r.qd[i])
        np.testing.assert_array_equal(r.tip[i], model.tip_position(r.q[i]))
    assert r.energy is r.energy and r.adapted_frequency.shape == (len(r.t), 4)
    np.testing.assert_allclose(r.adapted_frequency[0], [1.0, 10.0, 1.0, 10.0], rtol=1e-9)  # Φ(σ0 = 1) at the start
    back = pickle.loads(pickle.dumps(flexarm.simulate(s)))
    assert not isinstance(back.__dict__["_tip"], closed_loop._Deferred) and back == r
    derived = flexarm._core.simulate_scenario(s.to_dict())["derived"]
    with pytest.raises(flexarm.ShapeError, match="payload"):
        derived.energy(r.q, r.qd, r.payload[:-1])
    with pytest.raises(flexarm.ShapeError, match="q"):
        derived.tip(r.q.T)


def test_loop_outputs_are_computed_on_first_access():
    """τ, τ_net, τ_d and θ̈ of a continuous-time core controller come from the record
    when read (issue 11), all four by one call, bit for bit what a run that records a
    signal (which keeps them in the run) records; τ_net = τ − f(θ̇) with the joint
    friction f(v) = V_f v + C_f (2/π) atan(v/ε) (SPEC 1.4); the trajectory is the same."""
    s = sc.adaptive_case1().replace(t_end=0.4)
    s = s.replace(plant=s.plant.replace(coulomb_friction=0.05))
    lazy, eager = flexarm.simulate(s), flexarm.simulate(s, record=["e1_dot"])
    assert all(isinstance(lazy.__dict__["_" + k], closed_loop._Deferred) for k in ("tau", "tau_d"))
    assert not isinstance(eager.__dict__["_tau"], closed_loop._Deferred)
    np.testing.assert_array_equal(lazy.q, eager.q)
    for key in ("tau", "tau_net", "tau_d", "theta_ddot"):
        np.testing.assert_array_equal(getattr(lazy, key), getattr(eager, key), err_msg=key)
    assert not isinstance(lazy.__dict__["_theta_ddot"], closed_loop._Deferred)
    p = s.plant
    v = lazy.qd[:, :2]
    f = p.viscous_friction * v + p.coulomb_friction * 2 / np.pi * np.arctan(v / p.friction_epsilon)
    np.testing.assert_allclose(lazy.tau_net, lazy.tau - f, rtol=0, atol=1e-14)
    assert np.abs(f).max() > 0.04
    d = flexarm._core.simulate_scenario(s.to_dict())
    with pytest.raises(flexarm.ShapeError, match="controller_state"):
        d["derived"].loop_outputs(d["t"], d["q"], d["qd"], d["controller_state"][:-1], d["exosystem_state"], d["payload"])


def test_save_load_round_trip_and_dataframe(tmp_path):
    r = flexarm.simulate(sc.adaptive_case1().replace(t_end=0.5))
    path = tmp_path / "run.npz"
    r.save(path)
    back = flexarm.load(path)
    assert back.scenario == r.scenario
    for key in closed_loop.ARRAYS:
        np.testing.assert_array_equal(getattr(back, key), getattr(r, key))
    assert (back.status, back.t_fail, back.stats) == (r.status, r.t_fail, r.stats)
    assert back.coordinate_names == r.coordinate_names and back.controller_state_names == r.controller_state_names
    assert back.within_envelope == r.within_envelope
    np.testing.assert_array_equal(back.validity["peak_slope"], r.validity["peak_slope"])

    pd = pytest.importorskip("pandas")
    df = r.to_dataframe()
    assert isinstance(df, pd.DataFrame) and df.index.name == "t" and len(df) == len(r.t)
    np.testing.assert_array_equal(df.index.to_numpy(), r.t)
    expected = set()
    for c in r.coordinate_names:
        expected |= {c, f"{c}_dot"}
    expected |= {"tip_x", "tip_y", "energy", "sigma", "payload"}
    for k in ("theta_ref", "tau", "tau_net", "tau_d", "theta_ddot"):
        expected |= {f"{k}_1", f"{k}_2"}
    expected |= set(r.controller_state_names)
    expected |= {f"adapted_frequency_{j}_{b}" for j in (1, 2) for b in ("low", "high")}
    assert set(df.columns) == expected
    np.testing.assert_array_equal(df["v_e"].to_numpy(), r.q_of("v_e"))
    np.testing.assert_array_equal(df["psi2_3"].to_numpy(), r.state_of("psi2_3"))

    # without an internal model: no adapted-frequency array, none stored
    r2 = flexarm.simulate(sc.nonadaptive().replace(t_end=0.05))
    r2.save(tmp_path / "na.npz")
    back2 = flexarm.load(tmp_path / "na.npz")
    assert back2.adapted_frequency is None and back2.scenario == r2.scenario
    assert not any(c.startswith("adapted_frequency") for c in r2.to_dataframe().columns)


# ------------------------------------------------------------------ the paper's scenarios


@pytest.mark.parametrize("factory", [sc.nonadaptive, sc.adaptive_case1, sc.adaptive_case2, sc.large_exosystem])
def test_paper_scenarios_run(factory, record_property):
    s = factory()
    r = flexarm.simulate(s)
    # Each of the paper's scenarios runs to its end on the full grid with finite signals.
    n_grid = int(round(s.t_end / s.dt_out)) + 1
    assert r.status == "ok" and r.t_fail is None
    assert len(r.t) == n_grid and r.t[-1] == s.t_end
    assert all(np.all(np.isfinite(getattr(r, k))) for k in ("q", "qd", "tau", "theta_ref", "energy"))
    record_property("wall_time_s", r.wall_time)
    record_property("status", r.status)
    print(f"{s.name}: status={r.status} wall={r.wall_time:.3f}s steps={r.stats['steps']} "
          f"final|e|={np.abs(r.error[-1]).max():.3g} within_envelope={r.within_envelope}")


def test_sim_case1_adapts_to_the_exosystem_frequency():
    """The SIM structure (issue 10): after σ switches 1 → 2 at 7 s the lowest adapted
    frequency of both joints is σ = 2 (the exosystem's, set independently of the
    controller), the nominal loop is predicted stable, and the paper's law in the same
    conditions stays at σ0 = 1."""
    r = flexarm.simulate("sim-case1")
    assert r.status == "ok" and r.controller == "sim"
    assert r.stability["stable"] and r.stability["max_real_part"] < 0
    np.testing.assert_allclose(r.adapted_frequency[-1, [0, 2]], 2.0, atol=1e-3)
    paper = sc.get("sim-case1").with_values({"controller.kind": "adaptive", "controller.kc1": 50.0,
                                             "controller.kc2": 10.0, "controller.observer.g": 10.0})
    p = flexarm.simulate(paper)
    np.testing.assert_allclose(p.adapted_frequency[-1, [0, 2]], 1.0, atol=1e-3)
    assert not p.stability["stable"]  # its ±j10σ pair is just right of the axis for K > 0


def test_sim_fields_are_validated_naming_them():
    s = sc.get("sim-case1")
    with pytest.raises(ValueError, match="f_poles"):
        flexarm.simulate(s.with_values({"controller.sim.f_poles": [(-1.0, 0.0)]}))
    with pytest.raises(ValueError, match="controller.sim.weights"):
        flexarm.simulate(s.with_values({"controller.sim.weights": [1.0, 2.0, 3.0]}))
    with pytest.raises(ValueError, match="k_s"):
        flexarm.simulate(s.with_values({"controller.sim.k_s": -1.0}))
    with pytest.raises(ValueError, match="harmonic_order"):
        flexarm.simulate(s.with_values({"disturbance.harmonic_order": 1}))


def test_small_step_budget_ends_the_run_instead_of_the_stiffness_refusal():
    # 50 step attempts cannot reach 0.5 s: the run stops with its partial trajectory
    # (the refusal is for stiffness alone: a stiff model's refusal does not advise the
    # reduction it already uses).
    s = sc.adaptive_case1().replace(t_end=0.5, dt_out=0.01, max_steps=50)
    r = flexarm.simulate(s)
    assert r.status == "max_steps_exceeded" and r.stats["steps"] + r.stats["rejected"] == 50
    assert 1 <= len(r.t) < 51 and r.t_fail < 0.5
    # The refusal is for an explicitly chosen explicit method on a stiff model (the
    # default "auto" switches to radau5 instead); its advice never names the model in use.
    stiff = sc.adaptive_case1().with_values({"plant.reduction": "full", "method": "dopri5", "t_end": 2.0})
    with pytest.raises(flexarm.UnsupportedError) as e:
        flexarm.simulate(stiff)
    advice = str(e.value).split("use method=", 1)[1]
    assert "radau5" in advice and "'full'" not in advice
