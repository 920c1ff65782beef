#!/usr/bin/python3
"""Head-on free collision of two equal spheres with the Hertz-Mindlin normal law of
LIGGGHTS 3.8 (`pair_style gran model hertz`): restitution and contact time, with the
total normal force clipped at >= 0 (drum's rule, LIGGGHTS' `limitForce on`) and
unclipped (LIGGGHTS' default `limitForce off`). Fine-ODE reference (scipy), checked
against the closed form of the undamped Hertz collision and against a second solver.

Law (LIGGGHTS-PUBLIC 3.8.0, src/normal_model_hertz.h lines 211-255 and
src/global_properties.cpp lines 432, 463, 516, 539):
    E* = 1 / ((1 - nu1^2)/Y1 + (1 - nu2^2)/Y2)          = Y / (2 (1 - nu^2))  for one material
    G* = 1 / (2 (2 - nu1)(1 + nu1)/Y1 + 2 (2 - nu2)(1 + nu2)/Y2) = Y / (4 (2 - nu)(1 + nu))
    R* = R1 R2/(R1 + R2),  m* = m1 m2/(m1 + m2)
    beta = ln e / sqrt(ln^2 e + pi^2)                    (negative for e < 1)
    S_n = 2 E* sqrt(R* delta),  k_n = 4/3 E* sqrt(R* delta)
    gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*)
    F = k_n delta + gamma_n delta'        (delta = overlap, delta' > 0 closing)
Relative motion: m* delta'' = -F, delta(0) = 0, delta'(0) = v0.

Scaled: delta = v0 T x, t = T tau with T = (m* / (k v0^(1/2)))^(2/5), k = 4/3 E* sqrt(R*):
    x'' = -(x^(3/2) + a x^(1/4) x'),  a = sqrt(5) (-beta),  x(0) = 0, x'(0) = 1,
so the restitution depends on e alone (not on v0, sizes or moduli) and every time scales
with T. More: with y = x^(5/4), x^(1/4) dx = 4/5 dy, the phase-plane equation
v dv/dx = -(x^(3/2) + a x^(1/4) v) becomes v dv/dy = -4/5 (y + a v), that of a linear
oscillator with omega^2 = 4/5 and damping ratio zeta = a/sqrt(5) = -beta, and the force
zero x^(3/2) + a x^(1/4) v = 0 maps onto the linear one y + a v = 0. So the restitution is
exactly that of the linear spring-dashpot (spring_dashpot_collision.py) with zeta = -beta:
unclipped e = exp(-pi zeta/sqrt(1 - zeta^2)) = the input e; clipped
e = exp(-zeta (pi - 2 asin zeta)/sqrt(1 - zeta^2)). The times have no such closed form;
the script checks the ODE against both restitutions. Clipped: the force reaches zero at tau* with x* > 0; it stays zero afterwards
(x^(5/4) keeps falling while |x'| stays constant), so the spheres fly apart freely:
e = -x'(tau*), t_c = T (tau* + x*/|x'(tau*)|). Unclipped: e = -x'(tau_end) and
t_c = T tau_end at the return to x = 0.
Undamped closed form: delta_max = (15 m* v0^2 / (16 E* sqrt(R*)))^(2/5),
    t_c = 2 (delta_max/v0) (2/5) B(2/5, 1/2) = 2.868266 (m*^2 / (R* E*^2 v0))^(1/5).

Also given, as diagnostics: the same collision with velocity-Verlet at the step of the
validation cases, the dashpot seeing the half-step velocity, as LIGGGHTS' fix nve/sphere
and drum both do.

Writes validation/reference/analytic/hertz_collision_equal_scalars.csv.
Run from the repository root:  /usr/bin/python3 validation/analytic/hertz_collision.py
(needs python3-numpy and python3-scipy; about 1 s).
"""
import math
import os
import sys

import numpy as np
from scipy.integrate import solve_ivp
from scipy.special import beta as beta_fn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import write_csv  # noqa: E402

SCRIPT = "validation/analytic/hertz_collision.py"

R1 = R2 = 0.5e-3           # m
RHO = 2500.0               # kg/m^3
YOUNG = 5e6                # Pa, LIGGGHTS' smallest allowed in SI without soft_particles
POISSON = 0.45
E_INPUT = 0.5              # coefficientRestitution
V0 = 0.1                   # m/s, relative approach speed
DT_CASE = 1e-7             # s, the step of the validation cases (t_c / 2023)
RTOL = 1e-12
AGREE = 1e-8               # the two solvers must agree to this (relative)


def material():
    m1 = RHO * 4.0 / 3.0 * math.pi * R1 ** 3
    m2 = RHO * 4.0 / 3.0 * math.pi * R2 ** 3
    e_star = 1.0 / ((1.0 - POISSON ** 2) / YOUNG + (1.0 - POISSON ** 2) / YOUNG)
    g_star = 1.0 / (2.0 * (2.0 - POISSON) * (1.0 + POISSON) / YOUNG
                    + 2.0 * (2.0 - POISSON) * (1.0 + POISSON) / YOUNG)
    r_star = R1 * R2 / (R1 + R2)
    m_star = m1 * m2 / (m1 + m2)
    ln_e = math.log(E_INPUT)
    beta = ln_e / math.sqrt(ln_e ** 2 + math.pi ** 2)
    return m1, m2, e_star, g_star, r_star, m_star, beta


def scaled_rhs(a, clipped):
    def rhs(_tau, y):
        x, v = y
        xp = x if x > 0.0 else 0.0
        f = xp ** 1.5 + a * xp ** 0.25 * v
        if clipped and f < 0.0:
            f = 0.0
        return [v, -f]
    return rhs


def solve_scaled(a, clipped, method, rtol):
    """Returns (e, tau_c, tau_star, x_star, x_max, f_max) in scaled units."""
    rhs = scaled_rhs(a, clipped)

    def out(_tau, y):
        return y[0]
    out.terminal, out.direction = True, -1

    def force_zero(_tau, y):
        x, v = y
        return x ** 1.5 + a * x ** 0.25 * v if x > 0.0 else 1.0
    force_zero.terminal, force_zero.direction = True, -1

    events = [out, force_zero] if (clipped and a > 0.0) else [out]
    # x'(0) = 1: start the event search after tau = 1e-9 (x = 1e-9 > 0)
    x0 = 1e-9
    y0 = [x0, 1.0 - a * x0 ** 1.25 / 1.25]          # first-order series of x' near 0
    sol = solve_ivp(rhs, (x0, 50.0), y0, method=method, rtol=rtol, atol=rtol * 1e-3,
                    events=events, dense_output=True, max_step=1e-2)
    if sol.status != 1:
        raise RuntimeError("no event reached: %s" % sol.message)
    grid = np.linspace(sol.t[0], sol.t[-1], 200001)
    xs, vs = sol.sol(grid)
    x_max = float(xs.max())
    xp = np.clip(xs, 0.0, None)
    f_max = float((xp ** 1.5 + a * xp ** 0.25 * vs).max())
    if len(sol.t_events[0]):
        tau_c = sol.t_events[0][0]
        v_end = sol.y_events[0][0][1]
        return -v_end, tau_c, float("nan"), 0.0, x_max, f_max
    tau_star = sol.t_events[1][0]
    x_star, v_star = sol.y_events[1][0]
    # after tau*: free flight (checked below: the force stays clipped)
    for s in (0.25, 0.5, 0.75, 0.999):
        x = x_star * (1.0 - s)
        assert x ** 1.5 + a * x ** 0.25 * v_star < 0.0
    return -v_star, tau_star + x_star / -v_star, tau_star, x_star, x_max, f_max


def verlet(m_star, k, c, v0, dt, clipped):
    """Velocity-Verlet on the overlap, the dashpot at the half-step velocity (as
    LIGGGHTS fix nve/sphere + pair gran and drum's step); crossings of delta = 0
    interpolated linearly. Returns (e, t_c)."""
    d, v, t = -v0 * 5.0 * dt, v0, 0.0        # start 5 steps before touching
    f = 0.0
    t_in = None
    while True:
        vh = v - 0.5 * dt * f / m_star
        d_new = d + dt * vh
        if d_new > 0.0:
            fn = k * d_new ** 1.5 + c * d_new ** 0.25 * vh
            if clipped and fn < 0.0:
                fn = 0.0
        else:
            fn = 0.0
        v_new = vh - 0.5 * dt * fn / m_star
        if t_in is None and d <= 0.0 < d_new:
            t_in = t + dt * -d / (d_new - d)
        if t_in is not None and d > 0.0 >= d_new:
            t_out = t + dt * d / (d - d_new)
            return -v_new / v0, t_out - t_in
        d, v, f, t = d_new, v_new, fn, t + dt


def main():
    m1, m2, e_star, g_star, r_star, m_star, beta = material()
    k = 4.0 / 3.0 * e_star * math.sqrt(r_star)                     # F_el = k delta^1.5
    c = -2.0 * math.sqrt(5.0 / 6.0) * beta * math.sqrt(2.0 * e_star * math.sqrt(r_star) * m_star)
    a = math.sqrt(5.0) * -beta
    assert abs(c / math.sqrt(k * m_star) - a) < 1e-12 * a
    T = (m_star / (k * math.sqrt(V0))) ** 0.4
    L = V0 * T

    # undamped: closed form and the solvers
    const = 2.0 * (15.0 / 16.0) ** 0.4 * 0.4 * beta_fn(0.4, 0.5)
    tc_hertz = const * (m_star ** 2 / (r_star * e_star ** 2 * V0)) ** 0.2
    dmax_hertz = (15.0 * m_star * V0 ** 2 / (16.0 * e_star * math.sqrt(r_star))) ** 0.4
    e0, tau0, _, _, xmax0, _ = solve_scaled(0.0, False, "DOP853", RTOL)
    assert abs(e0 - 1.0) < 1e-9, e0
    assert abs(T * tau0 - tc_hertz) < 1e-9 * tc_hertz, (T * tau0, tc_hertz)
    assert abs(L * xmax0 - dmax_hertz) < 1e-7 * dmax_hertz, (L * xmax0, dmax_hertz)

    res = {}
    for clipped in (True, False):
        r1 = solve_scaled(a, clipped, "DOP853", RTOL)
        r2 = solve_scaled(a, clipped, "Radau", 1e-11)
        for q in (0, 1):
            assert abs(r1[q] - r2[q]) < AGREE * abs(r1[q]), (clipped, q, r1[q], r2[q])
        res[clipped] = (r1, r2)
    (cl, cl2), (un, un2) = res[True], res[False]
    zeta = -beta
    e_cl_closed = math.exp(-zeta * (math.pi - 2.0 * math.asin(zeta)) / math.sqrt(1.0 - zeta ** 2))
    e_un_closed = math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta ** 2))
    assert abs(e_un_closed - E_INPUT) < 1e-14
    assert abs(cl[0] - e_cl_closed) < AGREE * e_cl_closed, (cl[0], e_cl_closed)
    assert abs(un[0] - e_un_closed) < AGREE * e_un_closed, (un[0], e_un_closed)
    e_cl, tc_cl = cl[0], T * cl[1]
    e_un, tc_un = un[0], T * un[1]
    ev_cl, tcv_cl = verlet(m_star, k, c, V0, DT_CASE, True)
    ev_un, tcv_un = verlet(m_star, k, c, V0, DT_CASE, False)
    print("E*=%.9e Pa G*=%.9e Pa R*=%.6e m m*=%.9e kg beta=%.9f a=sqrt5(-beta)=%.9f"
          % (e_star, g_star, r_star, m_star, beta, a))
    print("undamped Hertz: t_c=%.9e s (closed form), delta_max=%.9e m; dt_case=%.3e s = t_c/%.0f"
          % (tc_hertz, dmax_hertz, DT_CASE, tc_hertz / DT_CASE))
    print("closed-form restitution (phase-plane map, zeta=-beta): clipped %.12f unclipped %.12f"
          % (e_cl_closed, e_un_closed))
    print("clipped   e=%.10f t_c=%.10e s  (Radau: e=%.10f t_c=%.10e s)  Verlet dt: e=%.8f t_c=%.8e s"
          % (e_cl, tc_cl, cl2[0], T * cl2[1], ev_cl, tcv_cl))
    print("unclipped e=%.10f t_c=%.10e s  (Radau: e=%.10f t_c=%.10e s)  Verlet dt: e=%.8f t_c=%.8e s"
          % (e_un, tc_un, un2[0], T * un2[1], ev_un, tcv_un))

    params = [
        ("R1_m", "%.12e" % R1), ("R2_m", "%.12e" % R2), ("density_kg_per_m3", "%.12e" % RHO),
        ("youngs_modulus_Pa", "%.12e" % YOUNG), ("poisson_ratio", "%.12e" % POISSON),
        ("restitution_input", "%g" % E_INPUT), ("v0_m_per_s", "%.12e" % V0),
        ("m1_kg", "%.12e" % m1), ("m2_kg", "%.12e" % m2),
        ("law", "LIGGGHTS-3.8.0_model_hertz:F=4/3*E*sqrt(R*)*d^1.5+gamma_n*d',"
                "gamma_n=-2*sqrt(5/6)*beta*sqrt(2*E*sqrt(R*d)*m*)"),
        ("solver", "scipy_DOP853_rtol%g_checked_by_Radau_to_%g" % (RTOL, AGREE)),
        ("verlet_dt_s", "%.12e" % DT_CASE),
    ]
    scal = [
        ("restitution", e_cl),
        ("contact_time_s", tc_cl),
        ("restitution_unclipped", e_un),
        ("contact_time_unclipped_s", tc_un),
        ("restitution_closed_form", e_cl_closed),
        ("restitution_unclipped_closed_form", e_un_closed),
        ("force_zero_time_s", T * cl[2]),
        ("overlap_at_force_zero_m", L * cl[3]),
        ("max_overlap_m", L * cl[4]),
        ("max_overlap_unclipped_m", L * un[4]),
        ("max_force_N", k * L ** 1.5 * cl[5]),
        ("contact_time_undamped_s", tc_hertz),
        ("max_overlap_undamped_m", dmax_hertz),
        ("e_star_Pa", e_star),
        ("g_star_Pa", g_star),
        ("r_star_m", r_star),
        ("m_star_kg", m_star),
        ("beta", beta),
        ("elastic_coefficient_N_per_m1.5", k),
        ("damping_coefficient_Ns_per_m1.25", c),
        ("time_scale_s", T),
        ("restitution_verlet", ev_cl),
        ("contact_time_verlet_s", tcv_cl),
        ("restitution_unclipped_verlet", ev_un),
        ("contact_time_unclipped_verlet_s", tcv_un),
    ]
    write_csv(SCRIPT, "hertz_collision_equal_scalars.csv",
              "Head-on collision of two equal spheres, Hertz-Mindlin normal law of LIGGGHTS 3.8 "
              "(model hertz): restitution and contact time (delta > 0) with the total normal force "
              "clipped >= 0, unclipped values alongside; *_closed_form from the exact map onto the "
              "linear spring-dashpot (zeta = -beta); *_verlet are velocity-Verlet at verlet_dt_s "
              "with the dashpot at the half-step velocity (diagnostics)",
              params, "quantity,value", scal)


if __name__ == "__main__":
    main()
