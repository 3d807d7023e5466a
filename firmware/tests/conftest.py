"""Shared fixtures of the firmware tests: the native firmware library (classhil._fwlib) and an
I2C master that drives an emulated chip's register map the way the bus does."""
import pytest

from classhil._cffi import load


@pytest.fixture(scope="session")
def fw():
    return load("_fwlib")


class I2CMaster:
    """Bus-level transactions on a fw_regmap_t, in the order the TWI slave sees the events."""

    def __init__(self, ffi, lib, regmap):
        self.ffi, self.lib, self.rm = ffi, lib, regmap

    def write(self, sub, data):
        """START, address+W, SUB, data..., STOP."""
        buf = bytes(data)
        self.lib.fw_regmap_master_write(self.rm, sub, buf, len(buf))

    def read(self, sub, n):
        """START, address+W, SUB, repeated START, address+R, n bytes, STOP."""
        out = self.ffi.new("uint8_t[]", n)
        self.lib.fw_regmap_master_read(self.rm, sub, out, n)
        return list(out)

    def read1(self, reg):
        return self.read(reg, 1)[0]

    def read_xyz(self, out=0x28):
        """A driver's 6-byte burst of OUT_X_L..OUT_Z_H (auto-increment: MSb of SUB), as signed counts."""
        b = self.read(out | 0x80, 6)
        return [int.from_bytes(bytes(b[i:i + 2]), "little", signed=True) for i in (0, 2, 4)]


@pytest.fixture
def i2c_factory(fw):
    ffi, lib = fw
    return lambda regmap: I2CMaster(ffi, lib, regmap)
