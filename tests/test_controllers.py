"""Your own controller (flexarm.controllers): Python controllers against the built-in
PD, zero-order hold against continuous time, python-control state space against the
built-in PD, an LQR's designed eigenvalue in the nonlinear run, and the failure modes."""

import math

import numpy as np
import pytest

import flexarm
from flexarm import scenarios as sc
from flexarm.model.linearization import plant_model as _plant_model, signal_names
from flexarm.sweep import metrics as sweep_metrics

from _metric_reference import reference_row

control = pytest.importorskip("control")

KP, KD = 20.0, 2.0  # the built-in PD defaults (N m/rad, N m s/rad)


def _pd_scenario(t_end=1.5):
    """The quintic move with the built-in PD, constant payload, no Coulomb friction
    (its ε = 1e-6 rad/s ramp would make an uncompensated torque loop stiff)."""
    return sc.nonadaptive_smooth().replace(t_end=t_end, payload=sc.PayloadSchedule.constant()).with_values(
        {"controller.kind": "pd", "plant.coulomb_friction": 0.0, "rtol": 1e-10, "atol": 1e-12}
    )


class PythonPD(flexarm.controllers.Protocol):
    """τ = −Kp' e − Kd' ė, the built-in PD written in Python."""

    inputs = ("e1", "e2", "e1_dot", "e2_dot")
    outputs = ("tau1", "tau2")

    def __init__(self, dt=0.0):
        self.dt = dt

    def output(self, t, x, u):
        return -KP * u[:2] - KD * u[2:]


@pytest.fixture(scope="module")
def builtin_pd():
    r = flexarm.simulate(_pd_scenario())
    assert r.ok and r.controller == "pd"
    return r


def test_python_pd_in_continuous_time_reproduces_the_builtin(builtin_pd):
    r = flexarm.simulate(_pd_scenario(), controller=PythonPD())
    assert r.ok and r.controller == "PythonPD"
    assert np.abs(r.theta - builtin_pd.theta).max() < 1e-9
    np.testing.assert_allclose(r.tau, builtin_pd.tau, atol=1e-8)


def test_sampled_python_pd_converges_at_first_order_in_the_period():
    """ZOH delays the torque by T/2 on average: max|θ_T − θ| ∝ T (fitted order 1 ± 0.05).

    The periods are short because the PD's rate loop sees joint 2 through the light
    end-slope coordinate: Kd'·[M⁻¹B]_22 ≈ 2 · 7.7e3 ≈ 1.5e4 rad/s, so a held torque is
    stable only for T ≲ 2/1.5e4 ≈ 1.3e-4 s (at 1 kHz the sampled PD diverges)."""
    cont = flexarm.simulate(_pd_scenario(0.5))
    periods = np.array([1e-4, 5e-5, 2.5e-5])
    errs = []
    for T in periods:
        r = flexarm.simulate(_pd_scenario(0.5), controller=PythonPD(dt=T))
        assert r.ok, r.status
        errs.append(np.abs(r.theta - cont.theta).max())
    order = np.polyfit(np.log(periods), np.log(errs), 1)[0]
    assert abs(order - 1.0) < 0.05, (order, errs)
    # Divergence is declared once max|x| passes state_bound; 1e4 (rad, rad/s) is far past
    # any motion of this arm and reached long before the unstable loop's finite-time
    # blow-up collapses the step (with the default 1e8 that collapse can come first).
    slow = flexarm.simulate(_pd_scenario(0.5).replace(state_bound=1e4), controller=PythonPD(dt=1e-3))
    assert slow.status == "diverged"


def test_nlsys_discrete_equals_the_protocol_controller():
    """control.nlsys(dt > 0) is the same sampled controller as the protocol object,
    here with a state: a discrete integrator of e on top of the PD."""
    T, ki = 1e-4, 5.0

    def upd(t, x, u, params):
        return x + T * u[:2]

    def out(t, x, u, params):
        return -KP * u[:2] - KD * u[2:4] - params["ki"] * x

    sys = control.nlsys(upd, out, inputs=["e1", "e2", "e1_dot", "e2_dot"], outputs=["tau1", "tau2"],
                        states=2, dt=T, params={"ki": ki}, name="pid")

    class Pid(PythonPD):
        nstates = 2

        def update(self, t, x, u):
            return x + T * u[:2]

        def output(self, t, x, u):
            return -KP * u[:2] - KD * u[2:] - ki * x

    s = _pd_scenario(0.05).replace(dt_out=T)
    a = flexarm.simulate(s, controller=sys)
    b = flexarm.simulate(s, controller=Pid(dt=T))
    assert a.ok and a.controller == "pid" and a.controller_state.shape[1] == 2
    np.testing.assert_array_equal(a.q, b.q)
    # recorded after the update at t_k: x[k+1] = Σ_{j ≤ k} T e(t_j)
    np.testing.assert_allclose(a.controller_state, np.cumsum(T * a.error, axis=0), rtol=1e-12, atol=1e-15)


def test_static_state_space_equals_the_builtin_pd(builtin_pd):
    D = np.hstack([-KP * np.eye(2), -KD * np.eye(2)])
    ss = control.ss(np.zeros((0, 0)), np.zeros((0, 4)), np.zeros((2, 0)), D,
                    inputs=["e1", "e2", "e1_dot", "e2_dot"], outputs=["tau1", "tau2"])
    r = flexarm.simulate(_pd_scenario(), controller=ss)
    assert r.ok and r.controller == "statespace" and r.scenario.controller.kind == "statespace"
    assert np.abs(r.theta - builtin_pd.theta).max() < 1e-12
    # the same as a scenario written by hand: kind "statespace" with its section
    by_hand = _pd_scenario().with_values({"controller.kind": "statespace", "controller.statespace.inputs": ["e", "e_dot"],
                                          "controller.statespace.D": D})
    np.testing.assert_array_equal(flexarm.simulate(by_hand).q, r.q)
    # batches run it in Rust too, one controller for all or one per scenario
    many = flexarm.simulate_many([_pd_scenario(), _pd_scenario()], controller=[ss, None])
    np.testing.assert_array_equal(many[0].q, r.q)
    np.testing.assert_array_equal(many[1].q, builtin_pd.q)
    # its gains are declared (output gain, D entries) and tunable
    names = [g["name"] for g in flexarm.controllers.gains(_pd_scenario(), ss)]
    assert names[:3] == ["gain", "D[tau1,e1]", "D[tau1,e2]"] and len(names) == 9


def test_transfer_function_keeps_its_signal_names():
    """A SISO PD as a TransferFunction: joint 1 only (tau2 absent → 0)."""
    s = _pd_scenario(0.3)
    # lead-filtered PD on e1: C(s) = −(Kp + Kd s/(τs + 1)), τ = 1 ms
    tau_f = 1e-3
    tf = control.tf([-(KP * tau_f + KD), -KP], [tau_f, 1.0], inputs=["e1"], outputs=["tau1"])
    r = flexarm.simulate(s, controller=tf)
    assert r.ok and r.controller_state.shape[1] == 1
    assert np.all(r.tau[:, 1] == 0.0)
    # the filter state follows ẋ = −x/τ_f + e1 (A, B of the realisation): tau1 matches C x + D e1
    ss = control.ss(tf)
    y = (np.asarray(ss.C) @ r.controller_state.T).ravel() + float(np.asarray(ss.D)[0, 0]) * r.error[:, 0]
    np.testing.assert_allclose(r.tau[:, 0], y, rtol=1e-12, atol=1e-12)


def _lqr(target=(0.6, -0.4), offset=1e-3):
    """LQR on flexarm.linearize(paper) at θ* = ``target`` (a static state feedback on
    e and the flexible coordinates and rates), and the scenario starting ``offset`` rad
    from θ*. Returns (scenario, controller, A, B, K)."""
    s = sc.Scenario(name="lqr").replace(
        payload=sc.PayloadSchedule.constant(), t_end=3.0, rtol=1e-10, atol=1e-12,
        q0=[target[0] + offset, target[1] - offset, 0.0, 0.0, 0.0],
    ).with_values({"plant.coulomb_friction": 0.0, "reference.kind": "step", "reference.target": list(target)})
    A, B, _, _ = flexarm.linearize(s)
    n = A.shape[0] // 2
    Q = np.diag([100.0, 100.0] + [1.0] * (n - 2) + [1.0] * n)
    K, _, _ = control.lqr(A, B, Q, np.eye(2))
    states, _, _ = signal_names(_plant_model(s))
    coords = ["e1", "e2"] + states[2:n]
    inputs = coords + [c + "_dot" for c in coords]
    lqr = control.ss(np.zeros((0, 0)), np.zeros((0, 2 * n)), np.zeros((2, 0)), -K, inputs=inputs,
                     outputs=["tau1", "tau2"])
    return s, lqr, A, B, K


def _decay(r, A, B, K):
    """(fitted rate, designed Re λ): the modal coordinate z = wᵀδx of the slowest
    closed-loop eigenvalue λ of A − BK (w its left eigenvector) decays as e^{Re λ t};
    the rate is fitted on 0.5 … 2.5 s of the nonlinear run."""
    n = A.shape[0] // 2
    target = np.asarray(r.scenario.reference.target)
    lam, vl = np.linalg.eig((A - B @ K).T)
    i = np.argmax(lam.real)
    x = np.hstack([r.q - np.r_[target, np.zeros(n - 2)], r.qd])
    z = np.abs(x @ vl[:, i])
    keep = (r.t > 0.5) & (r.t < 2.5)
    return np.polyfit(r.t[keep], np.log(z[keep]), 1)[0], lam[i].real


def test_lqr_decay_rate_matches_the_designed_eigenvalue():
    """LQR on flexarm.linearize(paper) at θ*, run on the nonlinear plant from 1 mrad
    (as a controllers.statespace section): the fitted decay rate of the slowest mode
    matches the designed Re λ within 1 %."""
    s, sys, A, B, K = _lqr()
    lqr = flexarm.controllers.statespace(sys.A, sys.B, sys.C, sys.D, inputs=sys.input_labels,
                                         outputs=("tau1", "tau2"))
    r = flexarm.simulate(s, controller=lqr)
    assert r.ok, r.status
    assert r.scenario.controller.kind == "statespace" and r.scenario.controller.statespace == lqr
    rate, designed = _decay(r, A, B, K)
    assert abs(rate / designed - 1.0) < 0.01, (rate, designed)


def test_sweep_of_a_state_space_lqr_is_the_individual_runs():
    """A sweep over the initial offset with the LQR as its controller (scenario data,
    light record plus the tip signals) gives, row for row, the metrics of individual
    flexarm.simulate runs (full record) exactly; at these small amplitudes each run's
    decay matches the designed eigenvalue within 1 % (a callable metric: full record)."""
    s, lqr, A, B, K = _lqr()
    offsets = [1e-3, 5e-4]
    sset = flexarm.sweep.grid(s, {"q0": [[s.q0[0] - 1e-3 + d, s.q0[1] + 1e-3 - d, 0.0, 0.0, 0.0] for d in offsets]})
    names = ["itae", "control_energy", "final_error", "residual_vibration", "max_tip_deflection"]
    res = flexarm.sweep.run(sset, metrics=names, controller=lqr, progress=False)
    metrics = sweep_metrics.resolve_metrics(names)
    assert sweep_metrics.record_for(metrics, "metrics") == ["light", "tip"]

    def decay(r):
        return {"rate": _decay(r, A, B, K)[0]}

    rates = flexarm.sweep.run(sset, metrics=[decay], controller=lqr, progress=False)
    designed = _decay(flexarm.simulate(s, controller=lqr), A, B, K)[1]
    for i, scen in enumerate(sset):
        r = flexarm.simulate(scen, controller=lqr)
        assert r.ok and res.rows[i]["status"] == "ok"
        want = reference_row(r, metrics)
        assert {k: res.rows[i][k] for k in want} == want
        assert rates.rows[i]["rate"] == decay(r)["rate"]
        assert abs(rates.rows[i]["rate"] / designed - 1.0) < 0.01, (rates.rows[i]["rate"], designed)
    # a Python controller is code, not scenario data: refused, saying why
    with pytest.raises(TypeError, match="not a linear controller.*scenario data"):
        flexarm.sweep.run(sset, controller=PythonPD(), progress=False)


def test_statespace_scenario_round_trips_through_toml_and_dicts(tmp_path):
    """The controller is scenario data: TOML and to_dict/from_dict keep it exactly, and
    the loaded scenario runs the same trajectory bit for bit."""
    s, lqr, _, _, _ = _lqr()
    tf = control.tf([-(KP * 1e-3 + KD), -KP], [1e-3, 1.0], inputs=["e1"], outputs=["tau1"])
    for c in (lqr, tf):
        sc_ = flexarm.controllers.scenario_with(s.replace(t_end=0.2), c)
        sc_ = sc_.with_values({"controller.statespace.gain": 0.75, "controller.statespace.x0":
                               [0.1] * len(sc_.controller.statespace.A)})
        path = tmp_path / "ss.toml"
        sc_.to_toml(path)
        back = sc.Scenario.from_toml(path)
        assert back == sc_ and back.controller.statespace == sc_.controller.statespace
        assert sc.Scenario.from_dict(sc_.to_dict()) == sc_
        np.testing.assert_array_equal(flexarm.simulate(back).q, flexarm.simulate(sc_).q)


def test_statespace_bad_shapes_name_the_field():
    s = _pd_scenario(0.1)
    base = flexarm.controllers.scenario_with(
        s, flexarm.controllers.statespace([[-1.0]], [[1.0, 0.0]], [[1.0], [0.0]], np.eye(2), inputs=["e1", "e2"]))
    cases = [
        ({"controller.statespace.B": [[1.0, 2.0, 3.0]]}, r"controller\.statespace\.B.*\(1, 3\).*2 input signals"),
        ({"controller.statespace.inputs": ["e"], "controller.statespace.D": [[1.0]] * 2},
         r"controller\.statespace\.D.*\(2, 1\).*\(2, 2\)"),
        ({"controller.statespace.C": [[1.0]]}, r"controller\.statespace\.C.*2 outputs"),
        ({"controller.statespace.A": [[1.0, 2.0]]}, r"controller\.statespace\.A.*square"),
        ({"controller.statespace.D": [[1.0, 0.0], [1.0]]}, r"controller\.statespace\.D\[1\]"),
        ({"controller.statespace.output": "force"}, r"controller\.statespace\.output"),
        ({"controller.statespace.dt": -1.0}, r"controller\.statespace\.dt"),
        ({"controller.statespace.x0": [0.0, 0.0]}, r"controller\.statespace\.x0"),
    ]
    for edits, pattern in cases:
        with pytest.raises(ValueError, match=pattern):
            flexarm.simulate(base.with_values(edits))
    # the batch gives the scenario its own "invalid" row naming the field
    bad = flexarm.simulate_many([base.with_values(cases[0][0]), base])
    assert bad[0].status == "invalid" and "controller.statespace.B" in bad[0].message and bad[1].ok


# ------------------------------------------------------------------ failures


class Raises(PythonPD):

    def output(self, t, x, u):
        if t >= 0.1:
            raise RuntimeError("sensor fault at the elbow")
        return super().output(t, x, u)


def test_a_raising_controller_ends_the_run_with_its_own_status():
    for dt in (1e-4, 0.0):
        c = Raises()
        c.dt = dt
        r = flexarm.simulate(_pd_scenario(0.5), controller=c)
        assert r.status == "controller_error" and not r.ok
        assert "sensor fault at the elbow" in r.message and "RuntimeError" in r.message
        assert r.t_fail == pytest.approx(0.1, abs=2e-3)
        assert 95 <= len(r.t) <= 101 and np.all(np.isfinite(r.q))


def test_wrong_output_shape_raises_a_shape_error_naming_the_controller():
    class Three(PythonPD):
        dt = 1e-4
        name = "three-outputs"

        def output(self, t, x, u):
            return np.zeros(3)

    with pytest.raises(flexarm.ShapeError, match="three-outputs") as ei:
        flexarm.simulate(_pd_scenario(0.1), controller=Three())
    assert "(2,)" in str(ei.value) and "(3,)" in str(ei.value)


def test_nan_output_is_a_status_not_a_hang():
    class Nan(PythonPD):
        def output(self, t, x, u):
            return np.array([math.nan, 0.0]) if t > 0.05 else super().output(t, x, u)

    for dt in (1e-4, 0.0):
        c = Nan(dt=dt)
        r = flexarm.simulate(_pd_scenario(0.5), controller=c)
        assert r.status == "controller_error" and "non-finite" in r.message
        assert r.t_fail == pytest.approx(0.05, abs=2e-3)


def test_bad_controller_specs_name_the_field():
    with pytest.raises(flexarm.ParameterError, match="controller.outputs"):
        flexarm.simulate(_pd_scenario(0.1), controller=control.ss([], [], [], [[1.0]], inputs=["e1"], outputs=["force"]))
    with pytest.raises(flexarm.ParameterError, match=r"controller.statespace.inputs\[0\]"):
        flexarm.simulate(_pd_scenario(0.1), controller=control.ss([], [], [], [[1.0]], inputs=["omega"], outputs=["tau1"]))

    class Accel(PythonPD):
        inputs = ("theta1_ddot", "e2", "e1_dot", "e2_dot")

    with pytest.raises(flexarm.ParameterError, match="θ̈"):
        flexarm.simulate(_pd_scenario(0.1), controller=Accel())
    with pytest.raises(TypeError, match=r"not a linear controller.*batches.*flexarm\.simulate"):
        flexarm.simulate_many([_pd_scenario(0.1)], controller=PythonPD(dt=1e-4))
    with pytest.raises(TypeError, match="controller"):
        flexarm.simulate(_pd_scenario(0.1), controller=42)


def test_builtin_nonadaptive_sampled_holds_nu_and_rhs_failure_has_its_own_status():
    """The paper's law sampled at 1 kHz on the exact model: the inner loop (continuous)
    makes θ̈ = ν_k between samples, and the θ̈ loop at the sample gives
    (1 + ka) ν_k = θ̈_r(1 + ka) − Kp e − Kd ė at t_k: θ̈ is piecewise constant."""
    T = 1e-3
    s = sc.nonadaptive_smooth().replace(t_end=0.5, dt_out=T / 4, payload=sc.PayloadSchedule.constant(),
                                        rtol=1e-10, atol=1e-12).with_values({"controller.sample_period": T})
    assert s.reference.kind == "quintic" and s.q0 is None
    r = flexarm.simulate(s)
    assert r.ok
    c, D = s.controller, s.reference.duration
    tau = np.clip(r.t / D, 0.0, 1.0)
    move = np.asarray(s.reference.target)
    vel_r = np.outer((30 * tau**2 - 60 * tau**3 + 30 * tau**4) / D, move)
    acc_r = np.outer((60 * tau - 180 * tau**2 + 120 * tau**3) / D**2, move)
    law = (acc_r * (1 + c.ka) - c.kp * r.error - c.kd * (r.qd[:, :2] - vel_r)) / (1 + c.ka)
    samples = np.flatnonzero(np.rint(r.t / (T / 4)).astype(int) % 4 == 0)[:-1]
    assert len(samples) == 500
    scale = np.abs(r.theta_ddot).max()
    assert scale > 1.0
    for i in samples:
        np.testing.assert_allclose(r.theta_ddot[i:i + 4], np.repeat(law[i][None], 4, 0), rtol=0, atol=1e-7 * scale)
    bad = _pd_scenario(0.1).replace(q0=[0.0, 0.0, 1e160, 0.0, 0.0], state_bound=math.inf)
    r = flexarm.simulate(bad)
    assert r.status == "rhs_failed" and r.t_fail == 0.0 and r.message


def test_tune_reads_declared_gains_of_a_state_space_controller_and_of_a_factory():
    """The same BB-BC run on a state-space PD's D entries (Rust path) and on a factory
    gains → controller (evaluated from Python): same seed, same box, same runs, so the
    same best gains and cost; re-simulating the tuned controller reproduces the cost."""
    s = _pd_scenario(0.5)

    def pd(kp, kd):
        D = np.hstack([-kp * np.eye(2), -kd * np.eye(2)])
        return control.ss(np.zeros((0, 0)), np.zeros((0, 4)), np.zeros((2, 0)), D,
                          inputs=["e1", "e2", "e1_dot", "e2_dot"], outputs=["tau1", "tau2"])

    opts = dict(population=6, iterations=3, seed=1, progress=False)
    rust = flexarm.optimize.tune(s, ["D[tau1,e1]", "D[tau2,e2]"], [(-60.0, -5.0), (-60.0, -5.0)],
                                 controller=pd(KP, KD), **opts)
    assert rust.baseline_gains == {"D[tau1,e1]": -KP, "D[tau2,e2]": -KP}
    assert rust.cost <= rust.baseline_cost and rust.nfail == 0
    again = flexarm.simulate(s, controller=rust.controller)
    assert flexarm.optimize.cost(again, rust.weights) == rust.cost
    # the tuned scenario runs the tuned controller (its D entries written back in place)
    assert rust.scenario.controller.statespace == rust.controller
    assert flexarm.optimize.cost(flexarm.simulate(rust.scenario), rust.weights) == rust.cost
    # the same candidates evaluated from Python (scenario data through simulate_many)
    ev = flexarm.optimize.tune(s, ["D[tau1,e1]", "D[tau2,e2]"], [(-60.0, -5.0), (-60.0, -5.0)],
                               controller=pd(KP, KD), evaluator=flexarm.simulate_many, **opts)
    assert (ev.gains, ev.cost) == (rust.gains, rust.cost)
    def factory(g):
        D = np.hstack([np.diag([g["d11"], g["d22"]]), -KD * np.eye(2)])
        return control.ss(np.zeros((0, 0)), np.zeros((0, 4)), np.zeros((2, 0)), D,
                          inputs=["e1", "e2", "e1_dot", "e2_dot"], outputs=["tau1", "tau2"])

    fac = flexarm.optimize.tune(s, ["d11", "d22"], [(-60.0, -5.0), (-60.0, -5.0)], controller=factory, **opts)
    assert fac.cost == rust.cost
    assert [fac.gains["d11"], fac.gains["d22"]] == [rust.gains["D[tau1,e1]"], rust.gains["D[tau2,e2]"]]
    with pytest.raises(flexarm.ParameterError, match=r"has the gains gain, D\[tau1,e1\]"):
        flexarm.optimize.tune(s, ["kp"], [(1.0, 2.0)], controller=pd(KP, KD), **opts)


def test_python_law_with_declared_accel_feedthrough_is_the_builtin_sampled_law():
    """ν0 from Python plus accel_gain = −ka I is the paper's ν = ν0 − ka θ̈ with θ̈
    solved at the sample: it reproduces the built-in law sampled at 1 kHz exactly,
    through the payload switch at 1 s."""
    s = sc.nonadaptive().replace(t_end=1.2)
    c = s.controller

    class Law(flexarm.controllers.Protocol):
        inputs = ("e1", "e2", "e1_dot", "e2_dot", "theta_ref1_ddot", "theta_ref2_ddot")
        outputs = ("nu1", "nu2")
        dt = 1e-3
        accel_gain = -c.ka * np.eye(2)

        def output(self, t, x, u):
            return (1 + c.ka) * u[4:6] - c.kp * u[:2] - c.kd * u[2:4]

    a = flexarm.simulate(s, controller=Law())
    b = flexarm.simulate(s.with_values({"controller.sample_period": 1e-3}))
    assert a.ok and b.ok
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)


def test_recorder_light_set_and_named_signals():
    s = _pd_scenario(0.2)
    full = flexarm.simulate(s, record=["e1_dot", "v_e_dot", "tip"])
    light = flexarm.simulate(s, record="light")
    np.testing.assert_array_equal(light.q, full.q)
    np.testing.assert_array_equal(light.tau, full.tau)
    assert light.energy is None and light.tip is None and light.theta_ddot is None
    # the named signals are the measurement: ė1 = θ̇1 − θ̇_r1, v̇_e, the tip kinematics
    assert set(full.signals) == {"e1_dot", "v_e_dot", "tip_x", "tip_y"}
    np.testing.assert_array_equal(full.signals["v_e_dot"], full.qd[:, full.coordinate_names.index("v_e")])
    np.testing.assert_array_equal(full.signals["tip_x"], full.tip[:, 0])
    ref = flexarm.simulate(s, record=["theta_ref1_dot"])
    np.testing.assert_allclose(full.signals["e1_dot"], full.qd[:, 0] - ref.signals["theta_ref1_dot"], atol=1e-15)
    assert flexarm.optimize.cost(light) == flexarm.optimize.cost(full)
    with pytest.raises(flexarm.ParameterError, match=r"record.signals\[0\]"):
        flexarm.simulate(s, record=["omega"])
