"""Scenario sets: an ordered list of scenarios with the swept parameter values beside
them (:class:`ScenarioSet`), built as a full factorial :func:`grid` or drawn at random
(:func:`monte_carlo`, one reproducible stream per parameter path)."""

from __future__ import annotations

import itertools
import math
import zlib
from typing import Any, Iterable, Mapping, Optional, Sequence, Union

import numpy as np

from ..scenarios.paper import get
from ..scenarios.schema import Scenario

__all__ = ["ScenarioSet", "grid", "monte_carlo", "as_set", "plain_value", "require_pandas"]


def plain_value(v):
    """numpy scalars/arrays → python, tuples kept as tuples (for parameter columns)."""
    if isinstance(v, np.ndarray):
        return tuple(plain_value(x) for x in v.tolist()) if v.ndim else v.item()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, list):
        return tuple(plain_value(x) for x in v)
    return v


def require_pandas():
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("flexarm.sweep: the results table needs pandas (pip install pandas, "
                          "or pip install 'flexarm[dask]')") from None
    return pd


class ScenarioSet(Sequence):
    """An ordered list of scenarios with the swept parameter values beside them.

    ``scenarios[i]`` was built with ``params[path][i]`` for every swept dotted
    ``path``; :func:`run` puts these as columns in its table (a sequence value such as
    ``reference.target`` becomes the columns ``reference.target[0]``, ``[1]``, ...).
    Indexing with an int gives a :class:`Scenario`, with a slice a ``ScenarioSet``;
    ``a + b`` concatenates (parameters missing on one side are None).
    """

    def __init__(self, scenarios: Iterable[Scenario], params: Optional[Mapping[str, Sequence]] = None):
        self.scenarios = list(scenarios)
        self.params = {k: list(v) for k, v in (params or {}).items()}
        for k, v in self.params.items():
            if len(v) != len(self.scenarios):
                raise ValueError(f"params[{k!r}]: {len(v)} values for {len(self.scenarios)} scenarios")

    def __len__(self) -> int:
        return len(self.scenarios)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return ScenarioSet(self.scenarios[i], {k: v[i] for k, v in self.params.items()})
        return self.scenarios[i]

    def __add__(self, other: "ScenarioSet") -> "ScenarioSet":
        other = other if isinstance(other, ScenarioSet) else ScenarioSet(other)
        keys = list(self.params) + [k for k in other.params if k not in self.params]
        params = {k: self.params.get(k, [None] * len(self)) + other.params.get(k, [None] * len(other)) for k in keys}
        return ScenarioSet(self.scenarios + other.scenarios, params)

    def __repr__(self) -> str:
        return f"ScenarioSet({len(self)} scenarios, parameters {list(self.params)})"

    def param_rows(self) -> list:
        """One dict per scenario of its parameter columns (sequences expanded)."""
        rows = [dict() for _ in self.scenarios]
        for k, vals in self.params.items():
            for row, v in zip(rows, vals):
                if isinstance(v, (tuple, list)):
                    for j, x in enumerate(v):
                        row[f"{k}[{j}]"] = x
                else:
                    row[k] = v
        return rows

    def frame(self):
        """The parameter columns as a pandas DataFrame (one row per scenario)."""
        pd = require_pandas()
        return pd.DataFrame(self.param_rows(), index=pd.RangeIndex(len(self), name="run"))


def grid(base: Scenario, axes: Mapping[Union[str, tuple], Sequence]) -> ScenarioSet:
    """The full factorial grid over ``axes`` applied to ``base`` with dotted edits.

    ``axes`` maps a dotted path (``"plant.payload_mass"``) to its values, or a tuple
    of paths to a sequence of value tuples that vary together (a zipped axis, e.g.
    ``{("disturbance.sigma_values", "disturbance.w0"): [([1, 2], (0.1, -0.1)), ...]}``).
    Order: ``itertools.product`` over the axes in the given order, the last axis
    varying fastest (C order of ``np.meshgrid(..., indexing="ij")``). An unknown path
    raises ``ValueError`` at once (from :meth:`Scenario.with_values`); values are
    validated when run (bad values give "invalid" rows).
    """
    if not isinstance(base, Scenario):
        raise TypeError(f"base: expected a Scenario, got {type(base).__name__}")
    if not axes:
        raise ValueError("axes: need at least one axis")
    keys, levels = [], []
    for key, values in axes.items():
        paths = tuple(key) if isinstance(key, tuple) else (str(key),)
        if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, Iterable):
            raise TypeError(f"axes[{key!r}]: expected a sequence of values, got {type(values).__name__}")
        vals = list(values)
        if not vals:
            raise ValueError(f"axes[{key!r}]: no values")
        if len(paths) > 1:
            for v in vals:
                if len(v) != len(paths):
                    raise ValueError(f"axes[{key!r}]: each value must be a tuple of {len(paths)} values, got {v!r}")
            vals = [tuple(v) for v in vals]
        else:
            vals = [(v,) for v in vals]
        keys.append(paths)
        levels.append(vals)
    all_paths = [p for ps in keys for p in ps]
    if len(set(all_paths)) != len(all_paths):
        raise ValueError(f"axes: a path appears twice in {all_paths}")
    scenarios, params = [], {p: [] for p in all_paths}
    for combo in itertools.product(*levels):
        edits = {}
        for paths, vals in zip(keys, combo):
            for p, v in zip(paths, vals):
                edits[p] = v
                params[p].append(plain_value(v))
        scenarios.append(base.with_values(edits))
    return ScenarioSet(scenarios, params)


_DISTS = {
    "uniform": (2, lambda g, n, a, b: g.uniform(a, b, n)),
    "normal": (2, lambda g, n, m, s: g.normal(m, s, n)),
    "lognormal": (2, lambda g, n, m, s: g.lognormal(m, s, n)),
    "loguniform": (2, lambda g, n, a, b: np.exp(g.uniform(math.log(a), math.log(b), n))),
    "choice": (1, lambda g, n, vals: [vals[i] for i in g.integers(0, len(vals), n)]),
}


def _stream(seed: int, path: str) -> np.random.Generator:
    # A parameter's samples depend only on (seed, its path): adding, removing or
    # reordering other parameters never changes them. crc32 is stable across processes.
    return np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(zlib.crc32(path.encode()),)))


def _draw(path: str, spec, rng: np.random.Generator, n: int) -> list:
    if hasattr(spec, "rvs"):  # scipy.stats frozen distribution
        vals = spec.rvs(size=n, random_state=rng)
    elif callable(spec):
        vals = spec(rng, n)
    elif isinstance(spec, (tuple, list)) and spec and isinstance(spec[0], str):
        kind, args = spec[0], spec[1:]
        if kind not in _DISTS:
            raise ValueError(f"distributions[{path!r}]: unknown kind {kind!r}; known: {', '.join(_DISTS)} "
                             "(or a scipy.stats frozen distribution, or f(rng, n))")
        nargs, fn = _DISTS[kind]
        if len(args) != nargs:
            raise ValueError(f"distributions[{path!r}]: {kind!r} takes {nargs} parameter(s), got {len(args)}")
        if kind == "choice":
            if len(args[0]) == 0:
                raise ValueError(f"distributions[{path!r}]: 'choice' needs at least one value")
        elif kind == "loguniform" and not (0 < args[0] < args[1]):
            raise ValueError(f"distributions[{path!r}]: 'loguniform' needs 0 < low < high, got {args}")
        vals = fn(rng, n, *args)
    else:
        raise ValueError(f"distributions[{path!r}]: expected (kind, *params), a scipy.stats distribution "
                         f"or a callable f(rng, n), got {spec!r}")
    vals = list(vals) if not isinstance(vals, np.ndarray) else [vals[i] for i in range(vals.shape[0])]
    if len(vals) != n:
        raise ValueError(f"distributions[{path!r}]: produced {len(vals)} samples, expected {n}")
    return [plain_value(v) for v in vals]


def monte_carlo(base: Scenario, distributions: Mapping[str, Any], n: int, seed: int = 0) -> ScenarioSet:
    """``n`` scenarios with the parameters at the dotted paths drawn at random.

    Each value of ``distributions`` is one of

    * ``("uniform", low, high)``, ``("normal", mean, std)``, ``("lognormal", mu, sigma)``
      (of the underlying normal, as numpy), ``("loguniform", low, high)``,
      ``("choice", [v0, v1, ...])``;
    * a frozen ``scipy.stats`` distribution (``scipy.stats.truncnorm(...)``);
    * a callable ``f(rng, n)`` returning ``n`` values (``rng`` a numpy Generator);
      values may be sequences, e.g. for ``q0``.

    Every path has its own random stream derived from ``seed`` and the path, so the
    draws are reproducible, independent of the order of ``distributions`` and of the
    other parameters, and the first ``n`` samples do not change when ``n`` grows.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: expected a positive integer, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
    if not distributions:
        raise ValueError("distributions: need at least one parameter")
    n = int(n)
    params = {str(p): _draw(str(p), spec, _stream(seed, str(p)), n) for p, spec in distributions.items()}
    scenarios = [base.with_values({p: params[p][i] for p in params}) for i in range(n)]
    return ScenarioSet(scenarios, params)


def as_set(scenarios) -> ScenarioSet:
    if isinstance(scenarios, ScenarioSet):
        return scenarios
    if isinstance(scenarios, Scenario):
        return ScenarioSet([scenarios])
    items = []
    for s in scenarios:
        if isinstance(s, str):
            s = get(s)
        items.append(s)
    return ScenarioSet(items)
