#!/usr/bin/python3
"""Closed-form capillary bridge forces of YADE's Law2_ScGeom_ViscElCapPhys_Basic.

Two of its CapillarType laws, for a gap H >= 0 (negative = attractive):

    Willett analytic [Willett2000, eqs. 12-13]:
        f = -2 pi R' gamma_s cos(theta) / (1 + 2.1 s+ + 10 s+^2),
        s+ = (H/2) / sqrt(V_b / R')
    Lambert [Lambert2008 eq. 65, after Rabinovich 2005 eq. 20]:
        f = -2 pi R' gamma_s cos(theta) / (1 + H / (2 d_sp)),
        d_sp = (H/2) (-1 + sqrt(1 + 2 V_b / (pi R' H^2))),
        f = -2 pi R' gamma_s cos(theta) at H = 0

    R' = 2 R1 R2 / (R1 + R2)           (harmonic radius, YADE's phys.R)
    s_c = (1 + theta/2) (V*^(1/3) + 0.1 V*^(2/3)) R',  V* = V_b / R'^3
                                       (rupture distance [Willett2000, eq. 15])
    V_b = 0.09 * (4/3) pi R1^3,  theta in radians

Writes validation/reference/analytic/{willett,lambert}_equal.csv (curves, 4001 gaps
evenly from 0 to s_c inclusive) and {willett,lambert}_equal_scalars.csv.
Run from the repository root:  /usr/bin/python3 validation/analytic/capillary_yade_laws.py
"""
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import write_csv  # noqa: E402

SCRIPT = "validation/analytic/capillary_yade_laws.py"

GAMMA_S = 0.072            # N/m, surface tension
THETA_DEG = 4.0            # contact angle, degrees
THETA = math.radians(THETA_DEG)
VB_FRACTION = 0.09         # V_b = 0.09 * (4/3) pi R1^3
N_GAPS = 4001
R1 = 5e-6
R2 = 5e-6


def setup(r1, r2):
    r_prime = 2.0 * r1 * r2 / (r1 + r2)
    v_b = VB_FRACTION * 4.0 / 3.0 * math.pi * r1 ** 3
    v_star = v_b / r_prime ** 3
    s_c = (1.0 + THETA / 2.0) * (v_star ** (1.0 / 3.0) + 0.1 * v_star ** (2.0 / 3.0)) * r_prime
    f0 = 2.0 * math.pi * r_prime * GAMMA_S * math.cos(THETA)
    return dict(r_prime=r_prime, v_b=v_b, v_star=v_star, s_c=s_c, f0=f0)


def willett(gap, p):
    gap = np.asarray(gap, dtype=float)
    s_plus = (gap / 2.0) / math.sqrt(p["v_b"] / p["r_prime"])
    return -p["f0"] / (1.0 + 2.1 * s_plus + 10.0 * s_plus ** 2)


def lambert(gap, p):
    gap = np.asarray(gap, dtype=float)
    pos = gap > 0.0
    h = np.where(pos, gap, 1.0)     # placeholder avoids 0/0 at H = 0
    d_sp = h / 2.0 * (-1.0 + np.sqrt(1.0 + 2.0 * p["v_b"] / (math.pi * p["r_prime"] * h * h)))
    return np.where(pos, -p["f0"] / (1.0 + h / (2.0 * d_sp)), -p["f0"])


LAWS = {
    "willett": (willett, "Willett analytic (Willett 2000 eqs. 12-13)"),
    "lambert": (lambert, "Lambert (Lambert 2008 eq. 65; d_sp from Rabinovich 2005 eq. 20)"),
}


def main():
    p = setup(R1, R2)
    params = [
        ("R1_m", "%.12e" % R1), ("R2_m", "%.12e" % R2),
        ("R_prime_m", "%.12e" % p["r_prime"]),
        ("gamma_s_N_per_m", "%.12e" % GAMMA_S),
        ("theta_rad", "%.12e" % THETA), ("theta_deg", "%g" % THETA_DEG),
        ("V_b_m3", "%.12e" % p["v_b"]), ("V_b_over_sphere_R1", "%g" % VB_FRACTION),
        ("n_gaps", "%d" % N_GAPS),
    ]
    gaps = np.linspace(0.0, p["s_c"], N_GAPS)
    gaps[-1] = p["s_c"]
    for law, (fn, title) in LAWS.items():
        f = fn(gaps, p)
        assert f[0] == -p["f0"]
        assert np.all(np.diff(f) > 0.0) and np.all(f < 0.0)
        write_csv(SCRIPT, "%s_equal.csv" % law,
                  "%s capillary force vs gap as in YADE Law2_ScGeom_ViscElCapPhys_Basic, "
                  "equal radii; negative = attractive, bridge ruptured beyond the last gap "
                  "(s_c); YADE applies it only for 0 < gap < s_c" % title,
                  params, "gap_m,f_capillary_N", zip(gaps, f))
        f_rupt = float(fn(p["s_c"], p))
        scal = [
            ("rupture_gap_m", p["s_c"]),
            ("contact_force_N", p["f0"]),
            ("R_prime_m", p["r_prime"]),
            ("V_star", p["v_star"]),
            ("bridge_volume_m3", p["v_b"]),
            ("force_at_rupture_N", f_rupt),
        ]
        write_csv(SCRIPT, "%s_equal_scalars.csv" % law,
                  "%s capillary law scalars as in YADE Law2_ScGeom_ViscElCapPhys_Basic, "
                  "equal radii; contact_force_N = 2 pi R' gamma_s cos(theta) (magnitude)" % title,
                  params, "quantity,value", scal)
        print("%-7s s_c=%.9e m  2piR'gamma cos=%.9e N  f(s_c)=%.9e N" %
              (law, p["s_c"], p["f0"], f_rupt))


if __name__ == "__main__":
    main()
