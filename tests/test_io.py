"""Design TOML files: round trip, defaults, unknown keys and bad values."""

import dataclasses
import math

import pytest

import swgjax


def test_round_trip(tmp_path):
    d = dataclasses.replace(
        swgjax.seed_design(), module=0.5, z_flex=100, z_circular=102, pressure_angle=math.radians(25), wave_generator="cosine"
    )
    path = tmp_path / "d.toml"
    swgjax.save_design(d, path)
    assert swgjax.load_design(path) == d
    assert set(swgjax.design_to_dict(d)) == set(swgjax.TOML_KEYS)


def test_missing_keys_take_seed_values_and_angles_are_degrees(tmp_path):
    path = tmp_path / "d.toml"
    path.write_text('pressure_angle_deg = 25.0\nroller_angle_deg = 20\nwave_generator = "four_roller"\n')
    d = swgjax.load_design(path)
    assert d.pressure_angle == pytest.approx(math.radians(25.0))
    assert d.roller_angle == pytest.approx(math.radians(20.0))
    assert d.module == swgjax.seed_design().module


@pytest.mark.parametrize(
    "text,fragment",
    [
        ("pressure_angle = 0.3\n", "unknown design key 'pressure_angle'"),
        ("", "the design file is empty"),
        ("z_flex = 140.5\n", "z_flex=140.5"),
        ('module = "big"\n', "module='big'"),
        ("deformation = -1.0\n", "deformation=-1"),
        ("module = \n", "not a valid TOML file"),
    ],
)
def test_bad_files(tmp_path, text, fragment):
    path = tmp_path / "d.toml"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        swgjax.load_design(path)
    assert fragment in str(info.value)
    assert str(path) in str(info.value)
