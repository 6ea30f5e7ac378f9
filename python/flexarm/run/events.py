"""The switch times of a run, read from its scenario: payload changes, σ switches and the
adaptation start (what the figures mark as vertical lines)."""

from __future__ import annotations

__all__ = ["event_times"]


def event_times(result) -> list:
    """Switch times of a run as ``(time, kind, label)``: payload changes, σ switches
    and the adaptation start, restricted to the record."""
    s = result.scenario
    t0, t1 = float(result.t[0]), float(result.t[-1])
    ev = []
    pay = s.payload
    if pay.masses and pay.times:
        for tt, m in zip(pay.times, pay.masses[1:]):
            ev.append((float(tt), "payload", f"payload → {m:g} kg"))
    if s.disturbance.kind == "exosystem":
        for tt, sv in zip(s.disturbance.sigma_times, s.disturbance.sigma_values[1:]):
            ev.append((float(tt), "sigma", f"σ → {sv:g}"))
    if s.controller.kind in ("adaptive", "sim"):
        im = s.controller.sim if s.controller.kind == "sim" else s.controller.internal_model
        ev.append((float(im.t_adapt), "adapt", "adaptation on"))
    return sorted(e for e in ev if t0 <= e[0] <= t1)
