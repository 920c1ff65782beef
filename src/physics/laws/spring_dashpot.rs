//! Linear spring-dashpot contact with Coulomb friction, eqs. (2)-(3).
//!
//! Normal: f_n = k_n delta + gamma_n (closing speed) while the spheres overlap,
//! eq. (2). The total normal contact force is clipped at zero: a contact never
//! pulls (the dashpot's tensile part during separation is dropped, as in YADE's
//! `ViscElMat` and LIGGGHTS' `limitForce on`); cohesion comes only from the
//! capillary law.
//! Tangential: an incremental elastic displacement xi, kept per contact and
//! rotated into the current tangent plane every step, f_t = -k_t xi - gamma_t v_t,
//! capped by Coulomb at mu f_n, eq. (3); when the cap bites, xi is reset to the
//! value consistent with the capped force (LAMMPS' `history` convention).

use crate::model::Vec3;

/// The elastic part of eq. (2): k_n delta at overlap delta = -gap > 0, else 0 [N].
#[inline(always)]
pub fn elastic_force(k_n: f64, gap: f64) -> f64 {
    if gap < 0.0 {
        -k_n * gap
    } else {
        0.0
    }
}

/// Repulsive contact force from the elastic part and the dashpot term
/// `-c_n v_n` (`v_n` > 0 when separating), clipped at zero.
#[inline]
pub fn clipped_normal_force(elastic: f64, c_n: f64, v_n: f64) -> f64 {
    (elastic - c_n * v_n).max(0.0)
}

/// Rotates `spring` into the plane normal to `n`, keeping its length.
#[inline]
pub fn rotate_into_tangent_plane(spring: Vec3, n: &Vec3) -> Vec3 {
    let sn = spring.dot(n);
    if sn == 0.0 {
        return spring;
    }
    let len2 = spring.norm_squared();
    let projected = spring - n * sn;
    let p2 = projected.norm_squared();
    if p2 > 0.0 {
        projected * (len2 / p2).sqrt()
    } else {
        projected
    }
}

/// Tangential force of eq. (3). Updates `spring` with the tangential relative
/// velocity `v_t` over `dt`, then caps the force at `limit` = mu f_n.
#[inline]
pub fn tangential_force(
    spring: &mut Vec3,
    n: &Vec3,
    v_t: &Vec3,
    dt: f64,
    k_t: f64,
    c_t: f64,
    limit: f64,
) -> Vec3 {
    *spring = rotate_into_tangent_plane(*spring, n) + v_t * dt;
    coulomb_capped(spring, -(*spring * k_t) - v_t * c_t, v_t, k_t, c_t, limit)
}

/// The Coulomb cap of eq. (3) on a tangential force `f` = -k_t xi - c_t v_t:
/// where |f| exceeds `limit` = mu f_n, `f` scaled to it and the spring `xi`
/// reset to the value consistent with the capped force (LAMMPS' `history`
/// convention, -k_t xi - c_t v_t = f). Returns the force.
#[inline]
pub fn coulomb_capped(
    spring: &mut Vec3,
    mut f: Vec3,
    v_t: &Vec3,
    k_t: f64,
    c_t: f64,
    limit: f64,
) -> Vec3 {
    let f2 = f.norm_squared();
    if f2 > limit * limit {
        f *= limit / f2.sqrt();
        *spring = if k_t > 0.0 {
            -(f + v_t * c_t) / k_t
        } else {
            Vec3::zeros()
        };
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_law_matches_eq_2() {
        assert_eq!(elastic_force(100.0, -1e-7), 100.0 * 1e-7);
        assert_eq!(elastic_force(100.0, 1e-9), 0.0);
        // Separating fast: the dashpot would pull; the clipped force is zero.
        assert_eq!(clipped_normal_force(1e-5, 5e-5, 1.0), 0.0);
        assert_eq!(clipped_normal_force(1e-5, 5e-5, -0.1), 1e-5 + 5e-6);
    }

    #[test]
    fn tangential_force_sticks_then_slides_at_coulomb_limit() {
        let n = Vec3::new(0.0, 0.0, 1.0);
        let v = Vec3::new(1e-3, 0.0, 0.0);
        let mut s = Vec3::zeros();
        let f = tangential_force(&mut s, &n, &v, 1e-3, 80.0, 0.0, 1.0);
        assert!((f.x + 80.0 * 1e-6).abs() < 1e-18);
        let f = tangential_force(&mut s, &n, &v, 1.0, 80.0, 0.0, 1e-3);
        assert!((f.norm() - 1e-3).abs() < 1e-15);
        assert!((s.norm() * 80.0 - 1e-3).abs() < 1e-15);
    }

    #[test]
    fn spring_rotation_keeps_length_and_becomes_tangent() {
        let s = Vec3::new(1.0, 0.0, 1.0);
        let n = Vec3::new(0.0, 0.0, 1.0);
        let r = rotate_into_tangent_plane(s, &n);
        assert!(r.dot(&n).abs() < 1e-15);
        assert!((r.norm() - s.norm()).abs() < 1e-15);
    }
}
