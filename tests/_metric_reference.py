"""An independent reference for the sweep's performance metrics (computed by the core,
``flexarm_core::scenario::run_metrics``): each one written out from a :class:`flexarm.Result`
with ``flexarm.analysis`` and numpy, as the sweep computed them in Python before they
moved into the parallel run. Values that cannot be computed are NaN."""

import math

import numpy as np

from flexarm import analysis as an
from flexarm.kinematics import rigid_joint_positions


def _tip(r):
    return r.tip if r.tip is not None else np.column_stack([r.signals["tip_x"], r.signals["tip_y"]])


def _tip_deviation(r):
    return _tip(r) - rigid_joint_positions(tuple(r.scenario.plant.link_lengths), r.theta)[:, 2]


def _residual_window(r):
    t, ref = r.t, r.scenario.reference
    mask = t >= (t[0] + ref.duration if ref.kind == "quintic" else np.inf)
    if np.count_nonzero(mask) < 2:
        mask = t >= t[0] + 0.5 * (t[-1] - t[0])
    return mask


def _formulas():
    f = {}
    for j in (0, 1):
        k = j + 1
        tgt = lambda r, j=j: float(r.scenario.reference.target[j])  # noqa: E731
        f[f"overshoot_{k}"] = lambda r, j=j, tgt=tgt: an.overshoot(r.t, r.theta[:, j], tgt(r))
        f[f"rise_time_{k}"] = lambda r, j=j, tgt=tgt: an.rise_time(r.t, r.theta[:, j], tgt(r))
        f[f"settling_time_{k}"] = lambda r, j=j, tgt=tgt: an.settling_time(r.t, r.theta[:, j], tgt(r))
        f[f"steady_state_error_{k}"] = lambda r, j=j, tgt=tgt: an.steady_state_error(r.t, r.theta[:, j], tgt(r))
        f[f"final_error_{k}"] = lambda r, j=j, tgt=tgt: abs(float(r.theta[-1, j]) - tgt(r))
        f[f"peak_torque_{k}"] = lambda r, j=j: an.peak_torque(r.tau[:, j])
    f["itae"] = lambda r: float(np.sum(an.itae(r.t, r.error)))
    f["ise"] = lambda r: float(np.sum(an.ise(r.t, r.error)))
    f["control_energy"] = lambda r: an.control_energy(r.t, r.tau)
    f["peak_torque"] = lambda r: float(np.max(an.peak_torque(r.tau)))
    f["residual_vibration"] = lambda r: float(np.max(an.residual_vibration_half_p2p(
        r.t[_residual_window(r)], _tip_deviation(r)[_residual_window(r)])))
    f["max_tip_deflection"] = lambda r: float(np.max(np.linalg.norm(_tip_deviation(r), axis=1)))
    return f


FORMULAS = _formulas()


def reference_row(r, names) -> dict:
    """The named performance metrics of result ``r`` (NaN unless "ok" and defined)."""
    row = {}
    for name in names:
        v = math.nan
        if r.status == "ok":
            try:
                v = float(FORMULAS[name](r))
            except (ValueError, IndexError, ZeroDivisionError):
                pass
        row[name] = v
    return row
