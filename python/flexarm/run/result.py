"""The record of a closed-loop run: :class:`Result` (named arrays, some derived on first
access, the scenario that made it, ``to_dataframe()``, ``save``) and :func:`load`
(``.npz`` with the scenario stored beside the arrays); :func:`result_from_core` and
:func:`failed_result` build one from the core's answer (SPEC 4.1).
"""

from __future__ import annotations

import functools
import json
import zipfile
from dataclasses import dataclass, field, fields
from typing import Optional

import numpy as np

from ..errors import FormatError
from ..scenarios.schema import Scenario

__all__ = ["Result", "STATUSES", "ARRAYS", "load", "result_from_core", "failed_result"]

#: Every run status: "ok", or why the run stopped early.
STATUSES = ("ok", "diverged", "step_size_too_small", "max_steps_exceeded", "rhs_failed", "controller_error")

#: Array fields of a result, with their meaning (rows = output times).
ARRAYS = {
    "t": "output times [s] (M,)",
    "q": "plant coordinates (M, n), see coordinate_names",
    "qd": "plant coordinate rates (M, n)",
    "tip": "tip position of link 2 in the world frame [m] (M, 2)",
    "energy": "plant mechanical energy T + V [J] (M,)",
    "theta_ref": "joint reference θ_r [rad] (M, 2)",
    "tau": "commanded joint torque τ [N m] (M, 2)",
    "tau_net": "joint torque after friction τ − f(θ̇) [N m] (M, 2)",
    "tau_d": "disturbance torque acting on the joints [N m] (M, 2)",
    "sigma": "exosystem frequency σ(t) [rad/s] (M,)",
    "payload": "payload mass in force [kg] (M,)",
    "theta_ddot": "joint accelerations θ̈ [rad/s²] (M, 2)",
    "controller_state": "controller states (M, n_c), see controller_state_names",
    "adapted_frequency": "adapted frequencies (imaginary parts of eig(F + GΨ̂)) [rad/s] (M, 4): "
    "joint 1 low, high, joint 2 low, high; None without an internal model",
}


#: The loop's algebraic outputs at the samples, recomputed from the record together on
#: first access where the loop allows it (a continuous-time controller of the core, no
#: recorded signals; ``flexarm_core::sim::closed_loop::recompute_loop_outputs``).
_LOOP_OUTPUTS = ("tau", "tau_net", "tau_d", "theta_ddot")


class _Deferred:
    """A derived array not computed yet: ``fn(*args)`` on first access."""

    __slots__ = ("fn", "args")

    def __init__(self, fn, *args):
        self.fn, self.args = fn, args


class _Derived:
    """A field of :class:`Result` derived from the recorded states (tip, energy,
    adapted frequencies, and the loop's τ, τ_net, τ_d, θ̈): the core computes it on
    first access, not while the run integrates, and keeps it (issue 11: a run pays
    only for what is read). A field without a default for the dataclass (class
    access raises AttributeError)."""

    def __set_name__(self, owner, name):
        self.name, self.slot = name, "_" + name

    def __get__(self, obj, owner=None):
        if obj is None:
            raise AttributeError(self.name)
        v = obj.__dict__[self.slot]
        if isinstance(v, _Deferred):
            v = obj.__dict__[self.slot] = v.fn(*v.args)
        return v

    def __set__(self, obj, value):
        obj.__dict__[self.slot] = value


@dataclass
class Result:
    """One closed-loop run on its output grid (M rows; M < the grid if it ended early).

    Every entry of :data:`ARRAYS` is an attribute (``tip``, ``energy`` and
    ``adapted_frequency`` of a run are computed from its recorded states on first
    access, not while it integrates, and so are ``tau``, ``tau_net``, ``tau_d`` and
    ``theta_ddot`` of a loop with a continuous-time controller of the core and no
    recorded signals — bit for bit the values the run would have recorded; pickling
    computes them); ``status`` is one of
    :data:`STATUSES` (``t_fail`` the time it stopped; ``message`` the error text of
    "rhs_failed" and "controller_error"); ``stats`` the integrator counters;
    ``validity`` the small-deflection monitor of SPEC 1.7; ``signals`` the extra
    recorded signals by name; ``scenario`` the scenario that produced it;
    ``wall_time`` the seconds the core spent integrating it. From
    :func:`simulate_many`, a scenario that could not run has status "invalid"
    (rejected at set-up, e.g. a value out of range) or "error" (the core failed while
    running it), no samples, and ``message`` "ExceptionType: text" naming the scenario
    index and the field.
    """

    scenario: Scenario
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tip: np.ndarray = _Derived()
    energy: np.ndarray = _Derived()
    theta_ref: np.ndarray
    tau: np.ndarray = _Derived()
    tau_net: np.ndarray = _Derived()
    tau_d: np.ndarray = _Derived()
    sigma: np.ndarray
    payload: np.ndarray
    theta_ddot: np.ndarray = _Derived()
    controller_state: np.ndarray
    adapted_frequency: Optional[np.ndarray] = _Derived()
    status: str
    t_fail: Optional[float]
    stats: dict
    validity: dict
    coordinate_names: tuple
    controller_state_names: tuple
    reduction: str
    controller: str
    wall_time: float = field(default=float("nan"))
    message: Optional[str] = None
    #: Linear stability of the nominal loop predicted before the run (controllers with an
    #: internal model): ``{"stable", "max_real_part", "worst_sigma", "max_real_part_sigma0"}``.
    stability: Optional[dict] = None
    signals: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        m = 0 if self.t is None else self.t.size  # None: a sweep's summary without arrays
        span = f"t = {self.t[0]:g} … {self.t[-1]:g} s" if m else "no samples"
        fail = f" at t = {self.t_fail:.4g} s" if self.t_fail is not None else ""
        return (f"Result({self.scenario.name!r}, controller {self.controller!r}, reduction {self.reduction!r}, "
                f"status {self.status!r}{fail}, {span} ({m} samples, {len(self.coordinate_names)} "
                f"coordinates), {'inside' if self.within_envelope else 'outside'} the envelope, "
                f"{self.stats.get('steps')} steps, wall {self.wall_time:.3g} s)")

    def __eq__(self, other) -> bool:
        """Same scenario, arrays (bit for bit, NaN equal to NaN), status and metadata;
        ``wall_time`` (a measurement of the machine) is not compared, so a saved and
        loaded result, or a deterministic re-run, equals the original."""
        if not isinstance(other, Result):
            return NotImplemented
        return all(_same(getattr(self, f.name), getattr(other, f.name)) for f in fields(self) if f.name != "wall_time")

    __hash__ = None  # mutable, compared by value

    def __getstate__(self) -> dict:
        """Pickled (e.g. from a Dask worker) with the derived arrays computed."""
        return {k: getattr(self, k[1:]) if isinstance(v, _Deferred) else v for k, v in self.__dict__.items()}

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def theta(self) -> np.ndarray:
        """Joint angles θ (M, 2) [rad]."""
        return self.q[:, :2]

    @property
    def error(self) -> np.ndarray:
        """Joint tracking error θ − θ_r (M, 2) [rad]."""
        return self.q[:, :2] - self.theta_ref

    @property
    def q_flex(self) -> np.ndarray:
        """Flexible coordinates (M, n − 2)."""
        return self.q[:, 2:]

    @property
    def within_envelope(self) -> bool:
        """True when the run stayed inside the small-deflection envelope (SPEC 1.7)."""
        return bool(self.validity["within_envelope"])

    def q_of(self, name: str) -> np.ndarray:
        """Column of ``q`` for a coordinate name ("theta1", "v_e", "q5", ...)."""
        return self.q[:, list(self.coordinate_names).index(name)]

    def state_of(self, name: str) -> np.ndarray:
        """Column of ``controller_state`` by name ("e_hat1", "psi2_3", ...)."""
        return self.controller_state[:, list(self.controller_state_names).index(name)]

    def to_dataframe(self):
        """A pandas DataFrame indexed by t with one column per scalar signal
        (pandas is an optional dependency)."""
        import pandas as pd

        cols = {}
        for j, name in enumerate(self.coordinate_names):
            cols[name] = self.q[:, j]
            cols[f"{name}_dot"] = self.qd[:, j]
        for key in ("tip", "theta_ref", "tau", "tau_net", "tau_d", "theta_ddot"):
            arr = getattr(self, key)
            labels = ("x", "y") if key == "tip" else ("1", "2")
            for j, lab in enumerate(labels):
                cols[f"{key}_{lab}"] = arr[:, j]
        cols["energy"] = self.energy
        cols["sigma"] = self.sigma
        cols["payload"] = self.payload
        for j, name in enumerate(self.controller_state_names):
            cols[name] = self.controller_state[:, j]
        if self.adapted_frequency is not None:
            for j, lab in enumerate(("1_low", "1_high", "2_low", "2_high")):
                cols[f"adapted_frequency_{lab}"] = self.adapted_frequency[:, j]
        return pd.DataFrame(cols, index=pd.Index(self.t, name="t"))

    def save(self, path) -> None:
        """Writes an ``.npz`` with every array and, as JSON, the scenario and metadata."""
        arrays = {k: getattr(self, k) for k in ARRAYS if getattr(self, k) is not None}
        meta = {
            "status": self.status,
            "t_fail": self.t_fail,
            "stats": self.stats,
            "validity": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.validity.items()},
            "coordinate_names": list(self.coordinate_names),
            "controller_state_names": list(self.controller_state_names),
            "reduction": self.reduction,
            "controller": self.controller,
            "wall_time": self.wall_time,
            "message": self.message,
            "stability": self.stability,
            "signals": list(self.signals),
        }
        np.savez_compressed(
            path,
            scenario=np.array(json.dumps(self.scenario.to_dict())),
            meta=np.array(json.dumps(meta)),
            **arrays,
            **{f"signal:{k}": v for k, v in self.signals.items()},
        )


def _same(a, b) -> bool:
    """Value equality for the fields of a result (arrays bit-exact, NaN == NaN)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)) or a.shape != b.shape:
            return False
        return bool(np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, float) and isinstance(b, float) and a != a and b != b:
        return True
    return bool(a == b)


def load(path) -> Result:
    """Reads a result written by :meth:`Result.save`.

    Raises ``FileNotFoundError`` for a missing file and :class:`flexarm.errors.FormatError`
    (a ``ValueError``) naming the file for one that is not such a result (truncated,
    corrupt, or another ``.npz``)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            scenario = Scenario.from_dict(json.loads(str(z["scenario"])))
            meta = json.loads(str(z["meta"]))
            arrays = {k: (z[k] if k in z.files else None) for k in ARRAYS}
            signals = {k: z[f"signal:{k}"] for k in meta.pop("signals")}
        validity = {k: (np.asarray(v) if isinstance(v, list) else v) for k, v in meta.pop("validity").items()}
        return Result(
            scenario=scenario,
            validity=validity,
            coordinate_names=tuple(meta.pop("coordinate_names")),
            controller_state_names=tuple(meta.pop("controller_state_names")),
            signals=signals,
            **meta,
            **arrays,
        )
    except FileNotFoundError:
        raise
    except (OSError, EOFError, KeyError, TypeError, ValueError, zipfile.BadZipFile) as e:
        raise FormatError(f"`{path}` is not a flexarm result file (Result.save): {type(e).__name__}: {e}") from e


def result_from_core(scenario: Scenario, d: dict, number: Optional[int] = None) -> Result:
    """A Result from a core result dict, or from a core error entry (``status``
    "invalid"/"error", ``error_type``, ``message`` "scenario {index}: ...", ``index``);
    ``number`` relabels the scenario (e.g. its run number in a sweep)."""
    if "error_type" in d:
        text = d["message"]
        if number is not None:
            text = f"scenario {number}: " + text.removeprefix(f"scenario {d['index']}: ")
        return failed_result(scenario, d["status"], f"{d['error_type']}: {text}")
    # Arrays outside the recorded set (record="light") come back empty: None here; a
    # summary without arrays (simulate_scenarios(..., arrays=False)) has them all None.
    m = len(d["t"]) if "t" in d else 0
    arrays = {k: (None if d.get(k) is not None and m and len(d[k]) == 0 else d.get(k)) for k in ARRAYS}
    derived = d.get("derived")
    if derived is not None:
        arrays["tip"] = _Deferred(derived.tip, d["q"])
        arrays["energy"] = _Deferred(derived.energy, d["q"], d["qd"], d["payload"])
        arrays["adapted_frequency"] = _Deferred(derived.adapted_frequency, d["controller_state"])
        if "exosystem_state" in d:  # the loop's outputs too, computed together when one is read
            outputs = functools.cache(functools.partial(derived.loop_outputs, d["t"], d["q"], d["qd"], d["controller_state"],
                                                        d["exosystem_state"], d["payload"]))
            for k in _LOOP_OUTPUTS:
                arrays[k] = _Deferred(lambda k=k: outputs()[k])
    return Result(
        scenario=scenario,
        **arrays,
        status=d["status"],
        t_fail=d["t_fail"],
        stats=d["stats"],
        validity=d["validity"],
        coordinate_names=tuple(d["coordinate_names"]),
        controller_state_names=tuple(d["controller_state_names"]),
        reduction=d["reduction"],
        controller=d["controller"],
        wall_time=d["wall_time"],
        stability=d.get("stability"),
        message=d["message"],
        signals=dict(d.get("signals", {})),
    )


def failed_result(scenario: Optional[Scenario], status: str, message: str) -> Result:
    """A Result with no samples for a scenario that could not run (``status`` "invalid"
    or "error", or a caller's own such as "lost"); ``message`` says why."""
    e2 = np.empty((0, 2))
    return Result(scenario=scenario, t=np.empty(0), q=e2, qd=e2, tip=e2, energy=np.empty(0), theta_ref=e2,
                  tau=e2, tau_net=e2, tau_d=e2, sigma=np.empty(0), payload=np.empty(0), theta_ddot=e2,
                  controller_state=np.empty((0, 0)), adapted_frequency=None, status=status, t_fail=None, stats={},
                  validity={"within_envelope": False}, coordinate_names=(), controller_state_names=(),
                  reduction="", controller="", message=message)
