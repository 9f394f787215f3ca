"""The validated case: every bad value is a CaseError naming the entry and its range."""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib

import numpy as np
import pytest

from fem.settings import FemSettings
from halfspace.settings import Numerics
from vecontact.case import (
    DEFAULT_CASE_TOML,
    Case,
    CreepTerm,
    Geometry,
    Material,
    default_case,
    load_case,
)
from vecontact.errors import CaseError
from vecontact.solvers import SOLVERS


def base() -> dict:
    """A fresh, valid case dict (docs/model.md §8 case 3)."""
    return tomllib.loads(DEFAULT_CASE_TOML)


def with_value(dotted: str, value) -> dict:
    d = base()
    section, key = dotted.split(".")
    d.setdefault(section, {})[key] = value
    return d


def to_toml(d: dict) -> str:
    """Minimal TOML writer for case dicts (tomllib only reads)."""

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, float):
            return "inf" if v == math.inf else repr(v)
        if isinstance(v, int):
            return str(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + "}"
        raise TypeError(v)

    lines = []
    for section, table in d.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


# -- the default case ------------------------------------------------------------------------
def test_default_case_is_the_published_case_3():
    case = default_case()
    assert case.radius == 10e-6
    assert case.forces.hamaker == 1e-19 and case.forces.z0 == 0.5e-9
    assert case.material.E_inf == 1e9 and case.material.E_0 == 1e10
    assert case.material.taus.tolist() == [1e-3]
    d = case.drive
    assert (d.kind, d.start, d.turn, d.speed) == ("triangle", 10e-9, -10e-9, 1e-6)
    assert case.numerics == Numerics() and case.fem == FemSettings()
    assert case.work_of_adhesion == pytest.approx(1e-19 / (16 * math.pi * 0.25e-18), rel=1e-14)


def test_load_case_reads_a_file_and_applies_overrides(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(DEFAULT_CASE_TOML)
    assert load_case(path) == default_case()
    assert load_case(str(path), {"drive.speed": 5e-6}).drive.speed == 5e-6


def test_load_case_reports_a_missing_or_broken_file(tmp_path):
    with pytest.raises(CaseError, match="cannot read case file .*nope.toml"):
        load_case(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[geometry\nradius = 1\n")
    with pytest.raises(CaseError, match="bad.toml is not valid TOML"):
        load_case(bad)


# -- bad values ------------------------------------------------------------------------------
BAD_POSITIVE = [
    ("geometry.radius", "must be > 0"),
    ("forces.hamaker", "must be > 0"),
    ("forces.z0", "must be > 0"),
    ("material.E_inf", "must be > 0"),
    ("material.E_0", "must be > 0"),
    ("material.tau", "must be > 0"),
    ("drive.speed", "must be > 0 m/s"),
]


@pytest.mark.parametrize("value", [0.0, -1e-9, 0])
@pytest.mark.parametrize(("field", "allowed"), BAD_POSITIVE)
def test_non_positive_values_are_rejected(field, allowed, value):
    with pytest.raises(CaseError, match=allowed) as info:
        Case.from_dict(with_value(field, value))
    assert info.value.field == field
    assert str(info.value).startswith(f"{field}: ")


@pytest.mark.parametrize(
    "field",
    [f for f, _ in BAD_POSITIVE] + ["drive.start", "drive.turn"],
)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_nan_and_inf_are_rejected(field, value):
    expected = r"must be (a number > 0, got NaN|a finite number, got|finite and > 0, got -?inf)"
    with pytest.raises(CaseError, match=expected) as info:
        Case.from_dict(with_value(field, value))
    assert info.value.field == field


@pytest.mark.parametrize("field", ["geometry.radius", "forces.z0", "material.E_0", "drive.speed"])
def test_non_numbers_are_rejected(field):
    with pytest.raises(CaseError, match=r"must be a (finite )?number( > 0)?, got .ten.") as info:
        Case.from_dict(with_value(field, "ten"))
    assert info.value.field == field


def test_booleans_are_not_numbers():
    with pytest.raises(CaseError, match=r"must be a number > 0, got True"):
        Case.from_dict(with_value("forces.z0", True))


def test_nan_from_toml_text_is_rejected():
    text = DEFAULT_CASE_TOML.replace("z0 = 0.5e-9", "z0 = nan")
    with pytest.raises(CaseError, match=r"forces.z0: must be a number > 0, got NaN"):
        Case.from_dict(tomllib.loads(text))


def test_flat_counterface_radius_inf_is_allowed():
    d = base()
    d["geometry"] = {"radius_1": 10e-6, "radius_2": math.inf}
    case = Case.from_dict(d)
    assert case.radius == 10e-6
    assert case.geometry.radius_2 == math.inf
    # two equal spheres: R = R1/2
    d["geometry"] = {"radius_1": 10e-6, "radius_2": 10e-6}
    assert Case.from_dict(d).radius == pytest.approx(5e-6, rel=1e-15)


@pytest.mark.parametrize(
    ("geometry", "field", "match"),
    [
        ({"radius_1": math.inf, "radius_2": math.inf}, "geometry", "cannot both be inf"),
        ({"radius_1": -1e-6, "radius_2": math.inf}, "geometry.radius_1", "must be > 0"),
        ({"radius_1": 1e-6, "radius_2": math.nan}, "geometry.radius_2", r"> 0 \(inf allowed\), got NaN"),
        ({"radius_1": 1e-6, "radius_2": -math.inf}, "geometry.radius_2", "must be > 0"),
        ({"radius_1": 1e-6}, "geometry.radius", "is required"),
        ({}, "geometry.radius", "is required"),
        ({"radius": 1e-6, "radius_1": 1e-6}, "geometry", "either radius or radius_1"),
        ({"radius": math.inf}, "geometry.radius", "must be finite and > 0"),
    ],
)
def test_bad_geometry(geometry, field, match):
    d = base()
    d["geometry"] = geometry
    with pytest.raises(CaseError, match=match) as info:
        Case.from_dict(d)
    assert info.value.field == field


@pytest.mark.parametrize("e0", [1e9, 5e8])
def test_instantaneous_modulus_must_exceed_the_relaxed_one(e0):
    with pytest.raises(CaseError, match=r"must be > material.E_inf \(1e\+09 Pa\)") as info:
        Case.from_dict(with_value("material.E_0", e0))
    assert info.value.field == "material.E_0"


@pytest.mark.parametrize(
    ("drive", "field", "match"),
    [
        ({"turn": 20e-9}, "drive.turn", r"must be below drive.start \(1e-08 m\)"),
        ({"turn": 10e-9}, "drive.turn", "must be below drive.start"),
        ({"speed": -1e-6}, "drive.speed", "must be > 0 m/s"),
        ({"kind": "triangel"}, "drive.kind", "did you mean 'triangle'"),
        ({"kind": "static"}, "drive.speed", "a static drive has no speed"),
    ],
)
def test_bad_drive(drive, field, match):
    d = base()
    d["drive"].update(drive)
    with pytest.raises(CaseError, match=match) as info:
        Case.from_dict(d)
    assert info.value.field == field


# -- unknown names ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("section", "key", "suggested"),
    [
        ("forces", "hamacker", "hamaker"),
        ("forces", "z_0", "z0"),
        ("geometry", "raduis", "radius"),
        ("material", "E_infinity", "E_inf"),
        ("drive", "sped", "speed"),
        ("numerics", "n_point", "n_points"),
        ("numerics", "methd", "method"),
        ("fem", "poison", "poisson"),
    ],
)
def test_unknown_keys_suggest_the_closest_name(section, key, suggested):
    d = base()
    d.setdefault(section, {})[key] = 1.0
    with pytest.raises(CaseError, match=f"unknown key; did you mean '{suggested}'") as info:
        Case.from_dict(d)
    assert info.value.field == f"{section}.{key}"


def test_unknown_key_without_a_close_match_lists_the_allowed_ones():
    d = base()
    d["forces"]["xyzzy"] = 1.0
    with pytest.raises(CaseError, match="unknown key; allowed: hamaker, z0"):
        Case.from_dict(d)


def test_unknown_section_suggests_the_closest_name():
    d = base()
    d["materal"] = d.pop("material")
    with pytest.raises(CaseError, match="unknown key; did you mean 'material'") as info:
        Case.from_dict(d)
    assert info.value.field == "case.materal"


@pytest.mark.parametrize("section", ["geometry", "forces", "material", "drive"])
def test_required_sections(section):
    d = base()
    del d[section]
    with pytest.raises(CaseError, match="section is required") as info:
        Case.from_dict(d)
    assert info.value.field == section


def test_an_optional_section_left_out_is_the_default_case_s(tmp_path):
    """The fit's case file may leave out [drive] (each curve is the drive); a run's may not."""
    path = tmp_path / "fit.toml"
    path.write_text('[geometry]\nradius = 5e-6\n[forces]\nhamaker = 1e-20\nz0 = 5e-10\n'
                    '[material]\nE = 4e4\n')
    case = load_case(path, optional=("drive",))
    assert case.drive == default_case().drive and case.radius == 5e-6
    with pytest.raises(CaseError, match="section is required") as info:
        load_case(path)
    assert info.value.field == "drive"


@pytest.mark.parametrize("section", ["geometry", "forces", "material", "drive", "numerics", "fem"])
def test_a_section_that_is_not_a_table(section):
    d = base()
    d[section] = 5
    with pytest.raises(CaseError, match="must be a table, got int") as info:
        Case.from_dict(d)
    assert info.value.field == section


@pytest.mark.parametrize("key", ["hamaker", "z0"])
def test_required_force_keys(key):
    d = base()
    del d["forces"][key]
    with pytest.raises(CaseError, match="is required") as info:
        Case.from_dict(d)
    assert info.value.field == f"forces.{key}"


# -- material forms and the creep compliance -------------------------------------------------
T = np.concatenate([[0.0], np.geomspace(1e-7, 1.0, 50), [np.inf]])


def test_elastic_material_has_a_constant_compliance():
    m = Material.from_dict({"E": 2e9})
    assert m.is_elastic and m.E_0 == m.E_inf == 2e9
    np.testing.assert_array_equal(m.compliance(T), np.full(T.shape, 1 / 2e9))
    assert m.to_dict() == {"E": 2e9}


def test_standard_linear_solid_compliance_is_eq_4():
    m = Material.from_dict({"E_inf": 1e9, "E_0": 1e10, "tau": 1e-3})
    assert not m.is_elastic and m.E_inf == 1e9 and m.E_0 == 1e10
    c = m.compliance(T)
    assert c[0] == pytest.approx(1 / 1e10, rel=1e-15)
    assert c[-1] == pytest.approx(1 / 1e9, rel=1e-14)
    expected = 1 / 1e9 + (1 / 1e10 - 1 / 1e9) * np.exp(-T / 1e-3)
    np.testing.assert_allclose(c, expected, rtol=1e-13)
    assert np.all(np.diff(c) >= 0)  # creep: the compliance never decreases


def test_terms_form_compliance_is_a_kelvin_voigt_series():
    d = {"E_0": 1e10, "terms": [{"E": 2e9, "tau": 1e-4}, {"E": 4e9, "tau": 1e-2}]}
    m = Material.from_dict(d)
    assert m.taus.tolist() == [1e-4, 1e-2]
    np.testing.assert_allclose(m.creep_amplitudes, [1 / 2e9, 1 / 4e9], rtol=1e-15)
    assert 1 / m.E_inf == pytest.approx(1 / 1e10 + 1 / 2e9 + 1 / 4e9, rel=1e-14)
    c = m.compliance(T)
    assert c[0] == pytest.approx(1 / m.E_0, rel=1e-15)
    assert c[-1] == pytest.approx(1 / m.E_inf, rel=1e-14)
    expected = 1 / 1e10 + (1 - np.exp(-T / 1e-4)) / 2e9 + (1 - np.exp(-T / 1e-2)) / 4e9
    np.testing.assert_allclose(c, expected, rtol=1e-13)
    assert m.to_dict() == d


def test_one_term_is_the_standard_linear_solid():
    sls = Material.standard_linear_solid(1e9, 1e10, 1e-3)
    e1 = 1 / (1 / 1e9 - 1 / 1e10)
    one = Material.from_dict({"E_0": 1e10, "terms": [{"E": e1, "tau": 1e-3}]})
    np.testing.assert_allclose(one.compliance(T), sls.compliance(T), rtol=1e-14)
    assert one.E_inf == pytest.approx(1e9, rel=1e-14)


@pytest.mark.parametrize(
    ("material", "field", "match"),
    [
        ({"E": 0}, "material.E", "must be > 0"),
        ({"E": 1e9, "tau": 1e-3}, "material", "an elastic body takes only E; remove"),
        ({"E_inf": 1e9, "E_0": 1e10}, "material.tau", "is required"),
        ({"E_0": 1e10, "tau": 1e-3}, "material.E_inf", "is required"),
        ({"terms": [{"E": 1e9, "tau": 1e-3}]}, "material.E_0", "is required with terms"),
        ({"E_0": 1e10, "E_inf": 1e9, "terms": [{"E": 1e9, "tau": 1}]}, "material.terms", "E_0 and the terms"),
        ({"E_0": 1e10, "terms": []}, "material.terms", "non-empty list"),
        ({"E_0": 1e10, "terms": [1e9]}, "material.terms[0]", "must be a table"),
        ({"E_0": 1e10, "terms": [{"E": 1e9}]}, "material.terms[0].tau", "is required"),
        ({"E_0": 1e10, "terms": [{"E": 1e9, "tau": 1, "t": 2}]}, "material.terms[0].t", "allowed: E, tau"),
        ({"E_0": 1e10, "terms": [{"E": 1e9, "tau": 1}, {"E": -1, "tau": 1}]}, "material.terms[1].E", "> 0"),
        ({"E_0": 1e10, "terms": [{"E": 1e9, "tau": math.nan}]}, "material.terms[0].tau", "NaN"),
        ({}, "material.E_inf", "give E_inf, E_0, tau; or E for an elastic body"),
    ],
)
def test_bad_material(material, field, match):
    d = base()
    d["material"] = material
    with pytest.raises(CaseError, match=match) as info:
        Case.from_dict(d)
    assert info.value.field == field


def test_material_dataclass_validates_directly():
    with pytest.raises(CaseError, match=r"material.terms\[0\].tau: must be > 0"):
        Material(E_0=1e10, terms=(CreepTerm(1e9, -1.0),))
    with pytest.raises(CaseError, match="material.E_inf: .* inconsistent"):
        Material(E_0=1e10, terms=(CreepTerm(1e9, 1.0),), sls_E_inf=1e9)


@pytest.mark.parametrize("seed", range(5))
def test_material_round_trip_is_exact(seed):
    rng = np.random.default_rng(seed)
    for _ in range(200):
        e_inf = 10 ** rng.uniform(5, 11)
        e_0 = e_inf * 10 ** rng.uniform(1e-3, 3)
        tau = 10 ** rng.uniform(-6, 1)
        for m in (
            Material.standard_linear_solid(e_inf, e_0, tau),
            Material(E_0=e_0, terms=(CreepTerm(e_inf, tau), CreepTerm(2 * e_inf, 10 * tau))),
            Material(E_0=e_0, terms=(CreepTerm(e_inf, tau),)),
            Material.elastic(e_inf),
        ):
            back = Material.from_dict(m.to_dict())
            assert back == m
            assert back.E_inf == m.E_inf
            assert back.to_dict() == m.to_dict()


def test_sls_is_written_back_with_the_given_values():
    d = {"E_inf": 1.3e9, "E_0": 7.1e9, "tau": 2.5e-3}
    assert Material.from_dict(d).to_dict() == d
    assert Material.from_dict(d).E_inf == 1.3e9


# -- numerics and fem ------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("method", "newtom", "must be one of 'newton', 'picard', 'cda'; got 'newtom' .did you mean 'newton'"),
        ("grid", "regular", "must be one of 'graded', 'uniform'"),
        ("dr", 0.0, "must be > 0"),
        ("dr", math.nan, "got NaN"),
        ("r_max", math.inf, "must be finite and > 0"),
        ("n_points", 5, r"must be an integer in \[10, 20000\]"),
        ("n_points", 300.5, r"must be an integer in \[10, 20000\]"),
        ("n_points", True, "must be an integer"),
        ("max_iterations", 0, "must be an integer >= 1"),
        ("picard_min_iterations", 2.5, "must be an integer >= 1"),
        ("growth", 0.9, r"must be in \[1, 2\]; got 0.9"),
        ("growth", 2.5, r"must be in \[1, 2\]"),
        ("picard_mixing", 0.0, r"must be in \(0, 1\]"),
        ("picard_mixing", 1.5, r"must be in \(0, 1\]"),
        ("step_tol", -1e-12, "must be > 0"),
        ("newton_tol", "small", "must be a number"),
        ("trace_unstable", "yes", "must be true or false"),
    ],
)
def test_bad_numerics(key, value, match):
    with pytest.raises(CaseError, match=match) as info:
        Case.from_dict(with_value(f"numerics.{key}", value))
    assert info.value.field == f"numerics.{key}"


def test_numerics_r_fine_must_not_exceed_r_max():
    d = base()
    d["numerics"] = {"r_fine": 2e-6, "r_max": 1e-6}
    with pytest.raises(CaseError, match=r"must not exceed numerics.r_max \(1e-06 m\); got 2e-06 m") as info:
        Case.from_dict(d)
    assert info.value.field == "numerics.r_fine"


def test_numerics_accepts_valid_settings():
    d = base()
    d["numerics"] = {"method": "picard", "grid": "uniform", "n_points": 300, "dr": 6e-9,
                     "drive_step": 1e-11, "trace_unstable": True}
    n = Case.from_dict(d).numerics
    assert (n.method, n.grid, n.n_points, n.dr, n.trace_unstable) == ("picard", "uniform", 300, 6e-9, True)


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("poisson", 0.5, r"must be in \[0, 0.5\); got 0.5"),
        ("poisson", -0.1, r"must be in \[0, 0.5\)"),
        ("poisson", math.nan, r"must be a number in \[0, 0.5\), got NaN"),
        ("counterface", "wall", "must be one of 'flat', 'sphere'"),
        ("relaxation", "bulk", "must be one of 'proportional', 'shear'"),
        ("holder", "equater", "did you mean 'equator'"),
        ("pole_element_size", 0.0, "must be > 0"),
        ("max_element_size", -1.0, "must be > 0"),
        ("sphere_radius", math.inf, "must be finite and > 0"),
    ],
)
def test_bad_fem_settings(key, value, match):
    with pytest.raises(CaseError, match=match) as info:
        Case.from_dict(with_value(f"fem.{key}", value))
    assert info.value.field == f"fem.{key}"


def test_fem_accepts_valid_settings():
    d = base()
    d["fem"] = {"poisson": 0.0, "counterface": "sphere", "relaxation": "shear",
                "holder": "equator"}
    f = Case.from_dict(d).fem
    assert (f.poisson, f.counterface, f.relaxation, f.holder) == (0.0, "sphere", "shear",
                                                                   "equator")


# -- round trips -----------------------------------------------------------------------------
def varied_cases() -> list[Case]:
    c = default_case()
    flat = base()
    flat["geometry"] = {"radius_1": 7e-6, "radius_2": math.inf}
    return [
        c,
        c.with_overrides({"material.E": 3e9}),
        c.with_overrides({"material.terms": [{"E": 2e9, "tau": 1e-4}, {"E": 3e9, "tau": 1e-2}]}),
        c.with_overrides({"drive": {"kind": "path", "points": [[0, 1e-8], [1e-3, 0.0], [2e-3, 0.0]]}}),
        c.with_overrides({"drive": {"kind": "static", "start": 5e-9, "turn": -2e-9}}),
        c.with_overrides({"numerics.method": "picard", "numerics.dr": 6e-9, "fem.poisson": 0.45}),
        Case.from_dict(flat),
    ]


@pytest.mark.parametrize("case", varied_cases(), ids=range(7))
def test_to_dict_from_dict_round_trip(case):
    d = case.to_dict()
    assert Case.from_dict(d) == case
    assert Case.from_dict(d).to_dict() == d
    assert set(d) == {"geometry", "forces", "material", "drive", "numerics", "fem"}


@pytest.mark.parametrize("case", varied_cases(), ids=range(7))
def test_round_trip_through_json_and_toml_text(case):
    assert Case.from_dict(json.loads(json.dumps(case.to_dict()))) == case
    assert Case.from_dict(tomllib.loads(to_toml(case.to_dict()))) == case


def test_fingerprint_is_stable_and_sensitive():
    a, b = default_case(), load_case(None)
    assert a.fingerprint() == b.fingerprint()
    fp = a.fingerprint()
    assert len(fp) == 16 and set(fp) <= set("0123456789abcdef"), fp  # 16 lowercase hex digits
    assert Case.from_dict(a.to_dict()).fingerprint() == a.fingerprint()
    changed = {
        a.with_overrides({"drive.speed": 2e-6}).fingerprint(),
        a.with_overrides({"material.tau": 2e-3}).fingerprint(),
        a.with_overrides({"numerics.method": "cda"}).fingerprint(),
        a.with_overrides({"fem.poisson": 0.25}).fingerprint(),
        a.with_overrides({"forces.z0": 0.4e-9}).fingerprint(),
    }
    assert len(changed) == 5 and a.fingerprint() not in changed


def test_case_is_frozen():
    case = default_case()
    with pytest.raises(AttributeError):
        case.geometry = Geometry(1e-6)  # type: ignore[misc]


# -- overrides -------------------------------------------------------------------------------
def test_override_drive_speed_and_numerics():
    c = default_case().with_overrides({"drive.speed": 2e-6, "numerics.method": "picard"})
    assert c.drive.speed == 2e-6 and c.numerics.method == "picard"
    assert default_case().drive.speed == 1e-6  # the original is untouched


def test_override_material_keeps_the_sls_form():
    c = default_case().with_overrides({"material.E_0": 2e10})
    assert c.material.E_0 == 2e10 and c.material.E_inf == 1e9 and c.material.taus.tolist() == [1e-3]
    c = default_case().with_overrides({"material.E_inf": 2e9, "material.tau": 5e-3})
    assert c.material.to_dict() == {"E_inf": 2e9, "E_0": 1e10, "tau": 5e-3}


def test_override_viscoelastic_to_elastic_and_back():
    elastic = default_case().with_overrides({"material.E": 1e9})
    assert elastic.material.is_elastic and elastic.material.E_0 == 1e9
    back = elastic.with_overrides({"material.E_0": 1e10, "material.tau": 1e-3})
    assert back.material.to_dict() == {"E_inf": 1e9, "E_0": 1e10, "tau": 1e-3}
    assert back == default_case()
    # order of the keys does not matter
    again = elastic.with_overrides({"material.tau": 1e-3, "material.E_0": 1e10})
    assert again == default_case()


def test_override_elastic_to_viscoelastic_with_a_missing_key_names_it():
    elastic = default_case().with_overrides({"material.E": 1e9})
    with pytest.raises(CaseError, match="is required when switching to a viscoelastic body") as info:
        elastic.with_overrides({"material.E_0": 1e10})
    assert info.value.field == "material.tau"


def test_override_to_terms_and_back_to_sls():
    terms = [{"E": 2e9, "tau": 1e-4}, {"E": 3e9, "tau": 1e-2}]
    c = default_case().with_overrides({"material.terms": terms})
    assert c.material.E_0 == 1e10 and c.material.taus.tolist() == [1e-4, 1e-2]
    # a single term can be edited as an SLS
    one = default_case().with_overrides({"material.terms": [{"E": 2e9, "tau": 1e-4}]})
    sls = one.with_overrides({"material.tau": 2e-4})
    assert sls.material.taus.tolist() == [2e-4]
    assert sls.material.E_inf == pytest.approx(1 / (1 / 1e10 + 1 / 2e9), rel=1e-14)
    # E_inf of several terms is derived, not settable
    with pytest.raises(CaseError, match="give E_0 and the terms only"):
        c.with_overrides({"material.E_inf": 1e9})


def test_override_a_whole_section():
    c = default_case().with_overrides({"material": {"E": 4e9}})
    assert c.material.is_elastic and c.material.E_0 == 4e9


def test_override_geometry_radius_forms():
    c = default_case().with_overrides({"geometry.radius_1": 20e-6, "geometry.radius_2": 20e-6})
    assert c.radius == pytest.approx(10e-6, rel=1e-15) and c.geometry.radius_1 == 20e-6
    flat = default_case().with_overrides({"geometry.radius_1": 5e-6, "geometry.radius_2": math.inf})
    assert flat.radius == 5e-6
    back = c.with_overrides({"geometry.radius": 3e-6})
    assert back.geometry == Geometry(3e-6)
    with pytest.raises(CaseError, match="is required") as info:
        default_case().with_overrides({"geometry.radius_1": 20e-6})
    assert info.value.field == "geometry.radius"


def test_override_drive_kind_drops_keys_the_new_kind_does_not_take():
    static = default_case().with_overrides({"drive.kind": "static"})
    assert static.drive.kind == "static" and static.drive.speed is None
    assert (static.drive.start, static.drive.turn) == (10e-9, -10e-9)
    tri = static.with_overrides({"drive.kind": "triangle", "drive.speed": 3e-6})
    assert tri.drive.speed == 3e-6
    with pytest.raises(CaseError, match="is required for kind = 'triangle'") as info:
        static.with_overrides({"drive.kind": "triangle"})
    assert info.value.field == "drive.speed"
    path = default_case().with_overrides({"drive.points": [[0, 1e-8], [1e-3, 0.0]]})
    assert path.drive.kind == "path" and path.drive.speed is None
    # an explicit conflicting key is still an error
    with pytest.raises(CaseError, match="a static drive has no speed"):
        default_case().with_overrides({"drive.kind": "static", "drive.speed": 1e-6})


@pytest.mark.parametrize(
    ("key", "field", "match"),
    [
        ("materal.E", "materal.E", "unknown section; did you mean 'material'"),
        ("xyz.a", "xyz.a", "unknown section; sections: geometry"),
        ("drive.speed.x", "drive.speed.x", "override keys look like section.key"),
        ("drive.", "drive.", "override keys look like section.key"),
        ("drive.sped", "drive.sped", "did you mean 'speed'"),
        ("forces.hamacker", "forces.hamacker", "did you mean 'hamaker'"),
    ],
)
def test_bad_override_keys(key, field, match):
    with pytest.raises(CaseError, match=match) as info:
        default_case().with_overrides({key: 1.0})
    assert info.value.field == field


def test_bad_override_values_name_the_field():
    with pytest.raises(CaseError, match="must be > 0 m/s") as info:
        default_case().with_overrides({"drive.speed": -1.0})
    assert info.value.field == "drive.speed"
    with pytest.raises(CaseError, match=r"must be in \[0, 0.5\)") as info:
        default_case().with_overrides({"fem.poisson": 0.7})
    assert info.value.field == "fem.poisson"


def test_the_readme_case_example_is_the_default_case():
    from pathlib import Path

    top = Path(__file__).resolve().parents[1]
    section = (top / "README.md").read_text().split("## A case", 1)[1]
    block = section.split("```toml\n", 1)[1].split("```", 1)[0]
    assert Case.from_dict(tomllib.loads(block)) == default_case()
    # every key of every solver's section is documented on that solver's page
    docs = Path(__file__).resolve().parents[1] / "docs"
    for name, entry in SOLVERS.items():
        text = (docs / f"{name}.md").read_text()
        for key in (f.name for f in dataclasses.fields(entry.settings_class())):
            assert f"`{key}`" in text, (name, key)


@pytest.mark.parametrize("value", [[1], {"a": 1}, None, 3])
def test_a_drive_kind_of_the_wrong_type_is_a_case_error(value):
    with pytest.raises(CaseError, match="must be one of 'triangle', 'path', 'static'") as info:
        default_case().with_overrides({"drive.kind": value})
    assert info.value.field == "drive.kind"
