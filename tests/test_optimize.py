"""flexarm.optimize.minimize: BB-BC on Python callables (SPEC 5)."""

import math

import numpy as np
import pytest

from flexarm.optimize import OptimizeResult, minimize

X_STAR = np.array([0.7, -1.3, 2.1])


def quadratic(x):
    # Known minimum 3.0 at X_STAR, anisotropic.
    return 3.0 + float(np.sum(np.array([1.0, 4.0, 0.5]) * (x - X_STAR) ** 2))


BOUNDS = [(-3.0, 3.0)] * 3


def test_quadratic_minimum_to_tolerance():
    r = minimize(quadratic, bounds=BOUNDS, population=40, iterations=300, seed=1)
    assert isinstance(r, OptimizeResult)
    assert r.fun == pytest.approx(3.0, abs=1e-4)
    np.testing.assert_allclose(r.x, X_STAR, atol=1e-2)
    assert r.fun == quadratic(r.x)
    assert r.nfev == 40 * 300 and r.nit == 300 and r.nfail == 0
    assert r.stop_reason == "max_iterations"


def test_best_crunch_and_off_centre_optimum():
    x0 = np.array([2.8, -2.9])
    r = minimize(lambda x: float(np.sum((x - x0) ** 2)), bounds=[(-3, 3), (-3, 3)], crunch="best", iterations=200, population=30)
    assert r.fun < 1e-4
    np.testing.assert_allclose(r.x, x0, atol=1e-2)


def test_same_seed_identical_results_other_seed_differs():
    kw = dict(population=20, iterations=50, seed=42)
    a = minimize(quadratic, bounds=BOUNDS, **kw)
    b = minimize(quadratic, bounds=BOUNDS, **kw)
    assert a.x.tobytes() == b.x.tobytes() and a.fun == b.fun
    for name in ("best_f", "iteration_best_f", "spread", "nfev", "nfail", "best_x", "centre"):
        assert getattr(a.history, name).tobytes() == getattr(b.history, name).tobytes(), name
    c = minimize(quadratic, bounds=BOUNDS, population=20, iterations=50, seed=43)
    assert c.x.tobytes() != a.x.tobytes()


def test_history_shapes_and_monotone_best():
    r = minimize(quadratic, bounds=BOUNDS, population=10, iterations=25)
    h = r.history
    assert h.best_x.shape == (25, 3) and h.centre.shape == (25, 3)
    np.testing.assert_array_equal(h.iteration, np.arange(1, 26))
    np.testing.assert_array_equal(h.nfev, 10 * np.arange(1, 26))
    assert np.all(np.diff(h.best_f) <= 0)
    assert h.best_f[-1] == r.fun
    assert np.all(h.iteration_best_f >= h.best_f)


def test_evaluation_budget_exact():
    calls = []

    def f(x):
        calls.append(1)
        return quadratic(x)

    r = minimize(f, bounds=BOUNDS, population=16, iterations=1000, max_evaluations=101)
    assert len(calls) == 101 and r.nfev == 101
    assert r.nit == math.ceil(101 / 16)
    assert r.stop_reason == "max_evaluations"


def test_nan_is_penalised_and_counted():
    seen = {"bad": 0}

    def f(x):
        if x[0] > 1.0:
            seen["bad"] += 1
            return float("nan")
        if x[0] < -2.0:
            seen["bad"] += 1
            return math.inf
        return quadratic(x)

    r = minimize(f, bounds=BOUNDS, population=30, iterations=100)
    assert r.nfail == seen["bad"] > 0
    assert r.history.nfail[-1] == r.nfail
    assert math.isfinite(r.fun) and r.fun < 3.01


def test_exception_in_fun_propagates_and_stops():
    calls = []

    def f(x):
        calls.append(1)
        if len(calls) == 5:
            raise RuntimeError("simulation blew up")
        return quadratic(x)

    with pytest.raises(RuntimeError, match="simulation blew up"):
        minimize(f, bounds=BOUNDS, population=10, iterations=100)
    assert len(calls) == 5


def test_non_float_return_raises_type_error():
    with pytest.raises(TypeError):
        minimize(lambda x: "cheap", bounds=BOUNDS, iterations=2)


def test_callback_sees_records_and_can_stop():
    recs = []

    def cb(intermediate_result):
        recs.append(intermediate_result)
        return intermediate_result.nit == 3

    r = minimize(quadratic, bounds=BOUNDS, population=8, iterations=100, callback=cb)
    assert [q.nit for q in recs] == [1, 2, 3]
    assert [q.nfev for q in recs] == [8, 16, 24]
    assert r.stop_reason == "callback" and r.nit == 3 and r.nfev == 24
    assert not r.success and r.status == 2
    assert set(recs[0]) >= {"fun", "x", "centre", "spread", "nfev", "nfail"}
    assert recs[-1].fun == r.fun

    # SciPy's other convention: raising StopIteration stops too.
    def stop_at_2(intermediate_result):
        if intermediate_result.nit == 2:
            raise StopIteration

    assert minimize(quadratic, bounds=BOUNDS, population=8, iterations=100, callback=stop_at_2).nit == 2


def test_tolerance_stop():
    r = minimize(quadratic, bounds=BOUNDS, population=20, iterations=100000, tol=1e-3)
    assert r.stop_reason == "tolerance"
    assert r.history.spread[-1] < 1e-3 <= r.history.spread[-2]


def test_progress_off_and_forced(capsys):
    pytest.importorskip("tqdm")
    r = minimize(quadratic, bounds=BOUNDS, population=5, iterations=7, progress=True)
    assert r.nit == 7
    assert "BB-BC" in capsys.readouterr().err
    minimize(quadratic, bounds=BOUNDS, population=5, iterations=7, progress=False)
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize(
    "bounds, kwargs, field",
    [
        ([(0.0, 1.0), (2.0, 1.0)], {}, "lower[1]"),
        ([(1.0, 1.0)], {}, "lower[0]"),
        ([(0.0, math.inf)], {}, "upper[0]"),
        ([(math.nan, 1.0)], {}, "lower[0]"),
        ([0.0, 1.0], {}, "bounds"),
        ([], {}, "bounds"),
        ([(0.0, 1.0)], {"population": 0}, "population"),
        ([(0.0, 1.0)], {"alpha": 0.0}, "alpha"),
        ([(0.0, 1.0)], {"alpha": -2.0}, "alpha"),
        ([(0.0, 1.0)], {"iterations": 0}, "iterations"),
        ([(0.0, 1.0)], {"iterations": True}, "iterations"),
        ([(0.0, 1.0)], {"population": 10**9}, "population"),
        ([(0.0, 1.0)] * 100, {"population": 10**6}, "population"),
        ([(0.0, 1.0)], {"workers": 0}, "workers"),
        ([(0.0, 1.0)], {"method": "nelder-mead"}, "method"),
        ([(0.0, 1.0)], {"max_evaluations": 0}, "max_evaluations"),
        ([(0.0, 1.0)], {"tol": -1.0}, "tol"),
        ([(0.0, 1.0)], {"crunch": "median"}, "crunch"),
        ([(0.0, 1.0)], {"seed": -1}, "seed"),
    ],
)
def test_bad_input_raises_value_error_naming_field(bounds, kwargs, field):
    with pytest.raises(ValueError) as e:
        minimize(quadratic, bounds=bounds, **kwargs)
    assert f"`{field}`" in str(e.value)


def test_scipy_conventions_args_x0_vectorized_workers_and_result_class():
    scipy_optimize = pytest.importorskip("scipy.optimize")
    kw = dict(bounds=BOUNDS, population=12, iterations=30, seed=3)
    ref = minimize(quadratic, **kw)
    assert isinstance(ref, scipy_optimize.OptimizeResult)
    assert ref["x"] is ref.x and ref.success and ref.status == 0 and "iterations" in ref.message
    # args: fun(x, *args).
    got = set()
    with_args = minimize(lambda x, a, b: got.add((a, b)) or quadratic(x), args=(2, "k"), **kw)
    assert got == {(2, "k")} and with_args.x.tobytes() == ref.x.tobytes()
    # vectorized: X of shape (d, S), SciPy's layout; same costs → same bits.
    shapes = []

    def vec(X):
        shapes.append(X.shape)
        return 3.0 + np.sum(np.array([1.0, 4.0, 0.5])[:, None] * (X - X_STAR[:, None]) ** 2, axis=0)

    v = minimize(vec, vectorized=True, **kw)
    assert set(shapes) == {(3, 12)}
    np.testing.assert_allclose(v.x, ref.x, rtol=0, atol=1e-15)
    # workers as a map-like callable sees every candidate once.
    seen = []

    def mapper(f, xs):
        seen.extend(xs)
        return map(f, xs)

    w = minimize(quadratic, workers=mapper, **kw)
    assert len(seen) == 12 * 30 and w.x.tobytes() == ref.x.tobytes()
    # x0 replaces the first candidate of the first population.
    first = []
    minimize(lambda x: first.append(x.copy()) or quadratic(x), x0=X_STAR, bounds=BOUNDS, population=4, iterations=1)
    np.testing.assert_array_equal(first[0], X_STAR)
    with pytest.raises(ValueError, match="`x0\\[1\\]`"):
        minimize(quadratic, x0=[0.0, 5.0, 0.0], bounds=BOUNDS)
    with pytest.raises(ValueError, match="`bounds`"):
        minimize(quadratic, BOUNDS)  # the old positional bounds are refused, not read as x0
    with pytest.raises(ValueError, match="`bounds`"):
        minimize(quadratic)


def test_ask_tell_equals_minimize():
    from flexarm.optimize import BBBC

    ref = minimize(quadratic, bounds=BOUNDS, population=9, iterations=20, seed=4)
    es = BBBC(BOUNDS, population=9, iterations=20, seed=4)
    n = 0
    while not es.stop():
        X = es.ask()
        assert X.shape == (9, 3)
        es.tell(X, [quadratic(x) for x in X])
        n += 1
    assert n == 20 and es.stop() == "max_iterations"
    assert es.result.x.tobytes() == ref.x.tobytes() and es.result.fun == ref.fun
    np.testing.assert_array_equal(es.result.history.centre, ref.history.centre)
    es2 = BBBC(BOUNDS, population=3)
    with pytest.raises(ValueError, match="solutions"):
        es2.tell(np.zeros((3, 3)), [1.0, 2.0, 3.0])


@pytest.mark.parametrize("method, module", [("cma", "cma"), ("de", "scipy")])
def test_other_optimizers_through_the_same_interface(method, module):
    pytest.importorskip(module)
    r = minimize(quadratic, bounds=BOUNDS, method=method, population=20, iterations=100, seed=0)
    assert r.method == method and r.nfev <= 20 * 100
    assert r.fun == quadratic(r.x)
    assert r.fun == pytest.approx(3.0, abs=1e-8)
    np.testing.assert_allclose(r.x, X_STAR, atol=1e-4)
    assert r.history.nfev[-1] == r.nfev and np.all(np.diff(r.history.best_f) <= 0)
    again = minimize(quadratic, bounds=BOUNDS, method=method, population=20, iterations=100, seed=0)
    assert again.x.tobytes() == r.x.tobytes()


def test_every_failed_evaluation_warns():
    from flexarm.errors import FailedCostWarning

    with pytest.warns(FailedCostWarning, match="Every one of the 20 evaluations failed"):
        r = minimize(lambda x: math.nan, bounds=BOUNDS, population=10, iterations=2)
    assert not r.success and r.status == 3 and r.nfail == 20
