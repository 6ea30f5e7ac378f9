"""Reproduction of the seed paper: ``python -m flexarm.reproduce [--out DIR] [--quick] [--seed N] [--jobs N]``.

Stages (each printed with its elapsed time):

1. model facts — FEM link frequencies vs the analytic frequency equation and the
   paper's neglected-mode figures (344 / 245 rad/s);
2. BB-BC tuning of the adaptive stabiliser gains Kc1, Kc2 for adaptive cases 1 and 2
   (``flexarm.optimize.tune``, seeded);
3. the runs: non-adaptive (literal step, constant-payload twin, quintic reference,
   geometric stiffening), adaptive cases 1/2 untuned and tuned, large exosystem, the
   paper's 800/60 gains in the adaptive loop, the torque reading of the disturbance,
   the most favourable adaptation variant, controller-vs-plant reduction spillover, the
   literal step and adaptive case 1 on the geometrically exact plant (issue 13) and a
   step-amplitude study of the difference between the exact and the `paper` plant;
   Figs. 3-13 as PNG, the GIF and the other figures of the literal step and the tuned
   cases are drawn alongside, while the other runs compute;
4. the other extra figures: payload sweep, basin-of-attraction map, comparisons;
5. ``REPORT.md`` and a self-contained ``report.html`` with the claims table of SPEC 6,
   every number and verdict computed from this invocation's runs (claim 9 is read from
   ``benchmarks/results/bbbc_benchmark.md``, if present);
6. a summary table on stdout.

Everything is deterministic for a given ``--seed``. ``--quick`` uses the same
figures with smaller budgets (tuning, sweeps, animation frames).

The room: :mod:`~flexarm.paper.log` (the logger), :mod:`~flexarm.paper.measures` (what
is measured on a run, the report's number format), :mod:`~flexarm.paper.runs` (budgets
and the reproduction's scenarios), :mod:`~flexarm.paper.claims` (the claims as data: id,
text, measurement, verdict rule), :mod:`~flexarm.paper.figures` (the figure tables),
:mod:`~flexarm.paper.report` (the report writer), :mod:`~flexarm.paper.pipeline` (the
stages, ``run``) and :mod:`~flexarm.paper.cli`, each importing only ones listed before
it. ``python -m flexarm.reproduce`` is the public path. May import every room below it
(scenarios, model, analysis, run, sweep, optimize, viz, errors, progress; ``lint-imports``
checks it); nothing imports it but the command line. This ``__init__`` re-exports
nothing, so that ``flexarm --help`` reads the parser without importing the stages (and
SciPy).
"""
