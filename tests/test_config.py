"""Configuration: defaults, TOML round trip, and clear errors for bad values."""

import dataclasses

import pytest

from mgsp_core.config import (
    Payload,
    default_design,
    design_from_dict,
    design_to_dict,
    load_design,
    save_design,
)
from mgsp_core.validation import InputError


def test_default_is_the_papers_payload(design):
    p = design.payload
    assert p.mass_kg == 10.0
    assert p.inertia_kgm2 == ((0.066, 0, 0), (0, 0.066, 0), (0, 0, 0.1230))
    assert p.cm_height_m == 0.05


def test_toml_round_trip(design, tmp_path):
    path = tmp_path / "d.toml"
    save_design(design, path)
    assert load_design(path) == design
    assert not (tmp_path / "d.toml.tmp").exists()


def _bad(mutate):
    data = design_to_dict(default_design())
    mutate(data)
    with pytest.raises(InputError) as err:
        design_from_dict(data)
    return str(err.value)


def test_negative_mass_names_field_value_and_rule():
    msg = _bad(lambda d: d["payload"].__setitem__("mass_kg", -1.0))
    assert "payload.mass_kg" in msg and "-1.0" in msg and "> 0" in msg


def test_inertia_not_positive_definite():
    msg = _bad(lambda d: d["payload"].__setitem__("inertia_kgm2", [[0.066, 0, 0], [0, -0.066, 0], [0, 0, 0.1]]))
    assert "payload.inertia_kgm2" in msg and "positive definite" in msg


def test_inertia_not_symmetric():
    msg = _bad(lambda d: d["payload"].__setitem__("inertia_kgm2", [[0.066, 0.01, 0], [0, 0.066, 0], [0, 0, 0.1]]))
    assert "symmetric" in msg


def test_radius_beyond_platform():
    msg = _bad(lambda d: d["geometry"]["groups"][0].__setitem__("top_radius_m", 0.5))
    assert "geometry.groups[0].top_radius_m" in msg and "0.5" in msg and "<=" in msg


def test_unknown_key_lists_allowed():
    msg = _bad(lambda d: d["payload"].__setitem__("colour", "red"))
    assert "payload.colour" in msg and "unknown key" in msg and "mass_kg" in msg


def test_unknown_section():
    msg = _bad(lambda d: d.__setitem__("paylod", {}))
    assert "paylod" in msg and "unknown section" in msg


def test_fill_fraction_range():
    msg = _bad(lambda d: d["particles"].__setitem__("fill_fraction", 0.99))
    assert "particles.fill_fraction" in msg and "0.95" in msg


def test_nan_rejected():
    with pytest.raises(InputError, match="payload.mass_kg = nan: must be a finite number"):
        Payload(mass_kg=float("nan"))


def test_bad_toml_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[payload\nmass_kg = 1")
    with pytest.raises(InputError, match="not valid TOML"):
        load_design(path)
    with pytest.raises(InputError, match="cannot be read"):
        load_design(tmp_path / "missing.toml")


def test_partial_file_takes_defaults(tmp_path, design):
    path = tmp_path / "p.toml"
    save_design(dataclasses.replace(design, payload=Payload(mass_kg=12.0)), path)
    text = path.read_text()
    start = text.index("[top_platform]")
    end = text.index("[structure]")
    path.write_text(text[:start] + text[end:])  # drop top_platform, base_platform, leg sections
    loaded = load_design(path)
    assert loaded.payload.mass_kg == 12.0
    assert loaded.top_platform == design.top_platform
