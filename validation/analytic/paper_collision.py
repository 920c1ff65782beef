#!/usr/bin/python3
"""Head-on collisions of the `paper` preset's smallest pairs (Vo et al. 2019, Table 1):
the clipped linear spring-dashpot law resolved in time (closed form, checked against
RK4) against drum's bare scheme (no stability guard) at the convergence study's time
steps and at t_c/80.

Table 1's contacts: k_n = 100 N/m and a constant pair damping gamma_n = 5e-5 N s/m
(`contact.damping = "constant"`), spheres of d = 10 and 50 um (d_min and alpha = 5),
rho = 3500 kg/m^3. For the 10-10 pair the damping ratio is zeta_p = 2.6 (overdamped),
and the dashpot's own time m_eff/gamma_n = 1.8e-8 s is about the wet dt of the preset
(t_c/20 = 1.5e-8 s): the closed form gives e = 0.030, and how far drum's velocity-Verlet
with the half-step dashpot (exact-decay coefficient) is from it at each dt is what this
file records. The closed form and the scheme's emulation are those of
spring_dashpot_collision.py (imported, not copied), here from the cases' start gap
1e-7 m at a relative approach speed of 0.02 m/s (the linear law's e does not depend on
the speed).

Writes validation/reference/analytic/collision_paper_{equal,ratio5}_scalars.csv:
`restitution` and `contact_time_s` of the law, and per dt `restitution_verlet_exact_decay_<tag>`
and `contact_time_verlet_exact_decay_<tag>_s`, tag in dt_1e-7, dt_5e-8, dt_2.5e-8,
tc20, tc40, tc80. These are the scheme without the stability guard: drum agrees with
them wherever its guard does not act on a lone pair (t_c/20 and finer; at 2.5e-8 s
`dashpots_first` scales the 10-50 pair's dashpot, and at 1e-7 s every pair's, and
drum's e differs: docs/model.md 3.1). From 1e-7 m at 2.5e-8 s the contact begins
exactly at a step's end (200 steps of 5e-10 m), so rounding decides on which step it
begins; the `paper` presets' wet dt 2.5e-8 s therefore also has rows from a start
gap half a step longer (`..._dt_2.5e-8_midstep`, which tests/dashpot_sweep.rs checks
drum's dashpot sweep against) and the mean over 16 start phases spread evenly over
one step (`..._dt_2.5e-8_phase_mean`; min and max too), the e a bed of such pairs
sees.
Run from the repository root:  /usr/bin/python3 validation/analytic/paper_collision.py
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import write_csv  # noqa: E402
from spring_dashpot_collision import closed_form, rk4_clipped, verlet  # noqa: E402

SCRIPT = "validation/analytic/paper_collision.py"

RHO = 3500.0           # kg/m^3, Table 1
K = 100.0              # N/m, k_n of Table 1
GAMMA = 5e-5           # N s/m, gamma_n of Table 1 (one constant per pair)
V0 = 0.02              # m/s, relative approach speed of the cases
GAP0 = 1e-7            # m, the cases' start gap (1 % of d_min)
# t_c of the smallest pair, `collision_time_min` of `drum config --preset paper`
# (the dts of validation/convergence/ are fractions of it).
TC_PAPER = 3.0072408225959293e-7
# t_c/N as validation/convergence/run.sh spells it (%.6e), the preset's time.wet_dt
# for N = 20.
DTS = [("dt_1e-7", 1e-7), ("dt_5e-8", 5e-8), ("dt_2.5e-8", 2.5e-8)] + [
    ("tc%d" % n, float("%.6e" % (TC_PAPER / n))) for n in (20, 40, 80)]
# The `paper` presets' time.wet_dt, and the number of start phases averaged there.
WET_DT = 2.5e-8
PHASES = 16
CASES = {"equal": (5e-6, 5e-6), "ratio5": (5e-6, 25e-6)}
RTOL = 1e-6


def main():
    for case, (r1, r2) in CASES.items():
        m1 = RHO * 4.0 / 3.0 * math.pi * r1 ** 3
        m2 = RHO * 4.0 / 3.0 * math.pi * r2 ** 3
        m = m1 * m2 / (m1 + m2)
        cf = closed_form(m, GAMMA, K, V0)
        # RK4 check at 1/1e5 of the law's contact time
        dt_rk4 = cf["t_c"] / 1e5
        e_rk4, tc_rk4, _, steps = rk4_clipped(m, GAMMA, K, V0, dt_rk4, 10 ** 7)
        assert abs(e_rk4 - cf["e"]) < RTOL * cf["e"], (case, e_rk4, cf["e"])
        assert abs(tc_rk4 - cf["t_c"]) < RTOL * cf["t_c"], (case, tc_rk4, cf["t_c"])
        print("%-6s zeta_p=%.4f m_eff/gamma=%.3e s  law: e=%.6f t_c=%.6e s (RK4 %d steps: e=%.6f)"
              % (case, cf["zeta"], m / GAMMA, cf["e"], cf["t_c"], steps, e_rk4))
        rows = [("restitution", cf["e"]), ("contact_time_s", cf["t_c"]),
                ("damping_ratio", cf["zeta"]), ("m_eff_kg", m),
                ("dashpot_time_s", m / GAMMA), ("restitution_rk4", e_rk4)]
        for tag, dt in DTS:
            e_v, tc_v = verlet(m, GAMMA, K, V0, dt, True, GAP0)
            print("       dt=%.4e s (t_c/%.1f, %s): e=%.6f (%+.1f %% of the law's) t_c=%.4e s"
                  % (dt, TC_PAPER / dt, tag, e_v, 100 * (e_v / cf["e"] - 1), tc_v))
            rows += [("restitution_verlet_exact_decay_%s" % tag, e_v),
                     ("contact_time_verlet_exact_decay_%s_s" % tag, tc_v)]
        # The presets' wet dt, away from a contact that begins at a step's end.
        dt, advance = WET_DT, V0 * WET_DT
        e_mid, tc_mid = verlet(m, GAMMA, K, V0, dt, True, GAP0 + 0.5 * advance)
        phases = [verlet(m, GAMMA, K, V0, dt, True, GAP0 + (k + 0.5) / PHASES * advance)
                  for k in range(PHASES)]
        es = [e for e, _ in phases]
        e_mean = sum(es) / PHASES
        print("       dt=%.4e s from mid-step: e=%.6f (%+.1f %%); over %d start phases "
              "e=%.6f (%+.1f %%), %.6f to %.6f"
              % (dt, e_mid, 100 * (e_mid / cf["e"] - 1), PHASES, e_mean,
                 100 * (e_mean / cf["e"] - 1), min(es), max(es)))
        rows += [("restitution_verlet_exact_decay_dt_2.5e-8_midstep", e_mid),
                 ("contact_time_verlet_exact_decay_dt_2.5e-8_midstep_s", tc_mid),
                 ("restitution_verlet_exact_decay_dt_2.5e-8_phase_mean", e_mean),
                 ("restitution_verlet_exact_decay_dt_2.5e-8_phase_min", min(es)),
                 ("restitution_verlet_exact_decay_dt_2.5e-8_phase_max", max(es))]
        params = [("R1_m", "%.12e" % r1), ("R2_m", "%.12e" % r2),
                  ("density_kg_per_m3", "%.12e" % RHO), ("k_N_per_m", "%.12e" % K),
                  ("gamma_n_Ns_per_m", "%.12e" % GAMMA), ("v0_m_per_s", "%.12e" % V0),
                  ("verlet_gap0_m", "%.12e" % GAP0), ("tc_paper_s", "%.16e" % TC_PAPER),
                  ("wet_dt_s", "%.12e" % WET_DT), ("start_phases", "%d" % PHASES),
                  ("rk4_dt_s", "%.12e" % dt_rk4), ("rk4_rtol", "%g" % RTOL)]
        write_csv(SCRIPT, "collision_paper_%s_scalars.csv" % case,
                  "Head-on collision of the paper preset's pair (%s radii %.3g and %.3g m), "
                  "linear spring-dashpot (Table 1: k_n = 100 N/m, gamma_n = 5e-5 N s/m) clipped "
                  ">= 0: the law's restitution and contact time, and drum's scheme (velocity-"
                  "Verlet, half-step dashpot, exact-decay coefficient, no stability guard) at "
                  "the study's dts and t_c/80, and at the presets' wet dt from other start gaps"
                  % (case, r1, r2), params, "quantity,value", rows)


if __name__ == "__main__":
    main()
