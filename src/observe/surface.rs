//! Free-surface inclination beta and filling level, by the method of
//! `benches/peers/liggghts/surface_angle.py` so that our angles compare with the peers':
//! particles in the middle third of the drum length (|z| < L/6) are binned along
//! the horizontal cross-section coordinate x (bin width `bin`); per bin the
//! highest particle top y + r marks the surface; a least-squares line y = a x + b
//! is fitted over the bins with |x| < 0.6 R. beta = atan(a) in degrees, positive
//! when the surface rises towards +x (the side a drum turning counter-clockwise
//! about +z drags the bed up). The filling level is 2 (b + R) / d_c.

use crate::model::State;

/// Fraction of the radius over which the surface line is fitted.
pub const FIT_HALF_WIDTH: f64 = 0.6;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    pub angle_deg: f64,
    pub fill_level: f64,
    pub bins_used: usize,
}

pub fn free_surface(state: &State, radius: f64, length: f64, bin: f64) -> Option<Surface> {
    let p = &state.particles;
    let n_bins = (2.0 * radius / bin).ceil() as usize;
    let mut top = vec![f64::NEG_INFINITY; n_bins];
    for i in 0..p.len() {
        let x = p.position[i];
        if x.z.abs() >= length / 6.0 {
            continue;
        }
        let b = ((x.x + radius) / bin).floor();
        if b < 0.0 || b as usize >= n_bins {
            continue;
        }
        let b = b as usize;
        top[b] = top[b].max(x.y + p.radius[i]);
    }
    let (mut sx, mut sy, mut sxx, mut sxy, mut m) = (0.0, 0.0, 0.0, 0.0, 0usize);
    for (b, &y) in top.iter().enumerate() {
        let xc = -radius + (b as f64 + 0.5) * bin;
        if y.is_finite() && xc.abs() < FIT_HALF_WIDTH * radius {
            sx += xc;
            sy += y;
            sxx += xc * xc;
            sxy += xc * y;
            m += 1;
        }
    }
    if m < 2 {
        return None;
    }
    let mf = m as f64;
    let den = mf * sxx - sx * sx;
    if den == 0.0 {
        return None;
    }
    let a = (mf * sxy - sx * sy) / den;
    let b = (sy - a * sx) / mf;
    Some(Surface {
        angle_deg: a.atan().to_degrees(),
        fill_level: (b + radius) / radius,
        bins_used: m,
    })
}
