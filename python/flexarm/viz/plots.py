"""Figures of closed-loop runs (the paper's Figs. 3-13 and the reproduction's extras).

Every public plot function takes results (or plain arrays) and an ``ax=`` argument
(the matplotlib convention): ``ax=None`` creates a new
:class:`matplotlib.figure.Figure` (object-oriented API, no ``pyplot`` state, so it
works without a display and is garbage-collected normally); otherwise the function
draws into the given Axes — one :class:`~matplotlib.axes.Axes` for a one-panel figure,
a sequence (or array) of as many Axes as the figure has panels otherwise (the count is
in each docstring). **Every plot function returns the Figure it drew into** (the new
one, or ``ax``'s figure). The caption goes to the figure's suptitle when the function
created the figure, and to the first given Axes' title otherwise (figures whose panels
carry their own titles — ``bbbc_convergence``, ``payload_sweep`` — keep those)::

    from flexarm import plots, simulate
    r = simulate("adaptive-case1")
    plots.joint_angle(r, 1, title="Fig. 6. Θ1 – Adaptive Case 1").savefig("fig6.png")

    import matplotlib.pyplot as plt
    fig, axs = plt.subplots(2, 2, sharex=True)
    plots.joint_angle(r, 1, ax=axs[:, 0]); plots.joint_angle(r, 2, ax=axs[:, 1])

Runs that left the small-deflection envelope of SPEC 1.7 are marked on the figure
("outside the small-deflection envelope"), so a figure cannot be read without that
warning.

The data helpers ``event_times`` (:mod:`flexarm.run.events`), ``arm_model`` and
``tip_deflection`` (:mod:`flexarm.model.kinematics`) live with the data they read and
are re-exported here, where the figures use them.
"""

from __future__ import annotations

from typing import Mapping, Optional, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from ..model.kinematics import arm_model, rigid_joint_positions, tip_deflection
from ..run.events import event_times

__all__ = [
    "payload_schedule",
    "joint_angle",
    "control_torque",
    "flexible_coordinates",
    "adapted_frequency",
    "bbbc_convergence",
    "payload_sweep",
    "basin_map",
    "plant_difference",
    "comparison",
    "side_by_side",
    "overview",
    "event_times",
    "arm_model",
    "tip_deflection",
    "OVERVIEW_QUANTITIES",
]

_ENVELOPE_NOTE = "outside the small-deflection envelope (SPEC 1.7)"
_EVENT_STYLE = {
    "payload": dict(color="tab:brown", ls=":", lw=1.0),
    "sigma": dict(color="tab:purple", ls="-.", lw=1.0),
    "adapt": dict(color="tab:green", ls="--", lw=1.0),
}


def _axes(ax, width=7.0, height=4.0, nrows=1, ncols=1, sharex=False, **kw):
    """``(fig, axes (nrows, ncols), own)``: a new constrained-layout Figure when ``ax`` is
    None (``own`` True), otherwise ``ax`` (one Axes or nrows·ncols of them) and its Figure."""
    if ax is None:
        fig = Figure(figsize=(width, height), layout="constrained")
        return fig, fig.subplots(nrows, ncols, sharex=sharex, squeeze=False, **kw), True
    axes = np.asarray(ax, dtype=object).reshape(-1)
    if axes.size != nrows * ncols:
        raise ValueError(f"ax: this figure has {nrows * ncols} panel(s), got {axes.size} Axes")
    return axes[0].figure, axes.reshape(nrows, ncols), False


def _caption(fig, axes, own, title):
    """The figure's caption: its suptitle on an own figure, else the first Axes' title."""
    if own:
        fig.suptitle(title)
    else:
        axes.flat[0].set_title(title, fontsize=9)


# --------------------------------------------------------------------------------------
# helpers


def _mark_events(ax, result, labels=True):
    """Vertical lines at the run's switch times, labelled just inside the top edge."""
    for tt, kind, label in event_times(result):
        ax.axvline(tt, **_EVENT_STYLE[kind])
        if labels:
            ax.annotate(label, xy=(tt, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -3),
                        textcoords="offset points", ha="left", va="top", fontsize=7,
                        color=_EVENT_STYLE[kind]["color"], rotation=90)


def _envelope_note(axes, own, result):
    """Red note when the run left the small-deflection envelope: the first Axes' title
    under the suptitle of an own figure, else a boxed note inside the last Axes."""
    if result.within_envelope:
        return
    v = result.validity
    text = (f"{_ENVELOPE_NOTE}: peak slope {np.max(v['peak_slope']):.2f} rad, "
            f"peak |w|/L {np.max(v['peak_deflection_ratio']):.2f}")
    if own:
        axes.flat[0].set_title(text, fontsize=7, color="tab:red")
    else:
        axes.flat[-1].text(0.99, 0.98, text, transform=axes.flat[-1].transAxes, ha="right", va="top", fontsize=6,
                           color="tab:red", bbox=dict(facecolor="white", alpha=0.8, lw=0))


def _status_note(ax, result):
    if result.status != "ok":
        ax.text(0.99, 0.02, f"status: {result.status} at t = {result.t_fail:.3g} s", transform=ax.transAxes,
                ha="right", va="bottom", fontsize=8, color="tab:red")


def _robust_limits(y, q=99.0, pad=0.15):
    """y-limits that show the bulk of ``y`` (the ``q``-th percentile of |y| around the
    median) — used for the zoomed torque panel."""
    y = np.asarray(y, float)
    y = y[np.isfinite(y)]
    if y.size == 0:
        return None
    lo, hi = np.percentile(y, [100 - q, q])
    span = max(hi - lo, 1e-12)
    return lo - pad * span, hi + pad * span


# --------------------------------------------------------------------------------------
# the paper's figures


def payload_schedule(result, title="Fig. 3. Tip Mass Variation", ax=None):
    """Payload mass in force vs time (paper Fig. 3). One panel."""
    fig, axes, own = _axes(ax, 6.5, 3.2)
    ax = axes[0, 0]
    ax.step(result.t, result.payload, where="post", color="tab:blue", lw=1.8, label="tip mass $m_2(t)$")
    _mark_events(ax, result)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("tip mass $m_2$ [kg]")
    ax.set_ylim(0.0, max(1.0, 1.15 * float(np.max(result.payload))))
    ax.set_xlim(result.t[0], result.t[-1])
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=None if own else 9)
    ax.legend(loc="lower right", fontsize=8)
    return fig


def joint_angle(result, joint: int, title: Optional[str] = None, *, show_error_inset: bool = True, ax=None):
    """Joint angle θ_joint vs time with the reference dashed and the switch times
    (payload, σ, adaptation) as labelled vertical lines (paper Figs. 4, 6, 7, 10, 11).

    A second panel shows the tracking error θ − θ_r on a log scale so the residual
    (often 1e-3 rad or less) can be read beside the π/2 step. Two panels (one without
    the error panel)."""
    j = int(joint) - 1
    if j not in (0, 1):
        raise ValueError(f"joint: expected 1 or 2, got {joint!r}")
    nrows = 2 if show_error_inset else 1
    fig, axes, own = _axes(ax, 7.0, 5.0 if show_error_inset else 3.6, nrows=nrows, sharex=True,
                           gridspec_kw={"height_ratios": [2.2, 1.0]} if show_error_inset else None)
    ax = axes[0, 0]
    ax.plot(result.t, result.theta[:, j], color="tab:blue", lw=1.4, label=f"$\\theta_{j + 1}$")
    ax.plot(result.t, result.theta_ref[:, j], color="k", ls="--", lw=1.0, label="set-point / reference")
    _mark_events(ax, result)
    ax.set_ylabel(f"$\\theta_{j + 1}$ [rad]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8, framealpha=0.85)
    _caption(fig, axes, own, title or f"Θ{j + 1} – {result.scenario.name}")
    _status_note(ax, result)
    if show_error_inset:
        ex = axes[1, 0]
        e = np.abs(result.error[:, j])
        ex.semilogy(result.t, np.maximum(e, 1e-12), color="tab:red", lw=1.0)
        pos = e[e > 0]
        if pos.size:
            ex.set_ylim(max(1e-12, 0.5 * float(np.percentile(pos, 1))), 2.0 * float(pos.max()))
        _mark_events(ex, result, labels=False)
        ex.set_ylabel("|θ − θ$_r$| [rad]", fontsize=8)
        ex.grid(alpha=0.3)
        ex.set_xlabel("time t [s]")
    else:
        ax.set_xlabel("time t [s]")
    axes[-1, 0].set_xlim(result.t[0], result.t[-1])
    _envelope_note(axes, own, result)
    return fig


def control_torque(result, joint: int, title: Optional[str] = None, *, zoom_after: Optional[float] = None, ax=None):
    """Commanded joint torque τ_joint vs time (paper Figs. 5, 8, 9, 12, 13).

    Top: the whole record. Bottom: the same signal after the initial transient
    (``zoom_after`` seconds, default 10 % of the record but at least 0.5 s), with its own
    y-range, because the step's first-instant torque otherwise hides the rest. Two panels."""
    j = int(joint) - 1
    if j not in (0, 1):
        raise ValueError(f"joint: expected 1 or 2, got {joint!r}")
    t = result.t
    tau = result.tau[:, j]
    if zoom_after is None:
        zoom_after = max(0.5, 0.1 * float(t[-1] - t[0]))
    fig, axes, own = _axes(ax, 7.0, 5.0, nrows=2)
    ax = axes[0, 0]
    ax.plot(t, tau, color="tab:orange", lw=1.0, label=f"$\\tau_{j + 1}$ commanded")
    if np.any(result.tau_d[:, j] != 0):
        ax.plot(t, result.tau_d[:, j], color="tab:gray", lw=0.8, alpha=0.8, label="disturbance torque")
    _mark_events(ax, result)
    ax.set_ylabel(f"$\\tau_{j + 1}$ [N m]")
    ax.set_xlim(t[0], t[-1])
    ax.grid(alpha=0.3)
    ipk = int(np.argmax(np.abs(tau))) if tau.size else 0
    ax.legend(loc="upper right", fontsize=8, framealpha=0.85,
              title=f"peak |τ| = {abs(tau[ipk]):.3g} N m at t = {t[ipk]:.3g} s", title_fontsize=7)
    _caption(fig, axes, own, title or f"Control on Θ{j + 1} – {result.scenario.name}")
    _status_note(ax, result)
    zx = axes[1, 0]
    m = t >= t[0] + zoom_after
    if np.count_nonzero(m) > 2:
        zx.plot(t[m], tau[m], color="tab:orange", lw=1.0)
        lim = _robust_limits(tau[m], q=100.0, pad=0.08)
        if lim:
            zx.set_ylim(*lim)
        zx.set_xlim(t[m][0], t[-1])
        _mark_events(zx, result, labels=False)
    zx.set_title(f"after t = {zoom_after:.2g} s (own scale)", fontsize=9)
    zx.set_xlabel("time t [s]")
    zx.set_ylabel(f"$\\tau_{j + 1}$ [N m]")
    zx.grid(alpha=0.3)
    _envelope_note(axes, own, result)
    return fig


# --------------------------------------------------------------------------------------
# extras


def flexible_coordinates(result, title: Optional[str] = None, model=None, ax=None):
    """Flexible coordinates (one panel each) and the physical end deflections
    u_e = w1(L1), w2(L2) of both links [m]: n − 2 + 1 panels for n coordinates."""
    names = list(result.coordinate_names[2:])
    n = len(names)
    fig, axes, own = _axes(ax, 7.5, 1.5 * (n + 1) + 1.0, nrows=n + 1, sharex=True)
    for i, name in enumerate(names):
        ax = axes[i, 0]
        ax.plot(result.t, result.q_flex[:, i], lw=0.8, color=f"C{i}")
        unit = "rad" if name.startswith("v") else "(modal)"
        ax.set_ylabel(f"{name} {unit}", fontsize=8)
        ax.grid(alpha=0.3)
        _mark_events(ax, result, labels=(i == 0))
    ax = axes[n, 0]
    try:
        w = tip_deflection(result, model)
        ax.plot(result.t, w[:, 0], lw=0.9, label="$u_e = w_1(L_1)$ end of link 1")
        ax.plot(result.t, w[:, 1], lw=0.9, label="$w_2(L_2)$ tip of link 2")
        ax.legend(loc="upper right", fontsize=7, framealpha=0.85)
    except Exception as exc:  # the basis could not be rebuilt: say so on the figure
        ax.text(0.5, 0.5, f"tip deflection unavailable: {exc}", transform=ax.transAxes, ha="center")
    ax.set_ylabel("deflection [m]", fontsize=8)
    ax.set_xlabel("time t [s]")
    ax.grid(alpha=0.3)
    _caption(fig, axes, own, title or f"Flexible coordinates and end deflections – {result.scenario.name}")
    _envelope_note(axes, own, result)
    return fig


def adapted_frequency(result, title: Optional[str] = None, ax=None):
    """Frequencies of the internal model F + GΨ̂(t) (lower pair vs σ(t), upper pair vs
    10σ(t), the structure Φ(σ) of Table II) for both joints. Two panels; a one-frequency
    SIM model has no upper pair (its panel says so)."""
    fig, axes, own = _axes(ax, 7.0, 5.0, nrows=2, sharex=True)
    af = result.adapted_frequency
    ctrl = result.scenario.controller
    one = ctrl.kind == "sim" and len(ctrl.sim.harmonics) == 1  # a single pair: nothing above it
    for k, (lab, mult) in enumerate((("low", 1.0), ("high", 10.0))):
        ax = axes[k, 0]
        if one and k == 1:
            ax.text(0.5, 0.5, "one-frequency internal model: no upper pair", transform=ax.transAxes, ha="center")
            ax.set_ylabel(f"{lab} frequency [rad/s]")
            ax.set_yticks([])
            continue
        if af is not None:
            ax.plot(result.t, af[:, k], lw=1.3, label=f"joint 1 ({lab})")
            ax.plot(result.t, af[:, 2 + k], lw=1.3, ls="--", label=f"joint 2 ({lab})")
        ax.plot(result.t, mult * result.sigma, color="k", lw=1.0, ls=":",
                label="σ(t) (exosystem)" if mult == 1 else "10·σ(t)")
        _mark_events(ax, result, labels=(k == 0))
        ax.set_ylabel(f"{lab} frequency [rad/s]")
        ax.grid(alpha=0.3)
        ax.legend(loc="center right", fontsize=8, framealpha=0.85)
    axes[1, 0].set_xlabel("time t [s]")
    axes[1, 0].set_xlim(result.t[0], result.t[-1])
    _caption(fig, axes, own, title or f"Adapted internal-model frequency vs σ – {result.scenario.name}")
    _envelope_note(axes, own, result)
    if af is None:
        axes[0, 0].text(0.5, 0.5, "no internal model in this run", transform=axes[0, 0].transAxes, ha="center")
    return fig


def _history(tr):
    h = tr.history
    get = (lambda k: h[k]) if isinstance(h, Mapping) else (lambda k: getattr(h, k))
    return {k: np.asarray(get(k), float) for k in ("best_f", "spread", "centre", "best_x")}


def bbbc_convergence(tune_result, title="BB-BC convergence of the stabiliser gains", labels=None, ax=None):
    """Best cost, spread and best gains per BB-BC iteration. ``tune_result`` is one
    ``TuneResult`` or a dict ``{label: TuneResult}`` (overlaid). Three panels."""
    items = tune_result if isinstance(tune_result, Mapping) else {"": tune_result}
    fig, axes, own = _axes(ax, 10.0, 3.6, ncols=3)
    for i, (lab, tr) in enumerate(items.items()):
        h = _history(tr)
        it = np.arange(1, h["best_f"].size + 1)
        c = f"C{i}"
        axes[0, 0].semilogy(it, h["best_f"], "o-", color=c, ms=3, label=lab or "best")
        base = getattr(tr, "baseline_cost", None)
        if base is not None and np.isfinite(base) and base > 0:
            axes[0, 0].axhline(base, color=c, ls=":", lw=1, label=f"{lab} untuned".strip())
        axes[0, 1].semilogy(it, np.maximum(h["spread"], 1e-12), "o-", color=c, ms=3, label=lab or None)
        bx = np.atleast_2d(h["best_x"])
        names = list(getattr(tr, "gains", {}).keys()) or [f"x{k}" for k in range(bx.shape[1])]
        for k in range(bx.shape[1]):
            axes[0, 2].semilogy(it, bx[:, k], ["o-", "s--", "^-."][k % 3], color=c, ms=3,
                                label=f"{lab} {names[k]}".strip())
    axes[0, 0].set_title("best cost so far", fontsize=9)
    axes[0, 0].set_ylabel("cost J [-]")
    axes[0, 1].set_title("spread of the Big Bang", fontsize=9)
    axes[0, 1].set_ylabel("RMS distance / box width [-]")
    axes[0, 2].set_title("best gains so far", fontsize=9)
    axes[0, 2].set_ylabel("gain value [-]")
    for ax in axes[0]:
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3, which="both")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
    if own:
        fig.suptitle(title)
    return fig


def payload_sweep(masses, overshoot, settling, title="Payload robustness of the non-adaptive controller",
                  nominal: float = 0.2, note: Optional[str] = None, ax=None):
    """Overshoot [%] and 2 % settling time [s] per joint vs the (constant) plant
    payload; the controller keeps its nominal model. ``overshoot``/``settling`` are
    (N, 2) arrays or dicts ``{label: (N, 2)}`` for several readings; NaN settling
    (never settled within the record) is drawn as a cross at the top. Two panels."""
    masses = np.asarray(masses, float)
    ov = overshoot if isinstance(overshoot, Mapping) else {"": overshoot}
    st = settling if isinstance(settling, Mapping) else {"": settling}
    fig, axes, own = _axes(ax, 10.0, 3.8, ncols=2)
    marks = ["o-", "s--", "^-.", "d:"]
    for i, lab in enumerate(ov):
        o = np.asarray(ov[lab], float)
        s = np.asarray(st[lab], float)
        for j in range(o.shape[1]):
            tag = f"{lab} θ{j + 1}".strip()
            axes[0, 0].plot(masses, o[:, j], marks[(2 * i + j) % 4], color=f"C{2 * i + j}", ms=4, label=tag)
            axes[0, 1].plot(masses, s[:, j], marks[(2 * i + j) % 4], color=f"C{2 * i + j}", ms=4, label=tag)
            bad = ~np.isfinite(s[:, j])
            if np.any(bad):
                top = np.nanmax(s) if np.any(np.isfinite(s)) else 1.0
                axes[0, 1].plot(masses[bad], np.full(bad.sum(), top * 1.05), "x", color=f"C{2 * i + j}", ms=7)
    for ax in axes[0]:
        ax.axvline(nominal, color="k", ls=":", lw=1)
        ax.annotate("controller nominal", xy=(nominal, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -3),
                    textcoords="offset points", fontsize=7, va="top", rotation=90)
        ax.set_xlabel("payload (tip mass) $m_2$ [kg]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    allov = np.concatenate([np.ravel(np.asarray(v, float)) for v in ov.values()])
    if np.any(np.isfinite(allov)) and np.nanmax(allov) > 200:
        axes[0, 0].set_yscale("symlog", linthresh=10.0)
        axes[0, 0].set_ylabel("overshoot [%] (symlog)")
    else:
        axes[0, 0].set_ylabel("overshoot [%]")
    axes[0, 1].set_ylabel("2 % settling time [s] (× = not settled)")
    if own:
        fig.suptitle(title)
    if note:
        axes[0, 0].set_title(note, fontsize=7, color="tab:red", loc="left")
    return fig


def basin_map(A_grid, outcome, title="Basin of attraction over the exosystem initial state w(0)",
              metric=None, threshold: Optional[float] = None, marks=(np.pi / 20, np.pi / 3), ax=None):
    """Outcome over a grid w1(0) = A_grid[i], w2(0) = A_grid[j].

    ``outcome`` (n, n) bool (True = converged); optional ``metric`` (n, n), e.g. the
    final-window max |e| [rad], is drawn as log-coloured cells with non-converged cells
    hatched. The squares ±π/20 (Table II) and ±π/3 (the paper's claimed boundary) are
    outlined. One panel (plus its colorbar)."""
    A = np.asarray(A_grid, float)
    out = np.asarray(outcome, bool)
    if out.shape != (A.size, A.size):
        raise ValueError(f"outcome: expected shape {(A.size, A.size)}, got {out.shape}")
    edges = np.concatenate([[A[0] - 0.5 * (A[1] - A[0])], 0.5 * (A[1:] + A[:-1]), [A[-1] + 0.5 * (A[-1] - A[-2])]]) \
        if A.size > 1 else np.array([A[0] - 0.5, A[0] + 0.5])
    fig, axes, own = _axes(ax, 6.4, 5.4)
    ax = axes[0, 0]
    from matplotlib.colors import ListedColormap, LogNorm

    if metric is not None:
        m = np.asarray(metric, float)
        mm = np.where(np.isfinite(m) & (m > 0), m, np.nan)
        vmin = np.nanmin(mm) if np.any(np.isfinite(mm)) else 1e-6
        vmax = np.nanmax(mm) if np.any(np.isfinite(mm)) else 1.0
        pc = ax.pcolormesh(edges, edges, mm.T, cmap="viridis", norm=LogNorm(vmin=vmin, vmax=max(vmax, vmin * 10)),
                           shading="flat")
        fig.colorbar(pc, ax=ax, label="final-window max |e| [rad]")
        from matplotlib.patches import Rectangle

        for i in range(A.size):
            for k in range(A.size):
                if not out[i, k]:
                    ax.add_patch(Rectangle((edges[i], edges[k]), edges[i + 1] - edges[i], edges[k + 1] - edges[k],
                                           fill=False, hatch="xx", edgecolor="tab:red", lw=0.0))
    else:
        ax.pcolormesh(edges, edges, out.T.astype(float), cmap=ListedColormap(["tab:red", "tab:green"]),
                      vmin=0, vmax=1, shading="flat")
    import matplotlib.patheffects as pe

    for r, ls, lab, col in zip(marks, (":", "--"), ("±π/20 (Table II)", "±π/3 (claimed boundary)"),
                               ("tab:cyan", "w")):
        ax.plot([-r, r, r, -r, -r], [-r, -r, r, r, -r], color=col, ls=ls, lw=1.8, label=lab,
                path_effects=[pe.Stroke(linewidth=3.2, foreground="k"), pe.Normal()])
    ax.set_xlabel("$w_1(0)$ [rad/s²]")
    ax.set_ylabel("$w_2(0)$ [rad/s²]")
    ax.set_aspect("equal")
    from matplotlib.patches import Patch

    handles, labels = ax.get_legend_handles_labels()
    handles.append(Patch(facecolor="none", edgecolor="tab:red", hatch="xx"))
    labels.append("not converged" + (f" (|e| ≥ {threshold:g} rad or failed)" if threshold else ""))
    ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize=7)
    ax.set_title(title, fontsize=10)
    return fig


_QUANTITY_LABEL = {
    "theta": "$\\theta_{j}$ [rad]",
    "error": "error $\\theta_{j}-\\theta_r$ [rad]",
    "tau": "$\\tau_{j}$ [N m]",
}


def plant_difference(amplitude, peak_slope, tip, theta, statuses=None,
                     title="Plant difference against deflection amplitude", ax=None):
    """The difference between plants under the same controller and an input scaled by
    ``amplitude`` (a, N values). ``peak_slope`` (the peak slope [rad] each run reached),
    ``tip`` (largest tip distance [m]) and ``theta`` (largest |Δθ| [rad]) are (N,) arrays
    or dicts ``{pair label: (N,)}`` for several plant pairs; ``statuses`` likewise (text
    per point, drawn where it is not "ok"). Left: tip distance against peak slope
    (log-log, points marked with a); right: tip distance (solid) and |Δθ| (dashed) per
    unit a against a — flat where the difference is linear in a, rising where the
    geometry takes over. Two panels."""
    a = np.asarray(amplitude, float)
    slope, tip, theta = (v if isinstance(v, Mapping) else {"": v} for v in (peak_slope, tip, theta))
    statuses = {} if statuses is None else statuses if isinstance(statuses, Mapping) else {"": statuses}
    fig, axes, own = _axes(ax, 10.0, 4.0, ncols=2)
    left, right = axes[0, 0], axes[0, 1]
    for i, lab in enumerate(tip):
        c = f"C{i}"
        x, y, th = np.asarray(slope[lab], float), np.asarray(tip[lab], float), np.asarray(theta[lab], float)
        left.loglog(x, y, "o-", color=c, ms=4, label=lab)
        right.loglog(a, y / a, "o-", color=c, ms=4, label=f"{lab}: tip / a [m]".lstrip(": "))
        right.loglog(a, th / a, "s--", color=c, ms=4, label=f"{lab}: |Δθ| / a [rad]".lstrip(": "))
        for xi, yi, ai in zip(x, y, a):
            left.annotate(f"a = {ai:g}", (xi, yi), xytext=(4, -10), textcoords="offset points", fontsize=7, color=c)
        for ai, yi, st in zip(a, y / a, statuses.get(lab, ())):
            if st != "ok":
                right.annotate(st, (ai, yi), xytext=(4, 4), textcoords="offset points", fontsize=7, color="tab:red")
    left.axvline(0.1, color="k", ls=":", lw=1)
    left.annotate("small-deflection envelope", xy=(0.1, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -3),
                  textcoords="offset points", fontsize=7, va="top", rotation=90)
    left.set_xlabel("peak slope [rad]")
    left.set_ylabel("max tip distance [m]")
    right.set_xlabel("amplitude a (input scale)")
    right.set_ylabel("difference per unit a")
    for x in (left, right):
        x.grid(alpha=0.3, which="both")
        x.xaxis.set_minor_formatter(NullFormatter())
        if x.get_legend_handles_labels()[0]:
            x.legend(fontsize=7, loc="best")
    _caption(fig, axes, own, title)
    return fig


def _check_quantity(quantity):
    if quantity not in _QUANTITY_LABEL:
        raise ValueError(f"quantity: expected 'theta', 'error' or 'tau', got {quantity!r}")


def _joint_series(ax, r, j, quantity, color, label):
    """One run's θ (with its reference dashed), error or τ of joint j+1 into ``ax``."""
    y = {"theta": r.theta, "error": r.error, "tau": r.tau}[quantity][:, j]
    suffix = "" if r.status == "ok" else f" [{r.status} @ {r.t_fail:.2g} s]"
    ax.plot(r.t, y, color=color, lw=1.2, label=label + suffix)
    if quantity == "theta":
        ax.plot(r.t, r.theta_ref[:, j], color=color, lw=0.8, ls="--", alpha=0.7)


def comparison(results: Mapping, joint: int, quantity: str = "theta", title: Optional[str] = None,
               t_max: Optional[float] = None, ax=None):
    """Overlay of several runs ``{label: Result}`` for one joint; ``quantity`` is
    "theta" (with the references dashed), "error", or "tau". One panel; for one panel
    per run see :func:`side_by_side`."""
    j = int(joint) - 1
    _check_quantity(quantity)
    fig, axes, own = _axes(ax, 7.0, 4.0)
    ax = axes[0, 0]
    any_out = []
    for i, (lab, r) in enumerate(results.items()):
        _joint_series(ax, r, j, quantity, f"C{i}", lab)
        if not r.within_envelope:
            any_out.append(lab)
    ax.set_ylabel(_QUANTITY_LABEL[quantity].format(j=j + 1))
    ax.set_xlabel("time t [s]")
    if t_max is not None:
        ax.set_xlim(0, t_max)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best", framealpha=0.85)
    _caption(fig, axes, own, title or f"comparison, joint {j + 1}")
    if any_out:
        note = f"{_ENVELOPE_NOTE}: {', '.join(any_out)}"
        if own:
            ax.set_title(note, fontsize=7, color="tab:red", wrap=True)
        else:
            ax.text(0.01, 0.01, note, transform=ax.transAxes, fontsize=7, color="tab:red", va="bottom", wrap=True)
    return fig


def side_by_side(results: Mapping, joint: int, quantities: Sequence[str] = ("theta", "tau"),
                 title: Optional[str] = None, t_max: Optional[float] = None, ax=None):
    """Several runs ``{label: Result}`` side by side: one column per run, one row per
    quantity ("theta" with its reference dashed, "error", "tau") of one joint; the rows
    share their y-range so the runs compare at a glance. len(quantities) × len(results)
    panels. Runs outside the small-deflection envelope or not "ok" say so in their panel."""
    j = int(joint) - 1
    quantities = list(quantities)
    for q in quantities:
        _check_quantity(q)
    if not results:
        raise ValueError("results: need at least one run")
    nr, nc = len(quantities), len(results)
    fig, axes, own = _axes(ax, 3.2 * nc + 0.8, 2.4 * nr + 0.8, nrows=nr, ncols=nc, sharex=True, sharey="row")
    for c, (lab, r) in enumerate(results.items()):
        for row, q in enumerate(quantities):
            ax = axes[row, c]
            _joint_series(ax, r, j, q, f"C{c}", lab)
            ax.grid(alpha=0.3)
            _mark_events(ax, r, labels=False)
            if c == 0:
                ax.set_ylabel(_QUANTITY_LABEL[q].format(j=j + 1))
            if row == nr - 1:
                ax.set_xlabel("time t [s]")
            if t_max is not None:
                ax.set_xlim(r.t[0], t_max)
        top = axes[0, c]
        top.set_title(lab, fontsize=9)
        _status_note(axes[-1, c], r)
        if not r.within_envelope:
            top.text(0.99, 0.98, "outside envelope", transform=top.transAxes, ha="right", va="top", fontsize=7,
                     color="tab:red")
    for row in range(nr):  # shared y-range per row even on Axes the caller made
        lo = min(a.get_ylim()[0] for a in axes[row])
        hi = max(a.get_ylim()[1] for a in axes[row])
        for a in axes[row]:
            a.set_ylim(lo, hi)
    if own:
        fig.suptitle(title or f"side by side, joint {j + 1}")
    return fig


#: Quantities of :func:`overview` and the command line's ``--plot``.
OVERVIEW_QUANTITIES = ("theta", "tau", "tip", "flex")


def overview(result, quantities: Sequence[str] = OVERVIEW_QUANTITIES, joints: Sequence[int] = (1, 2),
             title: Optional[str] = None, model=None, ax=None):
    """One run's signals stacked over time, one panel per quantity: "theta" (joint
    angles of ``joints`` with their references dashed), "tau" (commanded torques),
    "tip" (the tip's world x, y [m], with the rigid arm's tip dashed) and "flex" (the
    end deflections w1(L1), w2(L2) [m] of the plant's deflection field).
    len(quantities) panels."""
    quantities = list(quantities)
    bad = [q for q in quantities if q not in OVERVIEW_QUANTITIES]
    if bad or not quantities:
        raise ValueError(f"quantities: expected some of {', '.join(OVERVIEW_QUANTITIES)}, got {quantities!r}")
    js = [int(j) - 1 for j in joints]
    if not js or any(j not in (0, 1) for j in js):
        raise ValueError(f"joints: expected 1 and/or 2, got {joints!r}")
    fig, axes, own = _axes(ax, 7.0, 1.9 * len(quantities) + 1.0, nrows=len(quantities), sharex=True)
    t = result.t
    for ax, q in zip(axes[:, 0], quantities):
        if q == "theta":
            for j in js:
                ax.plot(t, result.theta[:, j], color=f"C{j}", lw=1.2, label=f"$\\theta_{j + 1}$")
                ax.plot(t, result.theta_ref[:, j], color=f"C{j}", lw=0.8, ls="--")
            ax.set_ylabel("θ [rad]")
        elif q == "tau":
            for j in js:
                ax.plot(t, result.tau[:, j], color=f"C{j}", lw=1.0, label=f"$\\tau_{j + 1}$")
            ax.set_ylabel("τ [N m]")
        elif q == "tip":
            rigid = rigid_joint_positions(tuple(result.scenario.plant.link_lengths), result.theta)[:, 2]
            for c, name in enumerate("xy"):
                ax.plot(t, result.tip[:, c], color=f"C{c + 2}", lw=1.2, label=f"tip {name}")
                ax.plot(t, rigid[:, c], color=f"C{c + 2}", lw=0.8, ls="--", label=f"rigid tip {name}")
            ax.set_ylabel("tip [m]")
        else:
            w = tip_deflection(result, model)
            ax.plot(t, w[:, 0], lw=1.0, color="C4", label="$w_1(L_1)$")
            ax.plot(t, w[:, 1], lw=1.0, color="C5", label="$w_2(L_2)$")
            ax.set_ylabel("end deflection [m]")
        _mark_events(ax, result, labels=(ax is axes[0, 0]))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right", framealpha=0.85, ncol=2)
    axes[-1, 0].set_xlabel("time t [s]")
    if t.size:
        axes[-1, 0].set_xlim(t[0], t[-1])
    _status_note(axes[-1, 0], result)
    _caption(fig, axes, own, title or result.scenario.name)
    _envelope_note(axes, own, result)
    return fig
