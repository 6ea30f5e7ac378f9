"""The reproduction's stages (see :mod:`flexarm.paper`): model facts, BB-BC tuning, the runs
with the lead figures drawn alongside, the other figures, the claims and the report, a
summary. :func:`run` is ``python -m flexarm.reproduce``'s work.
"""

from __future__ import annotations

import concurrent.futures
import pathlib
import sys
import threading
import time

import numpy as np

from .._core import ArmModel, ArmParams, clamped_free_frequencies_analytic, link_frequencies
from ..optimize.tune import tune
from ..run.simulate import simulate_many
from ..scenarios.paper import get
from . import claims as claims_table
from . import figures, report
from .log import logger
from .measures import PAPER_NEGLECTED, final_err, fmt, overshoot, peak_tau, plant_difference, settling
from .runs import AMPLITUDE_PAIRS, BUDGETS, amplitude_study, basin, main_runs, payload_sweep

__all__ = ["run"]

class _Log:
    def __init__(self, total_stages: int):
        self.t0 = time.perf_counter()
        self.n = 0
        self.total = total_stages

    def stage(self, name: str):
        self.n += 1
        logger.info("[%d/%d] %s  (t = %.1f s)", self.n, self.total, name, self.elapsed())

    def info(self, text: str):
        logger.debug("      %s", text)

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0


def _alongside(work, jobs: list):
    """``work()`` in this thread (a Rust batch: the GIL released, Ctrl-C reaches it)
    while a helper thread runs ``jobs`` in order (figures: Python). Returns what
    ``work`` returned once both are done; an error in either is raised, and a failed or
    interrupted ``work`` stops the jobs after the current one."""
    stop = threading.Event()

    def run_jobs():
        for job in jobs:
            if stop.is_set():
                return
            job()

    with concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="flexarm-figures") as ex:
        drawn = ex.submit(run_jobs)
        try:
            result = work()
        except BaseException:
            stop.set()
            raise
        drawn.result()
    return result


def run(out="reproduce-out", quick=False, seed=0, jobs=None, repo_root=None) -> dict:
    """Runs every stage (see :mod:`flexarm.paper`) and writes the files into ``out``.
    ``repo_root``: the flexarm checkout whose ``benchmarks/results/bbbc_benchmark.md``
    feeds claim 9 (default: searched from the working directory and the package
    location). Returns a dict with the results, tuning results, claims and elapsed time."""
    budget = BUDGETS["quick" if quick else "full"]
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    log = _Log(6)
    threads = jobs
    logger.info("flexarm reproduction (%s mode, seed %d, jobs %s) → %s", "quick" if quick else "full", seed,
                jobs or "all", out)

    # ---------------------------------------------------------------- 1 model facts
    log.stage("model facts: FEM link frequencies")
    p0 = ArmParams()
    fem = {1: link_frequencies(p0, link=1, count=2), 2: link_frequencies(p0, link=2, count=2)}
    exact = {1: clamped_free_frequencies_analytic(p0.link_lengths[0], p0.ei, p0.rho_a, p0.joint2_mass, 2),
             2: clamped_free_frequencies_analytic(p0.link_lengths[1], p0.ei, p0.rho_a, p0.payload_mass, 2)}
    freq_rows = []
    for k in (1, 2):
        end = "bare (m_J = 0)" if k == 1 else f"m_P = {p0.payload_mass:g} kg"
        row = [f"link {k}", end, fmt(fem[k][0], 4), fmt(fem[k][1], 4), fmt(exact[k][0], 4), fmt(exact[k][1], 4),
               f"{PAPER_NEGLECTED[k - 1]:g}", f"{100 * (fem[k][1] / PAPER_NEGLECTED[k - 1] - 1):+.1f} %",
               fmt(fem[k][1] / fem[k][0], 3)]
        freq_rows.append(row)
        log.info(f"link {k} ({end}): FEM {fem[k][0]:.2f}, {fem[k][1]:.1f} rad/s; analytic {exact[k][0]:.2f}, "
                 f"{exact[k][1]:.1f}; paper (first neglected) {PAPER_NEGLECTED[k - 1]:g}; ratio {fem[k][1] / fem[k][0]:.2f}")
    lin_locked = ArmModel(p0, "paper").linear_frequencies(True)
    log.info("arm (paper basis, joints locked) [rad/s]: " + ", ".join(f"{f:.2f}" for f in lin_locked))

    # ---------------------------------------------------------------- 2 tuning
    log.stage(f"BB-BC tuning of Kc1, Kc2 (population {budget['population']}, {budget['iterations']} iterations, "
              f"box {budget['tune_bounds']})")
    # The two cases are independent. Without a --jobs limit they are tuned side by side on
    # the one shared rayon pool (the core releases the GIL), so that each BB-BC iteration's
    # wait for its last run is filled with the other case's runs; the results do not
    # depend on it (every run is deterministic).
    cases = {"case1": "adaptive-case1", "case2": "adaptive-case2"}
    side_by_side = threads is None
    progress = None if sys.stdout.isatty() and not side_by_side else False

    def tune_case(name):
        t0 = time.perf_counter()
        tr = tune(get(name), ("kc1", "kc2"), budget["tune_bounds"], population=budget["population"],
                  iterations=budget["iterations"], seed=seed, threads=threads, progress=progress)
        return tr, time.perf_counter() - t0

    if side_by_side:
        with concurrent.futures.ThreadPoolExecutor(len(cases)) as ex:
            outcomes = list(ex.map(tune_case, cases.values()))
    else:
        outcomes = [tune_case(name) for name in cases.values()]
    tuned = {}
    for (key, name), (tr, dt) in zip(cases.items(), outcomes):
        tuned[key] = tr
        hb = np.asarray(tr.history.best_f)
        log.info(f"{name}: Kc1 = {tr.gains['kc1']:.4f}, Kc2 = {tr.gains['kc2']:.4f}, cost {tr.cost:.4g} "
                 f"(untuned 50/10: {tr.baseline_cost:.4g}), {tr.nfev} runs, {tr.nfail} failed, "
                 f"best per iteration {' → '.join(f'{v:.3g}' for v in hb)} ({dt:.1f} s)")

    # ---------------------------------------------------------------- 3 runs
    log.stage("closed-loop runs; Figs. 3-13, the GIF and the tuned cases' figures alongside")
    runs_spec = main_runs(budget, tuned)
    masses, sweep_bases, sweep_scen = payload_sweep(budget)
    nb = budget["basin_n"]
    A_grid, basin_scen = basin(budget, runs_spec["large-exo"])
    amps, amp_scen = amplitude_study(budget)

    # Figs. 3-13, the GIF and a few extras show only the literal step and the tuned
    # cases: those three runs go first; the figures are then drawn in a helper thread
    # (Python, holding the GIL) while this thread runs one batch of every other run in
    # Rust (GIL released), the costly ones (exact plant, long horizons) first, so that
    # no thread is left with a long run at the end.
    lead = ("nonadaptive", "case1", "case2")
    res_lead = dict(zip(lead, simulate_many([runs_spec[k] for k in lead], threads=threads)))
    others = [k for k in runs_spec if k not in lead]
    batch = [runs_spec[k] for k in others] + amp_scen + sweep_scen + basin_scen
    order = sorted(range(len(batch)), key=lambda i: (batch[i].plant.reduction != "exact", -batch[i].t_end))
    lead_jobs = figures.jobs("lead", dict(res=res_lead, tuned=tuned), out)
    lead_jobs.insert(len(figures.FIGURES), lambda: log.info(f"{len(figures.FIGURES)} paper figures written"))
    lead_jobs.append(lambda: figures.animation(res_lead, out, budget, log.info))
    t0 = time.perf_counter()
    ran = _alongside(lambda: simulate_many([batch[i] for i in order], threads=threads), lead_jobs)
    out_all = [None] * len(batch)
    for i, r in zip(order, ran):
        out_all[i] = r
    log.info(f"{len(batch) + len(lead)} runs ({len(runs_spec)} closed-loop runs, {len(amp_scen)} of the step-amplitude "
             f"study, {len(sweep_scen)} of the payload sweep, {len(basin_scen)} of the basin map); the batch after the "
             f"first {len(lead)} took {time.perf_counter() - t0:.1f} s with the figures alongside")
    n1, n2, n3 = len(others), len(others) + len(amp_scen), len(others) + len(amp_scen) + len(sweep_scen)
    rest = iter(out_all[:n1])
    res = {k: res_lead[k] if k in res_lead else next(rest) for k in runs_spec}
    amp_res, sweep_res, basin_res = out_all[n1:n2], out_all[n2:n3], out_all[n3:]
    for r in res.values():
        log.info(f"{r.scenario.name:<48} {r.status:<20} final max|e| {fmt(final_err(r))} rad, "
                 f"{'inside' if r.within_envelope else 'OUTSIDE'} envelope")
    amp = dict(a=amps, tip={}, theta={}, slope={}, status={}, runs={})
    for i, lab in enumerate(AMPLITUDE_PAIRS):
        ex, small = amp_res[2 * i * amps.size:(2 * i + 1) * amps.size], amp_res[(2 * i + 1) * amps.size:(2 * i + 2) * amps.size]
        amp["tip"][lab], amp["theta"][lab] = np.array([plant_difference(b, e) for e, b in zip(ex, small)]).T
        amp["slope"][lab] = np.array([np.max(r.validity["peak_slope"]) for r in ex])
        amp["status"][lab] = [e.status if e.status == b.status else f"{e.status}/{b.status}" for e, b in zip(ex, small)]
        amp["runs"][lab] = (ex[0].reduction, small[0].reduction)

    # ---------------------------------------------------------------- 4 extras
    log.stage("extra figures of the batch: sweeps, basin map, comparisons")
    ov = {lab: np.array([overshoot(r) for r in sweep_res[i * masses.size:(i + 1) * masses.size]])
          for i, lab in enumerate(sweep_bases)}
    st = {lab: np.array([settling(r) for r in sweep_res[i * masses.size:(i + 1) * masses.size]])
          for i, lab in enumerate(sweep_bases)}
    sweep_status = {lab: [r.status for r in sweep_res[i * masses.size:(i + 1) * masses.size]]
                    for i, lab in enumerate(sweep_bases)}
    basin_metric = np.array([np.max(final_err(r)) for r in basin_res]).reshape(nb, nb)
    basin_prev = np.array([np.abs(r.error[(r.t >= r.t[-1] - 3) & (r.t < r.t[-1] - 2)]).max()
                           if r.status == "ok" else np.inf for r in basin_res]).reshape(nb, nb)
    BASIN_THR = 0.5
    converged = np.isfinite(basin_metric) & (basin_metric < BASIN_THR) & (basin_metric <= 1.5 * basin_prev + 1e-9)
    ctx = dict(res=res, tuned=tuned, fem=fem, exact=exact, amp=amp, masses=masses, ov=ov, st=st, sweep_status=sweep_status,
               sweep_res=sweep_res, A_grid=A_grid, converged=converged, basin_metric=basin_metric,
               basin_thr=BASIN_THR, basin_res=basin_res, repo_root=repo_root)
    for job in figures.jobs("batch", ctx, out):
        job()

    # ---------------------------------------------------------------- 5 report
    log.stage("claims, REPORT.md and report.html")
    claims = claims_table.evaluate(ctx)
    rep = report.build(ctx, claims, freq_rows, lin_locked, budget, quick, seed, jobs, log.elapsed())
    (out / "REPORT.md").write_text(rep.markdown(), encoding="utf-8")
    (out / "report.html").write_text(rep.html(out), encoding="utf-8")

    # ---------------------------------------------------------------- 6 summary
    log.stage("summary")
    logger.debug(f"  {'run':<50} {'status':<20} {'final max|e| [rad]':<22} {'peak |τ| [N m]':<20} envelope")
    for r in res.values():
        logger.debug(f"  {r.scenario.name:<50} {r.status:<20} {fmt(final_err(r)):<22} {fmt(peak_tau(r)):<20} "
                     f"{'inside' if r.within_envelope else 'outside'}")
    logger.debug("")
    logger.info(f"  {'claim':<6} {'verdict':<15} reading")
    for c in claims:
        logger.info(f"  {c['id']:<6} {c['verdict']:<15} {c['reading']}")
    elapsed = log.elapsed()
    logger.info(f"files in {out.resolve()}: REPORT.md, report.html, {len(figures.FIGURES)} paper figures, "
                f"{len(figures.EXTRA_FILES) - 2} extras")
    logger.info(f"elapsed {elapsed:.1f} s ({'quick' if quick else 'full'} mode)")
    return dict(results=res, tuned=tuned, claims=claims, elapsed=elapsed, out=out)
