"""NRLMSISE-00 (rt_core/src/nrlmsise00.c) against the published check values of the reference code.

The 17 cases of the NRLMSISE-00 test driver (Brodowski's C package nrlmsise-00_test.c, release
20041227, whose printed output equals NRL's Fortran driver except for the 1e-42 anomalous-oxygen
value of case 4, noted in the package): GTD7, CGS units, switch 0 off and switches 1..23 on, cases
16-17 with switch 9 = -1 and an ap array of 100s. Values are printed with 7 significant digits, so
agreement is required to 1e-6 relative (half a unit in the 7th digit is <= 5e-7).
"""
import numpy as np
import pytest

from classhil.core import atmosphere

# columns: He, O, N2, O2, Ar, rho (g/cm^3), H, N, anomalous O (cm^-3), T_exo, T (K)
REF = np.array([
    [6.665177E+05, 1.138806E+08, 1.998211E+07, 4.022764E+05, 3.557465E+03, 4.074714E-15, 3.475312E+04, 4.095913E+06, 2.667273E+04, 1.250540E+03, 1.241416E+03],
    [3.407293E+06, 1.586333E+08, 1.391117E+07, 3.262560E+05, 1.559618E+03, 5.001846E-15, 4.854208E+04, 4.380967E+06, 6.956682E+03, 1.166754E+03, 1.161710E+03],
    [1.123767E+05, 6.934130E+04, 4.247105E+01, 1.322750E-01, 2.618848E-05, 2.756772E-18, 2.016750E+04, 5.741256E+03, 2.374394E+04, 1.239892E+03, 1.239891E+03],
    [5.411554E+07, 1.918893E+11, 6.115826E+12, 1.225201E+12, 6.023212E+10, 3.584426E-10, 1.059880E+07, 2.615737E+05, 2.819879E-42, 1.027318E+03, 2.068878E+02],
    [1.851122E+06, 1.476555E+08, 1.579356E+07, 2.633795E+05, 1.588781E+03, 4.809630E-15, 5.816167E+04, 5.478984E+06, 1.264446E+03, 1.212396E+03, 1.208135E+03],
    [8.673095E+05, 1.278862E+08, 1.822577E+07, 2.922214E+05, 2.402962E+03, 4.355866E-15, 3.686389E+04, 3.897276E+06, 2.667273E+04, 1.220146E+03, 1.212712E+03],
    [5.776251E+05, 6.979139E+07, 1.236814E+07, 2.492868E+05, 1.405739E+03, 2.470651E-15, 5.291986E+04, 1.069814E+06, 2.667273E+04, 1.116385E+03, 1.112999E+03],
    [3.740304E+05, 4.782720E+07, 5.240380E+06, 1.759875E+05, 5.501649E+02, 1.571889E-15, 8.896776E+04, 1.979741E+06, 9.121815E+03, 1.031247E+03, 1.024848E+03],
    [6.748339E+05, 1.245315E+08, 2.369010E+07, 4.911583E+05, 4.578781E+03, 4.564420E-15, 3.244595E+04, 5.370833E+06, 2.667273E+04, 1.306052E+03, 1.293374E+03],
    [5.528601E+05, 1.198041E+08, 3.495798E+07, 9.339618E+05, 1.096255E+04, 4.974543E-15, 2.686428E+04, 4.889974E+06, 2.805445E+04, 1.361868E+03, 1.347389E+03],
    [1.375488E+14, 0.000000E+00, 2.049687E+19, 5.498695E+18, 2.451733E+17, 1.261066E-03, 0.000000E+00, 0.000000E+00, 0.000000E+00, 1.027318E+03, 2.814648E+02],
    [4.427443E+13, 0.000000E+00, 6.597567E+18, 1.769929E+18, 7.891680E+16, 4.059139E-04, 0.000000E+00, 0.000000E+00, 0.000000E+00, 1.027318E+03, 2.274180E+02],
    [2.127829E+12, 0.000000E+00, 3.170791E+17, 8.506280E+16, 3.792741E+15, 1.950822E-05, 0.000000E+00, 0.000000E+00, 0.000000E+00, 1.027318E+03, 2.374389E+02],
    [1.412184E+11, 0.000000E+00, 2.104370E+16, 5.645392E+15, 2.517142E+14, 1.294709E-06, 0.000000E+00, 0.000000E+00, 0.000000E+00, 1.027318E+03, 2.795551E+02],
    [1.254884E+10, 0.000000E+00, 1.874533E+15, 4.923051E+14, 2.239685E+13, 1.147668E-07, 0.000000E+00, 0.000000E+00, 0.000000E+00, 1.027318E+03, 2.190732E+02],
    [5.196477E+05, 1.274494E+08, 4.850450E+07, 1.720838E+06, 2.354487E+04, 5.881940E-15, 2.500078E+04, 6.279210E+06, 2.667273E+04, 1.426412E+03, 1.408608E+03],
    [4.260860E+07, 1.241342E+11, 4.929562E+12, 1.048407E+12, 4.993465E+10, 2.914304E-10, 8.831229E+06, 2.252516E+05, 2.415246E-42, 1.027318E+03, 1.934071E+02],
])
KEYS = ["He", "O", "N2", "O2", "Ar", "rho", "H", "N", "anomalous_O", "T_exo", "T"]


def _case(i):
    """The driver's inputs: a base point and one change per case."""
    p = dict(doy=172, sec=29000.0, alt_km=400.0, lat_deg=60.0, lon_deg=-70.0, lst_h=16.0, f107a=150.0,
             f107=150.0, ap=4.0, ap_array=None)
    change = {1: dict(doy=81), 2: dict(sec=75000.0, alt_km=1000.0), 3: dict(alt_km=100.0), 4: dict(lat_deg=0.0),
              5: dict(lon_deg=0.0), 6: dict(lst_h=4.0), 7: dict(f107a=70.0), 8: dict(f107=180.0), 9: dict(ap=40.0),
              10: dict(alt_km=0.0), 11: dict(alt_km=10.0), 12: dict(alt_km=30.0), 13: dict(alt_km=50.0),
              14: dict(alt_km=70.0), 15: dict(ap_array=[100.0] * 7), 16: dict(alt_km=100.0, ap_array=[100.0] * 7)}
    p.update(change.get(i, {}))
    return p


def _cgs(out):
    """SI output -> the driver's CGS (cm^-3, g/cm^3)."""
    return np.array([out[k] * (1e-3 if k == "rho" else 1.0 if k.startswith("T") else 1e-6) for k in KEYS])


@pytest.mark.parametrize("i", range(17))
def test_gtd7_reproduces_the_published_driver_output(i):
    p = _case(i)
    out = atmosphere.nrlmsise00(p["doy"], p["sec"], p["alt_km"], p["lat_deg"], p["lon_deg"], lst_h=p["lst_h"],
                                f107=p["f107"], f107a=p["f107a"], ap=p["ap"], ap_array=p["ap_array"],
                                anomalous_o=False)
    got, ref = _cgs(out), REF[i]
    zero = ref == 0.0
    assert np.all(got[zero] == 0.0), (i, got)
    rel = np.abs(got[~zero] / ref[~zero] - 1.0)
    assert rel.max() < 1e-6, (i, dict(zip(np.array(KEYS)[~zero], rel)))


def test_gtd7d_adds_anomalous_oxygen_to_the_mass_density():
    p = _case(2)   # 1000 km: hot O is a visible part of the mass
    args = (p["doy"], p["sec"], p["alt_km"], p["lat_deg"], p["lon_deg"])
    d7 = atmosphere.nrlmsise00(*args, lst_h=p["lst_h"], anomalous_o=False)
    d7d = atmosphere.nrlmsise00(*args, lst_h=p["lst_h"], anomalous_o=True)
    amu = 1.66e-27   # the model's atomic mass unit
    assert d7d["rho"] == pytest.approx(d7["rho"] + 16.0 * amu * d7["anomalous_O"], rel=1e-12)
    assert d7d["rho"] > 1.1 * d7["rho"]
    for k in KEYS:
        if k != "rho":
            assert d7d[k] == d7[k]
