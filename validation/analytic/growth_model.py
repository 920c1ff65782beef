#!/usr/bin/python3
"""Synthetic granule-growth series from the model of Vo et al. 2019 (eqs. 16-18), with
seeded Gaussian noise, and reference least-squares fits of the rate constants.

    N_g(N_r) = N_g0 + A (1 - exp(-k+ N_r / N_w))                 (16)
    N-(N_r)  = k- N_r                                           (17)
    N+(N_r)  = A (1 - exp(-k+ N_r / N_w)) + k- N_r              (18)
    A = N_w (1 - k-/k+) - N_g0

Noise: rng = numpy.random.default_rng(20191127); first 601 N(0, 1) draws are added to N+,
the next 601 to N-; then N_g = N_g0 + N+ - N- from the noisy values (bookkeeping identity).
Fits (N_w and N_g0 held at their true values):
    eq. 17: linear least squares through the origin on (N_r, N-)      -> k-
    eq. 16: Gauss-Newton on (N_r, N_g) for (k+, k-)
    eq. 18: Gauss-Newton on (N_r, N+) for (k+, k-)
    standard errors from s^2 (J^T J)^-1, s^2 = RSS / (n - p).
Writes validation/reference/analytic/growth_synthetic.csv and growth_synthetic_scalars.csv.
Run from the repository root:  /usr/bin/python3 validation/analytic/growth_model.py
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import write_csv  # noqa: E402

SCRIPT = "validation/analytic/growth_model.py"

N_W = 300.0
N_G0 = 100.0
K_PLUS = 20.0              # per rotation
K_MINUS = 4.0              # per rotation
NR_STEP, NR_MAX = 0.05, 30.0
NOISE_STD = 1.0
SEED = 20191127
START = (10.0, 2.0)        # Gauss-Newton starting guess (k+, k-)


def amplitude(kp, km):
    return N_W * (1.0 - km / kp) - N_G0


def model_ng(x, kp, km):
    return N_G0 + amplitude(kp, km) * (1.0 - np.exp(-kp * x / N_W))


def model_nplus(x, kp, km):
    return amplitude(kp, km) * (1.0 - np.exp(-kp * x / N_W)) + km * x


def jac_ng(x, kp, km):
    e = np.exp(-kp * x / N_W)
    d_kp = N_W * km / kp ** 2 * (1.0 - e) + amplitude(kp, km) * x / N_W * e
    d_km = -N_W / kp * (1.0 - e)
    return np.column_stack((d_kp, d_km))


def jac_nplus(x, kp, km):
    j = jac_ng(x, kp, km)
    j[:, 1] += x
    return j


def check_jacobian(model, jac, x, p):
    num = np.empty((x.size, 2))
    for i in range(2):
        h = 1e-6 * p[i]
        pp, pm = list(p), list(p)
        pp[i] += h
        pm[i] -= h
        num[:, i] = (model(x, *pp) - model(x, *pm)) / (2.0 * h)
    assert np.allclose(num, jac(x, *p), rtol=1e-6, atol=1e-6 * np.abs(num).max())


def gauss_newton(model, jac, x, y, p0, tol=1e-13, max_iter=200):
    p = np.array(p0, dtype=float)
    rss = np.sum((y - model(x, *p)) ** 2)
    for _ in range(max_iter):
        r = y - model(x, *p)
        j = jac(x, *p)
        step, *_ = np.linalg.lstsq(j, r, rcond=None)
        lam = 1.0
        while True:        # backtracking: halve the step until the RSS does not increase
            q = p + lam * step
            if q[0] > 0.0:
                rss_q = np.sum((y - model(x, *q)) ** 2)
                if rss_q <= rss:
                    break
            lam *= 0.5
            if lam < 1e-12:
                raise RuntimeError("Gauss-Newton line search failed")
        converged = np.all(np.abs(q - p) <= tol * np.abs(q))
        p, rss = q, rss_q
        if converged:
            break
    else:
        raise RuntimeError("Gauss-Newton did not converge")
    j = jac(x, *p)
    dof = x.size - p.size
    s2 = rss / dof
    cov = s2 * np.linalg.inv(j.T @ j)
    # optimality: gradient J^T r ~ 0
    g = j.T @ (y - model(x, *p))
    assert np.all(np.abs(g) <= 1e-8 * np.linalg.norm(j, axis=0) * np.linalg.norm(y)), g
    return p, np.sqrt(np.diag(cov)), s2


def main():
    n = int(round(NR_MAX / NR_STEP)) + 1
    x = np.arange(n) * NR_STEP
    assert n == 601 and abs(x[-1] - NR_MAX) < 1e-12

    rng = np.random.default_rng(SEED)
    noise_plus = rng.normal(0.0, NOISE_STD, n)
    noise_minus = rng.normal(0.0, NOISE_STD, n)
    n_plus = model_nplus(x, K_PLUS, K_MINUS) + noise_plus
    n_minus = K_MINUS * x + noise_minus
    n_g = N_G0 + n_plus - n_minus
    # exact model satisfies the identity too
    assert np.allclose(model_ng(x, K_PLUS, K_MINUS),
                       N_G0 + model_nplus(x, K_PLUS, K_MINUS) - K_MINUS * x, rtol=0, atol=1e-9)

    # eq. 17: through-origin linear least squares
    sxx = np.dot(x, x)
    km17 = np.dot(x, n_minus) / sxx
    s2_17 = np.sum((n_minus - km17 * x) ** 2) / (n - 1)
    km17_se = np.sqrt(s2_17 / sxx)

    check_jacobian(model_ng, jac_ng, x, (K_PLUS, K_MINUS))
    check_jacobian(model_nplus, jac_nplus, x, (K_PLUS, K_MINUS))
    p16, se16, s2_16 = gauss_newton(model_ng, jac_ng, x, n_g, START)
    p18, se18, s2_18 = gauss_newton(model_nplus, jac_nplus, x, n_plus, START)

    params = [
        ("n_w", "%.12e" % N_W), ("n_g0", "%.12e" % N_G0),
        ("k_plus_per_rotation", "%.12e" % K_PLUS), ("k_minus_per_rotation", "%.12e" % K_MINUS),
        ("n_r_step", "%g" % NR_STEP), ("n_r_max", "%g" % NR_MAX), ("n_samples", "%d" % n),
        ("noise_std_particles", "%g" % NOISE_STD), ("rng", "numpy.default_rng"),
        ("seed", "%d" % SEED), ("noise_order", "n_plus_then_n_minus"),
        ("n_g", "n_g0+n_plus-n_minus"), ("fit_fixed", "n_w,n_g0"),
        ("gauss_newton_start_k_plus", "%g" % START[0]), ("gauss_newton_start_k_minus", "%g" % START[1]),
    ]
    write_csv(SCRIPT, "growth_synthetic.csv",
              "Synthetic granule-growth series (Vo et al. 2019 eqs. 16-18) with seeded Gaussian "
              "noise on N+ and N-, N_g = N_g0 + N+ - N-; n_r in rotations, counts in particles",
              params, "n_r,n_g,n_plus,n_minus", zip(x, n_g, n_plus, n_minus))
    scal = [
        ("k_plus", K_PLUS), ("k_minus", K_MINUS), ("n_w", N_W), ("n_g0", N_G0),
        ("noise_std", NOISE_STD),
        ("k_minus_fit_eq17", km17), ("k_minus_fit_eq17_se", km17_se),
        ("k_plus_fit_eq16", p16[0]), ("k_plus_fit_eq16_se", se16[0]),
        ("k_minus_fit_eq16", p16[1]), ("k_minus_fit_eq16_se", se16[1]),
        ("k_plus_fit_eq18", p18[0]), ("k_plus_fit_eq18_se", se18[0]),
        ("k_minus_fit_eq18", p18[1]), ("k_minus_fit_eq18_se", se18[1]),
        ("residual_std_eq17", np.sqrt(s2_17)), ("residual_std_eq16", np.sqrt(s2_16)),
        ("residual_std_eq18", np.sqrt(s2_18)),
        ("n_g_plateau", N_W * (1.0 - K_MINUS / K_PLUS)),
    ]
    write_csv(SCRIPT, "growth_synthetic_scalars.csv",
              "Growth-model truth and least-squares fits to growth_synthetic.csv "
              "(eq. 17 linear through origin; eqs. 16 and 18 Gauss-Newton with n_w, n_g0 fixed; "
              "se from s^2 (J^T J)^-1)", params, "quantity,value", scal)
    print("eq17: k- = %.6f +/- %.6f" % (km17, km17_se))
    print("eq16: k+ = %.6f +/- %.6f   k- = %.6f +/- %.6f   (resid std %.4f)"
          % (p16[0], se16[0], p16[1], se16[1], np.sqrt(s2_16)))
    print("eq18: k+ = %.6f +/- %.6f   k- = %.6f +/- %.6f   (resid std %.4f)"
          % (p18[0], se18[0], p18[1], se18[1], np.sqrt(s2_18)))


if __name__ == "__main__":
    main()
