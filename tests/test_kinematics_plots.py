"""Kinematics from the Rust core as the figures and the animation use it, and the
figures' ``ax=`` convention (SPEC 1.3)."""

import math

import numpy as np
import pytest
from matplotlib.figure import Figure

import flexarm
from flexarm.viz.animation import animate, arm_shape, frame_indices
from flexarm import kinematics as kin
from flexarm import plots
from flexarm import scenarios as sc


@pytest.fixture(scope="module")
def stiff_run():
    """A short quintic move of a cb(2,1) plant with geometric stiffening: the drawn arm
    must be the foreshortened one the model integrates."""
    s = sc.nonadaptive_smooth().with_values({"plant.reduction": "cb(2,1)", "plant.geometric_stiffening": True,
                                             "t_end": 0.6})
    return flexarm.simulate(s)


@pytest.fixture(scope="module")
def two_runs():
    return {"quintic": flexarm.simulate(sc.nonadaptive_smooth().with_values({"t_end": 0.8})),
            "step": flexarm.simulate(sc.nonadaptive().with_values({"t_end": 0.8}))}


def test_rigid_joint_positions_are_the_two_link_forward_kinematics():
    th = np.array([[0.0, 0.0], [0.3, -1.2], [-2.0, 2.5]])
    p = kin.rigid_joint_positions((0.5, 0.4), th)
    a, b = th[:, 0], th[:, 0] + th[:, 1]
    np.testing.assert_allclose(p[:, 1], np.c_[0.5 * np.cos(a), 0.5 * np.sin(a)], atol=1e-15)
    np.testing.assert_allclose(p[:, 2], np.c_[0.5 * np.cos(a) + 0.4 * np.cos(b), 0.5 * np.sin(a) + 0.4 * np.sin(b)],
                               atol=1e-15)
    assert p.shape == (3, 3, 2) and kin.rigid_joint_positions((1, 1), [0, math.pi / 2]).shape == (3, 2)


def test_drawn_arm_is_the_simulated_one_with_foreshortening(stiff_run):
    r = stiff_run
    assert r.ok
    m = kin.arm_model(r.scenario)
    k = kin.arm_kinematics(m, r.q, 3)
    # The tip of the drawn link 2 is the tip the simulation recorded at every sample.
    np.testing.assert_allclose(k["joints"][:, 2], r.tip, atol=1e-14)
    np.testing.assert_allclose(k["link2"][:, -1], r.tip, atol=1e-14)
    # Body-frame field at the nodes = the FEM DOFs d_k = T_k η_k (computed here).
    for link, rng in ((1, slice(2, 6)), (2, slice(6, 7))):  # (θ1, θ2, q1_1, q1_2, u_e, v_e, q2_1)
        d = r.q[:, rng] @ m.basis(link).T
        np.testing.assert_allclose(k[f"w{link}"][:, 3::3], d[:, 0::2], atol=1e-15)
        np.testing.assert_allclose(k[f"slope{link}"][:, 3::3], d[:, 1::2], atol=1e-14)
    # Foreshortening: s(L) = L − ½∫w'² < L by the (trapezoid-approximated) integral.
    i = int(np.argmax(np.abs(k["w2"][:, -1])))
    x, sl = k["x2"], k["slope2"][i]
    half_int = 0.5 * np.sum(0.5 * np.diff(x) * (sl[1:] ** 2 + sl[:-1] ** 2))
    assert half_int > 1e-7
    assert k["s2"][i, -1] == pytest.approx(0.5 - half_int, abs=1e-3 * half_int)
    # The animation's shape is the same arm (and its tip the recorded tip).
    p1, p2, rigid = arm_shape(r, i)
    np.testing.assert_allclose(p2[:, -1], r.tip[i], atol=1e-14)
    np.testing.assert_allclose(p1[:, -1], k["joints"][i, 1], atol=1e-14)


def test_tip_deflection_is_the_end_dof(stiff_run):
    r = stiff_run
    m = kin.arm_model(r.scenario)
    w = plots.tip_deflection(r)
    np.testing.assert_allclose(w[:, 0], r.q[:, 4], atol=1e-15)  # u_e is a coordinate of cb(m1, m2)
    np.testing.assert_allclose(w[:, 1], r.q[:, 6:7] @ m.basis(2)[-2], atol=1e-15)


def test_every_plot_function_draws_into_given_axes(two_runs):
    r = two_runs["quintic"]
    calls = [
        (lambda ax: plots.payload_schedule(r, ax=ax), 1),
        (lambda ax: plots.joint_angle(r, 2, ax=ax), 2),
        (lambda ax: plots.joint_angle(r, 2, show_error_inset=False, ax=ax), 1),
        (lambda ax: plots.control_torque(r, 1, ax=ax), 2),
        (lambda ax: plots.flexible_coordinates(r, ax=ax), 4),
        (lambda ax: plots.adapted_frequency(r, ax=ax), 2),
        (lambda ax: plots.payload_sweep([0.1, 0.2], np.ones((2, 2)), np.ones((2, 2)), ax=ax), 2),
        (lambda ax: plots.basin_map([0.0, 1.0], np.ones((2, 2), bool), ax=ax), 1),
        (lambda ax: plots.plant_difference([0.1, 1.0], [0.04, 0.4], [1e-4, 1e-2], [1e-4, 2e-2], ax=ax), 2),
        (lambda ax: plots.comparison(two_runs, 2, ax=ax), 1),
        (lambda ax: plots.side_by_side(two_runs, 2, ("theta", "error", "tau"), ax=ax), 6),
        (lambda ax: plots.overview(r, ax=ax), 4),
    ]
    for call, n in calls:
        own = call(None)
        assert isinstance(own, Figure) and len(own.axes) >= n
        fig = Figure()
        axes = fig.subplots(n, 1, squeeze=False)[:, 0] if n > 1 else fig.subplots()
        assert call(axes) is fig
        assert len(fig.axes) >= n and all(a.has_data() for a in np.atleast_1d(axes))
        with pytest.raises(ValueError, match="^ax: this figure has"):
            call(Figure().subplots(n + 1, 1))


def test_adapted_frequency_plots_the_pairs_the_model_has():
    """A (σ, 10σ) SIM model has two pairs: the panels carry the recorded lower and upper
    pair against σ(t) and 10σ(t); a one-frequency SIM model has no upper pair, so its
    upper panel draws no curve (the recorded "highest" is the same pair)."""
    two = flexarm.simulate(sc.sim_harmonic().replace(t_end=1.0))
    fig = plots.adapted_frequency(two)
    lo, hi = fig.axes[:2]
    np.testing.assert_array_equal(lo.lines[0].get_ydata(), two.adapted_frequency[:, 0])
    np.testing.assert_array_equal(hi.lines[1].get_ydata(), two.adapted_frequency[:, 3])
    np.testing.assert_array_equal(hi.lines[2].get_ydata(), 10 * two.sigma)
    one = flexarm.simulate(sc.sim_case1().replace(t_end=1.0))
    np.testing.assert_array_equal(one.adapted_frequency[:, 0], one.adapted_frequency[:, 1])
    assert not plots.adapted_frequency(one).axes[1].lines


def test_side_by_side_puts_each_run_in_its_own_column_with_shared_rows(two_runs):
    fig = plots.side_by_side(two_runs, 2, ("theta", "error"))
    axes = np.array(fig.axes).reshape(2, 2)
    for c, r in enumerate(two_runs.values()):
        np.testing.assert_array_equal(axes[0, c].lines[0].get_ydata(), r.theta[:, 1])
        np.testing.assert_array_equal(axes[1, c].lines[0].get_ydata(), r.error[:, 1])
    for row in axes:
        assert row[0].get_ylim() == row[1].get_ylim()
    # The exactly linearised quintic tracks to round-off; the step starts a full move off.
    e_quintic, e_step = (np.max(np.abs(a.lines[0].get_ydata())) for a in axes[1])
    assert e_quintic < 1e-9 and e_step == pytest.approx(abs(two_runs["step"].scenario.reference.target[1]))


def test_overview_panels_show_the_runs_signals(stiff_run):
    r = stiff_run
    fig = plots.overview(r, ("tip", "flex"), joints=(2,))
    tip_ax, flex_ax = fig.axes[:2]
    np.testing.assert_array_equal(tip_ax.lines[0].get_ydata(), r.tip[:, 0])
    rigid = kin.rigid_joint_positions(tuple(r.scenario.plant.link_lengths), r.theta)[:, 2]
    np.testing.assert_array_equal(tip_ax.lines[1].get_ydata(), rigid[:, 0])
    np.testing.assert_array_equal(flex_ax.lines[1].get_ydata(), plots.tip_deflection(r)[:, 1])
    with pytest.raises(ValueError, match="^quantities"):
        plots.overview(r, ("speed",))


def test_animation_frames_and_timing(stiff_run, tmp_path):
    from PIL import Image

    path = animate(stiff_run, tmp_path / "a.gif", fps=20, every=1, max_frames=12)
    with Image.open(path) as im:
        assert im.n_frames == 12 and im.info["duration"] == 50
    idx = frame_indices(stiff_run.t.size, every=1, max_frames=12)
    assert idx[0] == 0 and idx[-1] == stiff_run.t.size - 1 and idx.size == 12


def test_cli_simulate_plots_the_chosen_quantities(tmp_path):
    import subprocess
    import sys

    from PIL import Image

    toml = tmp_path / "s.toml"
    sc.nonadaptive_smooth().replace(t_end=0.3, dt_out=0.01).to_toml(toml)
    heights = {}
    for qs in ("theta", "theta,tau,tip,flex"):
        png = tmp_path / f"{len(qs)}.png"
        p = subprocess.run([sys.executable, "-m", "flexarm", "simulate", str(toml), "--plot", str(png),
                            "--quantities", qs, "--joint", "2"], capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stdout + p.stderr
        with Image.open(png) as im:
            heights[qs.count(",") + 1] = im.size[1]
    # overview() is 1.9 in per panel + 1 in, written at 110 dpi.
    assert heights == {1: round(2.9 * 110), 4: round(8.6 * 110)}
    p = subprocess.run([sys.executable, "-m", "flexarm", "simulate", str(toml), "--plot", str(tmp_path / "x.png"),
                        "--quantities", "theta,speed"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "expected some of theta,tau,tip,flex" in p.stderr


def test_tuning_cost_and_analysis_share_one_implementation(two_runs):
    """The core's tuning cost and flexarm.analysis compute the same numbers (bit for bit)."""
    from flexarm import analysis as an
    from flexarm import optimize

    r = two_runs["step"]
    terms = optimize.cost_terms(r)
    assert terms["itae"] == float(np.sum(an.itae(r.t, r.error)))
    assert terms["control_energy"] == an.control_energy(r.t, r.tau)
    assert terms["overshoot"] == float(np.sum(an.overshoot(r.t, r.theta, r.theta_ref[-1], start=r.theta[0])))


def test_kinematics_bad_input_names_the_argument():
    m = flexarm.ArmModel()
    with pytest.raises(flexarm.ShapeError, match="`q`.*\\(5,\\) or \\(M, 5\\)"):
        kin.arm_kinematics(m, np.zeros(3))
    for ppe in (0, -1, 1001):
        with pytest.raises(flexarm.ParameterError, match="points_per_element"):
            kin.arm_kinematics(m, np.zeros(5), ppe)
    with pytest.raises(flexarm.ParameterError, match=r"q\[1, 2\]"):
        kin.arm_kinematics(m, [[0, 0, 0, 0, 0], [0, 0, np.nan, 0, 0]])
