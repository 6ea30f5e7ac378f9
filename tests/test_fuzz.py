"""Fuzzing the public Python surface with hypothesis.

Every entry point gets arbitrary values for its arguments (wrong types, bools, None,
NaN/inf, huge and negative numbers, absurd but finite magnitudes, unknown names). The
contract checked on every case:

* no panic (``pyo3_runtime.PanicException``), no hang (hypothesis ``deadline``), no
  other exception type than ``ValueError``/``TypeError``/``flexarm.FlexarmError``;
* an error names the field: its message contains one of the argument or key names
  the case gave (as the user wrote them);
* a result that claims success is finite (``ok`` runs, models, frequencies,
  linearisations, optimiser results).

Size: ``FLEXARM_FUZZ_EXAMPLES`` cases per entry point (default 300: 2,400 per run in
CI, ~30 s); the long local job is ``FLEXARM_FUZZ_EXAMPLES=2500 pytest tests/test_fuzz.py``
(20,000). ``FLEXARM_FUZZ_REPORT=path.json`` writes the counts per entry point.
"""

import json
import math
import os
import re
from collections import Counter, defaultdict

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import flexarm as fa  # noqa: E402
from flexarm import optimize, sweep  # noqa: E402
from flexarm import scenarios as sc  # noqa: E402

EXAMPLES = int(os.environ.get("FLEXARM_FUZZ_EXAMPLES", "300"))
FUZZ = settings(max_examples=EXAMPLES, deadline=10_000, database=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much])
COUNTS: dict = defaultdict(Counter)

PARAM_KEYS = ["link_lengths", "youngs_modulus", "density", "area", "area_moment", "hub_inertia", "payload_mass",
              "payload_inertia", "joint2_mass", "joint2_stator_inertia", "joint2_rotor_inertia", "viscous_friction",
              "coulomb_friction", "friction_epsilon", "elements", "geometric_stiffening", "modal_damping",
              "rayleigh_damping"]

# Numbers of every kind a user (or a bug upstream) can pass.
wild_number = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=1e-12, max_value=1e12),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1.0, 5e-324, 1.7976931348623157e308]),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.integers(min_value=-3, max_value=40),
    st.booleans(),
)
wild = st.one_of(wild_number, st.none(), st.text(max_size=3), st.lists(wild_number, max_size=3),
                 st.tuples(wild_number, wild_number), st.dictionaries(st.text(max_size=2), wild_number, max_size=1))


def _run(entry: str, fn, names, check_ok=None):
    """Calls ``fn()``; classifies the outcome, enforcing the contract of the module doc."""
    try:
        out = fn()
    except (ValueError, TypeError, fa.FlexarmError) as e:
        msg = str(e)
        named = any(re.search(rf"(?<![\w.]){re.escape(str(n))}(?!\w)", msg) for n in names)
        COUNTS[entry]["error" if named else "unnamed_error"] += 1
        assert named, f"{entry}: error names none of {sorted(names)}: {type(e).__name__}: {msg}"
        return None
    except BaseException as e:  # PanicException is a BaseException
        if isinstance(e, KeyboardInterrupt):
            raise
        COUNTS[entry][f"crash:{type(e).__name__}"] += 1
        raise AssertionError(f"{entry}: {type(e).__name__}: {e}") from e
    COUNTS[entry]["ok"] += 1
    if check_ok is not None:
        check_ok(out)
    return out


def _finite(*arrays) -> bool:
    return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)


@pytest.fixture(scope="module", autouse=True)
def report():
    yield
    total = {k: dict(v) for k, v in sorted(COUNTS.items())}
    cases = sum(sum(v.values()) for v in COUNTS.values())
    print(f"\nfuzz: {cases} cases: " + "; ".join(f"{k} {dict(v)}" for k, v in total.items()))
    path = os.environ.get("FLEXARM_FUZZ_REPORT")
    if path:
        with open(path, "w") as f:
            json.dump({"cases": cases, "per_entry_point": total}, f, indent=1)


# ------------------------------------------------------------------ model construction

param_kwargs = st.dictionaries(st.sampled_from(PARAM_KEYS + ["densty", "reduction"]), wild, max_size=4)


def _check_model(m):
    M = m.mass_matrix(np.zeros(m.ndof))
    assert _finite(M, m.stiffness(), m.damping()), m
    assert np.linalg.eigvalsh(M).min() > 0, m


@FUZZ
@given(kw=param_kwargs)
def test_fuzz_arm_params(kw):
    p = _run("ArmParams", lambda: fa.ArmParams(**kw), set(kw))
    if p is not None:
        for k in kw:
            if k in ("modal_damping", "rayleigh_damping"):
                continue
            v = getattr(p, k)
            assert _finite(v), (k, v)


# Magnitudes around and far from Table I, for models that do build.
magnitude = st.one_of(st.floats(min_value=1e-300, max_value=1e300), st.floats(min_value=1e-3, max_value=1e3))
# Mostly valid values (so that successes are checked too), with wild ones mixed in.
model_kwargs = st.dictionaries(
    st.sampled_from(["density", "area", "youngs_modulus", "area_moment", "hub_inertia", "payload_mass", "joint2_mass",
                     "payload_inertia", "elements"]),
    st.one_of(magnitude, magnitude, magnitude, st.integers(min_value=-2, max_value=12), wild), max_size=3)
reduction = st.one_of(st.sampled_from(["paper", "full", "modal(2,2)", "cb(2,1)", "modal(0,0)", "cb(9,9)", "PAPER",
                                       "modal(", "cb(1,2,3)", ""]), st.text(max_size=6))


@FUZZ
@given(kw=model_kwargs, red=reduction)
def test_fuzz_arm_model(kw, red):
    def build():
        if isinstance(kw.get("elements"), int) and not isinstance(kw.get("elements"), bool) and red == "full":
            kw["elements"] = min(kw["elements"], 6)  # keep the full model small
        return fa.ArmModel(fa.ArmParams(**kw), red)

    _run("ArmModel", build, set(kw) | {"reduction", "modal", "cb", "elements", red} - {""}, _check_model)


@FUZZ
@given(kw=model_kwargs, link=st.one_of(st.sampled_from([1, 2]), st.sampled_from([1, 2]), wild),
       count=st.one_of(st.integers(min_value=1, max_value=6), st.integers(min_value=1, max_value=6), wild))
def test_fuzz_link_frequencies(kw, link, count):
    def check(w):
        w = np.asarray(w)
        assert _finite(w) and np.all(w > 0) and np.all(np.diff(w) > 0), w

    _run("link_frequencies", lambda: fa.link_frequencies(fa.ArmParams(**kw), link=link, count=count),
         set(kw) | {"link", "count"}, check)


# ------------------------------------------------------------------ open loop

PAPER = fa.ArmModel(fa.ArmParams(), "paper")


@st.composite
def open_loop_case(draw):
    n = draw(st.integers(min_value=0, max_value=6))
    grid = st.builds(lambda n, end: list(np.linspace(0, end, n)), st.integers(min_value=1, max_value=30),
                     st.floats(min_value=1e-3, max_value=0.5))
    t = draw(st.one_of(grid, grid, grid, st.lists(st.one_of(st.floats(min_value=-1, max_value=0.3), st.just(math.nan),
                                                           st.just(math.inf)), min_size=n, max_size=n), wild))
    nt = len(t) if isinstance(t, list) else 1
    amp = st.floats(min_value=-50, max_value=50)
    tau = draw(st.one_of(st.builds(lambda a, b: np.column_stack([a * np.ones(nt), b * np.ones(nt)]), amp, amp),
                         st.builds(lambda a, b: np.column_stack([a * np.ones(nt), b * np.ones(nt)]), amp, amp),
                         st.lists(st.tuples(wild_number, wild_number), min_size=nt, max_size=nt), wild))
    valid = {"q0": st.lists(st.floats(min_value=-0.5, max_value=0.5), min_size=5, max_size=5),
             "qd0": st.lists(st.floats(min_value=-1, max_value=1), min_size=5, max_size=5),
             "rtol": st.floats(min_value=1e-12, max_value=1e-2), "atol": st.floats(min_value=1e-14, max_value=1e-3),
             "method": st.sampled_from(["dopri5", "radau5", "rk4"]), "max_steps": st.integers(min_value=0, max_value=10**4),
             "state_bound": st.floats(min_value=1e-3, max_value=1e12),
             "envelope": st.tuples(st.floats(min_value=1e-3, max_value=1), st.floats(min_value=1e-3, max_value=1)),
             "h_max": st.floats(min_value=1e-4, max_value=1), "h_init": st.floats(min_value=1e-8, max_value=1e-2)}
    opts = {}
    for k in draw(st.lists(st.sampled_from(sorted(valid)), max_size=3, unique=True)):
        opts[k] = draw(st.one_of(valid[k], valid[k], valid[k], wild))
    return t, tau, opts


@FUZZ
@given(case=open_loop_case())
def test_fuzz_simulate_open_loop(case):
    t, tau, opts = case

    def check(r):
        if r.status == "ok":
            assert _finite(r.t, r.q, r.qd, r.tip, r.energy), r

    # A stiffness refusal (a long horizon for dopri5) names `method`.
    _run("simulate_open_loop", lambda: fa.simulate_open_loop(PAPER, t, tau, **opts), {"t", "tau", "method", *opts},
         check)


# ------------------------------------------------------------------ optimiser, linearisation, sweeps

@FUZZ
@given(bounds=st.one_of(*[st.lists(st.tuples(st.floats(min_value=-10, max_value=0), st.floats(min_value=0.5, max_value=10)),
                                    min_size=1, max_size=3)] * 3,
                        st.lists(st.tuples(wild_number, wild_number), max_size=3), wild),
       opts=st.dictionaries(st.sampled_from(["population", "iterations", "max_evaluations", "seed", "alpha", "tol",
                                             "crunch", "penalty", "shift_epsilon", "x0", "workers", "method"]),
                            st.one_of(wild, st.integers(min_value=1, max_value=20), st.floats(min_value=1e-3, max_value=2),
                                      st.sampled_from(["centre", "best", "bbbc", "de", "median"])), max_size=2),
       nan_cost=st.booleans())
def test_fuzz_minimize(bounds, opts, nan_cost):
    def fun(x):
        return math.nan if nan_cost else float(np.sum(np.asarray(x) ** 2))

    def call():
        o = dict(opts)
        for k in ("population", "iterations"):  # bounded work per case
            if isinstance(o.get(k), int) and not isinstance(o.get(k), bool):
                o[k] = min(o[k], 30)
        o.setdefault("population", 5)
        o.setdefault("iterations", 3)
        if isinstance(o.get("max_evaluations"), int) and not isinstance(o["max_evaluations"], bool):
            o["max_evaluations"] = min(o["max_evaluations"], 200)
        return optimize.minimize(fun, bounds=bounds, progress=False, **o)

    def check(r):
        if r.success:
            assert _finite(r.x, r.fun), r

    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fa.errors.CostWarning)
        _run("minimize", call, {"bounds", "lower", "upper", *opts}, check)


@FUZZ
@given(at=st.one_of(wild, st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=6)),
       friction=st.one_of(st.booleans(), wild))
def test_fuzz_linearize(at, friction):
    def check(lin):
        assert _finite(*lin), lin

    _run("linearize", lambda: fa.linearize(PAPER, at, friction=friction), {"at", "friction"}, check)


SWEEP_BASE = sc.nonadaptive_smooth().replace(t_end=0.05, dt_out=0.01)
sweep_paths = st.sampled_from(["plant.payload_mass", "controller.kp", "t_end", "plant.elements", "controller.nope",
                               "nope", "plant", "reference.target", ""])


@FUZZ
@given(grid=st.dictionaries(sweep_paths, st.one_of(st.lists(wild, max_size=3), wild), max_size=2))
def test_fuzz_sweep_grid(grid):
    def check(ss):
        sizes = [len(v) for v in grid.values()]
        assert len(ss) == (math.prod(sizes) if sizes else 1), (len(ss), sizes)

    _run("sweep.grid", lambda: sweep.grid(SWEEP_BASE, grid), set(grid) | {"axes"} - {""}, check)


# ------------------------------------------------------------------ scenarios through flexarm.simulate

# Short runs with a small step budget, so that no value can make a case slow.
SCENARIO_BASE = sc.adaptive_case1().replace(t_end=0.05, dt_out=0.01, max_steps=3000).to_dict()


def _leaves(d, prefix=""):
    for k, v in d.items():
        path = f"{prefix}{k}"
        if isinstance(v, dict):
            yield from _leaves(v, path + ".")
        else:
            yield path


SCENARIO_PATHS = sorted(p for p in _leaves(SCENARIO_BASE) if p not in ("max_steps", "name"))


@FUZZ
@given(edits=st.dictionaries(st.one_of(st.sampled_from(SCENARIO_PATHS), st.sampled_from(["controller.nope", "plantt",
                                                                                         "plant.payload_mass.x"])),
                             st.one_of(wild, st.floats(min_value=1e-3, max_value=2.0),
                                       st.sampled_from(["adaptive", "pd", "statespace", "none", "quintic", "radau5", "exosystem",
                                                        "torque", "modal(2,2)", "zero"])), max_size=3))
def test_fuzz_scenario_simulate(edits):
    def call():
        d = json.loads(json.dumps(SCENARIO_BASE))
        for path, v in edits.items():
            node, *rest = path.split(".")
            target = d
            keys = path.split(".")
            for k in keys[:-1]:
                if not isinstance(target.get(k), dict):
                    target[k] = {}
                target = target[k]
            target[keys[-1]] = v
        s = sc.Scenario.from_dict(d)
        num = (int, float)
        if (isinstance(s.t_end, num) and isinstance(s.dt_out, num) and not isinstance(s.t_end, bool)
                and not isinstance(s.dt_out, bool) and math.isfinite(s.t_end) and s.t_end > 1.0):
            s = s.replace(dt_out=max(s.dt_out, s.t_end / 50))  # bounded work per case
        return fa.simulate(s)

    def check(r):
        if r.status == "ok":
            assert _finite(r.t, r.q, r.qd, r.tau, r.theta_ref, r.energy), r

    # The path as written, each of its prefixes and last components; a stiffness refusal
    # names `method`.
    names = {".".join(p.split(".")[:i]) for p in edits for i in range(1, p.count(".") + 2)}
    names |= {p.rsplit(".", 1)[-1] for p in edits} | {"dt_out", "t_end", "method"}
    _run("scenario→simulate", call, names, check)
