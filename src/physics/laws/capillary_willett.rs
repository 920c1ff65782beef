//! Willett et al. (2000) analytic capillary force, as YADE's
//! `Law2_ScGeom_ViscElCapPhys_Basic::Willett_analytic_f` computes it (for
//! cross-checks with YADE's `ViscElCapMat`):
//!
//!   F = 2 pi R' gamma_s cos(theta) / (1 + 2.1 s+ + 10 s+^2),  s+ = (delta_n / 2) / sqrt(V_b / R'),
//!
//! with the harmonic radius R' = 2 R_i R_j / (R_i + R_j), and rupture at
//! s_c = (1 + theta/2) (V*^(1/3) + 0.1 V*^(2/3)) R', V* = V_b / R'^3 (Willett
//! eq. 15). Unlike YADE, which applies no capillary force while the spheres
//! overlap, an overlapping pair here feels the force at contact, F(0).

use super::{NormalLaw, NormalResponse};
use std::f64::consts::PI;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Willett {
    /// 2 pi R' gamma_s cos(theta) [N].
    pub contact_force: f64,
    /// sqrt(V_b / R') [m].
    pub length: f64,
    pub rupture: f64,
}

/// YADE's rupture distance (1 + theta/2) (V*^(1/3) + 0.1 V*^(2/3)) R'.
pub fn yade_rupture_distance(theta: f64, r_harmonic: f64, volume: f64) -> f64 {
    let v_star = volume / r_harmonic.powi(3);
    (1.0 + 0.5 * theta) * (v_star.cbrt() + 0.1 * v_star.powf(2.0 / 3.0)) * r_harmonic
}

impl Willett {
    pub fn new(surface_tension: f64, theta: f64, r_i: f64, r_j: f64, volume: f64) -> Self {
        let r_h = 2.0 * r_i * r_j / (r_i + r_j);
        Willett {
            contact_force: 2.0 * PI * r_h * surface_tension * theta.cos(),
            length: (volume / r_h).sqrt(),
            rupture: yade_rupture_distance(theta, r_h, volume),
        }
    }
}

impl NormalLaw for Willett {
    fn normal(&self, gap: f64) -> NormalResponse {
        if gap > self.rupture {
            return NormalResponse::default();
        }
        let s = 0.5 * gap.max(0.0) / self.length;
        NormalResponse {
            force: -self.contact_force / (1.0 + 2.1 * s + 10.0 * s * s),
            damping: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_willett_analytic_form() {
        let (gs, theta, r, v) = (0.072, 0.1, 1e-3, 1e-11);
        let law = Willett::new(gs, theta, r, r, v);
        let f0 = 2.0 * PI * r * gs * theta.cos();
        assert!((law.normal(-1e-6).force + f0).abs() < 1e-15);
        let gap = 5e-5;
        let s = gap / 2.0 / (v / r).sqrt();
        let expected = -f0 / (1.0 + 2.1 * s + 10.0 * s * s);
        assert!((law.normal(gap).force / expected - 1.0).abs() < 1e-14);
        let vs = v / r.powi(3);
        let sc = (1.0 + theta / 2.0) * (vs.cbrt() + 0.1 * vs.powf(2.0 / 3.0)) * r;
        assert!((law.rupture / sc - 1.0).abs() < 1e-14);
        assert_eq!(law.normal(sc * 1.000001).force, 0.0);
    }
}
