//! Lambert et al. (2008) capillary force (Rabinovich et al. 2005's geometry
//! without the surface-tension term), as YADE's
//! `Law2_ScGeom_ViscElCapPhys_Basic::Lambert_f` computes it:
//!
//!   F = 2 pi R' gamma_s cos(theta) / (1 + H / (2 d_sp)),
//!   d_sp = H/2 (-1 + sqrt(1 + 2 V_b / (pi R' H^2))),
//!
//! H the gap, R' the harmonic radius, rupture at YADE's distance (see
//! `capillary_willett`). Overlapping pairs feel F(0) = 2 pi R' gamma_s cos(theta).

use super::capillary_willett::yade_rupture_distance;
use super::{NormalLaw, NormalResponse};
use std::f64::consts::PI;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lambert {
    pub contact_force: f64,
    pub r_harmonic: f64,
    pub volume: f64,
    pub rupture: f64,
}

impl Lambert {
    pub fn new(surface_tension: f64, theta: f64, r_i: f64, r_j: f64, volume: f64) -> Self {
        let r_h = 2.0 * r_i * r_j / (r_i + r_j);
        Lambert {
            contact_force: 2.0 * PI * r_h * surface_tension * theta.cos(),
            r_harmonic: r_h,
            volume,
            rupture: yade_rupture_distance(theta, r_h, volume),
        }
    }
}

impl NormalLaw for Lambert {
    fn normal(&self, gap: f64) -> NormalResponse {
        if gap > self.rupture {
            return NormalResponse::default();
        }
        let force = if gap <= 0.0 {
            -self.contact_force
        } else {
            let h = gap;
            let d_sp = 0.5
                * h
                * (-1.0 + (1.0 + 2.0 * self.volume / (PI * self.r_harmonic * h * h)).sqrt());
            -self.contact_force / (1.0 + h / (2.0 * d_sp))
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
    fn matches_lambert_form_and_is_continuous_at_contact() {
        let (gs, theta, r, v) = (0.072, 0.1, 1e-3, 1e-11);
        let law = Lambert::new(gs, theta, r, r, v);
        let f0 = 2.0 * PI * r * gs * theta.cos();
        assert!((law.normal(0.0).force + f0).abs() < 1e-15);
        assert!((law.normal(1e-12).force / -f0 - 1.0).abs() < 1e-3);
        let h = 3e-5;
        let d_sp = h / 2.0 * (-1.0 + (1.0 + 2.0 * v / (PI * r * h * h)).sqrt());
        let expected = -f0 / (1.0 + h / (2.0 * d_sp));
        assert!((law.normal(h).force / expected - 1.0).abs() < 1e-14);
    }
}
