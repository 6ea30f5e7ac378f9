"""Your own controller on the flexible arm.

``flexarm.simulate(scenario, controller=c)`` runs ``c`` instead of the scenario's
controller, on the scenario's plant, reference, disturbance and the controller's own
model (``scenario.controller.model``; its basis names the flexible signals). ``c`` is
one of:

* a python-control ``StateSpace`` or ``TransferFunction`` (continuous, or discrete
  with its ``dt``), or the :class:`flexarm.scenarios.StateSpace` section that
  :func:`statespace` builds from (A, B, C, D) arrays: a **linear** controller. It
  becomes the scenario's own controller (``controller.kind = "statespace"``, the
  section ``controller.statespace``: plain data, also in TOML files, sweeps and on
  Dask workers; :func:`scenario_with`) and runs in Rust, so it also works in
  :func:`flexarm.simulate_many`, :func:`flexarm.sweep.run` and
  :func:`flexarm.optimize.tune`; the Result's ``scenario`` carries it. Its input
  names are flexarm signal names (below); its output names are ``tau1``, ``tau2``
  (joint torques [N m]) or ``nu1``, ``nu2`` (joint accelerations [rad/s²] through
  the feedback-linearising inner loop on the controller's model); an output it
  lacks is zero. Tunable gains: ``gain`` (a scalar output gain, default 1) and every
  feedthrough entry ``D[<output>,<input>]``.
* a python-control ``control.nlsys(updfcn, outfcn, inputs=[...], outputs=[...],
  states=..., dt=...)``: ``dt > 0`` is a **sampled** controller with zero-order hold,
  x[k+1] = updfcn(t, x, u, params), y[k] = outfcn(t, x, u, params), called once per
  sample; ``dt = 0`` is **continuous** time, ẋ = updfcn, y = outfcn, called in every
  right-hand side evaluation of the integrator: exact, but slow (hundreds of Python
  calls per millisecond of simulated time).
* any object following flexarm's own protocol (:class:`Protocol`): the same, with
  ``update(t, x, u)`` / ``output(t, x, u)`` methods.

**Signals** (``inputs``): ``theta1``, ``theta2``, ``theta1_dot``, ``theta2_dot``,
``theta1_ddot``, ``theta2_ddot``, ``theta_ref1`` (``_dot``, ``_ddot``), ``e1``, ``e2``
(θ − θ_r), ``e1_dot``, ``e2_dot``, the controller model's flexible coordinates by name
(``q3``, ``v_e``, ``q5`` for ``paper``) and their ``_dot`` rates, ``tip_x``, ``tip_y``
and ``t``; the groups ``theta``, ``theta_dot``, ``theta_ddot``, ``theta_ref``, ``e``,
``e_dot``, ``q_flex``, ``q_flex_dot`` and ``tip`` expand to their channels.
:func:`signal_names` lists them for a scenario.

**What "sampled" means** (any controller, also the built-ins, via
``scenario.controller.sample_period``): at t_k = t0 + kT the loop measures u(t_k), calls
the output (then the state update) and holds the output y_k until t_{k+1}. A held ν
still passes through the inner loop, which runs in continuous time. The measured θ̈
seen by a sampled Python controller is the acceleration just before the sample (under
the output held so far); state-space and built-in controllers declare their θ̈
feedthrough, which is solved exactly with the plant at t_k. Continuous controller
states of a sampled controller integrate with the held u(t_k) (the exact zero-order-hold
discretisation of their ODE). A continuous-time Python controller may not read θ̈.

**Failures**: an exception inside the controller, or a non-finite output, ends the
run with ``status == "controller_error"``, the exception text in ``Result.message`` and
the trajectory up to that point; an output of the wrong shape raises
:class:`flexarm.ShapeError` naming the controller.
"""

from __future__ import annotations

from typing import Any, Optional, Sequence

import numpy as np

from .._core import controller_gains
from .._core import signal_names as _signal_names
from ..errors import ParameterError
from ..scenarios.paper import as_scenario
from ..scenarios.schema import StateSpace

__all__ = ["Protocol", "statespace", "as_statespace", "scenario_with", "split_controller", "to_spec", "signal_names", "gains"]

_OUTPUTS = {"tau": ("tau1", "tau2"), "nu": ("nu1", "nu2")}


class Protocol:
    """flexarm's controller protocol (duck-typed: any object with these attributes).

    ``inputs``: signal names (see the module doc). ``outputs``: ``("tau1", "tau2")`` or
    ``("nu1", "nu2")``. ``nstates`` (default 0), ``x0`` (default zeros), ``states``
    (names), ``dt``: sample period [s] (> 0: sampled with zero-order hold; 0:
    continuous time, exact and slow). ``output(t, x, u)`` returns the 2 outputs;
    ``update(t, x, u)`` returns x[k+1] (sampled) or ẋ (continuous); ``u`` is a float
    array in the order of ``inputs``. ``name`` labels the run (default: class name).

    ``accel_gain`` (optional, 2 × 2): a declared feedthrough of the measured joint
    acceleration, y = output(t, x, u) + G θ̈, which the loop solves exactly with the
    plant (as the paper's −ka θ̈ term: G = −ka I); reading θ̈ among ``inputs`` instead
    gives the value just before the sample.
    """

    inputs: Sequence[str] = ()
    outputs: Sequence[str] = _OUTPUTS["tau"]
    nstates: int = 0
    dt: float = 0.0

    def output(self, t: float, x: np.ndarray, u: np.ndarray):  # pragma: no cover - interface
        raise NotImplementedError

    def update(self, t: float, x: np.ndarray, u: np.ndarray):  # pragma: no cover - interface
        raise NotImplementedError


def _output_kind(names, who: str) -> tuple:
    """('tau' | 'nu', row index of each output name)."""
    names = [str(n) for n in names]
    for kind, channels in _OUTPUTS.items():
        if names and all(n in channels for n in names) and len(set(names)) == len(names):
            return kind, [channels.index(n) for n in names]
    raise ParameterError(
        f"invalid parameter `{who}.outputs` = {names!r}: must be named tau1, tau2 (joint torques) "
        f"or nu1, nu2 (joint accelerations through the inner loop)"
    )


def _dt(dt, who: str) -> Optional[float]:
    if dt is True:
        raise ParameterError(f"invalid parameter `{who}.dt` = True: give the sample period in seconds")
    if dt is None or dt == 0:
        return None
    return float(dt)


def statespace(A, B, C, D, *, inputs: Sequence[str], outputs: Sequence[str] = ("tau1", "tau2"),
               dt: Optional[float] = None, x0=None, states=None) -> StateSpace:
    """The scenario section of a linear controller ẋ = Ax + Bu, y = Cx + Du (``dt``
    None/0) or x[k+1] = Ax[k] + Bu[k], y[k] = Cx[k] + Du[k] (``dt`` > 0), run in Rust.
    ``outputs`` names the rows of C and D (``tau1``/``tau2`` or ``nu1``/``nu2``; a
    missing one is 0). Shapes are checked by the core when the scenario is built."""
    kind, rows = _output_kind(outputs, "controller")
    return StateSpace(A=_matrix(A), B=_matrix(B), C=_matrix(C, rows), D=_matrix(D, rows),
                      dt=_dt(dt, "controller") or 0.0, inputs=[str(i) for i in inputs], output=kind,
                      x0=[] if x0 is None else np.asarray(x0, float).ravel().tolist(),
                      states=[] if states is None else [str(s) for s in states])


def _matrix(M, rows=None) -> list:
    """A matrix as a list of rows (``[]`` without entries); with ``rows`` (the output
    row of each given row) placed in the two output rows, a missing one 0. Shapes are
    the core's to check (it names the field)."""
    M = np.asarray(M, dtype=float)
    if M.size == 0:
        return []
    M = np.atleast_2d(M)
    if rows is None or M.shape[0] != len(rows):
        return M.tolist()
    out = np.zeros((2, M.shape[1]))
    out[rows] = M
    return out.tolist()


def _control():
    try:
        import control
    except ImportError:  # pragma: no cover - python-control is optional
        return None
    return control


def as_statespace(controller: Any) -> Optional[StateSpace]:
    """The :class:`flexarm.scenarios.StateSpace` section of a linear controller (a
    section itself, or a python-control ``StateSpace``/``TransferFunction``); None for
    any other controller."""
    if isinstance(controller, StateSpace):
        return controller
    control = _control()
    if control is None:
        return None
    if isinstance(controller, control.TransferFunction):
        controller = control.ss(controller)
    if isinstance(controller, control.StateSpace):
        c = controller
        return statespace(c.A, c.B, c.C, c.D, inputs=c.input_labels, outputs=c.output_labels,
                          dt=_dt(c.dt, "controller"), states=c.state_labels)
    return None


def scenario_with(scenario, controller: Any):
    """``scenario`` running the linear ``controller`` (see :func:`as_statespace`) as its
    own: ``controller.kind = "statespace"``, the section in ``controller.statespace``,
    no vibration gains; its model, sample period and friction compensation are kept.
    A Python controller is code, not scenario data: TypeError."""
    s = as_scenario(scenario)
    section = as_statespace(controller)
    if section is None:
        raise TypeError(f"controller: a {type(controller).__name__} is not a linear controller (python-control "
                        "StateSpace/TransferFunction or flexarm.controllers.statespace), so it cannot be scenario data "
                        "for batches, sweeps or Dask workers; a Python controller runs in this process, one run at a "
                        "time, with flexarm.simulate")
    return s.replace(controller=s.controller.replace(kind="statespace", statespace=section, vibration_gains=[]))


def split_controller(scenario, controller: Any):
    """(scenario, Python spec or None) to run ``controller`` on ``scenario``: a linear
    controller goes into the scenario, a Python one becomes its spec dict."""
    if controller is None:
        return as_scenario(scenario), None
    if as_statespace(controller) is not None:
        return scenario_with(scenario, controller), None
    return as_scenario(scenario), to_spec(controller)


def to_spec(controller: Any) -> dict:
    """The core's spec dict of a Python controller (a ``control.nlsys``, a
    :class:`Protocol` object or a spec dict); linear controllers are scenario data
    (:func:`scenario_with`), not specs."""
    if isinstance(controller, dict):
        return controller
    if isinstance(controller, StateSpace):
        raise TypeError("controller: a state-space controller is scenario data, not a spec: use scenario_with")
    control = _control()
    if control is not None and isinstance(controller, control.NonlinearIOSystem):
        sys = controller
        kind, rows = _output_kind(sys.output_labels, "controller")
        if rows != [0, 1]:
            raise ParameterError(f"invalid parameter `controller.outputs` = {sys.output_labels!r}: a nonlinear "
                                 f"controller must have both outputs, in order ({', '.join(_OUTPUTS[kind])})")
        return {
            "kind": "python", "name": sys.name, "output_fn": sys.outfcn,
            "update_fn": sys.updfcn if sys.nstates else None, "params": dict(sys.params or {}),
            "inputs": list(sys.input_labels), "output": kind, "nstates": int(sys.nstates),
            "x0": None, "states": list(sys.state_labels), "dt": _dt(sys.dt, "controller"),
        }
    if hasattr(controller, "output") and hasattr(controller, "inputs"):
        kind, rows = _output_kind(getattr(controller, "outputs", _OUTPUTS["tau"]), "controller")
        if rows != [0, 1]:
            raise ParameterError(f"invalid parameter `controller.outputs`: both outputs, in order ({', '.join(_OUTPUTS[kind])})")
        n = int(getattr(controller, "nstates", 0))
        x0 = getattr(controller, "x0", None)
        return {
            "kind": "python", "name": str(getattr(controller, "name", type(controller).__name__)),
            "output_fn": controller.output, "update_fn": getattr(controller, "update", None) if n else None,
            "params": None, "inputs": [str(i) for i in controller.inputs], "output": kind, "nstates": n,
            "accel_gain": None if getattr(controller, "accel_gain", None) is None
            else np.asarray(controller.accel_gain, float).reshape(2, 2).tolist(),
            "x0": None if x0 is None else np.asarray(x0, float).ravel().tolist(),
            "states": getattr(controller, "states", None), "dt": _dt(getattr(controller, "dt", 0.0), "controller"),
        }
    raise TypeError(
        "controller: expected a python-control StateSpace/TransferFunction/nlsys, a "
        "flexarm.scenarios.StateSpace (flexarm.controllers.statespace), an object with `inputs`, "
        f"`outputs` and `output(t, x, u)` (flexarm.controllers.Protocol) or a spec dict, got {type(controller).__name__}"
    )


def signal_names(scenario) -> list:
    """The signal names a controller may read in ``scenario`` (its controller model's)."""
    return list(_signal_names(as_scenario(scenario).to_dict()))


def gains(scenario, controller: Any = None) -> list:
    """The tunable gains of ``controller`` (default: the scenario's; a Python controller
    declares none): a list of dicts ``name``, ``value``, ``unit``, ``lower``, ``upper``,
    ``lower_open``."""
    s, spec = split_controller(scenario, controller)
    return [] if spec is not None else list(controller_gains(s.to_dict()))
