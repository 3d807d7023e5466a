#!/usr/bin/env python3
"""Generate the IGRF coefficient tables of rt_core from the official IAGA .SHC files.

Inputs (shipped in the project, copied unchanged from the IAGA/BGS distribution):
    rt_core/data/igrf/IGRF13.SHC, rt_core/data/igrf/IGRF14.SHC
Outputs (committed, never edited by hand):
    rt_core/src/igrf_coeffs.h   internal header: table layout
    rt_core/src/igrf_coeffs.c   main-field coefficients at every 5-year epoch, secular variation,
                                and the constants of the Schmidt Legendre recursion

An IGRF .SHC file lists the Gauss coefficients at every 5-year epoch and, as its last column, the
field predicted at the end of the model from the secular-variation (SV) coefficients (degree 1..8;
degrees 9..13 are held constant). The generator keeps the epochs up to the last main-field model
and turns the last column back into the SV coefficients (nT/yr), so the C code applies the SV
exactly as the IGRF definition says; it checks that degrees above 8 carry no SV.

Usage:
    igrf_gen.py           write the outputs
    igrf_gen.py --check   exit 1 if the committed outputs differ from what the inputs generate
"""
import hashlib
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "rt_core" / "data" / "igrf"
OUT_C = ROOT / "rt_core" / "src" / "igrf_coeffs.c"
OUT_H = ROOT / "rt_core" / "src" / "igrf_coeffs.h"
NMAX = 13
SV_NMAX = 8
NGH = (NMAX + 1) ** 2 - 1  # g_n0, then g_nm, h_nm for m = 1..n, for n = 1..NMAX (SHC order)
MODELS = [("igrf13", "IGRF13.SHC"), ("igrf14", "IGRF14.SHC")]


class ShcError(ValueError):
    pass


def shc_keys(nmax):
    """(n, m) in SHC row order; m < 0 is the h coefficient of order |m|."""
    keys = []
    for n in range(1, nmax + 1):
        keys.append((n, 0))
        for m in range(1, n + 1):
            keys += [(n, m), (n, -m)]
    return keys


def _floats(fields, where):
    try:
        return [float(f) for f in fields]
    except ValueError as e:
        raise ShcError(f"{where}: not a number ({e})") from None


def parse_shc(path):
    """Parse an .SHC file strictly: returns (times, {(n, m): [values per time]}, end_year)."""
    lines = path.read_text().splitlines()
    rows = [(i + 1, ln.split()) for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")]
    if len(rows) < 3:
        raise ShcError(f"{path.name}: too short to be an .SHC file")
    (hl, head), (tl, tfields) = rows[0], rows[1]
    if len(head) < 7:
        raise ShcError(f"{path.name}:{hl}: header needs N_MIN N_MAX N_TIMES SP_ORDER N_STEPS START END")
    try:
        nmin, nmax, ntimes = (int(x) for x in head[:3])
    except ValueError:
        raise ShcError(f"{path.name}:{hl}: N_MIN, N_MAX, N_TIMES must be integers") from None
    start, end = _floats(head[5:7], f"{path.name}:{hl}")
    if (nmin, nmax) != (1, NMAX):
        raise ShcError(f"{path.name}:{hl}: degrees {nmin}..{nmax}, expected 1..{NMAX}")
    times = _floats(tfields, f"{path.name}:{tl}")
    if len(times) != ntimes:
        raise ShcError(f"{path.name}:{tl}: {len(times)} epochs, header says {ntimes}")
    if times[0] != start or times[-1] != end:
        raise ShcError(f"{path.name}:{tl}: epochs {times[0]}..{times[-1]} differ from header {start}..{end}")
    step = times[1] - times[0]
    for k, t in enumerate(times):
        if abs(t - (start + k * step)) > 1e-9:
            raise ShcError(f"{path.name}:{tl}: epoch {t} breaks the {step}-year spacing")
    coeffs = {}
    for ln, f in rows[2:]:
        where = f"{path.name}:{ln}"
        try:
            n, m = int(f[0]), int(f[1])
        except (ValueError, IndexError):
            raise ShcError(f"{where}: a row must start with integer degree and order") from None
        if not (1 <= n <= NMAX and abs(m) <= n):
            raise ShcError(f"{where}: degree/order ({n}, {m}) out of range")
        # The IAGA files give the h row of order m > 0 as a second row "n m"; some tools write "n -m".
        if m > 0 and (n, m) in coeffs:
            m = -m
        if (n, m) in coeffs:
            raise ShcError(f"{where}: duplicate row ({n}, {m})")
        vals = _floats(f[2:], where)
        if len(vals) != ntimes:
            raise ShcError(f"{where}: {len(vals)} values, expected {ntimes}")
        coeffs[(n, m)] = vals
    missing = [k for k in shc_keys(NMAX) if k not in coeffs]
    if missing:
        raise ShcError(f"{path.name}: missing rows {missing[:5]}")
    return times, coeffs, end


def model_tables(path):
    """Main-field epochs, per-epoch flat coefficients and the SV (nT/yr) after the last epoch."""
    times, coeffs, end = parse_shc(path)
    keys = shc_keys(NMAX)
    dt = times[-1] - times[-2]
    main = [[coeffs[k][j] for k in keys] for j in range(len(times) - 1)]
    # Rounded to 1e-6 nT/yr: removes the binary noise of the division and recovers the published
    # SV values (0.1 nT/yr), while changing the field by under 1e-5 nT.
    sv = [round((coeffs[k][-1] - coeffs[k][-2]) / dt, 6) + 0.0 for k in keys]
    for k, s in zip(keys, sv):
        if k[0] > SV_NMAX and s != 0.0:
            raise ShcError(f"{path.name}: row {k}: degree above {SV_NMAX} has secular variation {s}")
    return dict(epoch0=times[0], step=times[1] - times[0], end=end, main=main, sv=sv,
                sha256=hashlib.sha256(path.read_bytes()).hexdigest())


def recursion_constants():
    """Constants of the Schmidt semi-normalised Legendre recursions used by igrf.c.

    P_n^m = A cos(t) P_{n-1}^m - B P_{n-2}^m with A = (2n-1)/sqrt(n^2-m^2), B = sqrt((n-1)^2-m^2)/sqrt(n^2-m^2);
    dP_n^m/dt = n cos(t) R_n^m - E R_{n-1}^m with R = P/sin(t) (m >= 1) and E = sqrt(n^2-m^2);
    P_m^m = F_m sin(t) P_{m-1}^{m-1}, F_1 = 1, F_m = sqrt((2m-1)/(2m));
    dP_n^0/dt = -K_n sin(t) R_n^1, K_n = sqrt(n(n+1)/2).
    """
    A = [[0.0] * (NMAX + 1) for _ in range(NMAX + 1)]
    B = [[0.0] * (NMAX + 1) for _ in range(NMAX + 1)]
    E = [[0.0] * (NMAX + 1) for _ in range(NMAX + 1)]
    for n in range(1, NMAX + 1):
        for m in range(0, n + 1):
            E[n][m] = math.sqrt(n * n - m * m)
            if m < n:
                A[n][m] = (2 * n - 1) / E[n][m]
                B[n][m] = math.sqrt((n - 1) ** 2 - m * m) / E[n][m]
    F = [0.0, 1.0] + [math.sqrt((2 * m - 1) / (2 * m)) for m in range(2, NMAX + 1)]
    K = [math.sqrt(n * (n + 1) / 2) for n in range(NMAX + 1)]
    return A, B, E, F, K


def _num(x):
    return repr(float(x))


def _row(vals, per_line=8, indent="    "):
    chunks = [", ".join(_num(v) for v in vals[i:i + per_line]) for i in range(0, len(vals), per_line)]
    return (",\n" + indent).join(chunks)


def _matrix(name, rows):
    body = ",\n".join("    {" + ", ".join(_num(v) for v in r) + "}" for r in rows)
    return f"const double {name}[CHL_IGRF_NMAX + 1][CHL_IGRF_NMAX + 1] = {{\n{body}\n}};\n"


BANNER = "/* GENERATED by rt_core/gen/igrf_gen.py from the official IAGA files in rt_core/data/igrf/; do not edit.\n" \
         " * Regenerate with `python rt_core/gen/igrf_gen.py`; `make test` fails when this file is stale. */\n"


def render_header():
    return BANNER + f"""#ifndef CHL_IGRF_COEFFS_H
#define CHL_IGRF_COEFFS_H

#define CHL_IGRF_NMAX {NMAX}     /* highest degree of the main field */
#define CHL_IGRF_SV_NMAX {SV_NMAX}   /* highest degree of the secular variation */
#define CHL_IGRF_NGH {NGH}     /* coefficients per epoch, in .SHC row order: g_n0, then g_nm, h_nm (m = 1..n) */

/* One IGRF generation: main field at epoch0 + k*step (k < n_epochs), SV after the last epoch to year_end. */
typedef struct {{
    double epoch0, step, year_end;
    int n_epochs;
    const double (*gh)[CHL_IGRF_NGH]; /* [n_epochs][CHL_IGRF_NGH], nT */
    const double *sv;                 /* [CHL_IGRF_NGH], nT/yr */
}} chl_igrf_table_t;

extern const chl_igrf_table_t chl_igrf13_table, chl_igrf14_table;

/* Recursion constants of the Schmidt semi-normalised Legendre functions (see igrf_gen.py). */
extern const double chl_igrf_rec_a[CHL_IGRF_NMAX + 1][CHL_IGRF_NMAX + 1];
extern const double chl_igrf_rec_b[CHL_IGRF_NMAX + 1][CHL_IGRF_NMAX + 1];
extern const double chl_igrf_rec_e[CHL_IGRF_NMAX + 1][CHL_IGRF_NMAX + 1];
extern const double chl_igrf_rec_f[CHL_IGRF_NMAX + 1];
extern const double chl_igrf_rec_k[CHL_IGRF_NMAX + 1];

#endif /* CHL_IGRF_COEFFS_H */
"""


def render_source(models):
    out = [BANNER, '#include "igrf_coeffs.h"\n']
    for name, fname in MODELS:
        t = models[name]
        ne = len(t["main"])
        out.append(f"\n/* {fname} (sha256 {t['sha256']}): {ne} epochs {t['epoch0']:.1f}.."
                   f"{t['epoch0'] + (ne - 1) * t['step']:.1f}, SV to {t['end']:.1f} */\n")
        out.append(f"static const double {name}_gh[{ne}][CHL_IGRF_NGH] = {{\n")
        for j, row in enumerate(t["main"]):
            out.append(f"  {{ /* {t['epoch0'] + j * t['step']:.1f} */\n    {_row(row)}}},\n")
        out.append("};\n")
        out.append(f"static const double {name}_sv[CHL_IGRF_NGH] = {{\n    {_row(t['sv'])}}};\n")
        out.append(f"const chl_igrf_table_t chl_{name}_table = {{ {_num(t['epoch0'])}, {_num(t['step'])}, "
                   f"{_num(t['end'])}, {ne}, {name}_gh, {name}_sv }};\n")
    A, B, E, F, K = recursion_constants()
    out.append("\n")
    out.append(_matrix("chl_igrf_rec_a", A))
    out.append(_matrix("chl_igrf_rec_b", B))
    out.append(_matrix("chl_igrf_rec_e", E))
    out.append(f"const double chl_igrf_rec_f[CHL_IGRF_NMAX + 1] = {{\n    {_row(F)}}};\n")
    out.append(f"const double chl_igrf_rec_k[CHL_IGRF_NMAX + 1] = {{\n    {_row(K)}}};\n")
    return "".join(out)


def generate():
    models = {name: model_tables(DATA / fname) for name, fname in MODELS}
    return {OUT_H: render_header(), OUT_C: render_source(models)}


def main(argv):
    try:
        outputs = generate()
    except (ShcError, OSError) as e:
        sys.exit(f"igrf_gen: {e}")
    if argv == ["--check"]:
        stale = [p for p, text in outputs.items() if not p.exists() or p.read_text() != text]
        if stale:
            names = ", ".join(str(p.relative_to(ROOT)) for p in stale)
            sys.exit(f"igrf_gen --check: {names} stale; run `python rt_core/gen/igrf_gen.py`")
        print("igrf_gen --check: generated IGRF tables are up to date")
        return
    if argv:
        sys.exit("usage: igrf_gen.py [--check]")
    for p, text in outputs.items():
        p.write_text(text)
        print(f"igrf_gen: wrote {p.relative_to(ROOT)}")


if __name__ == "__main__":
    main(sys.argv[1:])
