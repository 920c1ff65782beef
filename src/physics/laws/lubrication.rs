//! Regularised lubrication between wet particles, eqs. (9)-(10):
//!
//!   f_vis = 3/2 pi R^2 eta v_n / (delta_n + delta_n0)  for delta_n > 0,
//!   f_vis = 3/2 pi R^2 eta v_n / delta_n0             for delta_n <= 0,
//!
//! v_n the closing speed, delta_n0 = 5e-4 d_min the asperity length, R the
//! geometric mean radius of eq. (4) (the paper uses one R for both laws). It
//! acts while the pair's liquid bridge exists. It is linear in the velocity, so
//! it is returned as a damping coefficient, which the engine integrates stably
//! (`physics::damping`): near contact it is stiff (c dt / m_eff = 2.6 at
//! d_min = 10 um, eta = 1 mPa s, dt = 1e-7 s; 154 at 60 mPa s).

use super::{NormalLaw, NormalResponse};
use std::f64::consts::PI;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lubrication {
    /// 3/2 pi R^2 eta [N s].
    pub prefactor: f64,
    /// delta_n0 [m].
    pub asperity: f64,
}

impl Lubrication {
    pub fn new(viscosity: f64, r_i: f64, r_j: f64, asperity: f64) -> Self {
        Lubrication {
            prefactor: 1.5 * PI * r_i * r_j * viscosity,
            asperity,
        }
    }

    /// The coefficient at contact, the largest it takes.
    pub fn max_damping(&self) -> f64 {
        self.prefactor / self.asperity
    }
}

impl NormalLaw for Lubrication {
    fn normal(&self, gap: f64) -> NormalResponse {
        NormalResponse {
            force: 0.0,
            damping: self.prefactor / (gap.max(0.0) + self.asperity),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_eqs_9_and_10() {
        let (eta, r, d0) = (1e-3, 5e-6, 5e-9);
        let law = Lubrication::new(eta, r, r, d0);
        let pre = 1.5 * PI * r * r * eta;
        assert!((law.normal(1e-7).damping / (pre / (1e-7 + d0)) - 1.0).abs() < 1e-14);
        assert_eq!(law.normal(-1e-8).damping, law.max_damping());
        assert!((law.max_damping() / (pre / d0) - 1.0).abs() < 1e-14);
        // Force = damping x closing speed: at v_n = 5e-3 m/s and a 1 um gap.
        let f = law.normal(1e-6).damping * 5e-3;
        assert!((f / (pre * 5e-3 / (1e-6 + d0)) - 1.0).abs() < 1e-14);
    }
}
