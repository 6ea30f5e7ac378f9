"""One scenario schema: the dataclass defaults are the core's, a partial dict means the
same scenario in Python and in the binding, the binding's errors name the dotted field,
and a batch gives one outcome per scenario."""

import math

import numpy as np
import pytest

import flexarm
from flexarm import _core
from flexarm import scenarios as sc
from flexarm.run import result as closed_loop

SHORT = {"t_end": 0.05, "dt_out": 0.01}


def _lists(v):
    """Tuples → lists at every level (the dataclasses' to_dict does the same)."""
    if isinstance(v, dict):
        return {k: _lists(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_lists(x) for x in v]
    return v


def _same(a, b, path=""):
    """Equal keys at every level, equal values of the same type (no 1 == 1.0 == True)."""
    if isinstance(b, dict):
        assert isinstance(a, dict), path
        assert set(a) == set(b), f"{path}: {set(a) ^ set(b)}"
        for k in b:
            _same(a[k], b[k], f"{path}.{k}" if path else k)
    elif isinstance(b, list):
        assert isinstance(a, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{path}[{i}]")
    else:
        assert type(a) is type(b) and a == b, f"{path}: {a!r} vs core {b!r}"


def test_every_dataclass_default_is_the_core_default():
    _same(sc.Scenario().to_dict(), _lists(_core.scenario_defaults()))
    # the optional controller model, when given, is a Plant with the plant defaults
    _same(sc.Plant().to_dict(), _lists(_core.scenario_defaults()["plant"]))


def test_core_defaults_hold_the_deliberate_choices():
    d = _core.scenario_defaults()
    assert d["payload"] == {"times": [], "masses": []}  # constant plant.payload_mass
    c = d["controller"]
    assert (c["kc1"], c["kc2"]) == (50.0, 10.0)
    # Routh test of the nominal adaptive loop s⁴ + a s³ + b s² + (Kc1 a + Kc2 b)/m s + Kc1 b/m
    # (a = g c1, b = g² c0, m = 1 + ka) with the default observer: 50/10 passes, 800/60 fails
    o = c["observer"]
    a, b, m = o["g"] * o["c1"], o["g"] ** 2 * o["c0"], 1 + c["ka"]
    for (kc1, kc2), stable in (((c["kc1"], c["kc2"]), True), ((800.0, 60.0), False)):
        roots = np.roots([1, a, b, (kc1 * a + kc2 * b) / m, kc1 * b / m])
        assert (roots.real.max() < 0) == stable


def test_partial_dict_is_the_same_scenario_in_python_and_in_the_binding():
    partial = {"plant": {"payload_mass": 0.8}, "controller": {"kind": "adaptive", "observer": {"g": 12}},
               "disturbance": {"kind": "exosystem"}, "t_end": 0.3}
    via_python = flexarm.simulate(sc.Scenario.from_dict(partial))
    direct = _core.simulate_scenario(partial)
    d = direct.pop("derived")  # the outputs computed from the record when asked
    direct |= {"tip": d.tip(direct["q"]), "energy": d.energy(direct["q"], direct["qd"], direct["payload"]),
               "adapted_frequency": d.adapted_frequency(direct["controller_state"])}
    direct |= d.loop_outputs(direct["t"], direct["q"], direct["qd"], direct["controller_state"], direct.pop("exosystem_state"),
                             direct["payload"])
    for key in closed_loop.ARRAYS:
        np.testing.assert_array_equal(getattr(via_python, key), direct[key], err_msg=key)
    assert via_python.stats == direct["stats"]
    # no payload schedule: constant plant.payload_mass; σ keeps its default first value
    assert np.all(direct["payload"] == 0.8) and np.all(direct["sigma"] == 1.0)


def test_toml_payload_mass_is_the_payload_that_runs(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("t_end = 0.02\ndt_out = 0.01\n[plant]\npayload_mass = 0.8\n")
    r = flexarm.simulate(sc.Scenario.from_toml(p))
    assert np.all(r.payload == 0.8)


def test_paper_factories_choose_their_payload():
    assert sc.nonadaptive().payload == sc.PayloadSchedule.paper() == sc.PayloadSchedule([1.0, 2.0], [0.2, 1.2, 0.5])
    assert sc.nonadaptive_smooth().payload == sc.PayloadSchedule.paper()
    for f in (sc.adaptive_case1, sc.adaptive_case2, sc.large_exosystem):
        assert f().payload == sc.PayloadSchedule.constant()


# ------------------------------------------------------------------ binding errors


@pytest.mark.parametrize(
    "data, exc, words",
    [
        ({"t_end": True}, TypeError, ["`t_end`", "a number", "bool"]),
        ({"controller": {"kp": False}}, TypeError, ["`controller.kp`", "a number", "bool"]),
        ({"t_end": None}, TypeError, ["`t_end`", "None"]),
        ({"t_end": "1"}, TypeError, ["`t_end`", "a number", "str"]),
        ({"plant": {"geometric_stiffening": 1}}, TypeError, ["`plant.geometric_stiffening`", "a bool", "int"]),
        ({"plant": {"elements": [10, 10.0]}}, TypeError, ["`plant.elements[1]`", "an integer", "float"]),
        ({"q0": [0, 0, "a", 0, 0]}, TypeError, ["`q0[2]`", "a number"]),
        ({"controller": {"internal_model": {"K": [1]}}}, TypeError, ["`controller.internal_model.K`"]),
        ({"controller": "pd"}, TypeError, ["`controller`", "dict"]),
        ({"reference": {"target": np.float64(0.3)}}, TypeError, ["`reference.target`", "a list of 2", "float64"]),
        ({"payload": {"masses": 0.5}}, TypeError, ["`payload.masses`", "a list", "float"]),
        ({"method": 5}, TypeError, ["`method`", "a string"]),
        ({"max_steps": 10**30}, flexarm.ParameterError, ["max_steps", "100000000000… (31 digits)"]),
        ({"t_end": 10**400}, flexarm.ParameterError, ["t_end", "float range"]),
        ({"plant": {"elements": [10, -2]}}, flexarm.ParameterError, ["plant.elements[1]", "-2", "1..=200"]),
        ({"reference": {"target": [1.0, 2.0, 3.0]}}, flexarm.ShapeError, ["reference.target", "(3,)", "(2,)"]),
        ({"plant": {"payload": 1.0}}, flexarm.ParameterError, ["plant.payload", "unknown key", "payload_mass"]),
        ({"controller": {"kind": "adaptive", "internal_model": {"K": -1.0}}}, flexarm.ParameterError,
         ["controller.internal_model.K", "-1", ">= 0"]),
        ({"controller": {"kind": "pd", "pd_kp": -1.0}}, flexarm.ParameterError, ["controller.pd_kp", "-1", "> 0"]),
        ({"controller": {"kind": "none", "vibration_gains": [1.0] * 6}}, flexarm.ParameterError,
         ["controller.vibration_gains", '"none"', '"nonadaptive"', '"adaptive"', '"pd"']),
        ({"controller": {"vibration_gains": [1.0] * 4}}, flexarm.ShapeError,
         ["controller.vibration_gains", "4 entries", "2 × 3 = 6", "joint"]),
        ({"q0": [0.0] * 3}, flexarm.ShapeError, ["q0"]),
        ({"controller": {"kind": "lqr"}}, flexarm.ParameterError, ["controller.kind", "lqr", '"pd"']),
    ],
)
def test_binding_errors_name_the_dotted_field(data, exc, words):
    with pytest.raises(exc) as ei:
        _core.simulate_scenario({**SHORT, **data})
    msg = str(ei.value)
    for w in words:
        assert w in msg, f"{w!r} not in {msg!r}"


def test_numpy_values_are_their_python_values():
    d = {"t_end": np.float64(0.05), "dt_out": 0.01, "max_steps": np.int64(100000),
         "controller": {"vibration_gains": np.zeros(6)}, "q0": np.zeros(5)}
    r = _core.simulate_scenario(d)
    assert r["status"] == "ok" and r["t"][-1] == 0.05


def test_the_scenario_path_names_the_field_too():
    with pytest.raises(TypeError, match=r"`controller\.observer\.g` must be a number, got bool"):
        flexarm.simulate(sc.adaptive_case1().replace(t_end=0.01).with_values({"controller.observer.g": True}))


# ------------------------------------------------------------------ per-scenario outcomes


def test_simulate_many_gives_one_outcome_per_scenario():
    good = sc.nonadaptive_smooth().replace(**SHORT)
    ss = [good, good.with_values({"controller.kp": -5.0}), good.with_values({"t_end": True}),
          good.with_values({"plant.reduction": "full", "method": "dopri5", "t_end": 10.0, "dt_out": 0.1}),
          good.with_values({"plant.payload_mass": 0.5})]
    out = flexarm.simulate_many(ss, threads=2)
    assert [r.status for r in out] == ["ok", "invalid", "invalid", "error", "ok"]
    assert out[1].message.startswith("ParameterError: scenario 1: ") and "controller.kp" in out[1].message
    assert out[2].message.startswith("TypeError: scenario 2: ") and "`t_end`" in out[2].message
    # the full FEM model is refused for an explicit dopri5 while running (stiffness guard;
    # the default method "auto" would switch to radau5 instead)
    assert out[3].message.startswith("UnsupportedError: scenario 3: ") and "radau5" in out[3].message
    assert out[1].t.size == 0 and not out[1].ok and out[1].scenario == ss[1]
    for i in (0, 4):
        alone = flexarm.simulate(ss[i])
        np.testing.assert_array_equal(out[i].q, alone.q)
        assert out[i].message is None and math.isfinite(out[i].wall_time) and out[i].wall_time > 0


def test_core_batch_error_entries():
    out = _core.simulate_scenarios([SHORT, {**SHORT, "dt_out": -1.0}])
    assert out[0]["status"] == "ok" and out[0]["wall_time"] > 0
    e = out[1]
    assert (e["status"], e["error_type"], e["index"]) == ("invalid", "ParameterError", 1)
    assert e["message"].startswith("scenario 1: ") and "dt_out" in e["message"]
    with pytest.raises(flexarm.ParameterError, match="threads"):
        _core.simulate_scenarios([SHORT], threads=0)
    with pytest.raises(flexarm.ParameterError, match="threads"):
        _core.simulate_scenarios([SHORT], threads=10**5)
    with pytest.raises(flexarm.ParameterError, match="threads"):
        _core.simulate_scenarios([SHORT], threads=10**30)
    with pytest.raises(TypeError, match="threads"):
        _core.simulate_scenarios([SHORT], threads=True)


def test_core_batch_metrics_and_summaries_without_arrays():
    """metrics= adds the core's run metrics to each result dict (NaN for a run that did
    not end ok), arrays=False leaves out exactly the arrays and signals: the summary
    entries and metric values are the same objects' values bit for bit; an unknown
    metric name is a ParameterError naming `metrics` and the known names."""
    diverging = {**SHORT, "controller": {"kind": "adaptive", "kc1": 1e5, "kc2": 1.0}, "t_end": 1.0, "rtol": 1e-6}
    batch = [SHORT, diverging, {**SHORT, "dt_out": -1.0}]
    names = ["itae", "overshoot_1", "control_energy"]
    full = _core.simulate_scenarios(batch, record=["light", "tip"], metrics=names)
    bare = _core.simulate_scenarios(batch, record=["light", "tip"], metrics=names, arrays=False)
    assert full[1]["status"] == "diverged" and all(math.isnan(v) for v in full[1]["metrics"].values())
    assert full[2] == bare[2] and full[2]["status"] == "invalid"
    r = closed_loop.result_from_core(None, full[0])
    assert full[0]["metrics"]["control_energy"] == flexarm.analysis.control_energy(r.t, r.tau)
    arrays = set(closed_loop.ARRAYS) | {"signals"}
    for f, b in zip(full[:2], bare[:2]):
        assert set(b) == set(f) - arrays
        for k in b:
            assert closed_loop._same(b[k], f[k]) or k == "wall_time", k
    with pytest.raises(flexarm.ParameterError, match="metrics.*no_such.*max_tip_deflection"):
        _core.simulate_scenarios([SHORT], metrics=["no_such"])
