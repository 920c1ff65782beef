//! Stable integration of stiff contacts: the paper's damping at d_min = 10 um.
//!
//! With velocity-Verlet the half-step velocities follow v' = v - dt M^-1 (C v + K x):
//! the explicit dashpot diverges once c dt / m_eff > 2 for an isolated pair, and
//! the paper's own values (gamma_n = 5e-5 N s/m, d_min = 10 um, dt = 1e-7 s)
//! give 5.5 for the smallest pair (19 for the tangential dashpot, whose
//! effective mass is 2/7 m_eff once rotation is counted), lubrication near
//! contact (eq. 10) far more. Two measures keep the scheme stable:
//!
//! 1. **Exact pair decay.** Each dashpot coefficient is replaced by
//!    c_eff = m (1 - exp(-c dt / m)) / dt, so that the isolated pair's relative
//!    velocity decays by exactly exp(-c dt / m) per step: the closed form of
//!    m dv/dt = -c v. For c dt / m << 1, c_eff = c to first order, so ordinary
//!    damping is unchanged; a stiff dashpot stops the pair's relative velocity
//!    within the step but never reverses it.
//! 2. **Per-particle stability guard.** For the isolated pair, the discrete
//!    oscillator z^2 - (2 - lambda dt - w^2 dt^2) z + (1 - lambda dt) = 0 is
//!    stable (Jury) iff w^2 dt^2 + 2 lambda dt < 4: a heavily damped pair loses
//!    half of the undamped limit w dt < 2 (the paper's tangential spring, k_t =
//!    80 N/m, has w dt = 1.75 against a damped limit of 1.41), and a particle
//!    with several stiff contacts sums them. Gershgorin's theorem bounds the
//!    eigenvalues of M^-1 C and M^-1 K by twice the row sums, which gives the
//!    sufficient condition s_i < 1 with
//!    s_i = 1/m_i sum_j [dt max(c_n, 3.5 c_t) + dt^2 / 2 max(k_n, 3.5 k_t)]
//!    (3.5 = m_i (1/m_i + r_i^2 / I_i), the tangential inverse mass of a sphere;
//!    exact for an isolated equal pair). Where s_i or s_j exceeds
//!    [`STABILITY_LIMIT`], every spring and dashpot coefficient of the contact
//!    is scaled by STABILITY_LIMIT / max(s_i, s_j), and only there (the
//!    `uniform` guard), or, with `time.guard = "dashpots_first"`, the
//!    dashpots give way first and the springs keep the law's stiffness
//!    wherever their own share fits ([`GuardMode`], [`particle_factors`]). The
//!    a-priori bound `physics::stability::guard_bound`, with the densest possible neighbourhood,
//!    says at start whether this can happen at all; the Coulomb limit mu f_n
//!    never changes, only how fast the contact relaxes towards it.
//! 3. **The dashpot sweep** (`time.guard = "dashpot_sweep"`,
//!    [`DampingTreatment::Swept`], `physics::sweep`): instead of scaling the
//!    dashpots, take them out of the explicit update and apply each
//!    contact's exact pair decay in turn, in a fixed order, to the velocities
//!    the sweep has reached. Each application is a momentum-conserving
//!    contraction of one contact's relative velocity, so the sweep is stable
//!    whatever c dt / m and however many contacts a particle has; the
//!    stability sums then hold the springs alone.

/// Tangential effective mass over the normal one for two solid spheres.
pub const TANGENTIAL_MASS_FACTOR: f64 = 2.0 / 7.0;
/// m (1/m + r^2 / I) for a solid sphere.
pub const TANGENTIAL_INVERSE_MASS_FACTOR: f64 = 3.5;
/// Largest stability sum s_i left unscaled (a 10 % margin below 1).
pub const STABILITY_LIMIT: f64 = 0.9;

/// c_eff = m (1 - exp(-c dt / m)) / dt: the coefficient whose explicit step
/// reproduces the exact exponential decay of the pair's relative velocity.
#[inline]
pub fn exact_decay_coefficient(c: f64, m_eff: f64, dt: f64) -> f64 {
    if c == 0.0 {
        return 0.0;
    }
    let x = c * dt / m_eff;
    if x < 1e-5 {
        // Series of 1 - exp(-x), avoiding cancellation; exact to f64 here.
        c * (1.0 - 0.5 * x)
    } else {
        m_eff * (-(-x).exp_m1()) / dt
    }
}

/// One contact's term of s_i, times m_i [kg]: dt max(c_n, 3.5 c_t) + dt^2/2 max(k_n, 3.5 k_t).
#[inline]
pub fn stability_share(c_n: f64, c_t: f64, k_n: f64, k_t: f64, dt: f64) -> f64 {
    let t = TANGENTIAL_INVERSE_MASS_FACTOR;
    dt * c_n.max(t * c_t) + 0.5 * dt * dt * k_n.max(t * k_t)
}

/// Scale of a contact's coefficients between particles with stability sums s_i, s_j.
#[inline]
pub fn guard_scale(s_i: f64, s_j: f64) -> f64 {
    let s = s_i.max(s_j);
    if s > STABILITY_LIMIT {
        STABILITY_LIMIT / s
    } else {
        1.0
    }
}

/// The spring part of one contact's share, times m_i [kg]: dt^2/2 max(k_n, 3.5 k_t)
/// (the rest of [`stability_share`] is the dashpot part, dt max(c_n, 3.5 c_t)).
#[inline]
pub fn spring_share(k_n: f64, k_t: f64, dt: f64) -> f64 {
    0.5 * dt * dt * k_n.max(TANGENTIAL_INVERSE_MASS_FACTOR * k_t)
}

/// The factors the guard applies to a contact's springs (k_n, k_t) and to
/// its dashpots (normal, tangential, lubrication). 1 is "as the law says".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardScale {
    pub spring: f64,
    pub dashpot: f64,
}

impl GuardScale {
    pub const UNSCALED: GuardScale = GuardScale {
        spring: 1.0,
        dashpot: 1.0,
    };

    /// Both coefficients by the same factor (the `uniform` guard).
    pub fn uniform(scale: f64) -> Self {
        GuardScale {
            spring: scale,
            dashpot: scale,
        }
    }

    /// The factors of a contact between particles with factors `self` and
    /// `other`: each the smaller, so that neither particle's sum can exceed
    /// the limit. For `uniform` factors L/s_i, L/s_j this is L / max(s_i, s_j)
    /// bit for bit (correctly rounded division is monotone), as [`guard_scale`].
    #[inline]
    pub fn min(self, other: GuardScale) -> GuardScale {
        GuardScale {
            spring: self.spring.min(other.spring),
            dashpot: self.dashpot.min(other.dashpot),
        }
    }

    pub fn is_unscaled(&self) -> bool {
        self.spring >= 1.0 && self.dashpot >= 1.0
    }

    /// The smaller of the two factors.
    pub fn smallest(&self) -> f64 {
        self.spring.min(self.dashpot)
    }
}

pub use crate::config::schema::GuardMode;

/// A particle's guard factors from its stability sum `s` (= K + D) and the
/// spring part `k` of it (both divided by m_i). Below the limit, none.
#[inline]
pub fn particle_factors(mode: GuardMode, s: f64, k: f64) -> GuardScale {
    if s <= STABILITY_LIMIT {
        return GuardScale::UNSCALED;
    }
    // A law without an a-priori bound (Hertz-Mindlin's facet share) has no split.
    let mode = if k.is_finite() {
        mode
    } else {
        GuardMode::Uniform
    };
    match mode {
        GuardMode::Uniform => GuardScale::uniform(guard_scale(s, 0.0)),
        // The sums hold the springs alone (`DampingTreatment::Swept`); the
        // swept dashpots are never scaled.
        GuardMode::DashpotSweep => GuardScale {
            spring: guard_scale(s, 0.0),
            dashpot: 1.0,
        },
        GuardMode::DashpotsFirst => {
            // D' = min(D, max(L - K, L / 2)), K' = L - D', in two cases so
            // that a spring that fits is not scaled by a rounding error.
            let l = STABILITY_LIMIT;
            let d = s - k;
            if k <= 0.5 * l {
                // Here D > L - K >= L / 2: the dashpots take what the springs leave.
                GuardScale {
                    spring: 1.0,
                    dashpot: (l - k) / d,
                }
            } else {
                let d_kept = d.min(0.5 * l);
                GuardScale {
                    spring: (l - d_kept) / k,
                    dashpot: if d > d_kept { d_kept / d } else { 1.0 },
                }
            }
        }
    }
}

/// How dashpot coefficients enter the step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DampingTreatment {
    /// Exact pair decay plus the per-particle guard (this module).
    Stable,
    /// The raw coefficients, explicitly: diverges once c dt / m_eff > 2
    /// (kept so that tests can show what the plain update does).
    Explicit,
    /// No dashpot in the explicit forces (and no Coulomb cap there, as the cap
    /// applies to spring plus dashpot): the dashpot sweep (`physics::sweep`)
    /// adds them with their exact-decay coefficients, unscaled, and caps.
    Swept,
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

    /// For an isolated equal pair, s < 1 is exactly the Jury condition
    /// w^2 dt^2 + 2 lambda dt < 4 (w^2 = k / m_eff, lambda = c / m_eff, m_eff = m / 2).
    #[test]
    fn stability_sum_of_an_equal_pair_is_the_jury_condition() {
        let (m, k, c, dt) = (2.0, 3.0, 0.4, 0.7);
        let s = stability_share(c, 0.0, k, 0.0, dt) / m;
        let m_eff = m / 2.0;
        let jury = (k / m_eff * dt * dt + 2.0 * c / m_eff * dt) / 4.0;
        assert!((s - jury).abs() < 1e-15);
    }

    /// Whatever the split, a particle's scaled sum K' + D' stays within the
    /// limit; `uniform` is `guard_scale`; `dashpots_first` keeps springs whose
    /// share fits beside half the budget and never drops the dashpots below it.
    #[test]
    fn particle_factors_keep_the_sum_within_the_limit() {
        let l = STABILITY_LIMIT;
        for &k in &[0.0, 0.05, 0.3, 0.45, 0.7, 0.9, 1.5, 4.0] {
            for &d in &[0.0, 0.1, 0.5, 0.9, 2.0, 10.0] {
                let s = k + d;
                for mode in [GuardMode::Uniform, GuardMode::DashpotsFirst] {
                    let f = particle_factors(mode, s, k);
                    let scaled = f.spring * k + f.dashpot * (s - k);
                    assert!(
                        scaled <= l * (1.0 + 1e-12),
                        "{mode:?} k {k} d {d}: {scaled}"
                    );
                    assert!(
                        f.spring > 0.0 && f.spring <= 1.0 && f.dashpot > 0.0 && f.dashpot <= 1.0
                    );
                    if s <= l {
                        assert!(f.is_unscaled());
                    }
                }
                let u = particle_factors(GuardMode::Uniform, s, k);
                assert_eq!(u.spring, guard_scale(s, 0.0));
                let f = particle_factors(GuardMode::DashpotsFirst, s, k);
                if s > l {
                    if k <= 0.5 * l {
                        assert_eq!(f.spring, 1.0, "k {k} d {d}");
                    }
                    assert!(
                        f.dashpot * d >= (0.5 * l).min(d) * (1.0 - 1e-12),
                        "k {k} d {d}"
                    );
                }
            }
        }
        // The dashpot sweep: the sum is the springs' alone, the dashpots are never scaled.
        for &k in &[0.0, 0.3, 0.9, 1.5, 4.0] {
            let f = particle_factors(GuardMode::DashpotSweep, k, k);
            assert_eq!(f.dashpot, 1.0);
            assert!(f.spring * k <= l * (1.0 + 1e-12), "sweep k {k}");
            assert_eq!(f.spring == 1.0, k <= l, "sweep k {k}");
        }
        // Pair factors are the smaller of the two particles' (L / max for uniform).
        let (a, b) = (
            particle_factors(GuardMode::Uniform, 1.7, 0.2),
            particle_factors(GuardMode::Uniform, 2.3, 0.9),
        );
        assert_eq!(a.min(b).spring, guard_scale(1.7, 2.3));
    }

    #[test]
    fn guard_scale_keeps_sums_at_the_limit() {
        assert_eq!(guard_scale(0.3, 0.9), 1.0);
        assert!((guard_scale(1.8, 0.2) - 0.5).abs() < 1e-15);
    }
}
