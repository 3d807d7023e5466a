"""[sensors.mag] and [sensors.gyro]: the software sensors of runs without an Arduino. The model is the
firmware's own (firmware/lib/sensor_model, compiled into rt_core); here only units are converted:
the magnetometer keys are in nT, the gyroscope keys in deg/s, rates in Hz and delays in ms; the flat form
holds SI (T, rad/s) and microseconds."""
from __future__ import annotations

import math

from .schema import ConfigError, Field, Section, register_section

NT = 1e-9
DPS = math.pi / 180.0


def _fields(unit, lsb_default):
    u = {"nt": "nT", "dps": "deg/s"}[unit]
    return [
        Field("enabled", "bool", "", False),
        Field(f"lsb_{unit}", "float", f"{u} per count", lsb_default, positive=True),
        Field("count_min", "int", "counts", -32768, (-2**31, 2**31 - 1)),
        Field("count_max", "int", "counts", 32767, (-2**31, 2**31 - 1)),
        Field(f"bias_{unit}", "vec", u, [0.0, 0.0, 0.0], n=3),
        Field("scale", "vec", "dimensionless (0 = perfect)", [0.0, 0.0, 0.0], n=3),
        Field("misalign", "mat3", "dimensionless", [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]),
        Field(f"noise_std_{unit}", "vec", u, [0.0, 0.0, 0.0], n=3),
        Field("odr_hz", "float", "Hz (0 = one sample per step)", 100.0, (0.0, 1e6)),
        Field("latency_ms", "float", "ms", 0.0, (0.0, 1e6)),
        Field("seed", "int", "", 1, (0, 2**53)),
    ]


MAG = Section("sensors.mag", _fields("nt", 1e5 / 6842.0), doc="LIS3MDL-like, +-4 gauss by default")
GYRO = Section("sensors.gyro", _fields("dps", 8.75e-3), doc="L3GD20H-like, 245 deg/s by default")


def _emit_one(name, sec, unit, si, v):
    t = sec.check_table(f"sensors.{name}", v)
    if t["count_min"] >= t["count_max"]:
        raise ConfigError(f"sensors.{name}.count_max", "must be greater than count_min")
    for k in (f"noise_std_{unit}",):
        if any(x < 0 for x in t[k]):
            raise ConfigError(f"sensors.{name}.{k}", "must be >= 0")
    odr_us = 0 if t["odr_hz"] == 0 else int(round(1e6 / t["odr_hz"]))
    p = f"sensors.{name}_"
    return [(p + "enabled", t["enabled"]), (p + "lsb", t[f"lsb_{unit}"] * si),
            (p + "count_range", [float(t["count_min"]), float(t["count_max"])]),
            (p + "bias", [x * si for x in t[f"bias_{unit}"]]), (p + "scale", t["scale"]),
            (p + "misalign", [x for row in t["misalign"] for x in row]),
            (p + "noise_std", [x * si for x in t[f"noise_std_{unit}"]]),
            (p + "odr_us", odr_us), (p + "latency_us", int(round(t["latency_ms"] * 1e3))), (p + "seed", t["seed"])]


def _emit(v, ctx):
    return _emit_one("mag", MAG, "nt", NT, v["mag"]) + _emit_one("gyro", GYRO, "dps", DPS, v["gyro"])


SENSORS = register_section(Section("sensors", [
    Field("mag", "any", "table [sensors.mag]", {}),
    Field("gyro", "any", "table [sensors.gyro]", {}),
], emit=_emit, order=60, doc="software sensors through the firmware's sensor model"))
