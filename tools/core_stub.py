#!/usr/bin/env python3
"""Checks ``python/flexarm/_core.pyi`` against the compiled ``flexarm._core``.

Every public name of the module must be in the stub and vice versa; functions and
methods must have the same parameters (names, order, which have defaults); classes the
same public methods and properties. ``tests/test_core_stub.py`` runs this check.

    python tools/core_stub.py            # check; lists every difference, exit 1 if any
    python tools/core_stub.py --append   # append typed-as-Any stubs for the names the
                                         # stub lacks (then give them real types by hand)

Run it after adding a ``#[pyfunction]``/``#[pyclass]`` to the bindings and rebuilding
(``maturin develop --release``).
"""

from __future__ import annotations

import argparse
import ast
import inspect
import sys
from pathlib import Path

STUB = Path(__file__).resolve().parents[1] / "python" / "flexarm" / "_core.pyi"


def _params(obj) -> list:
    """(name, has_default, kind) of a builtin's text signature, self/cls dropped."""
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return None
    return [(p.name, p.default is not inspect.Parameter.empty, p.kind.name) for p in sig.parameters.values()
            if p.name not in ("self", "cls", "$self", "$type")]


def module_api(mod) -> dict:
    """name → ("function", params) | ("class", ctor params, {member: ("method", params) | ("property", None)})."""
    api = {}
    for name in dir(mod):
        if name.startswith("_"):
            continue
        obj = getattr(mod, name)
        if inspect.isclass(obj):
            members = {}
            for m, a in vars(obj).items():
                if m.startswith("_"):
                    continue
                members[m] = ("property", None) if inspect.isdatadescriptor(a) else ("method", _params(a))
            api[name] = ("class", _params(obj), members)
        elif callable(obj):
            api[name] = ("function", _params(obj))
        else:
            api[name] = ("constant", None)
    return api


def _ast_params(fn: ast.FunctionDef) -> list:
    a = fn.args
    out = []
    pos = a.posonlyargs + a.args
    n_def = len(a.defaults)
    for i, p in enumerate(pos):
        out.append((p.arg, i >= len(pos) - n_def, "POSITIONAL_OR_KEYWORD"))
    if a.vararg:
        out.append((a.vararg.arg, False, "VAR_POSITIONAL"))
    for p, d in zip(a.kwonlyargs, a.kw_defaults):
        out.append((p.arg, d is not None, "KEYWORD_ONLY"))
    if a.kwarg:
        out.append((a.kwarg.arg, False, "VAR_KEYWORD"))
    return [p for p in out if p[0] not in ("self", "cls")]


def stub_api(path: Path = STUB) -> dict:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    api = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and not node.name.startswith("_"):
            api[node.name] = ("function", _ast_params(node))
        elif isinstance(node, ast.ClassDef):
            ctor, members = None, {}
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    deco = {ast.unparse(d) for d in item.decorator_list}
                    if item.name == "__init__":
                        ctor = _ast_params(item)
                    elif not item.name.startswith("_"):
                        members[item.name] = ("property", None) if "property" in deco else ("method", _ast_params(item))
                elif isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                    members[item.target.id] = ("property", None)
            api[node.name] = ("class", ctor if ctor is not None else [], members)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and not node.target.id.startswith("_"):
            api[node.target.id] = ("constant", None)
    return api


def _norm(params):
    # pyo3's text signatures mark nothing keyword-only; compare names, order, defaults.
    return None if params is None else [(n, d) for n, d, k in params if k not in ("VAR_POSITIONAL",)]


def differences(mod_api: dict, stub: dict) -> list:
    out = []
    for name in sorted(set(mod_api) - set(stub)):
        out.append(f"{name}: in flexarm._core, missing from the stub")
    for name in sorted(set(stub) - set(mod_api)):
        out.append(f"{name}: in the stub, not in flexarm._core")
    for name in sorted(set(mod_api) & set(stub)):
        a, b = mod_api[name], stub[name]
        if a[0] != b[0]:
            out.append(f"{name}: a {a[0]} in the module, a {b[0]} in the stub")
            continue
        if a[0] == "function" and _norm(a[1]) != _norm(b[1]):
            out.append(f"{name}: parameters {_norm(a[1])} in the module, {_norm(b[1])} in the stub")
        if a[0] == "class":
            if a[1] is not None and _norm(a[1]) != _norm(b[1]):
                out.append(f"{name}(): parameters {_norm(a[1])} in the module, {_norm(b[1])} in the stub")
            for m in sorted(set(a[2]) | set(b[2])):
                if m not in b[2]:
                    out.append(f"{name}.{m}: in flexarm._core, missing from the stub")
                elif m not in a[2]:
                    out.append(f"{name}.{m}: in the stub, not in flexarm._core")
                elif a[2][m][0] != b[2][m][0]:
                    out.append(f"{name}.{m}: a {a[2][m][0]} in the module, a {b[2][m][0]} in the stub")
                elif a[2][m][0] == "method" and a[2][m][1] is not None and _norm(a[2][m][1]) != _norm(b[2][m][1]):
                    out.append(f"{name}.{m}: parameters {_norm(a[2][m][1])} in the module, "
                               f"{_norm(b[2][m][1])} in the stub")
    return out


def _skeleton(name: str, entry) -> str:
    def sig(params, self_=False):
        ps = (["self"] if self_ else []) + [("**" if k == "VAR_KEYWORD" else "") + n + (": Any = ..." if d else ": Any")
                                            for n, d, k in (params or [])]
        return ", ".join(ps)

    if entry[0] == "function":
        return f"def {name}({sig(entry[1])}) -> Any: ...\n"
    if entry[0] == "constant":
        return f"{name}: Any\n"
    lines = [f"class {name}:", f"    def __init__({sig(entry[1], True)}) -> None: ..."]
    for m, (kind, params) in sorted(entry[2].items()):
        if kind == "property":
            lines += ["    @property", f"    def {m}(self) -> Any: ..."]
        else:
            lines.append(f"    def {m}({sig(params, True)}) -> Any: ...")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--append", action="store_true", help="append skeletons for names missing from the stub")
    args = ap.parse_args(argv)
    import flexarm._core as core

    mod, stub = module_api(core), stub_api()
    if args.append:
        missing = sorted(set(mod) - set(stub))
        if missing:
            with STUB.open("a", encoding="utf-8") as f:
                for name in missing:
                    f.write("\n\n" + _skeleton(name, mod[name]))
            print(f"appended {', '.join(missing)} to {STUB}")
        stub = stub_api()
    diff = differences(mod, stub)
    for d in diff:
        print(d)
    if not diff:
        print(f"{STUB.name} matches flexarm._core ({len(mod)} names)")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
