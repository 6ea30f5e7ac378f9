#!/usr/bin/env bash
# Instruction counts (valgrind callgrind, event Ir) of the flexarm core, to compare a checkout before
# and after a refactor: instruction counts do not move with the load of a shared machine.
#
#   benchmarks/instruction_counts.sh CHECKOUT TARGET_DIR [OUTDIR]
#
# Builds CHECKOUT's flexarm-core (release profile, `cargo --locked`, so the checkout is not
# touched) into TARGET_DIR, then runs under `valgrind --tool=callgrind --dump-instr=no`:
#   - examples/scenario_time.rs, repeat 1, record `deferred`, on adaptive case 1 and on E3
#     (`nonadaptive_smooth()` over 4 s): total Ir of the process and the inclusive Ir of
#     `simulate_closed_loop` (the run without JSON parse and build), with the example's status and stats;
#   - benches/rhs.rs with FLEXARM_BENCH_RHS_ONLY=1: the inclusive Ir per `accel_into` call for each
#     reduction the bench times. The bench calibrates its batches by wall time, so its total and its
#     number of calls are not repeatable; the per-call count is. Callgrind dumps before every `_print`
#     (each reduction's calls fall between two, matched in order to the bench's table rows) and every
#     `Timespec::now`, which puts the bench's first (warm-up) call of each reduction in a segment of its
#     own: it is reported apart (it pays one-off work such as the `full` model's cached band factor),
#     and the per-call count of every later segment must agree (else the range is printed).
# Functions are matched by the end of their demangled name (`accel_into`, not `model::ArmModel::...`)
# so that moved modules do not matter.
#
# OUTDIR (default TARGET_DIR/instruction-counts) holds the scenario JSONs, written once with
# $PYTHON (an interpreter that imports flexarm; default python3) from
# `json.dumps(flexarm.scenarios.<factory>().to_dict())` and reused afterwards, so that every
# checkout runs the same input; callgrind outputs go to OUTDIR/callgrind/<git describe --dirty>/.
# Prints a Markdown table to stdout. Repeatable: simulate_closed_loop and the per-call counts to the
# instruction; the process totals within ~100 Ir (the example prints its wall time). About 4 min with a cold target dir (fat LTO), 15 s warm.
set -euo pipefail

if [[ $# -lt 2 || $# -gt 3 ]]; then
    sed -n '2,27p' "$0" >&2
    exit 2
fi
CHECKOUT=$(cd "$1" && pwd)
TARGET=$(mkdir -p "$2" && cd "$2" && pwd)
OUT=$(mkdir -p "${3:-$TARGET/instruction-counts}" && cd "${3:-$TARGET/instruction-counts}" && pwd)
PYTHON=${PYTHON:-python3}
REV=$(git -C "$CHECKOUT" describe --always --dirty 2>/dev/null || echo unknown)
CG="$OUT/callgrind/$REV"
mkdir -p "$CG"

# Scenario inputs, once.
if [[ ! -f "$OUT/adaptive_case1.json" || ! -f "$OUT/e3.json" ]]; then
    (cd "$OUT" && "$PYTHON" -c '
import json
import flexarm.scenarios as sc
e3 = sc.nonadaptive_smooth()
e3 = e3 if e3.t_end == 4.0 else e3.replace(t_end=4.0)
for name, s in (("adaptive_case1", sc.adaptive_case1()), ("e3", e3)):
    with open(name + ".json", "w") as fh:
        fh.write(json.dumps(s.to_dict()))
')
fi

# Build (one cargo at a time); the executables from cargo's JSON messages.
artifact() {  # $1 = target name; reads cargo's JSON messages on stdin
    "$PYTHON" -c '
import json, sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == sys.argv[1] and m.get("executable"):
        print(m["executable"])' "$1"
}
cd "$CHECKOUT"
export CARGO_TARGET_DIR="$TARGET"
SCEN=$(nice -n 10 cargo build --locked --release -p flexarm-core --example scenario_time --message-format=json | artifact scenario_time)
RHS=$(nice -n 10 cargo bench --locked -p flexarm-core --bench rhs --no-run --message-format=json | artifact rhs)

# The programs run from a scratch copy, with short fixed arguments and an empty environment: the
# stack's layout, and so the alignment cost of libc's memcpy there, is then the same for every
# checkout, target dir and caller (it moved simulate_closed_loop by ~20 Ir otherwise).
STAGE=$(mktemp -d /tmp/flexarm-ic.XXXXXX)
trap 'rm -rf "$STAGE"' EXIT
cp "$SCEN" "$STAGE/scenario_time"
cp "$RHS" "$STAGE/rhs"
cp "$OUT/adaptive_case1.json" "$OUT/e3.json" "$STAGE/"
callgrind() {  # $1 = output file, $2 = environment entry, then valgrind options and the command
    local out=$1 envvar=$2
    shift 2
    (cd "$STAGE" && nice -n 10 env -i PATH=/usr/bin:/bin $envvar \
        valgrind --tool=callgrind --dump-instr=no --callgrind-out-file="$out" "$@" 2>"$out.log")
}
rm -f "$CG"/*.out "$CG"/*.out.*
for case in adaptive_case1 e3; do
    callgrind "$CG/$case.out" "" ./scenario_time "$case.json" 1 deferred >"$CG/$case.stdout"
done
callgrind "$CG/rhs.out" FLEXARM_BENCH_RHS_ONLY=1 --dump-before='*::_print' --dump-before='*Timespec>::now' ./rhs >"$CG/rhs.stdout"

"$PYTHON" - "$CG" "$CHECKOUT" "$REV" <<'PY'
import glob
import re
import sys

cg, checkout, rev = sys.argv[1:]


def parse(path):
    """(total Ir, trigger of the dump, {callee: [calls, inclusive Ir]} over call edges from other functions)."""
    names, total, trigger, edges, fn, callee, pending, ir = {}, 0, "", {}, None, None, None, 0

    def name(spec):
        m = re.match(r"\((\d+)\)(?: (.*))?", spec)
        if not m:
            return spec
        if m.group(2) is not None:
            names[m.group(1)] = m.group(2)
        return names[m.group(1)]

    for line in open(path):
        line = line.rstrip("\n")
        if pending and line[:1] in "0123456789+-*":
            (callee, n), pending = pending, None
            if callee != fn:
                e = edges.setdefault(callee, [0, 0])
                e[0] += n
                e[1] += int(line.split()[1 + ir])
        elif line.startswith("desc: Trigger:"):
            trigger = line.split(":", 2)[2].strip()
        elif line.startswith("events:"):
            ir = line.split()[1:].index("Ir")
        elif line.startswith(("summary:", "totals:")):
            total = int(line.split()[1 + ir])
        elif line.startswith("fn="):
            fn = name(line[3:])
        elif line.startswith("cfn="):
            callee = name(line[4:])
        elif line.startswith("calls="):
            pending = (callee, int(line[6:].split()[0]))
    return total, trigger, edges


def match(edges, suffix):
    """[calls, inclusive Ir] of the functions whose name ends with `suffix`."""
    hits = [v for k, v in edges.items() if k.endswith(suffix)]
    return [sum(v[0] for v in hits), sum(v[1] for v in hits)]


print(f"# Instruction counts (callgrind Ir), {checkout} at {rev}\n")
print("| case | total Ir | simulate_closed_loop incl. Ir | example's output (status, stats) |")
print("|---|---:|---:|---|")
for case in ("adaptive_case1", "e3"):
    total, _, edges = parse(f"{cg}/{case}.out")
    calls, scl = match(edges, "simulate_closed_loop")
    said = open(f"{cg}/{case}.stdout").read().strip()
    said = said[said.find("status"):] if "status" in said else said
    print(f"| {case} deferred | {total:,} | {f'{scl:,}' if calls else 'not found'} | {said} |")

# The bench's dumps in order: a `_print` trigger closes a table row's group, a `Timespec::now`
# trigger a segment (the warm-up call, a calibration call, a batch).
rows = [m.groups() for m in re.finditer(r"^\| ([^|\s]+) \| (\d+) \|", open(f"{cg}/rhs.stdout").read(), re.M)]
groups, seg = [], []
for p in sorted(glob.glob(f"{cg}/rhs.out.*[0-9]"), key=lambda p: int(p.rsplit(".", 1)[1])) + [f"{cg}/rhs.out"]:
    _, trigger, edges = parse(p)
    calls = match(edges, "accel_into")
    if calls[0]:
        seg.append(calls)
    if trigger.endswith("_print") or p.endswith("rhs.out"):
        if seg:
            groups.append(seg)
        seg = []
print("\n| RHS bench: reduction | ndof | accel_into calls (timed, vary) | Ir per call (inclusive, after the 1st) | 1st call |")
print("|---|---:|---:|---:|---:|")
if len(groups) != len(rows):
    print(f"WARNING: {len(groups)} groups of accel_into calls, the bench printed {len(rows)} rows", file=sys.stderr)
for (red, ndof), g in zip(rows, groups, strict=False):
    n = sum(c for c, _ in g)
    if len(g) < 2 or g[0][0] != 1:
        mean = sum(i for _, i in g) / n
        print(f"| {red} | {ndof} | {n:,} | {mean:,.2f} (mean over all calls, the first not separated) | |")
        continue
    per = {i / c for c, i in g[1:]}
    whole = len(per) == 1 and all(i % c == 0 for c, i in g[1:])
    steady = f"{int(per.pop()):,}" if whole else f"{min(per):,.2f} … {max(per):,.2f} (varies)"
    print(f"| {red} | {ndof} | {n:,} | {steady} | {g[0][1]:,} |")
PY
