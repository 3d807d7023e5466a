"""Loads a cffi extension module, with a clear message when it has not been built."""
import importlib


def load(name):
    try:
        mod = importlib.import_module(f"classhil.{name}")
    except ImportError as e:  # pragma: no cover - a setup problem, not a code path
        raise ImportError(
            f"classhil.{name} is not built ({e}); run `make setup` (or `python host/build_cffi.py {name}`)"
        ) from e
    return mod.ffi, mod.lib
