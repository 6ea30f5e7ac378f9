"""flexarm.optimize.tune / cost: BB-BC gain tuning on closed-loop runs (SPEC 5).

Small budgets and a 6 s horizon keep the file well under a minute.
"""


import numpy as np
import pytest

import flexarm
from flexarm import scenarios
from flexarm.errors import FailedCostWarning, FlatCostWarning
from flexarm.optimize import DEFAULT_WEIGHTS, TuneResult, cost, cost_terms, minimize, tune

KW = dict(population=6, iterations=3, seed=5, progress=False, threads=2)
BOUNDS = ((5.0, 120.0), (1.0, 30.0))


@pytest.fixture(scope="module")
def case():
    # adaptive-case1 shortened to 6 s (adaptation at 4 s still inside), coarser output.
    return scenarios.adaptive_case1().replace(t_end=6.0, dt_out=0.01)


@pytest.fixture(scope="module")
def tuned(case):
    return tune(case, ("Kc1", "KC2"), BOUNDS, **KW)


def test_tuned_cost_beats_baseline_and_history(case, tuned):
    r = tuned
    assert isinstance(r, TuneResult)
    assert r.params == ("kc1", "kc2")
    assert r.baseline_gains == {"kc1": 50.0, "kc2": 10.0}
    assert r.nfev == 18 and r.nit == 3
    assert r.cost <= r.baseline_cost
    assert np.all(r.cost <= r.history.best_f)
    assert r.cost == r.history.best_f[-1]
    assert np.all(np.diff(r.history.best_f) <= 0)
    np.testing.assert_array_equal(r.history.best_x[-1], [r.gains["kc1"], r.gains["kc2"]])
    for j, (lo, hi) in enumerate(BOUNDS):
        assert lo <= r.history.best_x[-1, j] <= hi
    assert r.history.centre.shape == (3, 2) and r.history.spread.shape == (3,)
    assert r.nfail == r.history.nfail[-1]


def test_tuned_scenario_has_the_gains_and_reproduces_the_cost(case, tuned):
    s = tuned.scenario
    assert s.controller.kc1 == tuned.gains["kc1"] and s.controller.kc2 == tuned.gains["kc2"]
    # Everything else is the input scenario.
    assert s.replace(controller=case.controller).to_dict() == case.to_dict()
    assert cost(flexarm.simulate(s), tuned.weights) == tuned.cost
    assert cost(flexarm.simulate(case)) == tuned.baseline_cost


def test_same_seed_identical_gains_other_seed_differs(case, tuned):
    again = tune(case, ("kc1", "kc2"), BOUNDS, **{**KW, "threads": 1})
    assert again.gains == tuned.gains and again.cost == tuned.cost
    np.testing.assert_array_equal(again.history.best_f, tuned.history.best_f)
    np.testing.assert_array_equal(again.history.centre, tuned.history.centre)
    other = tune(case, ("kc1", "kc2"), BOUNDS, **{**KW, "seed": 6, "iterations": 1})
    assert other.history.best_x[0].tolist() != tuned.history.best_x[0].tolist()


def test_rust_path_equals_evaluator_path(case, tuned):
    calls = []

    def evaluator(batch):
        calls.append(len(batch))
        return flexarm.simulate_many(batch)

    ev = tune(case, ("kc1", "kc2"), BOUNDS, **KW, evaluator=evaluator)
    assert calls == [1, 6, 6, 6]  # baseline, then one call per population
    assert ev.gains == tuned.gains
    assert ev.cost == tuned.cost and ev.baseline_cost == tuned.baseline_cost
    assert ev.nfail == tuned.nfail and ev.nfev == tuned.nfev
    np.testing.assert_array_equal(ev.history.best_f, tuned.history.best_f)
    np.testing.assert_array_equal(ev.history.iteration_best_f, tuned.history.iteration_best_f)
    np.testing.assert_array_equal(ev.history.centre, tuned.history.centre)
    np.testing.assert_array_equal(ev.history.nfail, tuned.history.nfail)


def test_unstable_gains_are_penalised_and_counted(case):
    # 800/60 with g = 10 is Routh-unstable: those runs diverge and cost ~1e6.
    with pytest.warns(FailedCostWarning, match="the best of 3 candidate runs failed"):
        r = tune(case, ("kc1", "kc2"), ((600.0, 900.0), (40.0, 80.0)), population=3, iterations=1, seed=0,
                 progress=False)
    assert r.nfail == 3 and r.history.nfail.tolist() == [3]
    assert 1e6 < r.cost <= 2e6
    res = flexarm.simulate(r.scenario)
    assert res.status != "ok"
    c = cost_terms(res)
    assert c["failed_at"] == pytest.approx(res.t_fail)
    assert c["total"] == pytest.approx(1e6 * (1 + 1 / (1 + res.t_fail)), rel=1e-12)


def test_cost_matches_a_direct_numpy_evaluation(case):
    res = flexarm.simulate(case)
    t, e, tau = res.t, res.error, res.tau
    itae = np.trapezoid(t[:, None] * np.abs(e), t, axis=0).sum()
    energy = np.trapezoid((tau**2).sum(axis=1), t)
    target = res.theta_ref[-1]
    move = target - res.theta[0]
    os_pct = sum(100 * max(0.0, np.max(np.sign(move[j]) * (res.theta[:, j] - target[j]))) / abs(move[j]) for j in range(2))
    c = cost_terms(res)
    assert c["itae"] == pytest.approx(itae, rel=1e-12)
    assert c["control_energy"] == pytest.approx(energy, rel=1e-12)
    assert c["overshoot"] == pytest.approx(os_pct, rel=1e-12)
    w = DEFAULT_WEIGHTS
    assert c["total"] == pytest.approx(itae + w["control_energy"] * energy + w["overshoot"] * os_pct, rel=1e-12)
    # A horizon keeps the samples with t <= horizon; custom weights are applied.
    keep = t <= 2.0 + 1e-12
    h = cost_terms(res, {"horizon": 2.0, "overshoot": 0.0, "control_energy": 0.0})
    assert h["total"] == pytest.approx(np.trapezoid(t[keep, None] * np.abs(e[keep]), t[keep], axis=0).sum(), rel=1e-12)


def test_bad_names_bounds_and_weights_raise_naming_them(case):
    with pytest.raises(ValueError, match="kp") as ei:
        tune(case, ("kc1", "kp"), BOUNDS, **KW)
    assert "kc1, kc2, ka" in str(ei.value)
    with pytest.raises(ValueError, match="bogus"):
        tune(case, ("bogus",), ((1, 2),), **KW)
    # The core's own check (Rust path) names it too.
    with pytest.raises(flexarm.ParameterError, match="kp"):
        flexarm._core.tune_scenario(case.to_dict(), ["kp"], [1.0], [2.0], population=2, iterations=1)
    with pytest.raises(ValueError, match="kc1"):
        tune(case, ("kc1",), ((0.0, 10.0),), **KW)
    with pytest.raises(ValueError, match="kc1"):
        tune(case, ("kc1",), ((0.0, 10.0),), **KW, evaluator=flexarm.simulate_many)
    with pytest.raises(ValueError, match="only once"):
        tune(case, ("kc1", "KC1"), BOUNDS, **KW)
    with pytest.raises(ValueError, match="weights"):
        tune(case, ("kc1", "kc2"), BOUNDS, **KW, weights={"itea": 1.0})
    with pytest.raises(ValueError, match="weights.control_energy"):
        tune(case, ("kc1", "kc2"), BOUNDS, **KW, weights={"control_energy": -1.0})


def test_progress_callback_sees_every_iteration(case, capsys):
    seen = []
    r = flexarm._core.tune_scenario(
        case.to_dict(), ["kc1"], [20.0], [60.0], population=2, iterations=2, callback=lambda rec: seen.append(rec["iteration"])
    )
    assert seen == [1, 2] and r["evaluations"] == 4
    stop = flexarm._core.tune_scenario(case.to_dict(), ["kc1"], [20.0], [60.0], population=2, iterations=5,
                                       callback=lambda rec: True)
    assert stop["iterations"] == 1 and stop["stop_reason"] == "callback"
    with pytest.raises(ZeroDivisionError):
        flexarm._core.tune_scenario(case.to_dict(), ["kc1"], [20.0], [60.0], population=2, iterations=5,
                                    callback=lambda rec: 1 / 0)


def test_minimize_vectorized_mode_equals_pointwise():
    f = lambda x: float((x[0] - 0.3) ** 2 + 2 * (x[1] + 0.4) ** 2)  # noqa: E731
    sizes = []

    def fb(X):  # SciPy's vectorized layout: X is (d, S)
        sizes.append(X.shape)
        return np.array([f(x) for x in X.T])

    a = minimize(f, bounds=[(-1, 1), (-1, 1)], population=7, iterations=20, seed=3, progress=False)
    b = minimize(fb, bounds=[(-1, 1), (-1, 1)], population=7, iterations=20, seed=3, progress=False, vectorized=True)
    assert sizes == [(2, 7)] * 20
    assert a.fun == b.fun and a.x.tolist() == b.x.tolist()
    np.testing.assert_array_equal(a.history.centre, b.history.centre)
    with pytest.raises(flexarm.ShapeError, match="batch evaluator output"):
        minimize(lambda X: [1.0], bounds=[(0, 1)], population=3, iterations=2, progress=False, vectorized=True)
    with pytest.raises(RuntimeError, match="boom"):
        minimize(lambda X: (_ for _ in ()).throw(RuntimeError("boom")), bounds=[(0, 1)], population=3, iterations=2,
                 progress=False, vectorized=True)
    # Options errors come through the shared exception tree.
    with pytest.raises(flexarm.ParameterError, match="crunch"):
        minimize(f, bounds=[(-1, 1), (-1, 1)], crunch="nope", progress=False)


def test_tune_sim_gains_with_the_adaptation_time_in_the_cost():
    """The SIM structure's own gains live in ``controller.sim``; with
    ``weights.adaptation`` the cost carries the time-to-5 %-of-σ of both joints, and the
    cost tune reports is the cost of its tuned scenario run again (one functional)."""
    w = {"adaptation": 1.0}
    tr = tune("sim-case1", params=("k_s", "gamma"), bounds=((10.0, 40.0), (20.0, 120.0)),
              population=4, iterations=2, seed=0, weights=w)
    assert tr.scenario.controller.sim.k_s == tr.gains["k_s"]
    assert tr.scenario.controller.sim.gamma == tr.gains["gamma"]
    r = flexarm.simulate(tr.scenario)
    c = cost_terms(r, w)
    assert c["total"] == pytest.approx(tr.cost, rel=1e-12)
    assert c["adaptation_time"] > 0
    assert c["total"] == pytest.approx(c["itae"] + 1e-4 * c["control_energy"] + 0.01 * c["overshoot"]
                                       + c["adaptation_time"], rel=1e-12)


@pytest.mark.parametrize("optimizer, module", [("cma", "cma"), ("de", "scipy")])
def test_other_optimizers_tune_through_the_same_cost(case, optimizer, module):
    pytest.importorskip(module)
    r = tune(case, ("kc1", "kc2"), BOUNDS, optimizer=optimizer, **KW)
    assert r.optimizer == optimizer and 0 < r.nfev <= 6 * 3
    # The reported cost is the cost of a fresh run of the tuned scenario.
    assert r.cost == cost(flexarm.simulate(r.scenario.replace(max_steps=r.max_steps)))
    assert r.history.best_f[-1] == r.cost and r.history.nfev[-1] == r.nfev
    with pytest.raises(flexarm.ParameterError, match="`optimizer`"):
        tune(case, ("kc1", "kc2"), BOUNDS, optimizer="pso", **KW)


def test_flat_cost_warns(case):
    # A PD arm at rest on a zero reference with no disturbance never moves: every gain
    # costs exactly 0, the flat cost the warning is for.
    still = case.with_values({"controller.kind": "pd", "reference.target": [0.0, 0.0], "disturbance.kind": "none",
                              "t_end": 0.2})
    with pytest.warns(FlatCostWarning, match="equals the baseline cost"):
        r = tune(still, ("pd_kp",), ((1.0, 50.0),), **KW)
    assert r.cost == r.baseline_cost == 0.0


def test_auto_step_budget_is_five_times_the_baseline_attempts(case):
    base = flexarm.simulate(case, record="light")
    r = tune(case, ("kc1", "kc2"), BOUNDS, **KW)
    assert r.max_steps == max(2000, 5 * (base.stats["steps"] + base.stats["rejected"]))
    assert r.scenario.max_steps == case.max_steps  # the returned scenario keeps its own budget
    assert tune(case, ("kc1", "kc2"), BOUNDS, max_steps=None, **KW).max_steps is None
    with pytest.raises(flexarm.ParameterError, match="`max_steps`"):
        tune(case, ("kc1", "kc2"), BOUNDS, max_steps="fast", **KW)


def test_tune_sim_f_poles_with_the_adaptation_time_in_the_cost():
    """The SIM F-pole gains ``f_re{i}``/``f_im{i}`` are ``controller.sim.f_poles[i]``: the
    declared values are the scenario's poles; the Rust path (the core's ``with_gains``)
    and the evaluator path (the scenario fields set in Python) are two implementations
    of that mapping and give the same tuning bit for bit; the tuned scenario carries the
    tuned poles and re-runs to the reported cost; and from a start with a slow pole
    (−0.5, adaptation time 9.9 s summed over the joints) the tuned design adapts faster."""
    from flexarm.controllers import gains

    base = flexarm.scenarios.sim_case1().replace(t_end=12.0).with_values(
        {"controller.sim.f_poles": [(-0.5, 0.0), (-20.0, 0.0)]})
    declared = {g["name"]: g["value"] for g in gains(base)}
    assert [declared[n] for n in ("f_re0", "f_im0", "f_re1", "f_im1")] == [-0.5, 0.0, -20.0, 0.0]
    w = {"adaptation": 1.0}
    kw = dict(population=4, iterations=2, seed=0, weights=w, progress=False)
    box = ((-8.0, -0.2), (-30.0, -1.0))
    tr = tune(base, ("f_re0", "f_re1"), box, **kw)
    via_fields = tune(base, ("f_re0", "f_re1"), box, evaluator=flexarm.simulate_many, **kw)
    assert via_fields.gains == tr.gains and via_fields.cost == tr.cost
    assert tr.scenario.controller.sim.f_poles == [(tr.gains["f_re0"], 0.0), (tr.gains["f_re1"], 0.0)]
    tuned, start = (cost_terms(flexarm.simulate(s), w) for s in (tr.scenario, base))
    assert tuned["total"] == pytest.approx(tr.cost, rel=1e-12)
    assert start["total"] == pytest.approx(tr.baseline_cost, rel=1e-12)
    assert tuned["adaptation_time"] < start["adaptation_time"]
