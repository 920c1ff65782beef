//! Hertz-Mindlin contact with Coulomb friction, as LIGGGHTS 3.8's default
//! `pair_style gran model hertz tangential history`.
//!
//! Every coefficient is a pure function of the overlap delta >= 0 [m] (the
//! negative of [`super::NormalLaw`]'s gap), so that the engine can treat the
//! law like [`super::spring_dashpot`]: an explicit elastic force plus a
//! linear dashpot coefficient on the relative velocity, both re-evaluated at
//! every step's overlap.
//!
//! Sources, LIGGGHTS-PUBLIC tag 3.8.0 (commit 7c32dc4e; these files are
//! unchanged up to the last public commit 3d5c00f2), the version Debian ships
//! as `liggghts` 3.8.0+repack1:
//!
//! * `src/global_properties.cpp`
//!   - l. 432 `Yeff = 1./((1.-pow(vi,2.))/Yi+(1.-pow(vj,2.))/Yj)`
//!   - l. 463 `Geff = 1./(2.*(2.-vi)*(1.+vi)/Yi+2.*(2.-vj)*(1.+vj)/Yj)`
//!   - l. 516 and 539 `betaeff = log(e) / sqrt(pow(log(e),2.)+pow(M_PI,2.))`
//!     (l. 488: LIGGGHTS refuses e <= 0.05 or e > 1)
//! * `src/normal_model_hertz.h`
//!   - l. 211 `reff = is_wall ? radi : radi*radj/(radi+radj)`
//!   - l. 221 `sqrtval = sqrt(reff*deltan)`
//!   - l. 231 `Sn = 2.*Yeff*sqrtval`, l. 232 `St = 8.*Geff*sqrtval`
//!   - l. 234 `kn = 4./3.*Yeff*sqrtval`, l. 235 `kt = St`
//!   - l. 237 `gamman = -2.*sqrtFiveOverSix*betaeff*sqrt(Sn*meff)`
//!   - l. 238 `gammat = tangential_damping ? -2.*sqrtFiveOverSix*betaeff*sqrt(St*meff) : 0`
//!     (`tangential_damping` is `on` by default, l. 90)
//!   - l. 253-261 `Fn = kn*deltan - gamman*vn`, set to 0 when negative only
//!     with `limitForce on` (default `off`, l. 70 and l. 91)
//! * `src/pair_gran_base.h` l. 384 `meff = mi*mj/(mi+mj)`;
//!   `src/fix_wall_gran_base.h` l. 195 `meff = mass` (the particle's) for a wall.
//! * `src/tangential_model_history.h` l. 147-217: the shear is projected onto the tangent plane without rescaling and Coulomb caps the elastic part; drum's own tangential spring (`spring_dashpot::tangential_force`) is used instead (see `physics::contact::Tangential::Mindlin`).
//!
//! Normal force (SI units; delta [m], delta' = closing speed [m/s]):
//!
//!   F_n = 4/3 E* sqrt(R*) delta^(3/2) + gamma_n(delta) delta'          [N]
//!
//! Drum clips the total at F_n >= 0 (a contact never pulls; the cohesion
//! comes only from the capillary law), which is LIGGGHTS' `limitForce on`:
//! use [`super::spring_dashpot::clipped_normal_force`] with
//! `normal_elastic_force(delta)` and `normal_damping(delta)`.
//!
//! Restitution: with y = delta^(5/4) the phase-plane equation of a head-on
//! collision, m* v dv/d delta = -F_n, becomes that of a linear oscillator
//! with damping ratio zeta = -beta, and F_n = 0 maps onto the linear force
//! zero. So a collision's restitution is exactly the linear spring-dashpot's
//! (`validation/analytic/hertz_collision.py`), for any speed and size:
//! unclipped e = exp(-pi zeta / sqrt(1 - zeta^2)), the e the dashpot was
//! built from; clipped e = exp(-zeta (pi - 2 asin zeta) / sqrt(1 - zeta^2)),
//! higher (0.5503 for e = 0.5). Only the contact time differs from the
//! linear law's.
//!
//! With a wall of the same material, LIGGGHTS takes the same E* and G*
//! (the wall is an atom type with its own Y and nu), R* = r and m* = m.

/// sqrt(5/6), as written out in `normal_model_hertz.h` l. 236.
pub const SQRT_FIVE_SIXTHS: f64 = 0.912_870_929_175_276_9;

/// 2 (15/16)^(2/5) (2/5) B(2/5, 1/2): t_c = this * (m*^2 / (R* E*^2 v0))^(1/5)
/// for the undamped Hertz collision (the often-quoted 2.868).
pub const HERTZ_COLLISION_TIME_FACTOR: f64 = 2.868_265_699_195_331;

/// E* [Pa] of two materials with Young's moduli `y1`, `y2` [Pa] and Poisson
/// ratios `nu1`, `nu2`: 1 / ((1 - nu1^2)/Y1 + (1 - nu2^2)/Y2) (LIGGGHTS
/// `createYeff`); Y / (2 (1 - nu^2)) for one material.
pub fn effective_youngs_modulus(y1: f64, nu1: f64, y2: f64, nu2: f64) -> f64 {
    1.0 / ((1.0 - nu1 * nu1) / y1 + (1.0 - nu2 * nu2) / y2)
}

/// G* [Pa]: 1 / (2 (2 - nu1)(1 + nu1)/Y1 + 2 (2 - nu2)(1 + nu2)/Y2) (LIGGGHTS
/// `createGeff`), i.e. 1 / ((2 - nu1)/G1 + (2 - nu2)/G2) with G = Y / (2 (1 + nu));
/// Y / (4 (2 - nu)(1 + nu)) for one material.
pub fn effective_shear_modulus(y1: f64, nu1: f64, y2: f64, nu2: f64) -> f64 {
    1.0 / (2.0 * (2.0 - nu1) * (1.0 + nu1) / y1 + 2.0 * (2.0 - nu2) * (1.0 + nu2) / y2)
}

/// beta = ln e / sqrt(ln^2 e + pi^2) (dimensionless, <= 0) for a restitution
/// coefficient 0 < e <= 1 (LIGGGHTS `createBetaEff`).
pub fn damping_beta(restitution: f64) -> f64 {
    debug_assert!(restitution > 0.0 && restitution <= 1.0);
    let ln_e = restitution.ln();
    ln_e / (ln_e * ln_e + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

/// The coefficients of one contact: a particle pair or a particle and a wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HertzMindlin {
    /// Effective Young's modulus E* [Pa].
    pub e_star: f64,
    /// Effective shear modulus G* [Pa].
    pub g_star: f64,
    /// Effective radius R* [m].
    pub r_star: f64,
    /// Effective mass m* [kg].
    pub m_star: f64,
    /// Damping parameter beta = ln e / sqrt(ln^2 e + pi^2) (dimensionless, <= 0).
    pub beta: f64,
}

impl HertzMindlin {
    /// Two spheres of one material (Young's modulus `youngs` [Pa], Poisson
    /// ratio `poisson`, restitution coefficient `restitution` in (0, 1]) with
    /// radii `r1`, `r2` [m] and masses `m1`, `m2` [kg]:
    /// E* = Y / (2 (1 - nu^2)), G* = Y / (4 (2 - nu)(1 + nu)),
    /// R* = r1 r2 / (r1 + r2), m* = m1 m2 / (m1 + m2).
    pub fn pair(
        youngs: f64,
        poisson: f64,
        r1: f64,
        r2: f64,
        m1: f64,
        m2: f64,
        restitution: f64,
    ) -> Self {
        HertzMindlin {
            e_star: effective_youngs_modulus(youngs, poisson, youngs, poisson),
            g_star: effective_shear_modulus(youngs, poisson, youngs, poisson),
            r_star: r1 * r2 / (r1 + r2),
            m_star: m1 * m2 / (m1 + m2),
            beta: damping_beta(restitution),
        }
    }

    /// A sphere of radius `r` [m] and mass `m` [kg] against a wall of the same
    /// material, as LIGGGHTS' `fix wall/gran model hertz`: the same E* and G*
    /// as a pair of that material, R* = r, m* = m.
    pub fn wall(youngs: f64, poisson: f64, r: f64, m: f64, restitution: f64) -> Self {
        HertzMindlin {
            e_star: effective_youngs_modulus(youngs, poisson, youngs, poisson),
            g_star: effective_shear_modulus(youngs, poisson, youngs, poisson),
            r_star: r,
            m_star: m,
            beta: damping_beta(restitution),
        }
    }

    /// sqrt(R* delta) [m], zero out of contact (delta <= 0).
    #[inline]
    fn root(&self, delta: f64) -> f64 {
        (self.r_star * delta.max(0.0)).sqrt()
    }

    /// F_el = 4/3 E* sqrt(R*) delta^(3/2) [N] = k_n delta with LIGGGHTS'
    /// secant k_n = 4/3 E* sqrt(R* delta); repulsive, zero for delta <= 0.
    #[inline]
    pub fn normal_elastic_force(&self, delta: f64) -> f64 {
        4.0 / 3.0 * self.e_star * self.root(delta) * delta.max(0.0)
    }

    /// dF_el/d delta = S_n = 2 E* sqrt(R* delta) [N/m], the tangent stiffness:
    /// the one that bounds the explicit step. Its largest value in a collision
    /// at closing speed v0 is `normal_stiffness(max_overlap(v0))`.
    #[inline]
    pub fn normal_stiffness(&self, delta: f64) -> f64 {
        2.0 * self.e_star * self.root(delta)
    }

    /// gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*) [N s/m], the coefficient of the
    /// closing speed in F_n (grows as delta^(1/4); zero at first touch).
    #[inline]
    pub fn normal_damping(&self, delta: f64) -> f64 {
        -2.0 * SQRT_FIVE_SIXTHS * self.beta * (self.normal_stiffness(delta) * self.m_star).sqrt()
    }

    /// k_t = S_t = 8 G* sqrt(R* delta) [N/m] (Mindlin's no-slip stiffness).
    #[inline]
    pub fn tangential_stiffness(&self, delta: f64) -> f64 {
        8.0 * self.g_star * self.root(delta)
    }

    /// gamma_t = -2 sqrt(5/6) beta sqrt(S_t m*) [N s/m] (LIGGGHTS'
    /// `tangential_damping on`, the default; it uses m*, not 2/7 m*).
    #[inline]
    pub fn tangential_damping(&self, delta: f64) -> f64 {
        -2.0 * SQRT_FIVE_SIXTHS
            * self.beta
            * (self.tangential_stiffness(delta) * self.m_star).sqrt()
    }

    /// Largest overlap of an undamped head-on collision at closing speed `v0`
    /// [m/s]: delta_max = (15 m* v0^2 / (16 E* sqrt(R*)))^(2/5) [m]. The
    /// damped law overlaps less.
    pub fn max_overlap(&self, v0: f64) -> f64 {
        (15.0 * self.m_star * v0 * v0 / (16.0 * self.e_star * self.r_star.sqrt())).powf(0.4)
    }

    /// Duration of an undamped head-on collision at closing speed `v0` [m/s]:
    /// t_c = 2.868 (m*^2 / (R* E*^2 v0))^(1/5) [s] (falls slowly with v0; the
    /// clipped e = 0.5 law lasts 8.6 % longer, the unclipped one 9.3 %).
    pub fn collision_time(&self, v0: f64) -> f64 {
        HERTZ_COLLISION_TIME_FACTOR
            * (self.m_star * self.m_star / (self.r_star * self.e_star * self.e_star * v0)).powf(0.2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // The validation pair: equal 1 mm spheres, rho = 2500 kg/m^3, Y = 5e6 Pa,
    // nu = 0.45 (validation/analytic/hertz_collision.py).
    const R: f64 = 0.5e-3;
    const Y: f64 = 5e6;
    const NU: f64 = 0.45;
    const V0: f64 = 0.1;

    fn mass() -> f64 {
        2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R * R * R
    }

    fn law(e: f64) -> HertzMindlin {
        HertzMindlin::pair(Y, NU, R, R, mass(), mass(), e)
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    #[test]
    fn force_overlap_curve_matches_closed_form() {
        let l = law(0.5);
        let e_star = Y / (2.0 * (1.0 - NU * NU));
        let g_star = Y / (4.0 * (2.0 - NU) * (1.0 + NU));
        let r_star = R / 2.0;
        assert!(close(l.e_star, e_star, 1e-15));
        assert!(close(l.g_star, g_star, 1e-15));
        assert!(close(l.r_star, r_star, 1e-15) && close(l.m_star, mass() / 2.0, 1e-15));
        let ln_e = 0.5f64.ln();
        let beta = ln_e / (ln_e * ln_e + std::f64::consts::PI.powi(2)).sqrt();
        assert!(close(l.beta, beta, 1e-15) && l.beta < 0.0);
        assert!(close(SQRT_FIVE_SIXTHS, (5.0f64 / 6.0).sqrt(), 1e-16));
        for k in 0..=40 {
            let delta = 1e-9 * 10f64.powf(k as f64 / 10.0); // 1 nm .. 10 um
            let f = 4.0 / 3.0 * e_star * r_star.sqrt() * delta.powf(1.5);
            assert!(close(l.normal_elastic_force(delta), f, 1e-13), "{delta}");
            // dF/d delta by a central difference
            let h = 1e-6 * delta;
            let fd =
                (l.normal_elastic_force(delta + h) - l.normal_elastic_force(delta - h)) / (2.0 * h);
            assert!(close(l.normal_stiffness(delta), fd, 1e-8), "{delta}");
            let s_n = 2.0 * e_star * (r_star * delta).sqrt();
            let s_t = 8.0 * g_star * (r_star * delta).sqrt();
            assert!(close(l.normal_stiffness(delta), s_n, 1e-14));
            assert!(close(l.tangential_stiffness(delta), s_t, 1e-14));
            let gn = -2.0 * (5.0f64 / 6.0).sqrt() * beta * (s_n * mass() / 2.0).sqrt();
            let gt = -2.0 * (5.0f64 / 6.0).sqrt() * beta * (s_t * mass() / 2.0).sqrt();
            assert!(close(l.normal_damping(delta), gn, 1e-14) && gn > 0.0);
            assert!(close(l.tangential_damping(delta), gt, 1e-14) && gt > 0.0);
        }
        for delta in [0.0, -1e-6] {
            assert_eq!(l.normal_elastic_force(delta), 0.0);
            assert_eq!(l.normal_stiffness(delta), 0.0);
            assert_eq!(l.normal_damping(delta), 0.0);
            assert_eq!(l.tangential_stiffness(delta), 0.0);
            assert_eq!(l.tangential_damping(delta), 0.0);
        }
        // e = 1: no dashpot.
        assert_eq!(law(1.0).normal_damping(1e-6), 0.0);
    }

    #[test]
    fn wall_contact_takes_the_particle_radius_and_mass() {
        let (p, w) = (law(0.5), HertzMindlin::wall(Y, NU, R, mass(), 0.5));
        assert_eq!((w.e_star, w.g_star, w.beta), (p.e_star, p.g_star, p.beta));
        assert_eq!((w.r_star, w.m_star), (R, mass()));
        // Two materials combine as in LIGGGHTS: E* of a soft against a rigid body
        // is Y/(1 - nu^2) of the soft one.
        assert!(close(
            effective_youngs_modulus(Y, NU, 1e300, 0.3),
            Y / (1.0 - NU * NU),
            1e-14
        ));
    }

    /// m* x'' = -F(x, x') by velocity-Verlet, the dashpot at the half-step
    /// velocity; returns (restitution, contact time), crossings interpolated.
    fn collide(l: &HertzMindlin, v0: f64, dt: f64, clipped: bool) -> (f64, f64) {
        let (mut x, mut v, mut f, mut t) = (-2.0 * v0 * dt, v0, 0.0, 0.0);
        let mut t_in = None;
        loop {
            let vh = v - 0.5 * dt * f / l.m_star;
            let x_new = x + dt * vh;
            let mut f_new = l.normal_elastic_force(x_new) + l.normal_damping(x_new) * vh;
            if clipped {
                f_new = f_new.max(0.0);
            }
            let v_new = vh - 0.5 * dt * f_new / l.m_star;
            if t_in.is_none() && x <= 0.0 && x_new > 0.0 {
                t_in = Some(t - dt * x / (x_new - x));
            }
            if let Some(t0) = t_in {
                if x > 0.0 && x_new <= 0.0 {
                    return (-v_new / v0, t + dt * x / (x - x_new) - t0);
                }
            }
            (x, v, f, t) = (x_new, v_new, f_new, t + dt);
            assert!(t < 1.0, "the contact never ended");
        }
    }

    #[test]
    fn undamped_collision_time_is_hertz() {
        let l = law(1.0);
        let tc = 2.868 * (l.m_star.powi(2) / (l.r_star * l.e_star.powi(2) * V0)).powf(0.2);
        assert!(close(l.collision_time(V0), tc, 1e-4));
        let dt = tc / 100_000.0;
        let (e, t) = collide(&l, V0, dt, true);
        assert!((e - 1.0).abs() < 1e-8, "{e}");
        assert!(close(t, tc, 2e-4), "{t} {tc}");
        assert!(close(t, l.collision_time(V0), 1e-6), "{t}");
        // 2.022605132467e-04 s from the closed form in hertz_collision.py
        assert!(close(l.collision_time(V0), 2.022605132467e-04, 1e-12));
    }

    #[test]
    fn damped_restitution_matches_the_linear_closed_form_and_the_fine_ode() {
        // Independent values: the restitution of the linear oscillator with
        // zeta = -beta (the phase-plane map of the module doc), and the contact
        // times of validation/reference/analytic/hertz_collision_equal_scalars.csv
        // (scipy DOP853 at rtol 1e-12, checked by Radau to 1e-8):
        // clipped t_c = 2.196253399e-4 s, unclipped t_c = 2.211452828e-4 s.
        let l = law(0.5);
        let zeta = -l.beta;
        let root = (1.0 - zeta * zeta).sqrt();
        let e_clipped = (-zeta * (std::f64::consts::PI - 2.0 * zeta.asin()) / root).exp();
        let e_unclipped = (-std::f64::consts::PI * zeta / root).exp();
        assert!(close(e_clipped, 0.550_283_169_6, 1e-9) && close(e_unclipped, 0.5, 1e-14));
        // The dashpot sees the half-step velocity, an error of first order in
        // dt: -1.4e-4 on t_c and -3e-5 on e at t_c/2000, so about 1.5e-6 and
        // 3e-7 here.
        let dt = l.collision_time(V0) / 200_000.0;
        let (e, t) = collide(&l, V0, dt, true);
        assert!(close(e, e_clipped, 5e-6), "{e}");
        assert!(close(t, 2.196_253_399e-4, 5e-6), "{t}");
        let (e, t) = collide(&l, V0, dt, false);
        assert!(close(e, e_unclipped, 5e-6), "{e}");
        assert!(close(t, 2.211_452_828e-4, 5e-6), "{t}");
        // Nor does the restitution depend on the speed.
        let (e_fast, _) = collide(&l, 10.0 * V0, l.collision_time(10.0 * V0) / 200_000.0, true);
        assert!(close(e_fast, e_clipped, 5e-6), "{e_fast}");
    }
}
