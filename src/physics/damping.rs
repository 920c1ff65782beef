//! Stable integration of stiff pair damping.
//!
//! With velocity-Verlet the half-step relative normal velocity of an isolated
//! pair under a dashpot c obeys v' = (1 - c dt / m_eff) v: explicit damping
//! diverges once c dt / m_eff > 2. The paper's own values (gamma_n = 5e-5 N s/m,
//! d_min = 10 um, dt = 1e-7 s) give 5.5 for the smallest pair, and lubrication
//! near contact (eq. 10) far more. Two measures keep the scheme stable for any c:
//!
//! 1. **Exact pair decay.** Each pair's coefficient is replaced by
//!    c_eff = m_eff (1 - exp(-c dt / m_eff)) / dt, which makes the isolated pair's
//!    relative velocity decay by exactly exp(-c dt / m_eff) per step, the closed
//!    form of m_eff dv/dt = -c v. For c dt / m_eff << 1, c_eff = c to first order,
//!    so ordinary damping is unchanged; for large c the pair's relative normal
//!    velocity is stopped within the step but never reversed.
//! 2. **Per-particle guard.** A particle with many stiff contacts could still be
//!    over-corrected by their sum. Gershgorin's theorem bounds the damping
//!    eigenvalues by 2 max_i s_i / dt with s_i = dt / m_i sum_j max(c_n,ij,
//!    3.5 c_t,ij) (3.5 = m_i (1/m_i + r_i^2 / I_i), the tangential inverse mass of a
//!    sphere); scaling every coefficient of pair ij by 1 / max(1, s_i, s_j) keeps
//!    all eigenvalues of the damping step within the stable range [0, 2] / dt.
//!    The guard is only evaluated when the a-priori bound [`guard_bound`] (with
//!    the densest possible neighbourhood) says it could bite.

use crate::config::resolve::{kissing_bound, PairCoefficients, SizeClass};

/// Tangential effective mass over the normal one for two solid spheres.
pub const TANGENTIAL_MASS_FACTOR: f64 = 2.0 / 7.0;
/// m (1/m + r^2 / I) for a solid sphere.
pub const TANGENTIAL_INVERSE_MASS_FACTOR: f64 = 3.5;

/// c_eff = m (1 - exp(-c dt / m)) / dt: the coefficient whose explicit step
/// reproduces the exact exponential decay of the pair's relative velocity.
#[inline]
pub fn exact_decay_coefficient(c: f64, m_eff: f64, dt: f64) -> f64 {
    if c == 0.0 {
        return 0.0;
    }
    let x = c * dt / m_eff;
    if x < 1e-5 {
        // Series of 1 - exp(-x) to avoid cancellation; exact to f64 here.
        c * (1.0 - 0.5 * x)
    } else {
        m_eff * (-(-x).exp_m1()) / dt
    }
}

/// The guard's contribution of one contact to s_i of a particle of mass `m_i`.
#[inline]
pub fn guard_share(c_n_eff: f64, c_t_eff: f64, m_i: f64, dt: f64) -> f64 {
    dt / m_i * c_n_eff.max(TANGENTIAL_INVERSE_MASS_FACTOR * c_t_eff)
}

/// Scale applied to all damping of a contact between particles with guard sums s_i, s_j.
#[inline]
pub fn guard_scale(s_i: f64, s_j: f64) -> f64 {
    1.0 / s_i.max(s_j).max(1.0)
}

/// A-priori upper bound of s_i over all particles, with the largest number of
/// spheres of each class that can touch one sphere (solid-angle bound) and three
/// wall facets. The guard is needed only if this exceeds 1.
pub fn guard_bound(
    classes: &[SizeClass],
    pairs: &[PairCoefficients],
    walls: &[PairCoefficients],
    dt: f64,
) -> f64 {
    guard_bound_with(classes, pairs, walls, dt, &|_, _| 0.0)
}

/// As [`guard_bound`], with an extra normal damping coefficient per class pair
/// (the largest lubrication coefficient, for instance).
pub fn guard_bound_with(
    classes: &[SizeClass],
    pairs: &[PairCoefficients],
    walls: &[PairCoefficients],
    dt: f64,
    extra_normal: &dyn Fn(usize, usize) -> f64,
) -> f64 {
    let nc = classes.len();
    let mut bound: f64 = 0.0;
    for a in 0..nc {
        let m = classes[a].mass;
        let mut worst_pair: f64 = 0.0;
        for b in 0..nc {
            let p = &pairs[a * nc + b];
            let cn = exact_decay_coefficient(p.gamma_n + extra_normal(a, b), p.m_eff, dt);
            let ct = exact_decay_coefficient(p.gamma_t, TANGENTIAL_MASS_FACTOR * p.m_eff, dt);
            let share = guard_share(cn, ct, m, dt);
            worst_pair =
                worst_pair.max(kissing_bound(classes[a].radius, classes[b].radius) * share);
        }
        let w = &walls[a];
        let cn = exact_decay_coefficient(w.gamma_n, w.m_eff, dt);
        let ct = exact_decay_coefficient(w.gamma_t, TANGENTIAL_MASS_FACTOR * w.m_eff, dt);
        bound = bound.max(worst_pair + 3.0 * guard_share(cn, ct, m, dt));
    }
    bound
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_decay_reproduces_exponential_and_small_c_limit() {
        let (m, dt) = (1e-12, 1e-7);
        let c = 5e-5; // x = 5
        let ce = exact_decay_coefficient(c, m, dt);
        let factor = 1.0 - ce * dt / m;
        assert!((factor - (-5.0f64).exp()).abs() < 1e-15);
        let small = 1e-12;
        let ce = exact_decay_coefficient(small, m, dt);
        assert!((ce / small - 1.0).abs() < 1e-6);
        assert_eq!(exact_decay_coefficient(0.0, m, dt), 0.0);
    }

    #[test]
    fn guard_scale_keeps_sums_at_most_one() {
        assert_eq!(guard_scale(0.3, 0.9), 1.0);
        assert_eq!(guard_scale(4.0, 2.0), 0.25);
    }
}
