"""Tests of flexarm.scenarios: schema, (de)serialisation, dotted edits, SPEC 6 factories."""

import dataclasses
import math

import pytest


import flexarm.scenarios as sc

ALL = sorted(sc.SCENARIOS)


# ---------------------------------------------------------------- round trips


@pytest.mark.parametrize("name", ALL)
def test_dict_round_trip(name):
    s = sc.get(name)
    assert sc.Scenario.from_dict(s.to_dict()) == s


@pytest.mark.parametrize("name", ALL)
def test_toml_round_trip(name, tmp_path):
    s = sc.get(name)
    p = tmp_path / f"{name}.toml"
    s.to_toml(p)
    back = sc.Scenario.from_toml(p)
    assert back == s
    assert back.reference.target == (math.pi / 2, -math.pi / 2)  # floats exact through TOML


def test_toml_round_trip_with_optional_sections(tmp_path):
    s = sc.nonadaptive().with_values(
        {
            "controller.model": sc.Plant(payload_mass=0.25, elements=(4, 4)),
            "reference.start": [0.1, -0.2],
            "q0": [0.0, 0.1, 0.0, 0.0, 0.0],
            "controller.vibration_gains": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            "payload": sc.PayloadSchedule.constant(0.7),
        }
    )
    p = tmp_path / "s.toml"
    s.to_toml(p)
    back = sc.Scenario.from_toml(p)
    assert back == s
    assert back.controller.model.elements == (4, 4)
    assert back.qd0 is None


def test_to_dict_is_plain_python():
    d = sc.adaptive_case1().to_dict()

    def check(v):
        if isinstance(v, dict):
            assert all(isinstance(k, str) for k in v)
            for x in v.values():
                check(x)
        elif isinstance(v, list):
            for x in v:
                check(x)
        else:
            assert v is None or type(v) in (float, int, bool, str), type(v)

    check(d)
    assert d["plant"]["link_lengths"] == [0.5, 0.5]
    assert d["controller"]["internal_model"]["K"] == 0.001
    assert d["controller"]["model"] is None
    assert set(d) == {
        "name", "plant", "payload", "controller", "reference", "disturbance",
        "t_end", "dt_out", "q0", "qd0", "rtol", "atol", "method", "max_steps", "state_bound",
    }


def test_schema_field_names():
    names = lambda cls: [f.name for f in dataclasses.fields(cls)]  # noqa: E731
    assert names(sc.Plant) == [
        "link_lengths", "youngs_modulus", "density", "area", "area_moment", "hub_inertia",
        "payload_mass", "payload_inertia", "joint2_mass", "joint2_stator_inertia",
        "joint2_rotor_inertia", "viscous_friction", "coulomb_friction", "friction_epsilon",
        "elements", "geometric_stiffening", "modal_damping", "rayleigh_damping", "reduction", "exact_elements",
        "exact_degree", "exact_gauss",
    ]
    assert names(sc.PayloadSchedule) == ["times", "masses"]
    assert names(sc.Reference) == ["kind", "target", "duration", "start"]
    assert names(sc.Observer) == ["g", "c0", "c1", "sat_e", "sat_edot", "init"]
    assert names(sc.InternalModel) == ["k", "K", "gamma", "sat_level", "t_adapt", "sigma0", "f_poles"]
    assert names(sc.Controller) == [
        "kind", "kp", "kd", "ka", "kc1", "kc2", "pd_kp", "pd_kd", "vibration_gains",
        "friction_compensation", "sample_period", "model", "observer", "internal_model", "sim", "statespace",
    ]
    assert names(sc.StateSpace) == ["A", "B", "C", "D", "dt", "inputs", "output", "x0", "states", "gain"]
    assert names(sc.Sim) == [
        "harmonics", "f_poles", "k", "k_s", "sat_level", "gamma", "normalised", "mu", "weights",
        "t_adapt", "sigma0", "tol_scale_zeta", "tol_scale_psi",
    ]
    assert names(sc.Disturbance) == [
        "kind", "entry", "w0", "sigma_times", "sigma_values", "harmonic_order", "harmonic_amplitude",
    ]
    assert names(sc.Scenario) == [
        "name", "plant", "payload", "controller", "reference", "disturbance", "t_end",
        "dt_out", "q0", "qd0", "rtol", "atol", "method", "max_steps", "state_bound",
    ]


def test_partial_dict_takes_defaults_and_coerces_ints():
    s = sc.Scenario.from_dict({"controller": {"kc1": 300, "observer": {"g": 20}}, "t_end": 3})
    assert s.controller.kc1 == 300.0 and isinstance(s.controller.kc1, float)
    assert s.controller.observer.g == 20.0 and s.controller.observer.c0 == 2.0
    assert s.t_end == 3.0 and s.plant == sc.Plant()
    assert isinstance(s.plant.elements, tuple)


# ---------------------------------------------------------------- unknown keys


@pytest.mark.parametrize(
    "data, key",
    [
        ({"t_final": 1.0}, "t_final"),
        ({"plant": {"payload": 1.0}}, "plant.payload"),
        ({"controller": {"observer": {"gg": 1.0}}}, "controller.observer.gg"),
        ({"controller": {"model": {"youngs": 1.0}}}, "controller.model.youngs"),
    ],
)
def test_unknown_keys_rejected(data, key):
    with pytest.raises(ValueError, match=f"'{key}'"):
        sc.Scenario.from_dict(data)


def test_unknown_key_in_toml_rejected(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('name = "x"\n[plant]\nyoungs_modulus = 1e9\nstiffness = 3.0\n')
    with pytest.raises(ValueError, match="'plant.stiffness'"):
        sc.Scenario.from_toml(p)


def test_section_must_be_a_table():
    with pytest.raises(ValueError, match="plant"):
        sc.Scenario.from_dict({"plant": 3.0})


# ---------------------------------------------------------------- editing


def test_with_values_nested_paths():
    s = sc.adaptive_case1()
    s2 = s.with_values({"plant.payload_mass": 1.0, "controller.kc1": 300,
                        "controller.internal_model.t_adapt": 5.0,
                        "controller.observer.g": 25, "disturbance.w0": [0.3, -0.3], "t_end": 8})
    assert s2.plant.payload_mass == 1.0
    assert s2.controller.kc1 == 300.0
    assert s2.controller.internal_model.t_adapt == 5.0
    assert s2.controller.observer.g == 25.0
    assert s2.disturbance.w0 == (0.3, -0.3)  # list converted to the tuple field type
    assert s2.t_end == 8.0
    # original untouched, other fields shared values
    assert s == sc.adaptive_case1()
    assert s2.controller.kc2 == s.controller.kc2 and s2.reference == s.reference


def test_with_values_rejects_unknown_and_none_sections():
    s = sc.nonadaptive()
    with pytest.raises(ValueError, match="'plant.mass'"):
        s.with_values({"plant.mass": 1.0})
    with pytest.raises(ValueError, match="'t_end.x'"):
        s.with_values({"t_end.x": 1.0})
    with pytest.raises(ValueError, match="controller.model"):
        s.with_values({"controller.model.payload_mass": 0.3})
    s2 = s.with_values({"controller.model": {"payload_mass": 0.3}})  # dict -> Plant
    assert s2.controller.model == sc.Plant(payload_mass=0.3)
    assert s2.with_values({"controller.model.payload_mass": 0.4}).controller.model.payload_mass == 0.4


def test_replace_helper():
    p = sc.Plant().replace(coulomb_friction=0.0)
    assert p.coulomb_friction == 0.0 and p.viscous_friction == 0.001
    s = sc.nonadaptive().replace(t_end=1.0)
    assert s.t_end == 1.0 and s.name == "nonadaptive"


def test_defaults_are_not_shared():
    a, b = sc.Scenario(), sc.Scenario()
    a.payload.masses.append(9.0)
    assert b.payload.masses == []


# ---------------------------------------------------------------- paper values


def test_plant_defaults_table_I():
    p = sc.Plant()
    assert p.link_lengths == (0.5, 0.5)
    assert p.youngs_modulus == 200e9 and p.density == 7800.0
    assert p.area == 9e-5 and p.area_moment == 4.7e-11
    assert p.youngs_modulus * p.area_moment == pytest.approx(9.4)  # EI, SPEC 1.1
    assert p.density * p.area == pytest.approx(0.702)  # ρA
    assert p.hub_inertia == 0.02 and p.payload_mass == 0.2
    assert p.viscous_friction == 0.001 and p.coulomb_friction == 0.07
    assert p.friction_epsilon == 1e-6 and p.elements == (10, 10)
    assert (p.payload_inertia, p.joint2_mass, p.joint2_stator_inertia, p.joint2_rotor_inertia) == (0, 0, 0, 0)
    assert p.geometric_stiffening is False and p.reduction == "paper"
    assert p.modal_damping == 0.0 and p.rayleigh_damping == (0.0, 0.0)


def test_nonadaptive_factory():
    s = sc.nonadaptive()
    assert s.name == "nonadaptive"
    assert s.plant.coulomb_friction == 0.07
    assert s.payload.times == [1.0, 2.0] and s.payload.masses == [0.2, 1.2, 0.5]
    c = s.controller
    assert (c.kind, c.kp, c.kd, c.ka) == ("nonadaptive", 800.0, 60.0, 1.0)
    assert c.friction_compensation is True and c.vibration_gains == [] and c.model is None
    assert s.reference.kind == "step" and s.reference.target == (math.pi / 2, -math.pi / 2)
    assert s.reference.start is None
    assert s.disturbance.kind == "none"
    assert s.t_end == 5.0
    assert s.q0 is None and s.qd0 is None


def test_nonadaptive_smooth_factory():
    s = sc.nonadaptive_smooth()
    assert s.reference.kind == "quintic" and s.reference.duration == 1.5
    assert s.replace(name="nonadaptive", reference=sc.nonadaptive().reference) == sc.nonadaptive()


def test_adaptive_case1_factory_table_II():
    s = sc.adaptive_case1()
    assert s.plant.coulomb_friction == 0.0
    assert s.payload.times == [] and s.payload.masses == []  # [interp] constant plant.payload_mass
    assert s.plant.payload_mass == 0.2
    c = s.controller
    assert c.kind == "adaptive" and c.ka == 1.0
    assert (c.kc1, c.kc2) == (50.0, 10.0)  # stable untuned pair (800/60 is unstable here)
    o = c.observer
    assert (o.g, o.c0, o.c1) == (10.0, 2.0, 3.0)
    im = c.internal_model
    assert (im.k, im.K, im.gamma, im.sat_level) == (0.5, 0.001, 1.0, 1.0)
    assert im.t_adapt == 4.0 and im.sigma0 == 1.0
    assert im.f_poles == (-1.0, -2.0, -3.0, -4.0)
    d = s.disturbance
    assert d.kind == "exosystem"
    assert d.w0 == (math.pi / 20, -math.pi / 20)
    assert d.sigma_times == [7.0] and d.sigma_values == [1.0, 2.0]
    assert s.t_end == 12.0
    assert s.reference.target == (math.pi / 2, -math.pi / 2)


def test_adaptive_case2_and_large_exo():
    c1 = sc.adaptive_case1()
    c2 = sc.adaptive_case2()
    assert c2.disturbance.sigma_values == [10.0, 40.0] and c2.disturbance.sigma_times == [7.0]
    assert c2.replace(name=c1.name, disturbance=c1.disturbance) == c1
    le = sc.large_exosystem()
    assert le.disturbance.w0 == (math.pi / 3, -math.pi / 3)
    assert math.hypot(*le.disturbance.w0) == pytest.approx(1.48, abs=0.01)  # SPEC 3.4
    assert le.replace(name=c1.name, disturbance=c1.disturbance) == c1


def test_registry_and_get():
    assert set(sc.SCENARIOS) == {"nonadaptive", "nonadaptive-smooth", "adaptive-case1",
                                 "adaptive-case2", "large-exo", "sim-case1", "sim-case2", "sim-g10", "sim-harmonic"}
    for name, factory in sc.SCENARIOS.items():
        s = sc.get(name)
        assert s.name == name and s == factory()
    assert sc.get("adaptive_case2") == sc.adaptive_case2()
    assert sc.get("nonadaptive") is not sc.get("nonadaptive")  # fresh copies
    with pytest.raises(ValueError, match="bogus"):
        sc.get("bogus")


def test_plant_defaults_match_the_core_defaults():
    """Plant's dataclass defaults mirror ArmParams (the core's single source): keep them equal."""
    import flexarm

    core = flexarm.ArmParams().to_dict()
    plant = sc.Plant().to_dict()
    for key, value in core.items():
        got = plant[key]
        if isinstance(value, (tuple, list)):
            assert list(got) == list(value), key
        else:
            assert got == value, key
