"""Every configuration error names its key, for every key (issue 4: "name the key in every error").

- Python (classhil.config): every field of every registered table section, given a value no field kind
  accepts (a table), is rejected with a ConfigError whose key is exactly that field's dotted key.
- C (chl_config_parse, the flat form classrt reads): every canonical flat key, given a malformed value,
  is rejected with an error message that starts with that key.
"""
import copy
import os
import re
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from _sim_common import base_config  # noqa: E402

from classhil import config  # noqa: E402
from classhil._cffi import load  # noqa: E402
from classhil.config import ConfigError  # noqa: E402
from classhil.config.schema import sections  # noqa: E402

ffi, lib = load("_core")
config.validate(base_config())              # imports every *_sections module (registers the sections)

TABLE_FIELDS = [(s.name, f.name) for s in sections().values() if not s.array
                for f in s.fields if f.kind != "any"]


@pytest.mark.parametrize("section,key", TABLE_FIELDS)
def test_python_error_names_the_key(section, key):
    doc = copy.deepcopy(base_config())
    doc.setdefault(section, {})[key] = {"not": "a value"}
    with pytest.raises(ConfigError) as e:
        config.validate(doc)
    assert e.value.key == f"{section}.{key}"
    assert str(e.value).startswith(f"{section}.{key}: ")


def _c_keys():
    src = open(os.path.join(os.path.dirname(__file__), "..", "src", "config.c")).read()
    keys = re.findall(r'^\s+\{ "([a-z0-9_.]+)", K_', src, re.M)
    for sensor in ("mag", "gyro"):
        keys += [f"sensors.{sensor}{suffix}" for suffix in re.findall(r'"sensors\." name "(_[a-z_]+)"', src)]
    return sorted(set(k for k in keys if not k.endswith(".")))


C_KEYS = _c_keys()


def test_c_key_list_is_complete():
    assert len(C_KEYS) > 60 and "sensors.gyro_latency_us" in C_KEYS and "ext.torque_nm" in C_KEYS


@pytest.mark.parametrize("key", C_KEYS)
@pytest.mark.parametrize("bad", ["{ bad }", '[1, 2, "x"]', '"no closing quote'])
def test_c_error_names_the_key(key, bad):
    lines = [ln for ln in config.to_flat(base_config()).splitlines() if not ln.startswith(key + " ")]
    text = "\n".join(lines) + f"\n{key} = {bad}\n"   # no key of any kind accepts these values
    cfg = ffi.new("chl_sim_config_t *")
    err = ffi.new("char[512]")
    rc = lib.chl_config_parse(text.encode(), cfg, err, 512)
    msg = ffi.string(err).decode()
    assert rc != 0
    assert re.match(rf"line \d+: {re.escape(key)}: ", msg), msg
