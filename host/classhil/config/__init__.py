"""classhil.config: the run configuration (TOML), its one schema, and the canonical flat form.

    from classhil import config
    ctx  = config.validate(toml_dict)          # checks every key; ConfigError names the key
    text = config.to_flat(toml_dict)           # the canonical flat text for rt_core / classrt
    text = config.load_flat("examples/paper_spin.toml")

The flat form is one ``section.key = value`` line per value (numbers, "strings", true/false, arrays of
numbers), itself valid TOML; rt_core's ``chl_config_parse`` reads it (and ignores sections it does not own),
and classrt reads the same text from ``--config FILE``. Units are in the user-facing key names
(``omega_deg_s``, ``max_speed_rpm``, ``t_start_min``); vectors given in another frame (ECI, ECEF, LVLH,
body) are converted to the canonical frames by rt_core's functions through ``classhil._core``.

Sections of the simulation (module ``classhil.config.sim_sections``): [sim], [orbit], [eop], [environment],
[torques], [spacecraft] (+ [[spacecraft.plates]]), [attitude], [[coils]], [[wheels]], [[external_torques]],
[sensors] (``classhil.config.sensor_sections``). rt_core/DESIGN.md lists every key.

Adding a section from another module (e.g. the host's [fsw], [devices], [telemetry], [logging]) needs
no edit here or in the simulation's modules:

    # classhil/config/fsw_sections.py
    from .schema import Field, Section, register_section
    def _emit(v, ctx):                              # v: the checked table; ctx.values: all sections
        return [("fsw.mode", v["mode"]), ("fsw.period_s", v["period_s"])]
    register_section(Section("fsw", [
        Field("mode", "str", "", "detumble", ["detumble", "pointing"]),
        Field("period_s", "float", "s", 7.0, positive=True),
    ], emit=_emit, order=200))

Every module of this package whose name ends in ``_sections`` is imported on first use, so dropping the
file in is enough (a module elsewhere can be listed in SECTION_MODULES, or imported before validating).
``emit`` returns the
flat pairs the section's readers need (flat keys under the section's own prefix: chl_config_parse skips
sections it does not own); ``emit=None`` keeps a section Python-only. Array-of-tables sections use
``Section(..., array=True)``. Field kinds: float, int, bool, str (allowed=[...]), vec (n=...), mat3,
strlist, any; ``allowed=(lo, hi)`` is a closed range, ``positive=True`` requires > 0; a Field without a
default is required. Every error a Field raises names the key, the allowed values and the unit.
"""
from __future__ import annotations

import importlib
import pkgutil
import tomllib
from pathlib import Path

from .schema import ConfigError, Context, Field, Section, emit_flat, format_flat, register_section, sections

# Modules elsewhere that register sections (this package's own *_sections modules are found by name).
SECTION_MODULES: list[str] = []

_loaded = False


def _section_modules():
    """This package's modules named *_sections, by name (import order does not matter: each Section has its
    own `order`), then SECTION_MODULES."""
    own = sorted(f"{__name__}.{m.name}" for m in pkgutil.iter_modules(__path__) if m.name.endswith("_sections"))
    return own + [m for m in SECTION_MODULES if m not in own]


def _load_sections():
    global _loaded
    if not _loaded:
        for m in _section_modules():
            try:
                importlib.import_module(m)
            except ModuleNotFoundError as e:
                if e.name != m:   # a real import error inside the module
                    raise
        _loaded = True


def read_toml(path) -> dict:
    p = Path(path)
    try:
        with p.open("rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(str(p), f"not valid TOML: {e}") from None
    except OSError as e:
        raise ConfigError(str(p), f"cannot read: {e.strerror}") from None


def validate(doc: dict, base_dir=None) -> Context:
    _load_sections()
    from .schema import validate as _validate
    return _validate(doc, base_dir)


def to_flat(doc: dict, base_dir=None) -> str:
    """Validates doc and returns the canonical flat text."""
    ctx = validate(doc, base_dir)
    return format_flat(emit_flat(ctx))


def load_flat(path) -> str:
    p = Path(path)
    return to_flat(read_toml(p), base_dir=p.parent)


__all__ = ["ConfigError", "Context", "Field", "Section", "register_section", "sections", "validate", "to_flat",
           "load_flat", "read_toml", "SECTION_MODULES"]
