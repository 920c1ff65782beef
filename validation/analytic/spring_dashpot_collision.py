#!/usr/bin/python3
"""Head-on free collision of two spheres with a linear spring-dashpot normal force,
force clipped at >= 0 (no tension). Closed form, checked against RK4.

Relative motion (delta = overlap, m_eff = m1 m2/(m1+m2), c = c1 c2/(c1+c2)):
    m_eff delta'' + c delta' + k delta = 0 while F = k delta + c delta' > 0,
    delta(0) = 0, delta'(0) = v0.
    omega_n = sqrt(k/m_eff), zeta_p = c/(2 sqrt(k m_eff)), omega_d = omega_n sqrt(1-zeta_p^2).

Underdamped: delta = v0/omega_d exp(-zeta_p omega_n t) sin(omega_d t). F = 0 when
    tan(omega_d t) = -2 zeta_p sqrt(1-zeta_p^2) / (1 - 2 zeta_p^2)
    i.e. omega_d t* = pi - 2 asin(zeta_p)  (first root, always before pi/omega_d).
At t*, k delta = -c delta', and the bracket of delta'/v0 reduces to 1, so
    e = -delta'(t*)/v0 = exp(-zeta_p omega_n t*).
After t* the force is zero, delta' stays constant and delta reaches 0 after
    delta(t*)/|delta'(t*)| = c/k, so t_c = t* + c/k.
Critically/overdamped (zeta_p >= 1): roots r1,2 = -omega_n (zeta_p -/+ s), s = sqrt(zeta_p^2-1);
    F = 0 when r1^2 exp(r1 t) = r2^2 exp(r2 t):  t* = ln((zeta_p+s)/(zeta_p-s)) / (omega_n s)
    (t* = 2/omega_n at zeta_p = 1); e = -delta'(t*)/v0; t_c = t* + c/k again.
Unclipped textbook values: e = exp(-pi zeta_p/sqrt(1-zeta_p^2)), t_c = pi/omega_d.

Also given, as diagnostics (*_verlet*): the same collision integrated by velocity-Verlet
at the validation cases' step, the dashpot seeing the half-step velocity (drum's step and,
equivalently, YADE's leapfrog, whose dashpot sees v(t - dt/2)), started at the cases' gap
and measured as src/validation/measure.rs does (e from the full-step velocities before and
after, t_c from the gap crossings interpolated linearly). Once with the raw coefficient c
(YADE's ViscElMat), once with drum's exact-decay coefficient
c_eff = m_eff (1 - exp(-c dt/m_eff))/dt (src/physics/damping.rs); at dt = 4.7e-8 s
(the _fine YADE step) and 4.7e-7 s (YADE's coarse step).

Writes validation/reference/analytic/collision_{equal,ratio5}_scalars.csv.
Run from the repository root:  /usr/bin/python3 validation/analytic/spring_dashpot_collision.py
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import write_csv  # noqa: E402

SCRIPT = "validation/analytic/spring_dashpot_collision.py"

RHO = 3500.0               # kg/m^3
K = 1000.0                 # N/m
V0 = 0.1                   # m/s, relative approach speed
E_TARGET = 0.1             # restitution the per-sphere damping ratio is built from
ZETA = -math.log(E_TARGET) / math.sqrt(math.pi ** 2 + math.log(E_TARGET) ** 2)
N_RK4 = 1_000_000
RTOL = 1e-6

GAP0 = 1e-5               # m, the validation cases' start gap (and YADE's)
DT_FINE = 4.7e-8           # s, the validation cases' step (YADE's _fine reference)
DT_COARSE = 4.7e-7         # s, YADE's coarse reference

CASES = {
    "equal": (0.5e-3, 0.5e-3),
    "ratio5": (0.5e-3, 2.5e-3),
}


def pair(r1, r2):
    m1 = RHO * 4.0 / 3.0 * math.pi * r1 ** 3
    m2 = RHO * 4.0 / 3.0 * math.pi * r2 ** 3
    c1 = 2.0 * ZETA * math.sqrt(2.0 * K * m1)
    c2 = 2.0 * ZETA * math.sqrt(2.0 * K * m2)
    c = c1 * c2 / (c1 + c2)
    m = m1 * m2 / (m1 + m2)
    return m1, m2, c1, c2, c, m


def closed_form(m, c, k, v0):
    wn = math.sqrt(k / m)
    z = c / (2.0 * math.sqrt(k * m))
    if z < 1.0:
        wd = wn * math.sqrt(1.0 - z * z)
        t_star = (math.pi - 2.0 * math.asin(z)) / wd
        a = z * wn
        e_closed = math.exp(-a * t_star)
        ddot = -v0 * e_closed
        # delta(t*) = v0/wd e^{-a t*} sin(wd t*) with sin(wd t*) = 2 zeta sqrt(1-zeta^2)
        delta_star = v0 / wd * e_closed * 2.0 * z * math.sqrt(1.0 - z * z)
        if z < 0.99:   # explicit check (cancels badly as zeta -> 1)
            ddot_explicit = v0 * e_closed * (math.cos(wd * t_star) - a / wd * math.sin(wd * t_star))
            delta_explicit = v0 / wd * e_closed * math.sin(wd * t_star)
            assert abs(ddot_explicit - ddot) <= 1e-12 * abs(ddot)
            assert abs(delta_explicit - delta_star) <= 1e-12 * delta_star
        e_unclipped = math.exp(-math.pi * z / math.sqrt(1.0 - z * z))
        tc_unclipped = math.pi / wd
    else:
        if z == 1.0:
            t_star = 2.0 / wn
            delta_star = v0 * t_star * math.exp(-wn * t_star)
            ddot = v0 * (1.0 - wn * t_star) * math.exp(-wn * t_star)
        else:
            s = math.sqrt(z * z - 1.0)
            r1, r2 = -wn * (z - s), -wn * (z + s)
            t_star = math.log((z + s) / (z - s)) / (wn * s)
            delta_star = v0 / (r1 - r2) * (math.exp(r1 * t_star) - math.exp(r2 * t_star))
            ddot = v0 / (r1 - r2) * (r1 * math.exp(r1 * t_star) - r2 * math.exp(r2 * t_star))
        e_closed = -ddot / v0
        e_unclipped = float("nan")   # unclipped overlap never returns to 0
        tc_unclipped = float("inf")
    # force-zero condition and the free-flight remainder delta*/|delta'*| = c/k
    assert abs(k * delta_star + c * ddot) <= 1e-9 * k * abs(delta_star)
    assert abs(delta_star / -ddot - c / k) <= 1e-9 * (c / k)
    t_c = t_star + c / k
    return dict(wn=wn, zeta=z, t_star=t_star, delta_star=delta_star, e=e_closed,
                t_c=t_c, e_unclipped=e_unclipped, tc_unclipped=tc_unclipped)


def rk4_clipped(m, c, k, v0, dt, n_max):
    """Integrate the clipped law with RK4 at fixed step dt (at most n_max steps); stop when
    delta returns to 0 (linear interpolation of the crossing: exact once the force is off).
    Returns restitution, contact time, force-zero time and the number of steps taken."""
    inv_m = 1.0 / m

    def acc(d, v):
        f = k * d + c * v
        return -(f if f > 0.0 else 0.0) * inv_m

    d, v, t = 0.0, v0, 0.0
    t_off = None
    for i in range(n_max):
        k1d, k1v = v, acc(d, v)
        k2d, k2v = v + 0.5 * dt * k1v, acc(d + 0.5 * dt * k1d, v + 0.5 * dt * k1v)
        k3d, k3v = v + 0.5 * dt * k2v, acc(d + 0.5 * dt * k2d, v + 0.5 * dt * k2v)
        k4d, k4v = v + dt * k3v, acc(d + dt * k3d, v + dt * k3v)
        d_new = d + dt / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d)
        v_new = v + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        if t_off is None and k * d_new + c * v_new <= 0.0:
            f_old = k * d + c * v
            f_new = k * d_new + c * v_new
            t_off = t + dt * f_old / (f_old - f_new)
        if d_new <= 0.0:
            t_end = t + dt * d / (d - d_new)
            return -v_new / v0, t_end, t_off, i + 1
        d, v, t = d_new, v_new, t + dt
    raise RuntimeError("contact did not end within n_max steps")


def verlet(m, c, k, v0, dt, exact_decay, gap0=GAP0):
    """Velocity-Verlet on the relative coordinate, gap g (overlap -g), approach speed v0
    from g = gap0; repulsive force max(0, -k g - c_applied u_half) with u_half the
    half-step velocity; c_applied = c, or drum's exact-decay c_eff. Runs until, after the
    contact, g > gap0 again. Returns (e, t_c): e = -u_last/u_first, t_c between the
    linearly interpolated crossings of g = 0 (as src/validation/measure.rs)."""
    ca = m * -math.expm1(-c * dt / m) / dt if exact_decay else c
    g, u, a, n = gap0, -v0, 0.0, 0
    t_in = t_out = None
    touched = False
    while True:
        n += 1
        uh = u + 0.5 * dt * a
        g_new = g + dt * uh
        f = max(0.0, -k * g_new - ca * uh) if g_new < 0.0 else 0.0
        a = f / m
        u = uh + 0.5 * dt * a
        t0, t1 = (n - 1) * dt, n * dt
        if t_in is None and g >= 0.0 > g_new:
            t_in = t0 + (t1 - t0) * g / (g - g_new)
        if t_in is not None and t_out is None and g < 0.0 <= g_new:
            t_out = t0 + (t1 - t0) * g / (g - g_new)
        touched |= g_new < 0.0
        g = g_new
        if touched and g > gap0:
            return -u / -v0, t_out - t_in


def main():
    for case, (r1, r2) in CASES.items():
        m1, m2, c1, c2, c, m = pair(r1, r2)
        cf = closed_form(m, c, K, V0)
        # step: undamped half-period / N_RK4 (independent of the closed-form answer);
        # the contact then takes ~1e6 steps
        dt = math.pi / cf["wn"] / N_RK4
        e_num, tc_num, toff_num, steps = rk4_clipped(m, c, K, V0, dt, 100 * N_RK4)
        err_e = abs(e_num - cf["e"]) / cf["e"]
        err_t = abs(tc_num - cf["t_c"]) / cf["t_c"]
        err_off = abs(toff_num - cf["t_star"]) / cf["t_star"]
        print("%-6s zeta_pair=%.6f  clipped e=%.9f t_c=%.9e s | unclipped e=%.9f t_c=%.9e s"
              % (case, cf["zeta"], cf["e"], cf["t_c"], cf["e_unclipped"], cf["tc_unclipped"]))
        print("       RK4 (%d steps of %.3e s): e=%.9f t_c=%.9e s t*=%.9e s  "
              "rel.err e=%.1e t_c=%.1e t*=%.1e" % (steps, dt, e_num, tc_num, toff_num,
                                                   err_e, err_t, err_off))
        assert err_e < RTOL and err_t < RTOL, (case, err_e, err_t)
        params = [
            ("R1_m", "%.12e" % r1), ("R2_m", "%.12e" % r2), ("density_kg_per_m3", "%.12e" % RHO),
            ("k_N_per_m", "%.12e" % K), ("v0_m_per_s", "%.12e" % V0),
            ("zeta_per_sphere", "%.12e" % ZETA), ("zeta_from_restitution", "%g" % E_TARGET),
            ("c_i", "2*zeta*sqrt(2*k*m_i)"), ("c_pair", "c1*c2/(c1+c2)"),
            ("m1_kg", "%.12e" % m1), ("m2_kg", "%.12e" % m2),
            ("c1_Ns_per_m", "%.12e" % c1), ("c2_Ns_per_m", "%.12e" % c2),
            ("rk4_dt_s", "%.12e" % dt), ("rk4_steps", "%d" % steps), ("rk4_rtol", "%g" % RTOL),
            ("verlet_gap0_m", "%.12e" % GAP0), ("verlet_dt_s", "%.12e" % DT_FINE),
            ("verlet_coarse_dt_s", "%.12e" % DT_COARSE),
        ]
        verlets = []
        for tag, step in (("", DT_FINE), ("_coarse", DT_COARSE)):
            for kind, exact in (("", False), ("_exact_decay", True)):
                e_v, tc_v = verlet(m, c, K, V0, step, exact)
                verlets += [("restitution_verlet%s%s" % (kind, tag), e_v),
                            ("contact_time_verlet%s%s_s" % (kind, tag), tc_v)]
                print("       velocity-Verlet, half-step dashpot, %s c, dt=%.1e s: e=%.9f t_c=%.9e s"
                      % ("exact-decay" if exact else "raw", step, e_v, tc_v))
        scal = [
            ("restitution", cf["e"]),
            ("contact_time_s", cf["t_c"]),
            ("restitution_unclipped", cf["e_unclipped"]),
            ("contact_time_unclipped_s", cf["tc_unclipped"]),
            ("pair_damping_Ns_per_m", c),
            ("m_eff_kg", m),
            ("damping_ratio", cf["zeta"]),
            ("force_zero_time_s", cf["t_star"]),
            ("max_overlap_clipped_law_m", max_overlap(m, c, K, V0, cf)),
            ("natural_frequency_rad_per_s", cf["wn"]),
            ("restitution_rk4", e_num),
            ("contact_time_rk4_s", tc_num),
        ] + verlets
        write_csv(SCRIPT, "collision_%s_scalars.csv" % case,
                  "Head-on collision, linear spring-dashpot with force clipped >= 0 (no tension), "
                  "%s radii: restitution and contact time (delta > 0), plus unclipped textbook values "
                  "and velocity-Verlet diagnostics (*_verlet*: half-step dashpot, raw or exact-decay c)"
                  % case, params, "quantity,value", scal)


def max_overlap(m, c, k, v0, cf):
    """Maximum overlap (reached where delta' = 0, before the force-zero time)."""
    wn, z = cf["wn"], cf["zeta"]
    if z < 1.0:
        wd = wn * math.sqrt(1.0 - z * z)
        a = z * wn
        t = math.atan2(wd, a) / wd           # cos - (a/wd) sin = 0
        return v0 / wd * math.exp(-a * t) * math.sin(wd * t)
    if z == 1.0:
        t = 1.0 / wn
        return v0 * t * math.exp(-wn * t)
    s = math.sqrt(z * z - 1.0)
    r1, r2 = -wn * (z - s), -wn * (z + s)
    t = math.log(r2 / r1) / (r1 - r2)
    return v0 / (r1 - r2) * (math.exp(r1 * t) - math.exp(r2 * t))


if __name__ == "__main__":
    main()
