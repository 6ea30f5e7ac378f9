"""Bit-for-bit fingerprint of flexarm trajectories, to prove that a refactor changes no result.

It runs a fixed set of closed-loop and open-loop cases through flexarm's PUBLIC Python API only
(``flexarm.simulate``, ``flexarm.simulate_open_loop``, ``flexarm.scenarios``, ``ArmModel``,
``ExactArmModel``), so the same file runs unchanged against the package before and after a refactor,
and records every numpy array a result exposes (found with ``dir()``, lazily computed fields such as
``tip``, ``energy``, ``tau`` and ``adapted_frequency`` included, and the arrays of ``validity`` and
``signals``), plus status, ``stats`` and the other plain metadata (t_fail, message, coordinate names,
reduction, controller, stability, the scenario dict). ``wall_time`` is a measurement and is left out.

Cases: closed loop ``e3`` (``nonadaptive_smooth`` over 4 s), ``adaptive_case1``, ``adaptive_case2``,
``sim_case1``, ``sim_case2``, ``pd_cb33`` (the joint PD on the ``cb(3,3)`` plant, E3 otherwise: payload
schedule, uncompensated Coulomb friction, so ``auto`` switches to radau5); open loop E1 (τ1 = 0.3 sin 2πt,
τ2 = 0.1 sin 3πt [N m], 2 s, 2001 samples, from rest, the defaults of ``simulate_open_loop``) with
p = ``ArmParams(coulomb_friction=0, payload_mass=0.2)`` on ``ArmModel(p, "paper")``, ``ArmModel(p, "cb(3,3)")``
and ``ExactArmModel(p)`` (that one over 0.2 s, 201 samples: it costs ~20 s).

Run it from a directory outside the checkouts, so that the installed package is the one imported::

    cd /tmp && python /path/to/tools/trajectory_fingerprint.py record OUTDIR    # OUTDIR/<case>.npz, fingerprint.json
    cd /tmp && python /path/to/tools/trajectory_fingerprint.py compare OUTDIR   # exit 1 on any difference

``compare`` runs every case again and prints, per case and array, ``identical`` or max |Δ| and max
|Δ|/|ref|, then the differing metadata; it exits 1 if an array or a metadata entry differs or is
missing (an array or entry the record does not have is reported as ``new`` and does not fail).
The whole run takes about a minute.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np

import flexarm as fa
from flexarm import scenarios as sc


def _e3() -> sc.Scenario:
    s = sc.nonadaptive_smooth()
    return s if s.t_end == 4.0 else s.replace(t_end=4.0)


def _pd_cb33() -> sc.Scenario:
    return _e3().with_values({"name": "pd-cb33", "controller.kind": "pd", "plant.reduction": "cb(3,3)"})


def _e1(model, t_end: float = 2.0, n: int = 2001):
    t = np.linspace(0.0, t_end, n)
    tau = np.column_stack([0.3 * np.sin(2 * np.pi * t), 0.1 * np.sin(3 * np.pi * t)])
    return fa.simulate_open_loop(model, t, tau)


P = fa.ArmParams(coulomb_friction=0.0, payload_mass=0.2)

CASES = {
    "e3": lambda: fa.simulate(_e3()),
    "adaptive_case1": lambda: fa.simulate(sc.adaptive_case1()),
    "adaptive_case2": lambda: fa.simulate(sc.adaptive_case2()),
    "sim_case1": lambda: fa.simulate(sc.sim_case1()),
    "sim_case2": lambda: fa.simulate(sc.sim_case2()),
    "pd_cb33": lambda: fa.simulate(_pd_cb33()),
    "e1_paper": lambda: _e1(fa.ArmModel(P, reduction="paper")),
    "e1_cb33": lambda: _e1(fa.ArmModel(P, reduction="cb(3,3)")),
    "e1_exact": lambda: _e1(fa.ExactArmModel(P), t_end=0.2, n=201),
}


def _plain(v):
    """JSON-able copy of a metadata value (numpy scalars to python, tuples to lists)."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in sorted(v.items())}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, float) and v != v:
        return "nan"
    return v


def capture(r) -> tuple[dict, dict]:
    """(arrays, meta) of a result: every public ndarray attribute, the ndarrays inside its dicts
    (``validity.peak_slope``, ``signals.<name>``), and every other plain attribute as metadata."""
    arrays, meta = {}, {}
    for name in sorted(n for n in dir(r) if not n.startswith("_")):
        if name == "wall_time":
            continue
        v = getattr(r, name)
        if callable(v):
            continue
        if isinstance(v, np.ndarray):
            arrays[name] = v
        elif isinstance(v, dict):
            for k in sorted(v):
                if isinstance(v[k], np.ndarray):
                    arrays[f"{name}.{k}"] = v[k]
            meta[name] = _plain({k: x for k, x in v.items() if not isinstance(x, np.ndarray)})
        elif hasattr(v, "to_dict"):  # the scenario
            meta[name] = _plain(v.to_dict())
        elif v is None or isinstance(v, (bool, int, float, str, tuple, list, np.generic)):
            meta[name] = _plain(v)
    return arrays, meta


def digest(a: np.ndarray) -> dict:
    return {"sha256": hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest(),
            "shape": list(a.shape), "dtype": str(a.dtype)}


def run_all() -> dict:
    out = {}
    for case, fn in CASES.items():
        t0 = time.perf_counter()
        arrays, meta = capture(fn())
        print(f"{case}: status {meta.get('status')!r}, {len(arrays)} arrays, {time.perf_counter() - t0:.2f} s",
              file=sys.stderr)
        out[case] = (arrays, meta)
    return out


def record(outdir: Path) -> int:
    outdir.mkdir(parents=True, exist_ok=True)
    fp = {"flexarm_version": fa.__version__, "numpy": np.__version__, "cases": {}}
    for case, (arrays, meta) in run_all().items():
        np.savez_compressed(outdir / f"{case}.npz", **arrays)
        fp["cases"][case] = {"arrays": {k: digest(a) for k, a in arrays.items()}, "meta": meta}
    (outdir / "fingerprint.json").write_text(json.dumps(fp, indent=1, sort_keys=True) + "\n")
    print(f"recorded {len(fp['cases'])} cases in {outdir}")
    return 0


def _delta(ref: np.ndarray, new: np.ndarray) -> str:
    if ref.dtype.kind not in "fiub" or new.dtype.kind not in "fiub":
        return "differs (not numeric)"
    a, b = ref.astype(np.float64), new.astype(np.float64)
    nan = np.isnan(a) != np.isnan(b)
    d = np.abs(a - b)
    d[np.isnan(a) & np.isnan(b)] = 0.0
    rel = d / np.maximum(np.abs(a), np.finfo(float).tiny)
    text = (f"max |Δ| {np.nanmax(d, initial=0.0):.3e}, max rel {np.nanmax(rel, initial=0.0):.3e}, "
            f"{int(np.count_nonzero(d))} of {d.size} elements differ")
    return text + (f", NaN pattern differs at {nan.sum()}" if nan.any() else "")


def compare(outdir: Path) -> int:
    fp = json.loads((outdir / "fingerprint.json").read_text())["cases"]
    bad = 0
    new_runs = run_all()
    for case in sorted(set(fp) | set(new_runs)):
        if case not in new_runs or case not in fp:
            print(f"[{case}] {'missing in this run' if case not in new_runs else 'new (not recorded)'}")
            bad += case not in new_runs
            continue
        arrays, meta = new_runs[case]
        ref = fp[case]
        print(f"[{case}] status {meta.get('status')!r}")
        npz = outdir / f"{case}.npz"
        with np.load(npz) if npz.exists() else contextlib.nullcontext({}) as z:
            for name in sorted(set(ref["arrays"]) | set(arrays)):
                if name not in arrays:
                    print(f"  {name:24s} MISSING in this run")
                    bad += 1
                    continue
                if name not in ref["arrays"]:
                    print(f"  {name:24s} new (not recorded)")
                    continue
                r, d = ref["arrays"][name], digest(arrays[name])
                if r == d:
                    print(f"  {name:24s} identical {tuple(d['shape'])}")
                    continue
                bad += 1
                if r["shape"] != d["shape"] or r["dtype"] != d["dtype"]:
                    print(f"  {name:24s} DIFFERS: {r['dtype']}{tuple(r['shape'])} recorded, {d['dtype']}{tuple(d['shape'])} now")
                elif name in z:
                    print(f"  {name:24s} DIFFERS: {_delta(z[name], arrays[name])}")
                else:
                    print(f"  {name:24s} DIFFERS (sha256; no .npz to measure Δ)")
        for key in sorted(set(ref["meta"]) | set(meta)):
            a, b = ref["meta"].get(key, "<missing>"), json.loads(json.dumps(meta.get(key, "<missing>")))
            if a == b:
                continue
            if isinstance(a, dict) and isinstance(b, dict):
                diff = {k: (a.get(k, "<missing>"), b.get(k, "<missing>"))
                        for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)}
                print(f"  meta {key} DIFFERS (recorded, now): {diff}")
                bad += any(k in a for k in diff)
                continue
            print(f"  meta {key} DIFFERS: recorded {a!r}, now {b!r}")
            bad += key in ref["meta"]
    print("IDENTICAL: every array and metadata entry matches" if not bad else f"DIFFERENT: {bad} mismatches")
    return 1 if bad else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mode", choices=("record", "compare"))
    ap.add_argument("outdir", type=Path)
    args = ap.parse_args()
    print(f"flexarm {fa.__version__} from {Path(fa.__file__).parent}", file=sys.stderr)
    return record(args.outdir) if args.mode == "record" else compare(args.outdir)


if __name__ == "__main__":
    sys.exit(main())
