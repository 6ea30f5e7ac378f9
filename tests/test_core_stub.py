"""python/flexarm/_core.pyi matches the compiled flexarm._core (tools/core_stub.py)."""

import importlib.util
import pathlib

import flexarm
from flexarm import _core

ROOT = pathlib.Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("core_stub", ROOT / "tools" / "core_stub.py")
core_stub = importlib.util.module_from_spec(spec)
spec.loader.exec_module(core_stub)


def test_stub_matches_the_compiled_module():
    diff = core_stub.differences(core_stub.module_api(_core), core_stub.stub_api())
    assert diff == [], "run `python tools/core_stub.py` and update python/flexarm/_core.pyi:\n" + "\n".join(diff)


def test_the_check_catches_a_missing_parameter_and_a_missing_name(tmp_path):
    text = core_stub.STUB.read_text(encoding="utf-8")
    bad = tmp_path / "_core.pyi"
    bad.write_text(text.replace("count: int = 3) -> _Array", "count: int) -> _Array")
                   .replace("    def tell(self, costs: Sequence[float])", "    def tell(self)"), encoding="utf-8")
    diff = core_stub.differences(core_stub.module_api(_core), core_stub.stub_api(bad))
    assert any(d.startswith("link_frequencies: parameters") for d in diff), diff
    assert any(d.startswith("BbbcState.tell: parameters") for d in diff), diff
    bad.write_text(text.replace("def tune_cost(", "def _tune_cost("), encoding="utf-8")
    assert core_stub.differences(core_stub.module_api(_core), core_stub.stub_api(bad)) == [
        "tune_cost: in flexarm._core, missing from the stub"]


def test_the_package_is_typed():
    pkg = pathlib.Path(flexarm.__file__).parent
    assert (pkg / "py.typed").is_file() and (pkg / "_core.pyi").is_file()


def test_the_cited_spec_is_shipped():
    import importlib.resources
    import re

    spec = (importlib.resources.files("flexarm") / "docs" / "SPEC.md").read_text(encoding="utf-8")
    sections = set(re.findall(r"^#+ (\d+(?:\.\d+)?)\b", spec, re.M))
    # Every "SPEC x.y" a docstring of the package cites is a section of the shipped file.
    cited = set()
    for py in pathlib.Path(flexarm.__file__).parent.glob("*.py"):
        cited |= set(re.findall(r"SPEC (\d+(?:\.\d+)?)", py.read_text(encoding="utf-8")))
    assert cited and cited <= sections, sorted(cited - sections)
