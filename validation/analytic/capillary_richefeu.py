#!/usr/bin/python3
"""Closed-form capillary bridge force of Richefeu (Vo et al. 2019, eqs. 4-7).

    f_c = -kappa R                   gap < 0
    f_c = -kappa R exp(-gap/lambda)  0 <= gap <= d_rupt
    f_c = 0                          gap > d_rupt          (negative = attractive)

    kappa  = 2 pi gamma_s cos(theta),  R = sqrt(R1 R2)
    d_rupt = (1 + theta/2) V_b^(1/3)   (theta in radians)
    lambda = c h(r) sqrt(V_b / R'),    c = 0.9, h(r) = r^(-1/2),
    r = max(R1/R2, R2/R1),             R' = 2 R1 R2 / (R1 + R2)
    V_b = 0.09 * (4/3) pi R_small^3

Writes validation/reference/analytic/richefeu_{equal,ratio3}.csv (curves, 4001 gaps
evenly from 0 to d_rupt inclusive) and richefeu_{equal,ratio3}_scalars.csv.
Run from the repository root:  /usr/bin/python3 validation/analytic/capillary_richefeu.py
"""
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import write_csv  # noqa: E402

SCRIPT = "validation/analytic/capillary_richefeu.py"

GAMMA_S = 0.072            # N/m, surface tension
THETA_DEG = 4.0            # contact angle, degrees
THETA = math.radians(THETA_DEG)
C_LAMBDA = 0.9
VB_FRACTION = 0.09         # V_b = 0.09 * (4/3) pi R_small^3
N_GAPS = 4001

CASES = {
    "equal": (5e-6, 5e-6),
    "ratio3": (5e-6, 15e-6),
}


def richefeu(r1, r2):
    kappa = 2.0 * math.pi * GAMMA_S * math.cos(THETA)
    r_geo = math.sqrt(r1 * r2)
    r_small = min(r1, r2)
    v_b = VB_FRACTION * 4.0 / 3.0 * math.pi * r_small ** 3
    d_rupt = (1.0 + THETA / 2.0) * v_b ** (1.0 / 3.0)
    ratio = max(r1 / r2, r2 / r1)
    h = ratio ** -0.5
    r_prime = 2.0 * r1 * r2 / (r1 + r2)
    lam = C_LAMBDA * h * math.sqrt(v_b / r_prime)
    return dict(kappa=kappa, r_geo=r_geo, v_b=v_b, d_rupt=d_rupt, ratio=ratio,
                h=h, r_prime=r_prime, lam=lam)


def force(gap, p):
    gap = np.asarray(gap, dtype=float)
    f0 = p["kappa"] * p["r_geo"]
    f = np.where(gap < 0.0, -f0, -f0 * np.exp(-np.maximum(gap, 0.0) / p["lam"]))
    return np.where(gap > p["d_rupt"], 0.0, f)


def main():
    for case, (r1, r2) in CASES.items():
        p = richefeu(r1, r2)
        params = [
            ("R1_m", "%.12e" % r1), ("R2_m", "%.12e" % r2),
            ("gamma_s_N_per_m", "%.12e" % GAMMA_S),
            ("theta_rad", "%.12e" % THETA), ("theta_deg", "%g" % THETA_DEG),
            ("V_b_m3", "%.12e" % p["v_b"]), ("V_b_over_sphere_small", "%g" % VB_FRACTION),
            ("c_lambda", "%g" % C_LAMBDA), ("h_r", "r^-0.5"),
            ("n_gaps", "%d" % N_GAPS),
        ]
        gaps = np.linspace(0.0, p["d_rupt"], N_GAPS)
        gaps[-1] = p["d_rupt"]
        f = force(gaps, p)
        assert f[0] == -p["kappa"] * p["r_geo"]
        assert np.all(np.diff(f) > 0.0) and np.all(f < 0.0)
        write_csv(SCRIPT, "richefeu_%s.csv" % case,
                  "Richefeu capillary force vs gap (Vo et al. 2019 eqs. 4-7), %s radii; "
                  "negative = attractive, zero beyond the last gap (rupture)" % case,
                  params, "gap_m,f_capillary_N", zip(gaps, f))
        scal = [
            ("rupture_gap_m", p["d_rupt"]),
            ("contact_force_N", p["kappa"] * p["r_geo"]),
            ("decay_length_m", p["lam"]),
            ("kappa_N_per_m", p["kappa"]),
            ("R_geometric_m", p["r_geo"]),
            ("R_prime_m", p["r_prime"]),
            ("radius_ratio", p["ratio"]),
            ("h_r", p["h"]),
            ("bridge_volume_m3", p["v_b"]),
            ("force_at_rupture_N", float(force(p["d_rupt"], p))),
        ]
        write_csv(SCRIPT, "richefeu_%s_scalars.csv" % case,
                  "Richefeu capillary law scalars (Vo et al. 2019 eqs. 4-7), %s radii; "
                  "contact_force_N = kappa R (magnitude)" % case,
                  params, "quantity,value", scal)
        print("%-7s d_rupt=%.6e m  kappa R=%.6e N  lambda=%.6e m" %
              (case, p["d_rupt"], p["kappa"] * p["r_geo"], p["lam"]))


if __name__ == "__main__":
    main()
