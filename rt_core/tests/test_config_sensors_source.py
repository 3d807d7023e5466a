"""sensors.<name>.source: 'software' (rt_core's sensor model) or a [[devices]] entry with role sensor_emulator
(an Arduino emulating the sensor from classrt's TRUTH frames). The cross-reference is checked against the
host's checked [[devices]] table; an emulated sensor's software model is off in the flat form (classrt then
sends no SENSOR frames of it to the flight computer) and sensors.<name>_source names the link."""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from _sim_common import base_config  # noqa: E402

from classhil import config  # noqa: E402
from classhil._cffi import load  # noqa: E402
from classhil.config import ConfigError  # noqa: E402
from classhil.core import Simulation  # noqa: E402

ffi, lib = load("_core")
DEVICES = [{"name": "ard_mag", "port": "/dev/ttyUSB0", "role": "sensor_emulator"},
           {"name": "coilbox", "port": "/dev/ttyUSB1", "role": "helmholtz"}]


def _doc(**mag):
    d = base_config(sensors={"mag": {"enabled": True, **mag}, "gyro": {"enabled": True}})
    d["devices"] = [dict(x) for x in DEVICES]
    return d


def _flat_value(flat, key):
    return [ln.split(" = ", 1)[1] for ln in flat.splitlines() if ln.startswith(key + " = ")]


def test_arduino_source_turns_the_software_sensor_off_and_names_the_link():
    flat = config.to_flat(_doc(source="ard_mag", noise_std_nt=[30.0, 30.0, 30.0]))
    assert _flat_value(flat, "sensors.mag_enabled") == ["false"]
    assert _flat_value(flat, "sensors.mag_source") == ['"ard_mag"']
    assert _flat_value(flat, "sensors.gyro_enabled") == ["true"] and not _flat_value(flat, "sensors.gyro_source")
    noise = [float(x) for x in _flat_value(flat, "sensors.mag_noise_std")[0].strip("[]").split(",")]
    assert noise == pytest.approx([30e-9] * 3, rel=1e-12)     # the model's parameters are kept for the link
    assert _flat_value(flat, "links.ard_mag.role") == ['"sensor_emulator"']
    cfg, err = ffi.new("chl_sim_config_t *"), ffi.new("char[512]")
    assert lib.chl_config_parse(flat.encode(), cfg, err, 512) == 0, ffi.string(err).decode()
    sim = Simulation.from_flat(flat)
    with pytest.raises(ValueError, match="not enabled"):
        sim.read_sensor("mag")                      # no software magnetometer: nothing for the FC link
    sim.step(1)
    assert sim.read_sensor("gyro")[0] == 0
    # the default, and an explicit 'software', keep today's flat form
    assert config.to_flat(_doc()) == config.to_flat(_doc(source="software"))


def test_c_refuses_an_emulated_sensor_left_on():
    flat = config.to_flat(_doc(source="ard_mag")).replace("sensors.mag_enabled = false", "sensors.mag_enabled = true")
    cfg, err = ffi.new("chl_sim_config_t *"), ffi.new("char[512]")
    assert lib.chl_config_parse(flat.encode(), cfg, err, 512) == lib.CHL_E_RANGE
    assert ffi.string(err).decode().startswith('sensors.mag_enabled: the sensor is emulated on link "ard_mag"')


@pytest.mark.parametrize("src,words", [
    ("ard_gyro", ["no [[devices]] entry is named 'ard_gyro'", "such devices: ard_mag"]),
    ("coilbox", ["[[devices]] 'coilbox' has role 'helmholtz'", "role = \"sensor_emulator\""]),
    ("", ["expected 'software' or the name of a [[devices]] entry"]),
])
def test_bad_source_names_the_key_and_what_is_allowed(src, words):
    with pytest.raises(ConfigError) as e:
        config.to_flat(_doc(source=src))
    assert e.value.key == "sensors.mag.source"
    for w in words:
        assert w in str(e.value), str(e.value)


def test_no_devices_and_faults_on_an_emulated_sensor():
    d = _doc(source="ard_mag")
    del d["devices"]
    with pytest.raises(ConfigError, match=r"^sensors\.mag\.source: .*such devices: none"):
        config.to_flat(d)
    with pytest.raises(ConfigError, match=r"^sensors\.mag\.source: got 3 "):
        config.to_flat(_doc(source=3))


def test_faults_on_an_emulated_sensor_go_to_the_link():
    """Scheduled faults of an Arduino-sourced sensor are emitted (classrt sends them as FAULT frames,
    rt_core/app/hwsensors.c); the C reader accepts them on the sensor that is off because of its source,
    and still refuses them on a software sensor that is simply off."""
    flat = config.to_flat(_doc(source="ard_mag", faults=[{"kind": "dropout", "t_start_s": 1.0},
                                                         {"kind": "stuck", "t_start_s": 2.0, "duration_s": 0.5}]))
    assert _flat_value(flat, "sensors.mag_fault_kind") == ["[4.0, 1.0]"]
    assert _flat_value(flat, "sensors.mag_fault_hold") == ["[0.0, 1.0]"]
    cfg, err = ffi.new("chl_sim_config_t *"), ffi.new("char[512]")
    assert lib.chl_config_parse(flat.encode(), cfg, err, 512) == 0, ffi.string(err).decode()
    off = flat.replace('sensors.mag_source = "ard_mag"\n', "")
    assert lib.chl_config_parse(off.encode(), cfg, err, 512) == lib.CHL_E_RANGE
    assert ffi.string(err).decode().startswith("sensors.mag_fault_kind: faults scheduled on a disabled sensor")


@pytest.mark.parametrize("addr,ok", [(0x1E, True), (0x1C, True), (0x6B, False), (0x1D, False)])
def test_i2c_address_is_one_of_the_chips_strap_addresses(addr, ok):
    d = _doc(source="ard_mag", i2c_address=addr)
    if not ok:
        with pytest.raises(ConfigError, match=r"^sensors\.mag\.i2c_address: got 0x.. \(expected 0x1e or 0x1c"):
            config.to_flat(d)
        return
    flat = config.to_flat(d)
    assert _flat_value(flat, "sensors.mag_i2c_address") == [str(addr)]
    cfg, err = ffi.new("chl_sim_config_t *"), ffi.new("char[512]")
    assert lib.chl_config_parse(flat.encode(), cfg, err, 512) == 0, ffi.string(err).decode()
    # the C reader checks it too, naming the key
    bad = flat.replace(f"sensors.mag_i2c_address = {addr}", "sensors.mag_i2c_address = 107")
    assert lib.chl_config_parse(bad.encode(), cfg, err, 512) == lib.CHL_E_RANGE
    assert ffi.string(err).decode().startswith("sensors.mag_i2c_address: must be 0x1E or 0x1C")


def test_hardware_only_keys_name_the_key():
    with pytest.raises(ConfigError, match=r"^sensors\.mag\.i2c_address: only for a sensor an Arduino emulates"):
        config.to_flat(_doc(i2c_address=0x1E))
    with pytest.raises(ConfigError, match=r"^sensors\.mag\.seed: got 4294967296 \(at most 4294967295"):
        config.to_flat(_doc(source="ard_mag", seed=2**32))
