//! Capillary bridge of Richefeu et al., the paper's law, eqs. (4)-(7):
//!
//!   f_c = -kappa R                      for delta_n < 0,
//!   f_c = -kappa R exp(-delta_n / lambda) for 0 <= delta_n <= d_rupt,
//!   f_c = 0                             for delta_n > d_rupt,
//!
//! kappa = 2 pi gamma_s cos(theta) (eq. 5), R = sqrt(R_i R_j), d_rupt =
//! (1 + theta/2) V_b^(1/3) with theta in radians (eq. 6), lambda = c h(r)
//! sqrt(V_b / R') with h(r) = r^(-1/2), c = 0.9, R' = 2 R_i R_j / (R_i + R_j) and
//! r = max(R_i/R_j, R_j/R_i) (eq. 7).

use super::{NormalLaw, NormalResponse};
use std::f64::consts::PI;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Richefeu {
    /// kappa R [N], the force at contact.
    pub kappa_r: f64,
    /// Decay length lambda [m], eq. (7).
    pub lambda: f64,
    /// Rupture distance d_rupt [m], eq. (6).
    pub rupture: f64,
}

impl Richefeu {
    /// `theta` in radians, `volume` V_b [m^3], `c` the prefactor of eq. (7).
    pub fn new(surface_tension: f64, theta: f64, r_i: f64, r_j: f64, volume: f64, c: f64) -> Self {
        let kappa = 2.0 * PI * surface_tension * theta.cos();
        let r_geometric = (r_i * r_j).sqrt();
        let r_harmonic = 2.0 * r_i * r_j / (r_i + r_j);
        let ratio = (r_i / r_j).max(r_j / r_i);
        Richefeu {
            kappa_r: kappa * r_geometric,
            lambda: c * ratio.powf(-0.5) * (volume / r_harmonic).sqrt(),
            rupture: (1.0 + 0.5 * theta) * volume.cbrt(),
        }
    }
}

impl NormalLaw for Richefeu {
    fn normal(&self, gap: f64) -> NormalResponse {
        let force = if gap < 0.0 {
            -self.kappa_r
        } else if gap <= self.rupture {
            -self.kappa_r * (-gap / self.lambda).exp()
        } else {
            0.0
        };
        NormalResponse {
            force,
            damping: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_eqs_4_to_7() {
        let (gs, theta) = (0.072, 4f64.to_radians());
        let (ri, rj): (f64, f64) = (5e-6, 15e-6);
        let v = 0.09 * 4.0 / 3.0 * PI * ri.powi(3);
        let law = Richefeu::new(gs, theta, ri, rj, v, 0.9);
        let kappa_r = 2.0 * PI * gs * theta.cos() * (ri * rj).sqrt();
        let lambda = 0.9 / 3f64.sqrt() * (v / (2.0 * ri * rj / (ri + rj))).sqrt();
        let rupt = (1.0 + theta / 2.0) * v.cbrt();
        assert!((law.kappa_r / kappa_r - 1.0).abs() < 1e-14);
        assert!((law.lambda / lambda - 1.0).abs() < 1e-14);
        assert!((law.rupture / rupt - 1.0).abs() < 1e-14);
        assert_eq!(law.normal(-1e-9).force, -law.kappa_r);
        assert_eq!(law.normal(0.0).force, -law.kappa_r);
        let g = 0.5 * rupt;
        assert!((law.normal(g).force / (-kappa_r * (-g / lambda).exp()) - 1.0).abs() < 1e-13);
        assert!(law.normal(rupt).force < 0.0);
        assert_eq!(law.normal(rupt * (1.0 + 1e-12)).force, 0.0);
    }
}
