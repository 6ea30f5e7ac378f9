#!/usr/bin/env python3
"""BB-BC versus other black-box optimisers on standard test functions.

Checks (rather than assumes) the seed paper's claim, taken from its ref. [19]
(Erol & Eksin 2006), that Big Bang - Big Crunch beats a classical genetic algorithm.

Protocol
--------
* Functions (all with f* = 0): sphere, Rosenbrock, step, ellipsoid, Rastrigin,
  Ackley, Griewank on their usual boxes; d = 2, 10, 30.
* Each function twice: with the optimum where it usually is (the box centre, except
  Rosenbrock at (1, ..., 1)), and "shifted": the optimum moved to a fixed point
  30-90 % of the half-width away from the centre in every coordinate (same point for
  every method and seed). Centre-of-mass methods are suspected of a bias toward the
  box centre; the shifted variant exposes it.
* Equal budgets: every method gets exactly BUDGET_PER_DIM * d evaluations; a counting
  wrapper records the best value among the first `budget` evaluations only, so a
  method that overshoots its generation count gains nothing.
* Methods: BB-BC (flexarm, centre-of-mass and best-point crunch), a real-coded GA
  (DEAP: tournament selection, SBX crossover, polynomial mutation, elitism 1), a
  classical GA (PyGAD: steady-state selection, single-point crossover, uniform
  replacement mutation, elitism 1), SciPy differential evolution (best1bin,
  polish off), CMA-ES (`cma`, with IPOP restarts until the budget is used), and
  uniform random search.
* Reported per (function, d, shifted, method): median final error f - f* over the
  seeds, and the success rate, success meaning f - f* <= SUCCESS.

Optional dependencies: scipy, cma, deap, pygad (each method is skipped if its package
is missing). Run:  python benchmarks/bbbc_benchmark.py  [--quick] [--jobs N]
Writes benchmarks/results/bbbc_benchmark.md (machine description, table) and prints it.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
import warnings
from collections import defaultdict
from multiprocessing import Pool
from pathlib import Path

import numpy as np

BUDGET_PER_DIM = 1000
SUCCESS = 1e-3
SEEDS = (0, 1, 2, 3, 4)
DIMS = (2, 10, 30)
BBBC_POP = 50


# --------------------------------------------------------------------------- functions
# Each takes z = x - shift (optimum of the unshifted function at z = z_opt) with the
# coordinates on the last axis, so one definition serves single points and batches.
def sphere(z):
    return np.sum(z * z, axis=-1)


def rosenbrock(z):
    a, b = z[..., :-1], z[..., 1:]
    return np.sum(100.0 * (b - a * a) ** 2 + (1.0 - a) ** 2, axis=-1)


def step(z):
    return np.sum(np.floor(z + 0.5) ** 2, axis=-1)


def ellipsoid(z):
    i = np.arange(1, z.shape[-1] + 1)
    return np.sum(i * z * z, axis=-1)


def rastrigin(z):
    return 10.0 * z.shape[-1] + np.sum(z * z - 10.0 * np.cos(2.0 * np.pi * z), axis=-1)


def ackley(z):
    d = z.shape[-1]
    r = np.sqrt(np.sum(z * z, axis=-1) / d)
    c = np.sum(np.cos(2.0 * np.pi * z), axis=-1) / d
    return -20.0 * np.exp(-0.2 * r) - np.exp(c) + 20.0 + np.e


def griewank(z):
    i = np.sqrt(np.arange(1, z.shape[-1] + 1))
    return 1.0 + np.sum(z * z, axis=-1) / 4000.0 - np.prod(np.cos(z / i), axis=-1)


# name: (function, half-width of the box [-h, h]^d, location of the optimum in z)
FUNCTIONS = {
    "sphere": (sphere, 5.12, 0.0),
    "rosenbrock": (rosenbrock, 2.048, 1.0),
    "step": (step, 5.12, 0.0),
    "ellipsoid": (ellipsoid, 5.12, 0.0),
    "rastrigin": (rastrigin, 5.12, 0.0),
    "ackley": (ackley, 32.768, 0.0),
    "griewank": (griewank, 600.0, 0.0),
}


def optimum(name, d, shifted):
    """Location of the optimum in x."""
    _, h, zopt = FUNCTIONS[name]
    if not shifted:
        return np.full(d, zopt)
    rng = np.random.default_rng(12345 + d)
    mag = rng.uniform(0.3, 0.9, d) * h
    sgn = rng.choice([-1.0, 1.0], d)
    return sgn * mag


class Counted:
    """Counts evaluations and keeps the best value among the first `budget` ones."""

    def __init__(self, name, d, shifted, budget):
        f, self.h, zopt = FUNCTIONS[name]
        self.f = f
        self.shift = optimum(name, d, shifted) - zopt  # x = z + shift
        self.budget = budget
        self.n = 0
        self.best = np.inf

    def __call__(self, x):
        v = float(self.f(np.asarray(x, dtype=float) - self.shift))
        self.n += 1
        if self.n <= self.budget and v < self.best:
            self.best = v
        return v

    def batch(self, xs):
        """Rows of xs, in order (for vectorised methods)."""
        vals = self.f(np.asarray(xs, dtype=float) - self.shift)
        k = max(0, min(len(vals), self.budget - self.n))
        if k:
            self.best = min(self.best, float(np.min(vals[:k])))
        self.n += len(vals)
        return vals

    @property
    def exhausted(self):
        return self.n >= self.budget


# --------------------------------------------------------------------------- methods
def run_bbbc(fc, d, seed, crunch):
    from flexarm.optimize import minimize

    minimize(fc, bounds=[(-fc.h, fc.h)] * d, population=BBBC_POP, iterations=10**9,
             max_evaluations=fc.budget, crunch=crunch, seed=seed, progress=False)


def run_bbbc_com(fc, d, seed):
    run_bbbc(fc, d, seed, "centre")


def run_bbbc_best(fc, d, seed):
    run_bbbc(fc, d, seed, "best")


def run_random(fc, d, seed):
    rng = np.random.default_rng(seed)
    while not fc.exhausted:
        n = min(10_000, fc.budget - fc.n)
        fc.batch(rng.uniform(-fc.h, fc.h, (n, d)))


def run_de(fc, d, seed):
    from scipy.optimize import differential_evolution

    popsize = 15  # scipy's default multiplier: population = 15 * d
    npop = popsize * d
    maxiter = max(1, fc.budget // npop - 1)  # (maxiter + 1) * npop evaluations
    differential_evolution(fc, [(-fc.h, fc.h)] * d, popsize=popsize, maxiter=maxiter,
                           tol=0.0, atol=0.0, polish=False, seed=seed)


def run_cma(fc, d, seed):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # cma warns when matplotlib is missing
        import cma

    rng = np.random.default_rng(seed)
    popsize = None
    restart = 0
    while not fc.exhausted:
        x0 = rng.uniform(-fc.h, fc.h, d)
        opts = {"bounds": [-fc.h, fc.h], "maxfevals": fc.budget - fc.n, "seed": 1000 * seed + restart + 1,
                "verbose": -9, "verb_log": 0, "verb_disp": 0}
        if popsize is not None:
            opts["popsize"] = popsize
        es = cma.CMAEvolutionStrategy(x0, 0.3 * fc.h, opts)
        while not es.stop() and not fc.exhausted:
            xs = es.ask()
            es.tell(xs, [fc(x) for x in xs])
        # IPOP restart: double the population, at most 2^9 times the default and
        # never beyond half the remaining budget (plateaus like `step` stop CMA-ES at
        # once and would otherwise blow the population up).
        default = 4 + int(3 * np.log(d))
        popsize = int(min(2 * es.popsize, 512 * default, max(default, (fc.budget - fc.n) // 2)))
        restart += 1


def run_ga_deap(fc, d, seed):
    import random

    from deap import tools

    rnd = random.Random(seed)
    random.seed(seed)  # DEAP's operators use the module-level generator
    lo, hi = -fc.h, fc.h
    npop, cxpb = 100, 0.9
    pop = [[rnd.uniform(lo, hi) for _ in range(d)] for _ in range(npop)]
    fit = [fc(p) for p in pop]

    class Ind(list):
        pass

    def tournament(k):
        out = []
        for _ in range(k):
            c = rnd.sample(range(npop), 3)
            out.append(min(c, key=lambda i: fit[i]))
        return out

    while not fc.exhausted:
        elite = int(np.argmin(fit))
        parents = tournament(npop - 1)
        kids = [Ind(pop[i]) for i in parents]
        for i in range(1, len(kids), 2):
            if rnd.random() < cxpb:
                tools.cxSimulatedBinaryBounded(kids[i - 1], kids[i], eta=15.0, low=lo, up=hi)
        for k in kids:
            tools.mutPolynomialBounded(k, eta=20.0, low=lo, up=hi, indpb=1.0 / d)
        newfit = [fc(k) for k in kids]
        pop = [pop[elite]] + [list(k) for k in kids]
        fit = [fit[elite]] + newfit


def run_ga_pygad(fc, d, seed):
    import pygad

    npop = 50
    gens = fc.budget  # upper bound; on_generation stops once the budget is used

    def fitness(ga, sol, idx):
        return -fc(sol)

    def on_gen(ga):
        return "stop" if fc.exhausted else None

    ga = pygad.GA(num_generations=gens, num_parents_mating=npop // 2, fitness_func=fitness,
                  sol_per_pop=npop, num_genes=d, gene_space=[{"low": -fc.h, "high": fc.h}] * d,
                  parent_selection_type="sss", crossover_type="single_point",
                  mutation_type="random", mutation_by_replacement=True, mutation_percent_genes=10,
                  keep_elitism=1, random_seed=seed, on_generation=on_gen, suppress_warnings=True)
    ga.run()


METHODS = {
    "BB-BC (centre)": (run_bbbc_com, "flexarm"),
    "BB-BC (best)": (run_bbbc_best, "flexarm"),
    "GA (DEAP, SBX)": (run_ga_deap, "deap"),
    "GA (PyGAD, classic)": (run_ga_pygad, "pygad"),
    "DE (SciPy)": (run_de, "scipy"),
    "CMA-ES (cma, IPOP)": (run_cma, "cma"),
    "random search": (run_random, "numpy"),
}


def available(pkg):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            __import__(pkg)
        return True
    except ImportError:
        return False


def task(args):
    name, d, shifted, method, seed, per_dim = args
    fc = Counted(name, d, shifted, per_dim * d)
    t0 = time.perf_counter()
    METHODS[method][0](fc, d, seed)
    return (name, d, shifted, method, seed, fc.best, min(fc.n, fc.budget), time.perf_counter() - t0)


def machine():
    def sh(cmd):
        try:
            return subprocess.run(cmd, shell=True, capture_output=True, text=True, timeout=10).stdout.strip()
        except Exception as e:  # noqa: BLE001
            return f"({e})"

    vers = []
    for pkg in ("numpy", "scipy", "cma", "deap", "pygad"):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m = __import__(pkg)
            vers.append(f"{pkg} {getattr(m, '__version__', '?')}")
        except ImportError:
            vers.append(f"{pkg} missing")
    return (f"`lscpu | head`:\n\n```\n{sh('lscpu | head')}\n```\n\nnproc: {sh('nproc')}; "
            f"Python {platform.python_version()}; " + ", ".join(vers))


def fmt(v):
    return "0" if v == 0 else f"{v:.1e}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="d = 2, 10 only, 3 seeds (smoke run)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bbbc_benchmark.md"))
    ap.add_argument("--summary-only", action="store_true",
                    help=f"only rewrite the packaged summary ({PACKAGED}) from the existing --out file")
    args = ap.parse_args()
    if args.summary_only:
        write_summary(Path(args.out))
        return 0

    dims = (2, 10) if args.quick else DIMS
    seeds = SEEDS[:3] if args.quick else SEEDS
    methods = [m for m, (_, pkg) in METHODS.items() if available(pkg)]
    missing = [m for m in METHODS if m not in methods]
    tasks = [(f, d, s, m, seed, BUDGET_PER_DIM)
             for d in sorted(dims, reverse=True) for f in FUNCTIONS for s in (False, True)
             for m in methods for seed in seeds]
    t0 = time.time()
    rows = []
    with Pool(args.jobs) as pool:
        for i, r in enumerate(pool.imap_unordered(task, tasks), 1):
            rows.append(r)
            if i % 50 == 0 or i == len(tasks):
                print(f"[{i}/{len(tasks)}] {time.time() - t0:.0f} s", file=sys.stderr, flush=True)
    wall = time.time() - t0

    res = defaultdict(list)
    secs = defaultdict(float)
    for name, d, shifted, method, _seed, best, nfev, dt in rows:
        assert nfev == BUDGET_PER_DIM * d or method.startswith("CMA") or method.startswith("DE"), (method, nfev)
        res[(name, d, shifted, method)].append(best)
        secs[method] += dt

    out = []
    out.append("# BB-BC benchmark\n")
    out.append("<!-- FINDINGS -->\n")
    out.append(f"Budget {BUDGET_PER_DIM}·d evaluations per run (exact, best of the first "
               f"{BUDGET_PER_DIM}·d counted), seeds {list(seeds)}, success = f − f* ≤ {SUCCESS:g}. "
               f"BB-BC: population {BBBC_POP}, α = 1, elitism on. "
               f"Cells: median final error f − f* over seeds / success rate. "
               f"'shifted': optimum moved 30–90 % of the half-width off the centre per coordinate.\n")
    if missing:
        out.append(f"Skipped (package missing): {', '.join(missing)}\n")
    out.append(f"Wall time {wall:.0f} s with {args.jobs} processes; CPU seconds per method: "
               + ", ".join(f"{m} {secs[m]:.0f}" for m in methods) + "\n")
    out.append("## Machine\n\n" + machine() + "\n")

    # Summary: per method, over all problems.
    out.append("## Summary over all problems\n")
    out.append("Per method: success rate over all runs; number of problems (function × d × shift) "
               "where its median error is the best of all methods (ties counted for each); "
               "median over problems of its rank (1 = best median error).\n")
    out.append("| method | success (all runs) | success unshifted | success shifted | best median on | median rank |")
    out.append("|---|---|---|---|---|---|")
    problems = sorted({k[:3] for k in res})
    ranks = defaultdict(list)
    wins = defaultdict(int)
    for p in problems:
        meds = {m: float(np.median(res[p + (m,)])) for m in methods}
        order = sorted(meds.values())
        for m in methods:
            ranks[m].append(1 + order.index(meds[m]))
            if meds[m] == order[0]:
                wins[m] += 1
    for m in methods:
        allv = [v for k, vs in res.items() if k[3] == m for v in vs]
        uns = [v for k, vs in res.items() if k[3] == m and not k[2] for v in vs]
        shf = [v for k, vs in res.items() if k[3] == m and k[2] for v in vs]
        sr = lambda vs: f"{np.mean(np.array(vs) <= SUCCESS) * 100:.0f} %"  # noqa: E731
        out.append(f"| {m} | {sr(allv)} | {sr(uns)} | {sr(shf)} | {wins[m]} / {len(problems)} | "
                   f"{np.median(ranks[m]):.1f} |")
    out.append("")

    # BB-BC vs each GA head to head.
    out.append("## Head to head: BB-BC (centre) against the GAs and the others\n")
    out.append("Problems where the BB-BC (centre) median error is lower / equal / higher than the other method's.\n")
    out.append("| other method | BB-BC better | equal | BB-BC worse | of the worse: shifted |")
    out.append("|---|---|---|---|---|")
    ref = "BB-BC (centre)"
    if ref in methods:
        for m in methods:
            if m == ref:
                continue
            b = e = w = ws = 0
            for p in problems:
                a, o = np.median(res[p + (ref,)]), np.median(res[p + (m,)])
                if a < o:
                    b += 1
                elif a == o:
                    e += 1
                else:
                    w += 1
                    ws += p[2]
            out.append(f"| {m} | {b} | {e} | {w} | {ws} |")
    out.append("")

    for d in sorted(dims):
        out.append(f"## d = {d}\n")
        out.append("| function | shifted | " + " | ".join(methods) + " |")
        out.append("|---|---|" + "---|" * len(methods))
        for name in FUNCTIONS:
            for s in (False, True):
                cells = []
                meds = {m: float(np.median(res[(name, d, s, m)])) for m in methods}
                bestmed = min(meds.values())
                for m in methods:
                    v = np.array(res[(name, d, s, m)])
                    c = f"{fmt(meds[m])} / {np.mean(v <= SUCCESS) * 100:.0f}%"
                    cells.append(f"**{c}**" if meds[m] == bestmed else c)
                out.append(f"| {name} | {'yes' if s else 'no'} | " + " | ".join(cells) + " |")
        out.append("")
    text = "\n".join(out)

    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    old = path.read_text() if path.exists() else ""
    # Keep a hand-written findings section from an earlier run (between the markers).
    if "<!-- FINDINGS -->" in old and "<!-- /FINDINGS -->" in old:
        found = old[old.index("<!-- FINDINGS -->"): old.index("<!-- /FINDINGS -->") + len("<!-- /FINDINGS -->")]
        text = text.replace("<!-- FINDINGS -->", found, 1)
    path.write_text(text + "\n")
    print(text)
    write_summary(path)


#: Package data read by ``python -m flexarm.reproduce`` for claim 9 outside a checkout.
PACKAGED = Path(__file__).resolve().parents[1] / "python" / "flexarm" / "data" / "bbbc_benchmark.json"


def write_summary(md: Path) -> None:
    """The head-to-head counts of ``md`` as the packaged JSON summary."""
    import json

    from flexarm.reproduce import head_to_head

    rows = head_to_head(md.read_text(encoding="utf-8"))
    PACKAGED.parent.mkdir(parents=True, exist_ok=True)
    PACKAGED.write_text(json.dumps({"source": f"benchmarks/results/{md.name}", "head_to_head": rows}, indent=1) + "\n")
    print(f"summary written to {PACKAGED}")


if __name__ == "__main__":
    sys.exit(main())
