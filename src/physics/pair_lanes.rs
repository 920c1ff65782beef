//! Pass 3's kernel for the commonest contact, [`LANES`] pairs at a time: two
//! touching particles without a liquid bridge, a linear spring-dashpot law
//! (eqs. 2-3, `contact.model = "linear"` with constant damping) and
//! unscaled coefficients, under the stable damping treatment or the dashpot
//! sweep's explicit part (springs alone, no Coulomb cap: `physics::sweep`
//! adds the rest). Its law half, [`dry_linear_at`], also serves pass 6's
//! facet contacts under a dry linear wall law (`step::FacetLanes`, stable
//! treatment), from their contact points ([`LanePoints::of`]); its pair
//! half is [`LanePoints::of_pairs`].
//!
//! Why: one contact evaluation is a long chain of dependent operations (a
//! square root, the divisions of the unit normal, the spring's rotation
//! into the tangent plane, the Coulomb cap), too long for the processor to
//! overlap two contacts evaluated one after the other, so one at a time it
//! waits on that chain. Here each operation is done for every lane before
//! the next (`[f64; LANES]` arrays, which the compiler turns into packed SSE2
//! instructions, part of every x86-64), so the lanes' chains run side by side.
//!
//! The bits are those of `contact::evaluate` for the same pair: every lane
//! performs the very IEEE operations of the scalar path, in its order (no
//! fused multiply-add, no reassociation, no approximate reciprocal); the
//! branches of the scalar path (Coulomb sliding or sticking, a fresh or a
//! rotated spring) are both computed and the one the scalar path takes is
//! selected. A lane that turns out not to touch (its gap rounds to zero) is
//! left to the scalar path by its caller. `tests::lanes_match_the_scalar_law`
//! checks the bits on random contacts; in the step, the kernel left the
//! state hashes of the quick preset, the bench drum and the wet flows as
//! they were (the commit that added it lists them).

use super::contact::{ContactLaw, ContactPoint, Elastic, NormalDamping, PairForce, Tangential};
use super::damping::{spring_share, stability_share, DampingTreatment};
use crate::model::state::Particles;
use crate::model::Vec3;

/// Pairs evaluated together.
pub const LANES: usize = 4;

type Lane = [f64; LANES];
/// A vector of the lanes, by component.
type Lanes3 = [Lane; 3];

/// The coefficients of a dry linear contact as pass 3 applies them
/// (unscaled, under one damping treatment), and its constant stability shares.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DryLinear {
    /// Normal spring k_n [N/m].
    pub k_n: f64,
    /// Normal dashpot, its exact-decay coefficient [N s/m].
    pub c_n: f64,
    /// Tangential spring k_t [N/m] (> 0).
    pub k_t: f64,
    /// Tangential dashpot, its exact-decay coefficient [N s/m].
    pub c_t: f64,
    /// Coulomb mu.
    pub friction: f64,
    /// Whether the Coulomb cap applies here (not under the dashpot sweep,
    /// which caps spring plus dashpot itself).
    pub capped: bool,
    /// The contact's stability share [kg], as `evaluate` gives it for any
    /// touching pair of this law: it depends on the coefficients alone.
    pub share: f64,
    /// Its spring part [kg].
    pub spring_share: f64,
}

impl DryLinear {
    /// The law's coefficients under `treatment`, when it is a linear
    /// spring-dashpot with constant damping and k_t > 0 and the treatment
    /// is the stable one or the dashpot sweep (else the scalar path serves
    /// it). Under the sweep pass 3 applies no dashpot (`AppliedDamping`
    /// zero but k_t) and no cap.
    pub fn of(law: &ContactLaw, dt: f64, treatment: DampingTreatment) -> Option<Self> {
        let swept = match treatment {
            DampingTreatment::Stable => false,
            DampingTreatment::Swept => true,
            DampingTreatment::Explicit => return None,
        };
        match (law.elastic, law.damping, law.tangential) {
            (
                Elastic::Hooke { k_n },
                NormalDamping::Constant { gamma_n_eff, .. },
                Tangential::Linear {
                    k_t, gamma_t_eff, ..
                },
            ) if k_t > 0.0 => {
                let (c_n, c_t) = if swept {
                    (0.0, 0.0)
                } else {
                    (gamma_n_eff, gamma_t_eff)
                };
                Some(DryLinear {
                    k_n,
                    c_n,
                    k_t,
                    c_t,
                    friction: law.friction,
                    capped: !swept,
                    // (`evaluate`: the normal and lubrication dashpots
                    // applied, the latter zero when dry.)
                    share: stability_share(c_n + 0.0, c_t, k_n, k_t, dt),
                    spring_share: spring_share(k_n, k_t, dt),
                })
            }
            _ => None,
        }
    }
}

/// What the kernel gives for one lane.
#[derive(Debug, Clone, Copy, Default)]
pub struct LaneResult {
    /// The pair's gap is negative; otherwise nothing else here holds and the
    /// caller evaluates the pair on the scalar path.
    pub touching: bool,
    pub force: PairForce,
    /// The tangential spring after this step.
    pub spring: Vec3,
}

/// The lanes `[f(0), .., f(LANES - 1)]`, written out rather than through
/// `std::array::from_fn`: whether LLVM inlined `from_fn` here, and so
/// whether it turned the lanes into packed instructions, changed with
/// unrelated code elsewhere in the crate (pair forces up to 10 % slower).
#[inline(always)]
fn lanes_of<T>(mut f: impl FnMut(usize) -> T) -> [T; LANES] {
    [f(0), f(1), f(2), f(3)]
}

/// The three components `[f(0), f(1), f(2)]` (see [`lanes_of`]).
#[inline(always)]
fn components(mut f: impl FnMut(usize) -> Lane) -> Lanes3 {
    [f(0), f(1), f(2)]
}

#[inline(always)]
fn lane(f: impl FnMut(usize) -> f64) -> Lane {
    lanes_of(f)
}

const _: () = assert!(LANES == 4, "lanes_of writes out four lanes");

#[inline(always)]
fn add(a: Lane, b: Lane) -> Lane {
    lane(|l| a[l] + b[l])
}

#[inline(always)]
fn sub(a: Lane, b: Lane) -> Lane {
    lane(|l| a[l] - b[l])
}

#[inline(always)]
fn mul(a: Lane, b: Lane) -> Lane {
    lane(|l| a[l] * b[l])
}

#[inline(always)]
fn v_add(a: Lanes3, b: Lanes3) -> Lanes3 {
    [add(a[0], b[0]), add(a[1], b[1]), add(a[2], b[2])]
}

#[inline(always)]
fn v_sub(a: Lanes3, b: Lanes3) -> Lanes3 {
    [sub(a[0], b[0]), sub(a[1], b[1]), sub(a[2], b[2])]
}

/// a s, componentwise (nalgebra's vector times scalar).
#[inline(always)]
fn v_scale(a: Lanes3, s: Lane) -> Lanes3 {
    [mul(a[0], s), mul(a[1], s), mul(a[2], s)]
}

/// a / s, componentwise (nalgebra's vector over scalar).
#[inline(always)]
fn v_div(a: Lanes3, s: Lane) -> Lanes3 {
    components(|c| lane(|l| a[c][l] / s[l]))
}

#[inline(always)]
fn v_neg(a: Lanes3) -> Lanes3 {
    components(|c| lane(|l| -a[c][l]))
}

/// (a_x b_x + a_y b_y) + a_z b_z: nalgebra's order for 3-vectors.
#[inline(always)]
fn dot(a: Lanes3, b: Lanes3) -> Lane {
    add(add(mul(a[0], b[0]), mul(a[1], b[1])), mul(a[2], b[2]))
}

/// nalgebra's cross product, term for term.
#[inline(always)]
fn cross(a: Lanes3, b: Lanes3) -> Lanes3 {
    [
        sub(mul(a[1], b[2]), mul(a[2], b[1])),
        sub(mul(a[2], b[0]), mul(a[0], b[2])),
        sub(mul(a[0], b[1]), mul(a[1], b[0])),
    ]
}

#[inline(always)]
fn select(mask: [bool; LANES], a: Lanes3, b: Lanes3) -> Lanes3 {
    components(|c| lane(|l| if mask[l] { a[c][l] } else { b[c][l] }))
}

#[inline(always)]
fn gather(v: &[Vec3], at: [usize; LANES]) -> Lanes3 {
    components(|c| lane(|l| v[at[l]][c]))
}

#[inline(always)]
fn per_lane(f: impl Fn(&DryLinear) -> f64, laws: &[DryLinear; LANES]) -> Lane {
    lane(|l| f(&laws[l]))
}

/// The contact points of [`LANES`] contacts, by component: what
/// `contact::evaluate` reads of a `ContactPoint`.
#[derive(Debug, Clone, Copy)]
pub struct LanePoints {
    /// Unit normal.
    n: Lanes3,
    /// Gap [m] (< 0 when touching).
    gap: Lane,
    /// Relative velocity at the contact [m/s].
    v_rel: Lanes3,
}

impl LanePoints {
    /// The lanes of four contact points computed elsewhere (a facet
    /// contact's, by `step::FacetContacts`).
    #[inline(always)]
    pub fn of(points: &[ContactPoint; LANES]) -> Self {
        LanePoints {
            n: components(|c| lane(|l| points[l].n[c])),
            gap: lane(|l| points[l].gap),
            v_rel: components(|c| lane(|l| points[l].v_rel[c])),
        }
    }

    /// The contact points of [`LANES`] particle pairs (storage indices `i`,
    /// `j`) at the half-step velocities of `p`, as `step::pair_at` makes
    /// them.
    #[inline(always)]
    pub fn of_pairs(p: &Particles, i: [usize; LANES], j: [usize; LANES]) -> Self {
        let (ri, rj) = (lane(|l| p.radius[i[l]]), lane(|l| p.radius[j[l]]));
        let d = v_sub(gather(&p.position, i), gather(&p.position, j));
        let rsum = add(ri, rj);
        let d2 = dot(d, d);
        let dist = lane(|l| d2[l].sqrt());
        let n = v_div(d, dist);
        let gap = sub(dist, rsum);
        let spin = v_add(
            v_scale(gather(&p.angular_velocity, i), ri),
            v_scale(gather(&p.angular_velocity, j), rj),
        );
        let v_rel = v_sub(
            v_sub(gather(&p.velocity, i), gather(&p.velocity, j)),
            cross(spin, n),
        );
        LanePoints { n, gap, v_rel }
    }
}

/// Forces and springs of [`LANES`] pairs (storage indices `i`, `j`, law
/// `laws`, spring before the step `springs`) at the half-step velocities of
/// `p`, as `contact::evaluate` gives them through `step::pair_at`.
#[inline(always)]
pub fn dry_linear(
    p: &Particles,
    i: [usize; LANES],
    j: [usize; LANES],
    laws: &[DryLinear; LANES],
    springs: [Vec3; LANES],
    dt: f64,
) -> [LaneResult; LANES] {
    dry_linear_at(&LanePoints::of_pairs(p, i, j), laws, springs, dt)
}

/// Forces and springs of [`LANES`] contacts at `points` (law `laws`,
/// spring before the step `springs`), as `contact::evaluate` gives them
/// unscaled and dry: the law's slots, every lane through the same
/// operations.
#[inline(always)]
pub fn dry_linear_at(
    points: &LanePoints,
    laws: &[DryLinear; LANES],
    springs: [Vec3; LANES],
    dt: f64,
) -> [LaneResult; LANES] {
    let LanePoints { n, gap, v_rel } = *points;
    // The normal slots (`contact::normal_parts_applied`): the clipped
    // spring-dashpot force, no capillary force, a zero lubrication term.
    let (k_n, c_n) = (per_lane(|c| c.k_n, laws), per_lane(|c| c.c_n, laws));
    let elastic = lane(|l| -k_n[l] * gap[l]);
    let v_n = dot(n, v_rel);
    let contact = lane(|l| (elastic[l] - c_n[l] * v_n[l]).max(0.0));
    let lubrication = lane(|l| -0.0 * v_n[l]);
    let f_n = lane(|l| contact[l] + 0.0 + lubrication[l]);
    // The tangential slot (`laws::spring_dashpot::tangential_force`).
    let (k_t, c_t) = (per_lane(|c| c.k_t, laws), per_lane(|c| c.c_t, laws));
    let v_t = v_sub(v_rel, v_scale(n, v_n));
    let limit = lane(|l| {
        if laws[l].capped {
            laws[l].friction * contact[l]
        } else {
            f64::INFINITY
        }
    });
    let old: Lanes3 = components(|c| lane(|l| springs[l][c]));
    // `rotate_into_tangent_plane`: kept where its normal part is zero, else
    // projected and rescaled to its length (unless the projection is zero).
    let along = dot(old, n);
    let len2 = dot(old, old);
    let projected = v_sub(old, v_scale(n, along));
    let p2 = dot(projected, projected);
    let rescaled = v_scale(projected, lane(|l| (len2[l] / p2[l]).sqrt()));
    let rotated = select(
        lanes_of(|l| along[l] == 0.0),
        old,
        select(lanes_of(|l| p2[l] > 0.0), rescaled, projected),
    );
    let trial = v_add(rotated, v_scale(v_t, [dt; LANES]));
    // `coulomb_capped`.
    let damping = v_scale(v_t, c_t);
    let f = v_sub(v_neg(v_scale(trial, k_t)), damping);
    let f2 = dot(f, f);
    let sliding: [bool; LANES] = lanes_of(|l| f2[l] > limit[l] * limit[l]);
    // (When no lane slides, the cap's square root and divisions are not
    // needed.)
    let (f_t, spring) = if sliding.iter().any(|&s| s) {
        let capped = v_scale(f, lane(|l| limit[l] / f2[l].sqrt()));
        let reset = v_div(v_neg(v_add(capped, damping)), k_t);
        (select(sliding, capped, f), select(sliding, reset, trial))
    } else {
        (f, trial)
    };
    let force = v_add(v_scale(n, f_n), f_t);
    let n_cross_ft = cross(n, f_t);
    lanes_of(|l| LaneResult {
        touching: gap[l] < 0.0,
        force: PairForce {
            force: Vec3::new(force[0][l], force[1][l], force[2][l]),
            n_cross_ft: Vec3::new(n_cross_ft[0][l], n_cross_ft[1][l], n_cross_ft[2][l]),
        },
        spring: Vec3::new(spring[0][l], spring[1][l], spring[2][l]),
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::model::state::PairHistory;
    use crate::physics::contact::{evaluate, ContactPoint};
    use crate::physics::damping::GuardScale;

    /// A counter-based stream of uniform numbers in [0, 1) (splitmix64;
    /// also for `step`'s tests).
    pub(crate) fn uniform(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        (z ^ (z >> 31)) as f64 / 2f64.powi(64)
    }

    /// The kernel gives the bits of the scalar law on random touching
    /// pairs: sticking and sliding, fresh springs, springs already in the
    /// tangent plane and springs to rotate; under the stable treatment and
    /// the dashpot sweep's explicit part.
    #[test]
    fn lanes_match_the_scalar_law() {
        lanes_match_under(DampingTreatment::Stable);
        lanes_match_under(DampingTreatment::Swept);
        assert!(DryLinear::of(&test_law(1e-8), 1e-8, DampingTreatment::Explicit).is_none());
    }

    fn test_law(dt: f64) -> ContactLaw {
        linear_law([2.0e4, 1.6e4, 0.05, 0.02], 0.4, (2.0e-6, 5.0e-4), dt)
    }

    /// A linear spring-dashpot law: `[k_n, k_t, gamma_n, gamma_t]`, Coulomb
    /// `friction`, `(m_eff, r_eff)`, at time step `dt` (also for
    /// `step`'s tests).
    pub(crate) fn linear_law(
        [k_n, k_t, gamma_n, gamma_t]: [f64; 4],
        friction: f64,
        (m_eff, r_eff): (f64, f64),
        dt: f64,
    ) -> ContactLaw {
        ContactLaw::new(
            &crate::config::resolve::PairCoefficients {
                law: crate::config::resolve::PairLaw::Linear {
                    k_n,
                    k_t,
                    gamma_n,
                    gamma_t,
                },
                friction,
                m_eff,
                r_eff,
            },
            dt,
        )
    }

    fn lanes_match_under(treatment: DampingTreatment) {
        let dt = 2.5e-8;
        let law = test_law(dt);
        let fast = DryLinear::of(&law, dt, treatment).expect("a linear law");
        let mut seed = 7u64;
        let mut u = |lo: f64, hi: f64| lo + (hi - lo) * uniform(&mut seed);
        let count = 4000;
        let mut p = Particles::default();
        for _ in 0..2 * count {
            p.position.push(Vec3::zeros());
            p.velocity.push(Vec3::zeros());
            p.angular_velocity.push(Vec3::zeros());
            p.radius.push(0.0);
        }
        let mut springs = Vec::new();
        let (mut sliding, mut sticking) = (0, 0);
        for k in 0..count {
            let (a, b) = (2 * k, 2 * k + 1);
            let r = [u(4e-4, 6e-4), u(4e-4, 6e-4)];
            let dir = Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)).normalize();
            let dist = (r[0] + r[1]) * u(0.999, 0.99999);
            p.radius[a] = r[0];
            p.radius[b] = r[1];
            p.position[a] = Vec3::new(u(-0.02, 0.02), u(-0.02, 0.02), u(-0.02, 0.02));
            p.position[b] = p.position[a] - dir * dist;
            let speed = if k % 3 == 0 { 1e-3 } else { 0.3 };
            for q in [a, b] {
                p.velocity[q] = Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)) * speed;
                p.angular_velocity[q] = Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)) * 100.0;
            }
            let spring = match k % 4 {
                0 => Vec3::zeros(),
                1 => {
                    let t = Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0));
                    (t - dir * t.dot(&dir)) * 1e-7
                }
                _ => Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)) * 1e-6,
            };
            springs.push(spring);
        }
        for chunk in 0..count / LANES {
            let ks: [usize; LANES] = std::array::from_fn(|l| chunk * LANES + l);
            let out = dry_linear(
                &p,
                ks.map(|k| 2 * k),
                ks.map(|k| 2 * k + 1),
                &[fast; LANES],
                ks.map(|k| springs[k]),
                dt,
            );
            for (l, &k) in ks.iter().enumerate() {
                let (a, b) = (2 * k, 2 * k + 1);
                let d = p.position[a] - p.position[b];
                let dist = d.norm();
                let n = d / dist;
                let cp = ContactPoint {
                    n,
                    gap: dist - (p.radius[a] + p.radius[b]),
                    v_rel: p.velocity[a]
                        - p.velocity[b]
                        - (p.angular_velocity[a] * p.radius[a]
                            + p.angular_velocity[b] * p.radius[b])
                            .cross(&n),
                };
                let before = PairHistory {
                    spring: springs[k],
                    bridge: false,
                };
                let want = evaluate(&law, None, &cp, before, dt, GuardScale::UNSCALED, treatment);
                let got = out[l];
                assert!(got.touching, "pair {k}");
                let bits = |v: Vec3| v.map(f64::to_bits);
                assert_eq!(bits(got.force.force), bits(want.force.force), "pair {k}");
                assert_eq!(
                    bits(got.force.n_cross_ft),
                    bits(want.force.n_cross_ft),
                    "pair {k}"
                );
                assert_eq!(bits(got.spring), bits(want.spring), "pair {k}");
                assert_eq!(fast.share.to_bits(), want.share.to_bits());
                assert_eq!(fast.spring_share.to_bits(), want.spring_share.to_bits());
                let f_t = want.force.force - n * want.force.force.dot(&n);
                if f_t.norm() >= 0.4 * want.force.force.dot(&n) * (1.0 - 1e-9) {
                    sliding += 1;
                } else {
                    sticking += 1;
                }
            }
        }
        // Both branches of the Coulomb cap were exercised (none caps under
        // the sweep's explicit part).
        if treatment == DampingTreatment::Stable {
            assert!(
                sliding > 100 && sticking > 100,
                "{sliding} sliding, {sticking} sticking"
            );
        }
    }
}
