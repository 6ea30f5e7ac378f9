"""End-to-end test of ``python -m flexarm.reproduce --quick`` and of the ``flexarm`` CLI.

The reproduction runs once per session (module fixture) in a subprocess; the tests then
check the promised files, that the PNGs decode, and that the claims table of
REPORT.md is complete and filled from the run.
"""

from __future__ import annotations

import pathlib
import re
import subprocess
import sys
import time

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]

PAPER_FIGURES = [
    "fig03_tip_mass.png",
    "fig04_theta2_nonadaptive.png",
    "fig05_control_theta2_nonadaptive.png",
    "fig06_theta1_case1.png",
    "fig07_theta2_case1.png",
    "fig08_control_theta1_case1.png",
    "fig09_control_theta2_case1.png",
    "fig10_theta1_case2.png",
    "fig11_theta2_case2.png",
    "fig12_control_theta1_case2.png",
    "fig13_control_theta2_case2.png",
]
EXTRAS = [
    "flex_nonadaptive.png", "flex_case1.png", "adapted_frequency_case1.png", "adapted_frequency_variant.png",
    "bbbc_convergence.png", "payload_sweep.png", "basin_map.png", "literal_step_variants.png", "spillover.png",
    "torque_reading.png", "comparison_optimised.png", "animation_frame.png",
]


def _run(args, timeout, cwd):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=timeout, cwd=cwd)


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    t0 = time.perf_counter()
    p = _run(["-m", "flexarm.reproduce", "--quick", "--verbose", "--out", str(out), "--seed", "3", "--repo-root",
              str(REPO)],
             timeout=120, cwd=out)
    elapsed = time.perf_counter() - t0
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return out, p.stdout, elapsed


def test_quick_is_fast(quick):
    _, stdout, elapsed = quick
    assert elapsed <= 60.0, f"--quick took {elapsed:.1f} s"
    assert re.search(r"elapsed \d+(\.\d+)? s \(quick mode\)", stdout)


def test_every_file_exists_and_decodes(quick):
    out, _, _ = quick
    from PIL import Image
    import matplotlib.image as mpimg

    for name in PAPER_FIGURES + EXTRAS:
        path = out / name
        assert path.is_file(), name
        img = mpimg.imread(path)
        h, w = img.shape[:2]
        assert 300 <= w <= 3000 and 250 <= h <= 3000, (name, img.shape)
        assert img.std() > 0.01, f"{name} looks blank"
    gif = Image.open(out / "animation_case1.gif")
    assert gif.format == "GIF" and gif.n_frames >= 3
    for name in ("REPORT.md", "report.html"):
        assert (out / name).stat().st_size > 2000


def _claims_rows(report: str):
    sec = report.split("## Claims of the paper", 1)[1]
    rows = [ln for ln in sec.splitlines() if re.match(r"^\| \d \|", ln)]
    # split on unescaped pipes
    return [[c.strip() for c in re.split(r"(?<!\\)\|", ln)[1:-1]] for ln in rows]


def test_claims_table_complete_and_from_the_run(quick):
    out, stdout, _ = quick
    report = (out / "REPORT.md").read_text(encoding="utf-8")
    rows = _claims_rows(report)
    assert [r[0] for r in rows] == [str(i) for i in range(1, 10)]
    for r in rows:
        assert re.search(r"\d", r[2]), f"claim {r[0]} has no measured numbers: {r[2]}"
    # FEM frequencies of the model facts
    assert "322.5" in rows[7][2] and "245.3" in rows[7][2]
    # claim 9 comes from the benchmark file, and says so
    assert "bbbc_benchmark.md" in rows[8][2] and "not this run" in rows[8][2]
    # ... and its verdict follows from the file's head-to-head counts: the classical GA
    # (PyGAD) is beaten on more problems than it wins, the real-coded GA (DEAP) is not.
    md = (REPO / "benchmarks" / "results" / "bbbc_benchmark.md").read_text(encoding="utf-8")
    counts = {m.group(1): (int(m.group(2)), int(m.group(4)))
              for m in re.finditer(r"^\| (GA \([^)]*\)) \| (\d+) \| (\d+) \| (\d+) \|", md, re.M)}
    classic, real = counts["GA (PyGAD, classic)"], counts["GA (DEAP, SBX)"]
    expected = {(True, True): "holds", (False, False): "does not hold"}.get(
        (classic[0] > classic[1], real[0] > real[1]), "holds partly")
    assert rows[8][3] == expected
    # a number only this run can produce: the tuned gains printed on stdout
    m = re.search(r"adaptive-case1: Kc1 = ([0-9.]+), Kc2 = ([0-9.]+)", stdout)
    assert m, stdout
    assert m.group(1) in report and m.group(2) in report
    # the disturbance interpretation and the torque reading's outcome are stated
    assert 'disturbance.entry = "acceleration"' in report
    assert "torque reading" in report.lower()


def test_report_html_is_self_contained(quick):
    out, _, _ = quick
    html = (out / "report.html").read_text(encoding="utf-8")
    assert html.count("data:image/png;base64,") >= len(PAPER_FIGURES)
    assert "src='fig" not in html and 'src="fig' not in html


def test_cli_help():
    for args in ([], ["reproduce"], ["simulate"], ["tune"]):
        p = _run(["-m", "flexarm", *args, "--help"], timeout=60, cwd=REPO)
        assert p.returncode == 0, p.stderr
        assert "usage:" in p.stdout


def test_cli_simulate_toml(tmp_path):
    from flexarm import scenarios, load

    s = scenarios.adaptive_case1().replace(t_end=0.5, dt_out=0.01)
    toml = tmp_path / "s.toml"
    s.to_toml(toml)
    npz = tmp_path / "r.npz"
    png = tmp_path / "r.png"
    p = _run(["-m", "flexarm", "simulate", str(toml), "--out", str(npz), "--plot", str(png)], timeout=60, cwd=tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "status          ok" in p.stdout and "peak |τ|" in p.stdout
    r = load(npz)
    assert r.t[-1] == pytest.approx(0.5)
    assert png.stat().st_size > 1000


def test_claim9_outside_a_checkout_uses_the_packaged_summary_or_says_not_measured(tmp_path, monkeypatch):
    from flexarm.paper import claims as reproduce

    # A package location and working directory with no checkout above them.
    pkg = tmp_path / "site" / "flexarm"
    (pkg / "data").mkdir(parents=True)
    monkeypatch.setattr(reproduce, "__file__", str(pkg / "reproduce.py"))
    monkeypatch.chdir(tmp_path)
    row = reproduce._claim9(reproduce._benchmark_claim9(None))
    assert row["verdict"] == "not measured" and "not measured" in row["measured"]
    # With the summary the wheel ships, the verdict is the one the checkout's file gives.
    shipped = REPO / "python" / "flexarm" / reproduce.PACKAGED_BENCHMARK
    (pkg / reproduce.PACKAGED_BENCHMARK).write_bytes(shipped.read_bytes())
    row = reproduce._claim9(reproduce._benchmark_claim9(None))
    md = (REPO / "benchmarks" / "results" / "bbbc_benchmark.md").read_text(encoding="utf-8")
    assert "shipped with flexarm" in row["measured"]
    assert row == {**reproduce._claim9(("the benchmark summary shipped with flexarm (of benchmarks/results/"
                                        "bbbc_benchmark.md)", reproduce.head_to_head(md)))}


def test_reproduce_log_levels(capsys):
    from flexarm import reproduce

    for verbosity, shown in ((-1, set()), (0, {"info"}), (1, {"info", "debug"})):
        reproduce.configure_logging(verbosity)
        reproduce.logger.info("info")
        reproduce.logger.debug("debug")
        assert set(capsys.readouterr().out.split()) == shown


def test_cli_failing_run_prints_message_not_traceback(tmp_path):
    from flexarm import scenarios

    toml = tmp_path / "bad.toml"
    scenarios.adaptive_case1().replace(t_end=0.5, dt_out=1e-9).to_toml(toml)
    p = _run(["-m", "flexarm", "simulate", str(toml)], timeout=60, cwd=tmp_path)
    assert p.returncode == 1
    assert "Traceback" not in p.stderr
    assert p.stderr.startswith("flexarm: ") and "`dt_out`" in p.stderr and "1e6" in p.stderr
    p = _run(["-m", "flexarm", "tune", str(tmp_path / "missing.toml")], timeout=60, cwd=tmp_path)
    assert p.returncode == 1 and p.stderr.startswith("flexarm: ") and "Traceback" not in p.stderr
