"""The geometrically exact plant from Python (issue 13): construction, its link to the
small-deflection `full` model, open-loop runs and errors."""

import numpy as np
import pytest

import flexarm as fa


def test_degree_two_has_the_linearisation_of_the_full_model():
    # C0 quadratic tangent angles span exactly the cubic Hermite deflections.
    p = fa.ArmParams(elements=(4, 4))
    ex = fa.ExactArmModel(p, degree=2)
    full = fa.ArmModel(p, reduction="full")
    assert ex.ndof == full.ndof == 18
    np.testing.assert_allclose(ex.linear_frequencies(False), full.linear_frequencies(False), rtol=1e-9)
    assert ex.coordinate_names[:3] == ["theta1", "theta2", "phi1_1"]


def test_spinning_straight_arm_keeps_its_kinetic_energy():
    # Released straight and spinning at ω with θ2 = 0, no friction: the energy is the
    # rigid ½ω²(I0 + ρA(L1 + L2)³/3 + m_P(L1 + L2)²) and stays constant.
    p = fa.ArmParams(elements=(1, 1), viscous_friction=0.0, coulomb_friction=0.0)
    m = fa.ExactArmModel(p, degree=3)
    omega, length = 2.0, sum(p.link_lengths)
    qd0 = np.zeros(m.ndof)
    qd0[0] = omega
    t = np.linspace(0.0, 0.5, 51)
    r = fa.simulate_open_loop(m, t, np.zeros((t.size, 2)), qd0=qd0, rtol=1e-11, atol=1e-13)
    e_rigid = 0.5 * omega**2 * (p.hub_inertia + p.rho_a * length**3 / 3 + p.payload_mass * length**2)
    assert r.status == "ok" and r.reduction == "exact(p=3,g=7)"
    assert abs(r.energy[0] - e_rigid) < 1e-12 * e_rigid
    assert np.max(np.abs(r.energy - e_rigid)) < 1e-9 * e_rigid
    # The centrifugal load bends nothing (a straight spinning arm is an equilibrium
    # shape up to the hub's angular acceleration, which is zero here): tip on the circle.
    np.testing.assert_allclose(np.hypot(r.tip[:, 0], r.tip[:, 1]), length, rtol=1e-9)


def test_deflection_gives_the_arm_shape():
    m = fa.ExactArmModel(fa.ArmParams(elements=(2, 2)), degree=2)
    q = np.zeros(m.ndof)
    q[1] = np.pi / 2
    d = m.deflection(q)
    np.testing.assert_allclose(d["nodes"][[0, 2, 4]], [[0, 0], [0.5, 0], [0.5, 0.5]], atol=1e-15)
    np.testing.assert_allclose(d["max_slope"], 0.0)


def test_bad_arguments_are_named():
    with pytest.raises(fa.ParameterError, match="degree"):
        fa.ExactArmModel(degree=0)
    with pytest.raises(fa.ParameterError, match="gauss"):
        fa.ExactArmModel(degree=4, gauss=3)
    with pytest.raises(TypeError, match="ExactArmModel"):
        fa.simulate_open_loop("model", np.linspace(0, 1, 3), np.zeros((3, 2)))
    m = fa.ExactArmModel(fa.ArmParams(elements=(1, 1)))
    with pytest.raises(fa.ShapeError, match="q0"):
        fa.simulate_open_loop(m, np.linspace(0, 1, 3), np.zeros((3, 2)), q0=np.zeros(3))


# ---------------------------------------------------------------- the closed loop

def _exact_scenario(**plant):
    return fa.scenarios.nonadaptive_smooth().with_values({
        "payload": fa.scenarios.PayloadSchedule.constant(), "t_end": 0.3, "method": "auto",
        "plant.reduction": "exact", "plant.exact_elements": (1, 1), "plant.exact_degree": 3,
        "plant.exact_gauss": 5, **{f"plant.{k}": v for k, v in plant.items()}})


def test_exact_plant_defaults_come_from_the_core():
    d = fa._core.scenario_defaults()["plant"]
    p = fa.scenarios.Plant()
    assert (tuple(p.exact_elements), p.exact_degree, p.exact_gauss) == (tuple(d["exact_elements"]), d["exact_degree"],
                                                                        d["exact_gauss"]) == ((1, 1), 6, 8)


def test_zero_torque_closed_loop_on_the_exact_plant_is_its_open_loop_run():
    # Controller "none" commands τ = 0: the closed loop must integrate the same ODE as
    # the open-loop driver (an independent path through the core) from the same start.
    s = _exact_scenario(coulomb_friction=0.0).with_values({"controller.kind": "none", "rtol": 1e-10, "atol": 1e-12})
    m = fa.ExactArmModel(fa.ArmParams(elements=(1, 1), coulomb_friction=0.0), degree=3, gauss=5)
    q0 = np.zeros(m.ndof)
    q0[2:] = 0.3 * np.sin(np.arange(m.ndof - 2))  # tangent angles up to 0.3 rad
    r = fa.simulate(s.replace(q0=list(q0)))
    o = fa.simulate_open_loop(m, r.t, np.zeros((r.t.size, 2)), q0=q0, rtol=1e-10, atol=1e-12)
    assert r.status == o.status == "ok" and r.reduction == o.reduction == "exact(p=3,g=5)"
    assert list(r.coordinate_names) == list(m.coordinate_names)
    np.testing.assert_allclose(r.q, o.q, atol=1e-8)
    np.testing.assert_allclose(r.tip, o.tip, atol=1e-8)
    np.testing.assert_allclose(r.energy, o.energy, rtol=1e-8)
    assert r.validity["peak_slope"][0] == pytest.approx(o.validity["peak_slope"][0], rel=1e-6)


def test_the_controller_model_of_the_exact_plant_is_paper():
    # The controller's signals are those of the paper model (q3, v_e, q5), the plant's
    # coordinates the exact tangent angles.
    r = fa.simulate(_exact_scenario(), record=["q_flex"])
    assert r.status == "ok"
    assert sorted(r.signals) == ["q3", "q5", "v_e"]
    assert r.coordinate_names[2] == "phi1_1" and len(r.coordinate_names) == 8
    # Small quintic move: the measured v_e (link-1 end slope) is the plant's own end
    # tangent angle up to the least-squares projection of the shape (measured 1.7 %).
    phi_end = r.q[:, 4]
    assert np.max(np.abs(r.signals["v_e"] - phi_end)) < 0.05 * np.max(np.abs(phi_end))


def test_batches_mix_plants_and_say_which_ran():
    small = _exact_scenario().with_values({"plant.reduction": "paper"})
    rs = fa.simulate_many([small, _exact_scenario()])
    assert [r.status for r in rs] == ["ok", "ok"]
    assert [r.reduction for r in rs] == ["paper", "exact(p=3,g=5)"]


@pytest.mark.parametrize("key,value,field", [
    ("plant.exact_degree", 0, "plant.exact_degree"),
    ("plant.exact_gauss", 4, "plant.exact_gauss"),
    ("plant.exact_elements", (1, 0), "plant.exact_elements[1]"),
    ("plant.reduction", "exactly", "plant.reduction"),
])
def test_bad_exact_plant_settings_name_the_field(key, value, field):
    with pytest.raises(fa.ParameterError, match=field.replace("[", r"\[").replace("]", r"\]")) as e:
        fa.simulate(_exact_scenario().with_values({key: value}))
    if key == "plant.reduction":
        assert '"exact"' in str(e.value)


def test_the_controller_model_cannot_be_exact():
    s = _exact_scenario().with_values({"controller.model": fa.scenarios.Plant(reduction="exact")})
    with pytest.raises(fa.ParameterError, match="controller.model.reduction"):
        fa.simulate(s)


def _arc_state(model, curvature):
    """q of two circular arcs φ_k(s) = κ_k s (φ is nodal, exact for degree ≥ 1), θ = 0."""
    q = np.zeros(model.ndof)
    p, deg = model.params, model.degree
    for i, name in enumerate(model.coordinate_names):
        if name.startswith("phi"):
            k, j = int(name[3]) - 1, int(name.split("_")[1])
            q[i] = curvature[k] * p.link_lengths[k] * j / (p.elements[k] * deg)
    return q


def test_kinematics_draw_the_exact_centreline_of_circular_arcs():
    # A link bent into an arc of curvature κ ends at (sin κL, 1 − cos κL)/κ in its clamped
    # frame, turned by the end tangent κL (analytic; independent of the quadrature).
    m = fa.ExactArmModel(fa.ArmParams(elements=(2, 1)), 2, 4)
    kappa, (l1, l2) = (2.0, -1.5), m.params.link_lengths
    kin = fa.kinematics.arm_kinematics(m, _arc_state(m, kappa), 4)
    arc = [np.array([np.sin(c * ln), 1 - np.cos(c * ln)]) / c for c, ln in zip(kappa, (l1, l2))]
    a = kappa[0] * l1
    turn = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    assert np.abs(kin["joints"][1] - arc[0]).max() < 1e-12
    assert np.abs(kin["joints"][2] - (arc[0] + turn @ arc[1])).max() < 1e-12
    assert kin["slope2"][-1] == pytest.approx(kappa[1] * l2, abs=1e-13)
    # every drawn point lies on the arc: radius 1/κ about the centre (0, 1/κ)
    r = np.hypot(kin["link1"][:, 0], kin["link1"][:, 1] - 1 / kappa[0])
    assert np.abs(r - 1 / kappa[0]).max() < 1e-12


def test_exact_plant_results_animate_with_the_tip_they_recorded():
    r = fa.simulate(_exact_scenario().with_values({"t_end": 0.3, "dt_out": 0.01}))
    kin = fa.kinematics.of_result(r)  # the plant model of the scenario: ExactArmModel
    assert r.reduction.startswith("exact") and kin["joints"].shape == (r.t.size, 3, 2)
    # the loop's tip (node walk of the plant) and the drawn tip (clamped-frame sampler)
    assert np.abs(kin["joints"][:, 2] - r.tip).max() < 1e-9
