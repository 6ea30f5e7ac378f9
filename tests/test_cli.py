"""The command line and the scenario text it reads: `flexarm --version`, built-in scenario
names accepted by `simulate` (as by `sweep --scenario`), and `Scenario.to_toml()` as text."""

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import pytest

import flexarm as fa
from flexarm import cli


def test_version_names_the_package_version(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"flexarm {fa.__version__}"


def test_to_toml_without_a_path_returns_the_text_a_file_would_hold(tmp_path):
    s = fa.scenarios.adaptive_case1()
    text = s.to_toml()
    p = tmp_path / "case1.toml"
    assert s.to_toml(p) is None
    assert p.read_text() == text
    assert fa.scenarios.Scenario.from_dict(tomllib.loads(text)) == s


def test_simulate_takes_a_built_in_scenario_by_name_as_its_file(tmp_path, capsys):
    p = tmp_path / "e3.toml"
    fa.scenarios.get("nonadaptive-smooth").to_toml(p)
    assert cli.main(["simulate", str(p)]) == 0
    from_file = capsys.readouterr().out
    assert cli.main(["simulate", "nonadaptive-smooth"]) == 0
    by_name = capsys.readouterr().out
    # The same run: every line but the one with the wall time agrees.
    strip = lambda out: [line for line in out.splitlines() if "wall" not in line]  # noqa: E731
    assert strip(by_name) == strip(from_file) and "status          ok" in by_name


def test_an_unknown_name_says_what_is_known():
    with pytest.raises(SystemExit, match="nor a built-in scenario: .*adaptive-case1"):
        cli.main(["simulate", "no-such-scenario"])
