"""Configuration files validate into typed objects, and errors name file, key and expectation."""

import pytest

from oswec_ros.config import (CONFIG_DIR, ConfigError, DeviceConfig, load_device, load_sites,
                              load_yaml)

DEVICE_YAML = """
name: t
water_depth: 10.9
flap: {width: 18.0, thickness: 1.8, freeboard: 2.1, hinge_height: 2.0}
mass: {mass: 127000.0, cog_z: -3.9, pitch_inertia_cog: 1.85e6}
"""


def write(tmp_path, text, name="dev.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_reference_device_inertia_moves_to_the_hinge():
    dev = load_device(CONFIG_DIR / "devices" / "wecsim_oswec.yaml")
    assert dev.hinge_z == pytest.approx(-8.9)
    # parallel-axis rule: 1.85e6 + 127000 * 5^2 (capytaine notes: 5.025e6 kg m^2)
    assert dev.pitch_inertia_hinge == pytest.approx(5.025e6)
    assert dev.pto.damping == 12000.0


def test_sites_have_the_studys_boxes():
    sites = load_sites()
    assert [s.name for s in sites.sites] == ["Anzali", "Nowshahr", "Amirabad"]
    nowshahr = sites.site("nowshahr").box
    assert (nowshahr.lon_min, nowshahr.lat_max) == (51.30, 37.00)
    assert nowshahr.contains(51.5, 36.8) and not nowshahr.contains(49.5, 37.6)


def test_wrong_type_names_file_key_and_value(tmp_path):
    p = write(tmp_path, DEVICE_YAML.replace("width: 18.0", "width: wide"))
    with pytest.raises(ConfigError) as e:
        load_device(p)
    msg = str(e.value)
    assert str(p) in msg and "flap.width" in msg and "'wide'" in msg and "number" in msg


def test_missing_key(tmp_path):
    p = write(tmp_path, DEVICE_YAML.replace("water_depth: 10.9\n", ""))
    with pytest.raises(ConfigError, match=r"water_depth: Field required"):
        load_device(p)


def test_unknown_key(tmp_path):
    p = write(tmp_path, DEVICE_YAML + "colour: red\n")
    with pytest.raises(ConfigError, match=r"colour: unknown key"):
        load_device(p)


def test_negative_size(tmp_path):
    p = write(tmp_path, DEVICE_YAML.replace("width: 18.0", "width: -3"))
    with pytest.raises(ConfigError, match=r"flap.width: Input should be greater than 0 \(got -3\)"):
        load_device(p)


def test_hinge_above_the_surface(tmp_path):
    p = write(tmp_path, DEVICE_YAML.replace("hinge_height: 2.0", "hinge_height: 12.0"))
    with pytest.raises(ConfigError, match=r"hinge_height .* must be below the surface"):
        load_device(p)


def test_malformed_yaml_names_the_line(tmp_path):
    p = write(tmp_path, "name: t\nflap: {width: 18\n  mass: [\n")
    with pytest.raises(ConfigError, match=r"dev.yaml: line \d+, column \d+: malformed YAML"):
        load_device(p)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="no such configuration file"):
        load_yaml(tmp_path / "nope.yaml", DeviceConfig)


def test_unknown_site():
    with pytest.raises(ConfigError, match="unknown site 'Baku'; known sites: Anzali, Nowshahr, Amirabad"):
        load_sites().site("Baku")
