#!/usr/bin/python3
"""Closed-form regularised normal lubrication force (Vo et al. 2019, eqs. 9-10).

    f = 3/2 pi R^2 eta v / (gap + delta_n0)   gap > 0
    f = 3/2 pi R^2 eta v / delta_n0           gap <= 0
    R = sqrt(R1 R2), delta_n0 = 5e-4 d_min

Closing speed v > 0 (approach); the force is repulsive and given as positive.
Writes validation/reference/analytic/lubrication_equal.csv (curve; gaps = {0} union a
3000-point geometric grid from 1e-11 to 2e-6 m) and lubrication_equal_scalars.csv.
Run from the repository root:  /usr/bin/python3 validation/analytic/lubrication.py
"""
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import write_csv  # noqa: E402

SCRIPT = "validation/analytic/lubrication.py"

ETA = 1e-3                 # Pa s
D_MIN = 10e-6              # m, smallest diameter
ASPERITY_FRACTION = 5e-4   # delta_n0 = 5e-4 d_min
R1 = R2 = 5e-6             # m
V = 0.01                   # m/s, closing (approach) speed
GAP_MIN, GAP_MAX, N_GEOM = 1e-11, 2e-6, 3000


def main():
    delta_n0 = ASPERITY_FRACTION * D_MIN
    r = math.sqrt(R1 * R2)
    prefactor = 1.5 * math.pi * r * r * ETA

    def force(gap):
        gap = np.asarray(gap, dtype=float)
        return prefactor * V / np.where(gap > 0.0, gap + delta_n0, delta_n0)

    gaps = np.geomspace(GAP_MIN, GAP_MAX, N_GEOM)
    gaps[0], gaps[-1] = GAP_MIN, GAP_MAX
    gaps = np.unique(np.concatenate(([0.0], gaps)))
    assert gaps.size == N_GEOM + 1
    f = force(gaps)
    assert np.all(np.diff(f) < 0.0)

    params = [
        ("R1_m", "%.12e" % R1), ("R2_m", "%.12e" % R2), ("eta_Pa_s", "%.12e" % ETA),
        ("d_min_m", "%.12e" % D_MIN), ("asperity_fraction_of_d_min", "%g" % ASPERITY_FRACTION),
        ("delta_n0_m", "%.12e" % delta_n0), ("closing_speed_m_per_s", "%.12e" % V),
        ("gap_grid", "0+geomspace(%g,%g,%d)" % (GAP_MIN, GAP_MAX, N_GEOM)),
    ]
    write_csv(SCRIPT, "lubrication_equal.csv",
              "Regularised lubrication force vs gap (Vo et al. 2019 eqs. 9-10), equal radii, "
              "approach at closing speed v; repulsive force given as positive",
              params, "gap_m,f_lubrication_N", zip(gaps, f))
    scal = [
        ("asperity_m", delta_n0),
        ("prefactor_Ns", prefactor),
        ("R_geometric_m", r),
        ("force_at_contact_N", float(force(0.0))),
        ("force_at_gap_max_N", float(force(GAP_MAX))),
    ]
    write_csv(SCRIPT, "lubrication_equal_scalars.csv",
              "Regularised lubrication scalars (Vo et al. 2019 eqs. 9-10), equal radii; "
              "force = prefactor_Ns * v / (gap + asperity_m)",
              params, "quantity,value", scal)
    print("delta_n0=%.6e m  prefactor=%.6e N s  f(0)=%.6e N" % (delta_n0, prefactor, force(0.0)))


if __name__ == "__main__":
    main()
