//! Least-squares fits of the growth model, eqs. (13)-(18) of section 3:
//!
//!   N_g(N_r) = N_g0 + {N_w (1 - k-/k+) - N_g0} (1 - exp(-k+ N_r / N_w))    (16)
//!   N-(N_r)  = k- N_r                                                    (17)
//!   N+(N_r)  = {N_w (1 - k-/k+) - N_g0} (1 - exp(-k+ N_r / N_w)) + k- N_r  (18)
//!
//! Eq. (17) is linear (least squares through the origin); eqs. (16) and (18)
//! are fitted for (k+, k-) by Levenberg-Marquardt. Uncertainties are one
//! standard error from the covariance s^2 (J^T J)^-1, s^2 the residual variance.

use serde::Serialize;

/// The growth model's fixed numbers: N_w wet particles, N_g0 in the granule at N_r = 0.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Model {
    pub n_wet: f64,
    pub n_g0: f64,
}

impl Model {
    fn amplitude(&self, k_plus: f64, k_minus: f64) -> f64 {
        self.n_wet * (1.0 - k_minus / k_plus) - self.n_g0
    }
    /// Eq. (16).
    pub fn granule_size(&self, n_r: f64, k_plus: f64, k_minus: f64) -> f64 {
        self.n_g0 + self.amplitude(k_plus, k_minus) * (1.0 - (-k_plus * n_r / self.n_wet).exp())
    }
    /// Eq. (17).
    pub fn erosions(&self, n_r: f64, k_minus: f64) -> f64 {
        k_minus * n_r
    }
    /// Eq. (18).
    pub fn accretions(&self, n_r: f64, k_plus: f64, k_minus: f64) -> f64 {
        self.amplitude(k_plus, k_minus) * (1.0 - (-k_plus * n_r / self.n_wet).exp()) + k_minus * n_r
    }
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FitResult {
    pub equation: String,
    pub k_plus: Option<f64>,
    pub k_plus_std_error: Option<f64>,
    pub k_minus: f64,
    pub k_minus_std_error: f64,
    /// Root-mean-square residual [particles].
    pub rms_residual: f64,
    pub residuals: Vec<f64>,
    pub points: usize,
    pub converged: bool,
}

impl FitResult {
    /// Residuals are long for event series; keep them in the JSON only when few.
    pub fn trimmed(mut self) -> Self {
        if self.residuals.len() > 200 {
            self.residuals.clear();
        }
        self
    }
}

/// Eq. (17): k- = sum(N_r N-) / sum(N_r^2).
pub fn fit_erosion(n_r: &[f64], n_minus: &[f64]) -> FitResult {
    let sxx: f64 = n_r.iter().map(|x| x * x).sum();
    let sxy: f64 = n_r.iter().zip(n_minus).map(|(x, y)| x * y).sum();
    let k = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let residuals: Vec<f64> = n_r.iter().zip(n_minus).map(|(x, y)| y - k * x).collect();
    let dof = (n_r.len() as f64 - 1.0).max(1.0);
    let s2 = residuals.iter().map(|r| r * r).sum::<f64>() / dof;
    FitResult {
        equation: "17".into(),
        k_plus: None,
        k_plus_std_error: None,
        k_minus: k,
        k_minus_std_error: if sxx > 0.0 {
            (s2 / sxx).sqrt()
        } else {
            f64::NAN
        },
        rms_residual: rms(&residuals),
        residuals,
        points: n_r.len(),
        converged: true,
    }
}

fn rms(r: &[f64]) -> f64 {
    if r.is_empty() {
        return 0.0;
    }
    (r.iter().map(|x| x * x).sum::<f64>() / r.len() as f64).sqrt()
}

/// Levenberg-Marquardt for two parameters with a central-difference Jacobian.
fn levenberg_marquardt(
    xs: &[f64],
    ys: &[f64],
    f: &dyn Fn(f64, [f64; 2]) -> f64,
    start: [f64; 2],
) -> ([f64; 2], [[f64; 2]; 2], Vec<f64>, bool) {
    let residuals =
        |p: [f64; 2]| -> Vec<f64> { xs.iter().zip(ys).map(|(&x, &y)| y - f(x, p)).collect() };
    let cost = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let jacobian = |p: [f64; 2]| -> Vec<[f64; 2]> {
        xs.iter()
            .map(|&x| {
                let mut row = [0.0; 2];
                for k in 0..2 {
                    let h = 1e-6 * p[k].abs().max(1e-6);
                    let (mut up, mut down) = (p, p);
                    up[k] += h;
                    down[k] -= h;
                    row[k] = (f(x, up) - f(x, down)) / (2.0 * h);
                }
                row
            })
            .collect()
    };
    let normal = |j: &[[f64; 2]], r: &[f64]| {
        let mut a = [[0.0; 2]; 2];
        let mut g = [0.0; 2];
        for (row, ri) in j.iter().zip(r) {
            for u in 0..2 {
                g[u] += row[u] * ri;
                for v in 0..2 {
                    a[u][v] += row[u] * row[v];
                }
            }
        }
        (a, g)
    };
    let mut p = start;
    let mut r = residuals(p);
    let mut c = cost(&r);
    let mut lambda = 1e-3;
    let mut converged = false;
    for _ in 0..500 {
        let j = jacobian(p);
        let (a, g) = normal(&j, &r);
        let m = [
            [a[0][0] * (1.0 + lambda), a[0][1]],
            [a[1][0], a[1][1] * (1.0 + lambda)],
        ];
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        if det == 0.0 || !det.is_finite() {
            break;
        }
        let step = [
            (m[1][1] * g[0] - m[0][1] * g[1]) / det,
            (m[0][0] * g[1] - m[1][0] * g[0]) / det,
        ];
        let trial = [p[0] + step[0], p[1] + step[1]];
        let tr = residuals(trial);
        let tc = cost(&tr);
        let small = (step[0].abs() <= 1e-10 * p[0].abs().max(1e-12))
            && (step[1].abs() <= 1e-10 * p[1].abs().max(1e-12));
        let (accepted, done) = judge_step(c, tc, small, &mut lambda);
        if accepted {
            p = trial;
            r = tr;
            c = tc;
        }
        if done {
            converged = true;
            break;
        }
    }
    let j = jacobian(p);
    let (a, _) = normal(&j, &r);
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let dof = (xs.len() as f64 - 2.0).max(1.0);
    let s2 = c / dof;
    let cov = if det != 0.0 {
        [
            [a[1][1] / det * s2, -a[0][1] / det * s2],
            [-a[1][0] / det * s2, a[0][0] / det * s2],
        ]
    } else {
        [[f64::NAN; 2]; 2]
    };
    (p, cov, r, converged)
}

fn two_parameter_fit(
    equation: &str,
    xs: &[f64],
    ys: &[f64],
    f: &dyn Fn(f64, [f64; 2]) -> f64,
    start: [f64; 2],
) -> FitResult {
    let (p, cov, residuals, converged) = levenberg_marquardt(xs, ys, f, start);
    FitResult {
        equation: equation.into(),
        k_plus: Some(p[0]),
        k_plus_std_error: Some(cov[0][0].sqrt()),
        k_minus: p[1],
        k_minus_std_error: cov[1][1].sqrt(),
        rms_residual: rms(&residuals),
        residuals,
        points: xs.len(),
        converged,
    }
}

/// A starting point for (k+, k-): k- from eq. (17), k+ from the initial slope of N+.
fn start(model: &Model, n_r: &[f64], n_plus: &[f64], k_minus: f64) -> [f64; 2] {
    // The mean slope over the whole series: robust to the first few events.
    let slope = match (n_r.last(), n_plus.last()) {
        (Some(&x), Some(&y)) if x > 0.0 => y / x,
        _ => 1.0,
    };
    // dN+/dN_r at 0 = k+ (1 - N_g0 / N_w).
    let k_plus = (slope / (1.0 - model.n_g0 / model.n_wet).max(1e-3)).max(1e-3);
    [k_plus, k_minus.max(0.0)]
}

/// Eq. (16) fitted to N_g.
pub fn fit_growth(model: &Model, n_r: &[f64], n_g: &[f64], start_point: [f64; 2]) -> FitResult {
    let m = *model;
    two_parameter_fit(
        "16",
        n_r,
        n_g,
        &move |x, p| m.granule_size(x, p[0], p[1]),
        start_point,
    )
}

/// Eq. (18) fitted to N+.
pub fn fit_accretion(
    model: &Model,
    n_r: &[f64],
    n_plus: &[f64],
    start_point: [f64; 2],
) -> FitResult {
    let m = *model;
    two_parameter_fit(
        "18",
        n_r,
        n_plus,
        &move |x, p| m.accretions(x, p[0], p[1]),
        start_point,
    )
}

/// Gauss-Newton with a Levenberg damping for one parameter, central
/// differences; returns (k, variance, residuals, converged).
fn one_parameter_fit(
    xs: &[f64],
    ys: &[f64],
    f: &dyn Fn(f64, f64) -> f64,
    start: f64,
) -> (f64, f64, Vec<f64>, bool) {
    let residuals =
        |k: f64| -> Vec<f64> { xs.iter().zip(ys).map(|(&x, &y)| y - f(x, k)).collect() };
    let cost = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut k = start;
    let mut r = residuals(k);
    let mut c = cost(&r);
    let mut lambda = 1e-3;
    let mut converged = false;
    let slope = |k: f64| -> Vec<f64> {
        let h = 1e-6 * k.abs().max(1e-6);
        xs.iter()
            .map(|&x| (f(x, k + h) - f(x, k - h)) / (2.0 * h))
            .collect()
    };
    for _ in 0..500 {
        let j = slope(k);
        let a: f64 = j.iter().map(|v| v * v).sum();
        let g: f64 = j.iter().zip(&r).map(|(v, ri)| v * ri).sum();
        if a == 0.0 || !a.is_finite() {
            break;
        }
        let step = g / (a * (1.0 + lambda));
        let trial = k + step;
        let tr = residuals(trial);
        let tc = cost(&tr);
        let small = step.abs() <= 1e-12 * k.abs().max(1e-12);
        let (accepted, done) = judge_step(c, tc, small, &mut lambda);
        if accepted {
            k = trial;
            r = tr;
            c = tc;
        }
        if done {
            converged = true;
            break;
        }
    }
    let a: f64 = slope(k).iter().map(|v| v * v).sum();
    let dof = (xs.len() as f64 - 1.0).max(1.0);
    let var = if a > 0.0 { c / dof / a } else { f64::NAN };
    (k, var, r, converged)
}

/// Eq. (18) fitted to N+ for k+ alone, with k- fixed (the paper's second
/// step, after k- from eq. 17). The reported k- and its error are the fixed
/// value's.
pub fn fit_accretion_fixed_k_minus(
    model: &Model,
    n_r: &[f64],
    n_plus: &[f64],
    erosion: &FitResult,
) -> FitResult {
    let m = *model;
    let k_minus = erosion.k_minus;
    let s = start(model, n_r, n_plus, k_minus);
    let (k_plus, var, residuals, converged) = one_parameter_fit(
        n_r,
        n_plus,
        &move |x, kp| m.accretions(x, kp, k_minus),
        s[0],
    );
    FitResult {
        equation: "18".into(),
        k_plus: Some(k_plus),
        k_plus_std_error: Some(var.sqrt()),
        k_minus,
        k_minus_std_error: erosion.k_minus_std_error,
        rms_residual: rms(&residuals),
        residuals,
        points: n_r.len(),
        converged,
    }
}

/// The paper's procedure (section 3): k- from eq. (17) on the erosion series
/// (restricted to `window` of N_r when given, for a non-linear erosion as in
/// Fig. 10), then k+ from eq. (18) with that k- fixed; eq. (16) on N_g with
/// both free as a third estimate. Returns [eq. 16, eq. 17, eq. 18 with k- fixed].
pub fn fit_paper(
    model: &Model,
    n_r: &[f64],
    n_g: &[f64],
    n_plus: &[f64],
    n_minus: &[f64],
    window: Option<(f64, f64)>,
) -> [FitResult; 3] {
    let (wx, wy): (Vec<f64>, Vec<f64>) = n_r
        .iter()
        .zip(n_minus)
        .filter(|(x, _)| window.is_none_or(|(a, b)| **x >= a && **x <= b))
        .map(|(x, y)| (*x, *y))
        .unzip();
    let erosion = fit_erosion(&wx, &wy);
    let accretion = fit_accretion_fixed_k_minus(model, n_r, n_plus, &erosion);
    let s = start(model, n_r, n_plus, erosion.k_minus);
    let growth = fit_growth(model, n_r, n_g, s);
    [growth, erosion, accretion]
}

/// All three fits, each free (eq. 18 with k+ and k- both fitted).
pub fn fit_all(
    model: &Model,
    n_r: &[f64],
    n_g: &[f64],
    n_plus: &[f64],
    n_minus: &[f64],
) -> [FitResult; 3] {
    let erosion = fit_erosion(n_r, n_minus);
    let s = start(model, n_r, n_plus, erosion.k_minus);
    let growth = fit_growth(model, n_r, n_g, s);
    let accretion = fit_accretion(model, n_r, n_plus, s);
    [growth, erosion, accretion]
}

/// One Levenberg-Marquardt decision on a trial step of cost `tc` from cost
/// `c`: accept it (and relax the damping `lambda`) if the cost did not rise,
/// else stiffen `lambda`. Returns (accepted, done): done when an accepted step
/// was tiny (`small`) or gained almost nothing, or when `lambda` ran away.
fn judge_step(c: f64, tc: f64, small: bool, lambda: &mut f64) -> (bool, bool) {
    if tc.is_finite() && tc <= c {
        *lambda = (*lambda * 0.3).max(1e-12);
        (true, small || c - tc <= 1e-15 * tc.max(1e-300))
    } else {
        *lambda *= 10.0;
        (false, *lambda > 1e12)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's procedure on exact synthetic data recovers k+ and k-.
    #[test]
    fn paper_procedure_recovers_known_rates() {
        let model = Model {
            n_wet: 300.0,
            n_g0: 100.0,
        };
        let (kp, km) = (120.0, 4.0);
        let n_r: Vec<f64> = (0..=40).map(|k| k as f64 * 0.5).collect();
        let n_g: Vec<f64> = n_r.iter().map(|&x| model.granule_size(x, kp, km)).collect();
        let n_minus: Vec<f64> = n_r.iter().map(|&x| model.erosions(x, km)).collect();
        let n_plus: Vec<f64> = n_r.iter().map(|&x| model.accretions(x, kp, km)).collect();
        let [g, e, a] = fit_paper(&model, &n_r, &n_g, &n_plus, &n_minus, Some((0.0, 10.0)));
        assert!((e.k_minus - km).abs() < 1e-9);
        assert!((a.k_plus.unwrap() - kp).abs() < 1e-6 * kp, "{:?}", a.k_plus);
        assert_eq!(a.k_minus, e.k_minus);
        assert!((g.k_plus.unwrap() - kp).abs() < 1e-4 * kp);
        assert_eq!(e.points, 21, "the window keeps N_r in [0, 10]");
    }

    /// Synthetic data from eq. (16)-(18) with known k+ and k-: the fits
    /// recover them (exactly without noise, within 3 standard errors with
    /// a deterministic pseudo-noise of +-1 particle).
    #[test]
    fn fits_recover_known_rates() {
        let model = Model {
            n_wet: 300.0,
            n_g0: 100.0,
        };
        let (kp, km) = (120.0, 4.0);
        let n_r: Vec<f64> = (0..=40).map(|k| k as f64 * 0.5).collect();
        for noise in [0.0, 1.0] {
            let wobble = |k: usize| noise * ((k * 7919 % 13) as f64 / 6.0 - 1.0);
            let n_g: Vec<f64> = n_r
                .iter()
                .enumerate()
                .map(|(k, &x)| model.granule_size(x, kp, km) + wobble(k))
                .collect();
            let n_minus: Vec<f64> = n_r
                .iter()
                .enumerate()
                .map(|(k, &x)| model.erosions(x, km) + wobble(k + 3))
                .collect();
            let n_plus: Vec<f64> = n_r
                .iter()
                .enumerate()
                .map(|(k, &x)| model.accretions(x, kp, km) + wobble(k + 5))
                .collect();
            let [g, e, a] = fit_all(&model, &n_r, &n_g, &n_plus, &n_minus);
            for f in [&g, &a] {
                assert!(f.converged, "{f:?}");
                let (kp_fit, kp_err) = (f.k_plus.unwrap(), f.k_plus_std_error.unwrap());
                if noise == 0.0 {
                    assert!(
                        (kp_fit / kp - 1.0).abs() < 1e-6,
                        "eq {}: k+ {kp_fit}",
                        f.equation
                    );
                    assert!(
                        (f.k_minus / km - 1.0).abs() < 1e-5,
                        "eq {}: k- {}",
                        f.equation,
                        f.k_minus
                    );
                } else {
                    assert!(
                        (kp_fit - kp).abs() < 3.0 * kp_err + 1e-9,
                        "eq {}: k+ {kp_fit} +- {kp_err}",
                        f.equation
                    );
                    assert!((f.k_minus - km).abs() < 3.0 * f.k_minus_std_error + 1e-9);
                }
            }
            if noise == 0.0 {
                assert!((e.k_minus / km - 1.0).abs() < 1e-12);
            } else {
                assert!((e.k_minus - km).abs() < 3.0 * e.k_minus_std_error);
            }
        }
    }
}
