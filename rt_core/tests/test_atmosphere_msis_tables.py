"""NRLMSISE-00 coefficient tables (rt_core/src/nrlmsise00_data.c) against the model's published
parameter set as NRL's Fortran holds it: the REAL*4 COMMON blocks /PARM7/, /LOWER7/ and /MAVG7/
(BLOCK DATA GTD7BK) of pymsis's compiled NRLMSISE-00 (module msis00f), read from the shared
object's ELF symbol table. Every C literal must convert to exactly the stored REAL*4 value, and the
literals must carry the Fortran DATA statements' 6 significant digits (so the C doubles are the
published decimals, not float32 approximations).
"""
import re
import struct
from pathlib import Path

import numpy as np
import pymsis.msis00f

DATA_C = Path(__file__).resolve().parents[1] / "src" / "nrlmsise00_data.c"
# C array name -> (COMMON block symbol, first element, element count), in the blocks' storage order
LAYOUT = {
    "chl_msis_pt": ("parm7_", 0, 150), "chl_msis_pd": ("parm7_", 150, 1350), "chl_msis_ps": ("parm7_", 1500, 150),
    "chl_msis_pdl": ("parm7_", 1650, 50), "chl_msis_ptl": ("parm7_", 1700, 400),
    "chl_msis_pma": ("parm7_", 2100, 1000), "chl_msis_sam": ("parm7_", 3100, 100),
    "chl_msis_ptm": ("lower7_", 0, 10), "chl_msis_pdm": ("lower7_", 10, 80), "chl_msis_pavgm": ("mavg7_", 0, 10),
}


def _elf_symbols(path, names):
    """{name: (file offset, size)} of data symbols in an ELF64 little-endian shared object."""
    b = path.read_bytes()
    assert b[:4] == b"\x7fELF" and b[4] == 2 and b[5] == 1, f"{path}: not an ELF64 little-endian file"
    shoff, = struct.unpack_from("<Q", b, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", b, 0x3A)
    secs = [struct.unpack_from("<IIQQQQIIQQ", b, shoff + i * shentsize) for i in range(shnum)]
    found = {}
    for sh in secs:
        if sh[1] not in (2, 11):   # SHT_SYMTAB, SHT_DYNSYM
            continue
        strtab = secs[sh[6]]
        for off in range(sh[4], sh[4] + sh[5], sh[9]):
            st_name, _, _, st_shndx, st_value, st_size = struct.unpack_from("<IBBHQQ", b, off)
            end = b.index(b"\0", strtab[4] + st_name)
            name = b[strtab[4] + st_name:end].decode()
            if name in names and 0 < st_shndx < shnum:
                sec = secs[st_shndx]
                found[name] = (sec[4] + st_value - sec[3], st_size)
    return b, found


def _fortran_tables():
    so = Path(pymsis.msis00f.__file__)
    b, sym = _elf_symbols(so, {"parm7_", "lower7_", "mavg7_"})
    assert set(sym) == {"parm7_", "lower7_", "mavg7_"}, sym
    out = {}
    for name, (off, size) in sym.items():
        out[name] = np.frombuffer(b[off:off + size], dtype="<f4")
    return out


def _c_tables():
    text = DATA_C.read_text()
    tables = {}
    for m in re.finditer(r"const double (chl_msis_\w+)(?:\[\d+\])+ = \{(.*?)\};", text, re.S):
        tables[m.group(1)] = re.findall(r"-?\d\.\d+E[+-]\d\d", m.group(2))
    return tables


def test_every_table_equals_the_fortran_block_data():
    fortran, c = _fortran_tables(), _c_tables()
    assert fortran["parm7_"].size >= 3200 and fortran["lower7_"].size == 90 and fortran["mavg7_"].size == 10
    assert set(c) == set(LAYOUT)
    for name, (block, first, n) in LAYOUT.items():
        lits = c[name]
        assert len(lits) == n, (name, len(lits))
        ref = fortran[block][first:first + n]
        got = np.array([float(x) for x in lits], dtype=np.float32)
        bad = np.flatnonzero(got != ref)
        assert bad.size == 0, f"{name}: {bad.size} values differ, first at [{bad[:1]}]: {lits[bad[0]]} vs {ref[bad[0]]}"
        # six significant digits, as the Fortran DATA statements
        assert all(len(x.split("E")[0].lstrip("-").replace(".", "")) == 6 for x in lits), name
