"""Tests of flexarm.sweep: scenario sets, embedded runs, trajectory store, Dask LocalCluster
(bit-identical metrics, a 1,000-scenario sweep, a worker killed mid-sweep)."""

import math
import os
import signal
import sys
import threading
import time

import numpy as np
import pytest

import flexarm as fa
from flexarm import scenarios as sc
from flexarm import sweep
from flexarm.sweep import metrics as sweep_metrics, worker as sweep_worker
from flexarm.run import result as closed_loop

from _metric_reference import reference_row

try:
    import pandas as pd
except ImportError:  # only the tests that build tables need it
    pd = None
needs_pandas = pytest.mark.skipif(pd is None, reason="needs pandas (pip install 'flexarm[test]')")
try:
    import distributed  # noqa: F401
except ImportError:
    distributed = None
needs_dask = pytest.mark.skipif(distributed is None, reason="needs dask.distributed (pip install 'flexarm[dask]')")

# Metric columns that must agree bit for bit between executors (wall_time, worker and
# batch numbering legitimately differ).
VOLATILE = {"wall_time", "worker", "batch"}


def short(**edits):
    s = sc.nonadaptive_smooth().replace(t_end=0.3, dt_out=0.01, payload=sc.PayloadSchedule.constant())
    return s.with_values(edits) if edits else s


def diverging():
    # adaptive loop with absurd stabiliser gains: diverges at t ≈ 0.56 s (a few ms of CPU)
    return short(**{"controller.kind": "adaptive", "controller.kc1": 1e5, "controller.kc2": 1.0,
                    "t_end": 1.0, "rtol": 1e-6})


def invalid():
    return short(**{"plant.payload_mass": -1.0})


def mixed_set(n_grid=20):
    ss = sweep.grid(short(), {"plant.payload_mass": np.linspace(0.1, 2.0, n_grid)})
    return ss + sweep.ScenarioSet([invalid(), diverging()])


def comparable(df):
    return df[[c for c in df.columns if c not in VOLATILE]]


def assert_bit_identical(a, b):
    a, b = comparable(a), comparable(b)
    assert list(a.columns) == list(b.columns)
    assert a.index.equals(b.index)
    for c in a.columns:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        if x.dtype.kind == "f":
            assert np.array_equal(x, y, equal_nan=True), c
            assert np.array_equal(np.signbit(x), np.signbit(y)), c
        else:
            na = pd.isna(a[c]).to_numpy()
            assert np.array_equal(na, pd.isna(b[c]).to_numpy()), c
            assert list(x[~na]) == list(y[~na]), c


# ----------------------------------------------------------------------- scenario sets


def test_grid_is_c_ordered_product_with_parameter_columns():
    ss = sweep.grid(short(), {"plant.payload_mass": [0.1, 0.5, 1.0], "controller.kp": np.array([400.0, 800.0])})
    assert len(ss) == 6
    assert ss.params["plant.payload_mass"] == [0.1, 0.1, 0.5, 0.5, 1.0, 1.0]
    assert ss.params["controller.kp"] == [400.0, 800.0] * 3
    assert [s.plant.payload_mass for s in ss] == ss.params["plant.payload_mass"]
    assert all(type(s.controller.kp) is float for s in ss)
    zipped = sweep.grid(short(), {("reference.target", "controller.kd"): [((1.0, -1.0), 50.0), ((0.5, 0.5), 70.0)]})
    assert zipped[1].reference.target == (0.5, 0.5) and zipped[1].controller.kd == 70.0
    assert zipped.param_rows()[0] == {"reference.target[0]": 1.0, "reference.target[1]": -1.0, "controller.kd": 50.0}
    with pytest.raises(ValueError, match="plant.no_such"):
        sweep.grid(short(), {"plant.no_such": [1, 2]})
    with pytest.raises(ValueError, match="no values"):
        sweep.grid(short(), {"plant.payload_mass": []})


def test_monte_carlo_is_reproducible_and_per_parameter_streams():
    d = {"plant.payload_mass": ("uniform", 0.1, 2.0), "plant.coulomb_friction": ("normal", 0.07, 0.01)}
    a = sweep.monte_carlo(short(), d, 50, seed=7)
    b = sweep.monte_carlo(short(), dict(reversed(list(d.items()))), 50, seed=7)
    assert a.params == b.params and [s.to_dict() for s in a] == [s.to_dict() for s in b]
    alone = sweep.monte_carlo(short(), {"plant.payload_mass": ("uniform", 0.1, 2.0)}, 80, seed=7)
    assert alone.params["plant.payload_mass"][:50] == a.params["plant.payload_mass"]  # other params, n: no effect
    assert sweep.monte_carlo(short(), d, 50, seed=8).params != a.params
    m = np.array(a.params["plant.payload_mass"])
    assert m.min() >= 0.1 and m.max() <= 2.0
    q0 = sweep.monte_carlo(short(), {"q0": lambda rng, n: rng.normal(0, 1e-3, (n, 5))}, 3, seed=1)
    assert len(q0[2].q0) == 5 and q0.param_rows()[0]["q0[2]"] == q0[0].q0[2]
    with pytest.raises(ValueError, match="unknown kind"):
        sweep.monte_carlo(short(), {"plant.payload_mass": ("gamma", 1, 2)}, 3)


def test_rebuilding_from_wire_dicts_equals_from_dict():
    ss = (sweep.grid(short(), {"plant.payload_mass": [0.2, 0.9], "controller.kind": ["nonadaptive", "adaptive"]})
          + sweep.monte_carlo(sc.adaptive_case1(), {"controller.model": ("choice", [None, sc.Plant(payload_mass=0.5)])},
                              6, seed=2)
          + sweep.ScenarioSet([sc.get(n) for n in sc.SCENARIOS]))
    dicts = [s.to_dict() for s in ss]
    rebuilt = sweep_worker._rebuild(dicts)
    assert rebuilt == [sc.Scenario.from_dict(d) for d in dicts] == ss.scenarios


# ----------------------------------------------------------------------- embedded runs


@needs_pandas
def test_embedded_rows_in_order_with_statuses_and_failed_rows():
    ss = mixed_set(10)
    res = sweep.run(ss, batch_size=4, metrics=["overshoot", "itae", "control_energy", "residual_vibration", "t_fail"])
    t = res.table
    assert list(t.index) == list(range(12)) and res.n_batches == 3
    assert list(t["status"]) == ["ok"] * 10 + ["invalid", "diverged"]
    assert "payload_mass" in t.loc[10, "message"] and "ParameterError" in t.loc[10, "message"]
    assert np.allclose(t["plant.payload_mass"][:10], np.linspace(0.1, 2.0, 10))
    perf = ["overshoot_1", "overshoot_2", "itae", "control_energy", "residual_vibration"]
    assert t.loc[:9, perf].notna().all().all()
    assert t.loc[10:, perf].isna().all().all()  # failed runs: NaN metrics, but a row
    assert 0.5 < t.loc[11, "t_fail"] < 1.0 and math.isnan(t.loc[0, "t_fail"])
    # metrics equal a direct simulation + flexarm.analysis
    r = fa.simulate(ss[3])
    assert t.loc[3, "itae"] == float(np.sum(fa.analysis.itae(r.t, r.error)))
    assert t.loc[3, "control_energy"] == fa.analysis.control_energy(r.t, r.tau)
    assert res.statuses == {"ok": 10, "invalid": 1, "diverged": 1}


def test_core_metrics_equal_the_analysis_formulas_bit_for_bit():
    """Every performance metric, computed by the core inside the parallel run, equals
    the same formula written with flexarm.analysis on an individual flexarm.simulate
    run (full record) bit for bit: quintic and step references, a residual window that
    falls back to the second half, a zero step (NaN), a diverged run (NaN); with the
    light record plus the tip and with the full record (within_envelope asks for it)."""
    base = short()
    q0 = base.q0 if base.q0 is not None else (0.0, 0.0)
    cases = [base, short(**{"plant.payload_mass": 1.7}), short(**{"reference.kind": "step"}),
             short(**{"reference.duration": 0.295}),
             short(**{"reference.target": (base.reference.target[0], float(q0[1]))}), diverging()]
    names = [m for m in sweep.METRICS if m in sweep_metrics._PERF]
    assert len(names) == 18
    for extra in ([], ["within_envelope"]):
        res = sweep.run(cases, metrics=names + extra, progress=False, threads=2)
        for i, s in enumerate(cases):
            want = reference_row(fa.simulate(s), names)
            got = {k: res.rows[i][k] for k in names}
            assert np.array_equal(np.array(list(got.values())), np.array(list(want.values())), equal_nan=True), \
                (i, {k: (got[k], want[k]) for k in names if not (got[k] == want[k] or got[k] != got[k] == want[k] != want[k])})
    row = res.rows
    assert all(math.isnan(row[5][k]) for k in names) and row[5]["status"] == "diverged"
    assert math.isnan(row[4]["overshoot_2"]) and not math.isnan(row[4]["overshoot_1"])  # zero step of joint 2


@needs_pandas
def test_embedded_results_do_not_depend_on_threads_or_batching():
    ss = mixed_set(12)
    a = sweep.run(ss, threads=1, batch_size=5).table
    b = sweep.run(ss, threads=2, batch_size=64).table
    assert_bit_identical(a, b)


@needs_pandas
def test_callable_metrics_and_their_errors():
    def tip_x_end(r):
        return {"tip_x_end": float(r.tip[-1, 0])}

    def broken(r):
        raise RuntimeError("boom")

    res = sweep.run([short(), diverging()], metrics=["itae", tip_x_end, broken])
    t = res.table
    assert t.loc[0, "tip_x_end"] == fa.simulate(short()).tip[-1, 0]
    assert "boom" in t.loc[0, "message"] and t.loc[0, "status"] == "ok"
    assert math.isnan(t.loc[1, "tip_x_end"])
    with pytest.raises(ValueError, match="unknown metric"):
        sweep.run([short()], metrics=["no_such_metric"])


def test_trajectory_store_round_trip(tmp_path):
    ss = mixed_set(5)
    sweep.run(ss, keep="trajectories", out_dir=tmp_path / "store", batch_size=3)
    files = sorted(p.name for p in (tmp_path / "store").iterdir())
    assert files == ["batch_00000.npz", "batch_00001.npz", "batch_00002.npz", "sweep.json"]
    store = sweep.open_trajectories(tmp_path / "store")
    assert len(store) == 7
    r = store[4]
    ref = fa.simulate(ss[4])
    for k in closed_loop.ARRAYS:
        a, b = getattr(r, k), getattr(ref, k)
        assert (a is None and b is None) or np.array_equal(a, b), k
    assert r.scenario == ss[4] and r.status == "ok"
    assert store[5] is None and store.meta(5)["status"] == "invalid"
    d = store[6]
    assert d.status == "diverged" and 0 < d.t.size < 101
    assert [i for i, _ in store.iter_results()] == [0, 1, 2, 3, 4, 6]


@needs_pandas
def test_export_csv_parquet_and_missing_parquet_engine(tmp_path, monkeypatch):
    res = sweep.run(mixed_set(4), metrics=["itae", "peak_torque"])
    res.to_csv(tmp_path / "t.csv")
    back = pd.read_csv(tmp_path / "t.csv", index_col="run")
    assert list(back["status"]) == list(res.table["status"])
    if sys.modules.get("pyarrow") is not None or _has("pyarrow"):
        res.to_parquet(tmp_path / "t.parquet")
        assert pd.read_parquet(tmp_path / "t.parquet")["itae"].equals(res.table["itae"])
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "fastparquet", None)
    with pytest.raises(ImportError, match="pyarrow"):
        res.to_parquet(tmp_path / "u.parquet")


def _has(mod):
    import importlib.util

    return importlib.util.find_spec(mod) is not None


def test_population_evaluator_embedded():
    ev = sweep.population_evaluator(threads=2, arrays=("q", "theta_ref", "tau"), invalid="result")
    pop = [short(), short(**{"controller.kp": -5.0}), diverging()]
    out = ev(pop)
    assert [r.status for r in out] == ["ok", "invalid", "diverged"]
    assert np.array_equal(out[0].q, fa.simulate(short()).q) and out[0].tip is None
    assert "controller.kp" in out[1].message and out[1].t.size == 0
    with pytest.raises(fa.ParameterError, match="scenario 1 of the population"):
        sweep.population_evaluator()(pop)


def test_population_evaluator_fits_optimize_tune():
    from flexarm import optimize

    if not (hasattr(optimize, "tune") and hasattr(fa._core, "tune_cost")):
        pytest.skip("optimize.tune(evaluator=...) is not in this build")
    s = short(**{"controller.kind": "adaptive", "controller.kc1": 50.0, "controller.kc2": 10.0, "t_end": 0.5})
    kw = dict(params=("kc1", "kc2"), bounds=((10.0, 200.0), (1.0, 30.0)), population=6, iterations=2, seed=3)
    a = optimize.tune(s, evaluator=fa.simulate_many, **kw)
    b = optimize.tune(s, evaluator=sweep.population_evaluator(threads=2, arrays=("q", "theta_ref", "tau")), **kw)
    assert a.gains == b.gains and a.cost == b.cost and a.nfail == b.nfail


@needs_pandas
def test_cli_embedded(tmp_path, capsys):
    out = tmp_path / "cli.csv"
    rc = sweep.main(["--scenario", "nonadaptive-smooth", "--set", "t_end=0.3", "--set", "dt_out=0.01",
                     "--set", 'payload={"times": [], "masses": []}', "--grid", "plant.payload_mass=0.1:2:5",
                     "--metrics", "itae,overshoot", "--out", str(out)])
    assert rc == 0
    t = pd.read_csv(out)
    assert len(t) == 5 and set(t["status"]) == {"ok"} and "overshoot_2" in t.columns


# ----------------------------------------------------------------------- Dask LocalCluster

@pytest.fixture(scope="module")
def cluster():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=":0") as lc:
        with Client(lc) as client:
            yield lc, client


@needs_pandas
@needs_dask
def test_dask_bit_identical_to_embedded_on_1000_scenarios(cluster):
    _, client = cluster
    ss = sweep.grid(short(), {"plant.payload_mass": np.linspace(0.1, 2.0, 998)})
    ss = ss[:500] + sweep.ScenarioSet([invalid(), diverging()]) + ss[500:]
    assert len(ss) == 1000
    metrics = list(sweep.DEFAULT_METRICS) + ["t_fail", "steps", "within_envelope", "worker"]
    dask_res = sweep.run(ss, metrics=metrics, client=client, batch_size=50)
    emb = sweep.run(ss, metrics=metrics, threads=2)
    t = dask_res.table
    assert list(t.index) == list(range(1000)) and dask_res.n_batches == 20
    assert t.loc[500, "status"] == "invalid" and t.loc[501, "status"] == "diverged"
    assert (t["status"] == "ok").sum() == 998
    assert len(set(t["worker"].dropna())) == 2  # both worker processes took part
    assert_bit_identical(t, emb.table)


@needs_pandas
@needs_dask
def test_dask_trajectories_and_population_evaluator(cluster, tmp_path):
    _, client = cluster
    ss = mixed_set(6)
    res = sweep.run(ss, client=client, keep="trajectories", out_dir=tmp_path / "d", batch_size=2)
    store = res.trajectories
    assert np.array_equal(store[2].q, fa.simulate(ss[2]).q)
    ev = sweep.population_evaluator(client=client, invalid="result")
    out = ev(list(ss))
    assert [r.status for r in out] == list(res.table["status"])
    assert all(np.array_equal(a.tau, fa.simulate(s).tau) for a, s in zip(out[:6], ss[:6]))


@needs_pandas
@needs_dask
def test_killed_worker_mid_sweep_still_yields_every_row(tmp_path):
    from distributed import Client, LocalCluster

    ss = sweep.grid(short(t_end=1.0), {"plant.payload_mass": np.linspace(0.1, 2.0, 400)})
    emb = sweep.run(ss, metrics=["itae", "final_error", "worker"], threads=2)
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=":0") as lc, \
            Client(lc) as client:
        pids = sorted(client.run(os.getpid).values())
        out_dir = tmp_path / "kill"
        state = {}

        def killer():
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:  # wait until the sweep is under way
                if out_dir.exists() and len(list(out_dir.glob("batch_*.npz"))) >= 3:
                    break
                time.sleep(0.01)
            state["done_at_kill"] = len(list(out_dir.glob("batch_*.npz")))
            os.kill(pids[0], signal.SIGKILL)
            state["killed"] = True

        th = threading.Thread(target=killer)
        th.start()
        res = sweep.run(ss, metrics=["itae", "final_error", "worker"], client=client, batch_size=5,
                        keep="trajectories", out_dir=out_dir)
        th.join()
        new_pids = sorted(client.run(os.getpid).values())
    assert state["killed"] and state["done_at_kill"] < res.n_batches  # killed mid-sweep
    assert pids[0] not in new_pids  # the nanny started a fresh worker process
    t = res.table
    assert list(t.index) == list(range(400)) and list(t["status"]) == ["ok"] * 400
    assert_bit_identical(t, emb.table)
    assert len(list(out_dir.glob("batch_*.npz"))) == res.n_batches


def _pd_statespace(s):
    """The built-in PD τ = −Kp' e − Kd' ė of ``s`` as a static state-space controller."""
    kp, kd = s.controller.pd_kp, s.controller.pd_kd
    D = np.hstack([-kp * np.eye(2), -kd * np.eye(2)])
    return fa.controllers.statespace(np.zeros((0, 0)), np.zeros((0, 4)), np.zeros((2, 0)), D, inputs=["e", "e_dot"])


def pd_set():
    base = short(**{"controller.kind": "pd", "plant.coulomb_friction": 0.0})
    return sweep.grid(base, {"plant.payload_mass": [0.1, 0.5, 1.0, 2.0]})


def test_sweep_records_the_light_set_plus_what_the_metrics_read():
    resolve = sweep_metrics.resolve_metrics
    assert sweep_metrics.record_for(resolve(None), "metrics") == ["light", "tip"]  # residual_vibration
    assert sweep_metrics.record_for(resolve(["itae", "overshoot"]), "metrics") == "light"
    assert sweep_metrics.record_for(resolve(["itae", "within_envelope"]), "metrics") is None
    assert sweep_metrics.record_for(resolve([lambda r: 1.0]), "metrics") is None
    assert sweep_metrics.record_for(resolve(["itae"]), "trajectories") is None
    with pytest.raises(ValueError, match=r"record.*lacks tip"):
        sweep.run(pd_set()[:1], metrics=["residual_vibration"], record="light", progress=False)
    # the default metrics from the light record are those of full runs
    ss = pd_set()[:2]
    light = sweep.run(ss, progress=False)
    full = sweep.run(ss, record="full", progress=False)
    keys = [k for k in light.rows[0] if k not in VOLATILE]
    np.testing.assert_equal([[r[k] for k in keys] for r in light.rows], [[r[k] for k in keys] for r in full.rows])


@needs_dask
def test_dask_sweep_with_a_state_space_controller(cluster):
    """A state-space controller ships to the workers as scenario data: the Dask rows
    equal the embedded rows bit for bit, and (a static PD gain) the built-in PD's."""
    _, client = cluster
    ss = pd_set()
    c = _pd_statespace(ss[0])
    names = ["itae", "final_error_1", "final_error_2", "control_energy", "residual_vibration"]
    on_dask = sweep.run(ss, metrics=names, controller=c, client=client, batch_size=2, progress=False)
    embedded = sweep.run(ss, metrics=names, controller=c, progress=False)
    builtin = sweep.run(ss, metrics=names, progress=False)
    strip = lambda res: [{k: v for k, v in r.items() if k not in VOLATILE} for r in res.rows]  # noqa: E731
    assert all(r["status"] == "ok" for r in on_dask.rows)
    np.testing.assert_equal(strip(on_dask), strip(embedded))
    # D u adds only exact zeros to the PD's −Kp' e − Kd' ė: the same run, bit for bit
    np.testing.assert_equal(strip(on_dask), strip(builtin))


def test_batches_go_to_the_core_as_edits_of_their_first_scenario():
    """A batch reaches the core as its first scenario's dict and each scenario's dotted
    edits of it, found by identity (``with_values``/``replace`` keep the rest), and runs
    bit for bit as the whole dicts do; a non-finite value (JSON has none) sends whole
    dicts; an edit of the wrong type is reported naming its field, and a first scenario
    that does not parse leaves the others running."""
    from flexarm import _core
    from flexarm.scenarios.wire import wire_dicts as _wire_dicts, wire_edits as _wire_edits

    base = sc.nonadaptive_smooth().replace(t_end=0.2)
    ss = [base, base.with_values({"plant.payload_mass": 0.8}), base.with_values({"controller.kind": "pd"}),
          base.replace(t_end=0.25)]
    first, edits = _wire_edits(ss)
    assert first == base.to_dict()
    assert edits == [{}, {"plant.payload_mass": 0.8}, {"controller.kind": "pd"}, {"t_end": 0.25}]
    via_edits = _core.simulate_scenarios(edits, base=first, record="light")
    whole = _core.simulate_scenarios(_wire_dicts(ss), record="light")
    for a, b in zip(via_edits, whole):
        for key in ("t", "q", "qd", "tau", "theta_ref"):
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        assert a["stats"] == b["stats"] and a["status"] == b["status"] == "ok"
    assert _wire_edits([base, base.with_values({"reference.target": [math.inf, 0.0]})]) is None
    bad = fa.simulate_many([base, base.replace(t_end=True)])
    assert bad[0].ok and bad[1].status == "invalid"
    assert bad[1].message.startswith("TypeError: scenario 1: ") and "`t_end`" in bad[1].message
    bad_first = fa.simulate_many([base.replace(t_end=True), base])  # the base itself does not parse
    assert bad_first[0].status == "invalid" and "`t_end`" in bad_first[0].message and bad_first[1].ok
