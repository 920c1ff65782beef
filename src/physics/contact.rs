//! The contact model: one [`ContactLaw`] per kind of contact (class a with
//! class b, class a with a facet), each filled from five slots in the manner of
//! LAMMPS GRANULAR's sub-models:
//!
//! | slot | sub-model | paper | history | reach |
//! |---|---|---|---|---|
//! | normal elastic | [`Elastic`]: Hooke (eq. 2) or Hertz | eq. (2) | none | contact |
//! | normal damping | [`NormalDamping`]: constant gamma_n or Hertz restitution | eq. (2) | none | contact |
//! | tangential | [`Tangential`]: linear or Mindlin spring with Coulomb cap | eq. (3) | spring xi | contact |
//! | capillary | [`Capillary`]: Richefeu, Willett, Lambert | eqs. (4)-(7) | bridge | d_rupt |
//! | lubrication | [`Lubrication`] | eqs. (9)-(10) | (lives with the bridge) | d_rupt |
//!
//! Each slot answers its force (or damping coefficient) at a gap, its share of
//! the per-particle stability sum (`physics::damping`), the history it keeps
//! and how far it reaches. The reach of a wet pair, its rupture distance,
//! sizes the neighbour list (like MercuryDPM's species, the interaction owns
//! its distance). Dispatch is static (enums), so the hot loop stays inlined.
//!
//! [`evaluate`] composes the slots for one contact point, in one fixed order
//! of floating-point operations: the order is part of the determinism
//! contract, so a refactor here must leave the replay hashes unchanged.
//!
//! # How to add a contact law
//! 1. Write the law in `physics/laws/<name>.rs`: pure functions of the gap,
//!    its equation in the doc comment, unit tests against its closed form.
//! 2. Add its coefficients to `config::resolve::PairLaw` (plain numbers, SI)
//!    and its keys to `config::schema::ContactConfig`, refusing keys that do
//!    not apply to it.
//! 3. Add a variant to the slot enums it fills here ([`Elastic`],
//!    [`NormalDamping`], [`Tangential`]) and build it in [`ContactLaw::new`];
//!    give its stiffness and damping at a gap, and its a-priori stability
//!    share in [`ContactLaw::max_share`] (`f64::INFINITY` if it has none:
//!    the exact per-step sums are then always computed).
//! 4. If it keeps history beyond the tangential spring and the bridge flag,
//!    add the field to `model::state::PairHistory` (hashed and checkpointed
//!    through `model::snapshot`).
//! 5. Add an analytic validation case (`validation/cases/analytic/`) and, where
//!    a peer code has the law, a cross-code case.
//!
//! A new law needs nothing more for speed: pass 3 evaluates every law here
//! one pair at a time. The dry linear law alone also has a kernel that
//! takes four pairs at once (`physics::pair_lanes`), which repeats
//! [`evaluate`]'s operations for that law; change that law's arithmetic here
//! and its test `lanes_match_the_scalar_law` fails until the kernel follows.

use super::damping::{
    exact_decay_coefficient, spring_share, stability_share, DampingTreatment, GuardScale,
    TANGENTIAL_MASS_FACTOR,
};
use super::laws::capillary_lambert::Lambert;
use super::laws::capillary_richefeu::Richefeu;
use super::laws::capillary_willett::Willett;
use super::laws::hertz_mindlin::HertzMindlin;
use super::laws::lubrication::Lubrication;
use super::laws::spring_dashpot::{
    clipped_normal_force, coulomb_capped, elastic_force, tangential_force,
};
use super::laws::{Capillary, NormalLaw};
use crate::config::resolve::{PairCoefficients, PairLaw};
use crate::config::schema::{CapillaryLaw, GuardMode};
use crate::config::Params;
use crate::model::state::PairHistory;
use crate::model::Vec3;

/// Normal elastic slot: the repulsive force at an overlap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Elastic {
    /// f = k_n delta, eq. (2).
    Hooke { k_n: f64 },
    /// f = 4/3 E* sqrt(R*) delta^(3/2) (Hertz); stiffness 2 E* sqrt(R* delta).
    Hertz(HertzMindlin),
}

impl Elastic {
    /// Elastic force at `gap` < 0 [N] (zero otherwise).
    #[inline(always)]
    pub fn force(&self, gap: f64) -> f64 {
        if gap >= 0.0 {
            return 0.0;
        }
        match *self {
            Elastic::Hooke { k_n } => elastic_force(k_n, gap),
            Elastic::Hertz(law) => law.normal_elastic_force(-gap),
        }
    }

    /// Tangent stiffness df/d(delta) at `gap` < 0 [N/m] (zero otherwise).
    #[inline(always)]
    pub fn stiffness(&self, gap: f64) -> f64 {
        if gap >= 0.0 {
            return 0.0;
        }
        match *self {
            Elastic::Hooke { k_n } => k_n,
            Elastic::Hertz(law) => law.normal_stiffness(-gap),
        }
    }
}

/// Normal damping slot: the dashpot coefficient on the relative normal velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NormalDamping {
    /// Constant gamma_n (eq. 2), with its exact-decay coefficient for this dt.
    Constant { gamma_n: f64, gamma_n_eff: f64 },
    /// gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*), S_n = 2 E* sqrt(R* delta)
    /// (LIGGGHTS' restitution damping of `model hertz`).
    HertzRestitution(HertzMindlin),
}

impl NormalDamping {
    /// The raw coefficient at `gap` < 0 [N s/m].
    #[inline(always)]
    fn raw(&self, gap: f64) -> f64 {
        match *self {
            NormalDamping::Constant { gamma_n, .. } => gamma_n,
            NormalDamping::HertzRestitution(law) => law.normal_damping(-gap),
        }
    }

    /// The coefficient applied at `gap` < 0: the exact-decay one when stable.
    #[inline(always)]
    fn applied(&self, gap: f64, m_eff: f64, dt: f64, stable: bool) -> f64 {
        match *self {
            NormalDamping::Constant {
                gamma_n,
                gamma_n_eff,
            } => {
                if stable {
                    gamma_n_eff
                } else {
                    gamma_n
                }
            }
            NormalDamping::HertzRestitution(_) => {
                let raw = self.raw(gap);
                if stable {
                    exact_decay_coefficient(raw, m_eff, dt)
                } else {
                    raw
                }
            }
        }
    }
}

/// Tangential slot: incremental spring xi with a dashpot, capped by Coulomb (eq. 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tangential {
    /// Constant k_t and gamma_t (eq. 3), with gamma_t's exact-decay coefficient
    /// for the tangential effective mass 2/7 m_eff.
    Linear {
        k_t: f64,
        gamma_t: f64,
        gamma_t_eff: f64,
    },
    /// Mindlin: k_t = 8 G* sqrt(R* delta); gamma_t = -2 sqrt(5/6) beta sqrt(k_t m*).
    /// The spring is drum's (rotated into the tangent plane keeping its
    /// length, Coulomb on the total tangential force), not LIGGGHTS'
    /// `tangential history` (projected without rescaling, Coulomb on the
    /// elastic part): the two agree while sticking, differ in sliding.
    Mindlin(HertzMindlin),
}

impl Tangential {
    /// (k_t, applied c_t) at `gap`; k_t is used while touching only.
    #[inline(always)]
    fn coefficients(&self, gap: f64, m_eff: f64, dt: f64, stable: bool) -> (f64, f64) {
        match *self {
            Tangential::Linear {
                k_t,
                gamma_t,
                gamma_t_eff,
            } => {
                if gap >= 0.0 {
                    (k_t, 0.0)
                } else if stable {
                    (k_t, gamma_t_eff)
                } else {
                    (k_t, gamma_t)
                }
            }
            Tangential::Mindlin(law) => {
                if gap >= 0.0 {
                    return (0.0, 0.0);
                }
                let raw = law.tangential_damping(-gap);
                let c_t = if stable {
                    exact_decay_coefficient(raw, TANGENTIAL_MASS_FACTOR * m_eff, dt)
                } else {
                    raw
                };
                (law.tangential_stiffness(-gap), c_t)
            }
        }
    }
}

/// The sub-models of one kind of contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLaw {
    /// Effective mass of the contact [kg] (the exact decay is per pair).
    pub m_eff: f64,
    pub elastic: Elastic,
    pub damping: NormalDamping,
    pub tangential: Tangential,
    /// Coulomb mu of eq. (3).
    pub friction: f64,
}

impl ContactLaw {
    pub fn new(c: &PairCoefficients, dt: f64) -> Self {
        let (elastic, damping, tangential) = match c.law {
            PairLaw::Linear {
                k_n,
                k_t,
                gamma_n,
                gamma_t,
            } => (
                Elastic::Hooke { k_n },
                NormalDamping::Constant {
                    gamma_n,
                    gamma_n_eff: exact_decay_coefficient(gamma_n, c.m_eff, dt),
                },
                Tangential::Linear {
                    k_t,
                    gamma_t,
                    gamma_t_eff: exact_decay_coefficient(
                        gamma_t,
                        TANGENTIAL_MASS_FACTOR * c.m_eff,
                        dt,
                    ),
                },
            ),
            PairLaw::HertzMindlin {
                e_star,
                g_star,
                beta,
            } => {
                let law = HertzMindlin {
                    e_star,
                    g_star,
                    r_star: c.r_eff,
                    m_star: c.m_eff,
                    beta,
                };
                (
                    Elastic::Hertz(law),
                    NormalDamping::HertzRestitution(law),
                    Tangential::Mindlin(law),
                )
            }
        };
        ContactLaw {
            m_eff: c.m_eff,
            elastic,
            damping,
            tangential,
            friction: c.friction,
        }
    }

    /// The largest share of the stability sum one such contact can add, times
    /// the particle mass [kg], with `extra_normal` [N s/m] added to its normal
    /// damping (lubrication at contact). Infinite for Hertz-Mindlin, whose
    /// stiffness has no bound without one on the overlap: the exact sums are
    /// then computed every step.
    pub fn max_share(&self, extra_normal: f64, dt: f64) -> f64 {
        match (self.elastic, self.damping, self.tangential) {
            (
                Elastic::Hooke { k_n },
                NormalDamping::Constant { gamma_n, .. },
                Tangential::Linear {
                    k_t, gamma_t_eff, ..
                },
            ) => {
                let c_n = exact_decay_coefficient(gamma_n + extra_normal, self.m_eff, dt);
                stability_share(c_n, gamma_t_eff, k_n, k_t, dt)
            }
            _ => f64::INFINITY,
        }
    }

    /// [`Self::max_share`] as the stability sums count it under `guard`:
    /// the springs' part alone under the dashpot sweep, which integrates the
    /// dashpots without a budget ([`Self::max_spring_share`]).
    pub fn max_guarded_share(&self, guard: GuardMode, extra_normal: f64, dt: f64) -> f64 {
        if guard == GuardMode::DashpotSweep {
            self.max_spring_share(dt)
        } else {
            self.max_share(extra_normal, dt)
        }
    }

    /// (share, spring part) of one dry contact of this law at `gap` < 0 with
    /// unscaled coefficients [kg], as [`evaluate`] gives them: the exact
    /// term of the stability sums where [`Self::max_share`] has no bound.
    pub fn share_at(&self, gap: f64, dt: f64) -> (f64, f64) {
        let c_n = self.damping.applied(gap, self.m_eff, dt, true);
        let (k_t, c_t) = self.tangential.coefficients(gap, self.m_eff, dt, true);
        let k_n = self.elastic.stiffness(gap);
        (
            stability_share(c_n, c_t, k_n, k_t, dt),
            spring_share(k_n, k_t, dt),
        )
    }

    /// The spring part of [`Self::max_share`] [kg] (infinite for Hertz-Mindlin).
    pub fn max_spring_share(&self, dt: f64) -> f64 {
        match (self.elastic, self.tangential) {
            (Elastic::Hooke { k_n }, Tangential::Linear { k_t, .. }) => spring_share(k_n, k_t, dt),
            _ => f64::INFINITY,
        }
    }

    /// The raw normal dashpot gamma_n at contact [N s/m] (for the report).
    pub fn gamma_n_at_contact(&self) -> Option<f64> {
        match self.damping {
            NormalDamping::Constant { gamma_n, .. } => Some(gamma_n),
            NormalDamping::HertzRestitution(_) => None,
        }
    }

    /// The raw tangential dashpot gamma_t [N s/m] (for the report).
    pub fn gamma_t(&self) -> Option<f64> {
        match self.tangential {
            Tangential::Linear { gamma_t, .. } => Some(gamma_t),
            Tangential::Mindlin { .. } => None,
        }
    }
}

/// Everything a wet pair of two given size classes needs: the capillary and
/// lubrication slots and the bridge volume.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WetPair {
    pub capillary: Capillary,
    pub lubrication: Lubrication,
    /// Bridge volume V_b [m^3].
    pub volume: f64,
}

impl WetPair {
    /// The reach of the wet pair beyond contact: the rupture distance [m].
    pub fn reach(&self) -> f64 {
        self.capillary.rupture()
    }

    /// The bridge rule (section 2.2): a bridge forms at contact and lives
    /// until the gap exceeds d_rupt. `had_bridge` is the bridge before this
    /// evaluation (or, when wetting, whether both particles belong to the
    /// pre-nucleated seed).
    #[inline(always)]
    pub fn bridge_after(&self, gap: f64, had_bridge: bool) -> bool {
        gap < 0.0 || (had_bridge && gap <= self.capillary.rupture())
    }
}

/// The table `t[a * n + b]` of a law of class pairs, built for a <= b and
/// mirrored, so that (b, a) holds the very bits of (a, b). A pair is
/// evaluated with the law of (class of i, class of j), i being its particle
/// with the lower storage index, and storage is re-sorted at every neighbour
/// build: a coefficient that rounds differently with its arguments swapped
/// (as `1.5 pi r_a r_b eta`, evaluated left to right, did) would otherwise make
/// the state depend on the storage order.
fn symmetric_table<T: Clone>(n: usize, law: impl Fn(usize, usize) -> T) -> Vec<T> {
    let mut upper: Vec<Option<T>> = vec![None; n * n];
    for a in 0..n {
        for b in a..n {
            upper[a * n + b] = Some(law(a, b));
        }
    }
    (0..n * n)
        .map(|k| {
            let (a, b) = (k / n, k % n);
            upper[a.min(b) * n + a.max(b)]
                .clone()
                .expect("built for a <= b")
        })
        .collect()
}

/// Every contact law of a run, built from [`Params`].
#[derive(Debug, Clone)]
pub struct ContactModel {
    pub n_classes: usize,
    pub dt: f64,
    /// `pairs[a * n_classes + b]`.
    pub pairs: Vec<ContactLaw>,
    /// `walls[a]`.
    pub walls: Vec<ContactLaw>,
    /// Wet-pair laws per class pair (when a liquid is configured).
    pub wet: Option<Vec<WetPair>>,
}

impl ContactModel {
    pub fn new(params: &Params) -> Self {
        let dt = params.dt;
        let nc = params.n_classes();
        let wet = params.liquid.as_ref().map(|l| {
            symmetric_table(nc, |a, b| {
                let (ra, rb) = (params.classes[a].radius, params.classes[b].radius);
                let v_b = l.bridge_volumes[a * nc + b];
                let (gs, theta) = (l.surface_tension, l.contact_angle);
                let capillary = match l.capillary {
                    CapillaryLaw::Richefeu => Capillary::Richefeu(Richefeu::new(
                        gs,
                        theta,
                        ra,
                        rb,
                        v_b,
                        l.decay_length_prefactor,
                    )),
                    CapillaryLaw::Willett => {
                        Capillary::Willett(Willett::new(gs, theta, ra, rb, v_b))
                    }
                    CapillaryLaw::Lambert => {
                        Capillary::Lambert(Lambert::new(gs, theta, ra, rb, v_b))
                    }
                };
                WetPair {
                    capillary,
                    lubrication: Lubrication::new(l.viscosity, ra, rb, l.asperity),
                    volume: v_b,
                }
            })
        });
        ContactModel {
            n_classes: nc,
            dt,
            pairs: symmetric_table(nc, |a, b| ContactLaw::new(&params.pairs[a * nc + b], dt)),
            walls: params
                .walls
                .iter()
                .map(|c| ContactLaw::new(c, dt))
                .collect(),
            wet,
        }
    }

    /// Index of the class pair (a, b).
    #[inline(always)]
    pub fn kind(&self, a: u8, b: u8) -> usize {
        a as usize * self.n_classes + b as usize
    }

    /// The wet-pair laws of classes (a, b), if a liquid is configured.
    #[inline(always)]
    pub fn wet_pair(&self, a: u8, b: u8) -> Option<&WetPair> {
        self.wet.as_ref().map(|w| &w[self.kind(a, b)])
    }

    /// The wet-pair laws of a pair of particles (classes `a`, `b`): only
    /// when both are wet (`Particles::wet`) and a liquid is configured.
    #[inline(always)]
    pub fn wet_between(&self, (a, wet_a): (u8, bool), (b, wet_b): (u8, bool)) -> Option<&WetPair> {
        if wet_a && wet_b {
            self.wet_pair(a, b)
        } else {
            None
        }
    }

    /// Rupture distance per class pair (zero when dry): the reach the
    /// neighbour list must cover for wet pairs [m].
    pub fn reach(&self) -> Vec<f64> {
        match &self.wet {
            Some(w) => w.iter().map(WetPair::reach).collect(),
            None => vec![0.0; self.n_classes * self.n_classes],
        }
    }

    /// Largest lubrication coefficient per class pair, at contact [N s/m].
    pub fn lubrication_max(&self) -> Vec<f64> {
        match &self.wet {
            Some(w) => w.iter().map(|p| p.lubrication.max_damping()).collect(),
            None => vec![0.0; self.n_classes * self.n_classes],
        }
    }
}

/// Kinematics of one contact point: unit normal (towards particle i), surface
/// gap (negative in overlap), velocity of i relative to the other body at the
/// contact.
#[derive(Debug, Clone, Copy)]
pub struct ContactPoint {
    pub n: Vec3,
    pub gap: f64,
    pub v_rel: Vec3,
}

/// A pair's contribution: force on i (j gets the opposite) and n x f_t, from
/// which the torques -r_i (n x f_t) on i and -r_j (n x f_t) on j follow.
#[derive(Debug, Clone, Copy, Default)]
pub struct PairForce {
    pub force: Vec3,
    pub n_cross_ft: Vec3,
}

/// What one contact evaluation yields.
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactResult {
    pub force: PairForce,
    /// Tangential spring after this step.
    pub spring: Vec3,
    /// Capillary bridge after this step.
    pub bridge: bool,
    /// This contact's term of the stability sums, times the particle mass [kg].
    pub share: f64,
    /// The spring part of `share` [kg] (`damping::spring_share`).
    pub spring_share: f64,
}

impl ContactResult {
    /// The contact's history after this evaluation.
    pub fn history(&self) -> PairHistory {
        PairHistory {
            spring: self.spring,
            bridge: self.bridge,
        }
    }
}

/// The normal force of one contact split by slot, as [`evaluate`] applies
/// it: positive is repulsive [N].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NormalParts {
    /// Elastic + damping contact force, clipped at >= 0 (eq. 2).
    pub contact: f64,
    /// Capillary bridge force (eqs. 4-7; negative, attractive).
    pub capillary: f64,
    /// Lubrication force (eqs. 9-10), as integrated (exact-decay coefficient).
    pub lubrication: f64,
    /// Whether the bridge lives after this evaluation.
    pub bridge: bool,
}

/// Damping coefficients that [`normal_parts`] applied [N s/m].
#[derive(Debug, Clone, Copy, Default)]
struct AppliedDamping {
    normal: f64,
    tangential: f64,
    lubrication: f64,
    /// k_t as applied (scaled) [N/m].
    k_t: f64,
}

/// The normal slots of one contact point: elastic and damping while
/// overlapping, and for a wet pair the capillary bridge (eqs. 4-7) and
/// lubrication (eqs. 9-10) while the bridge lives. `before` is the history
/// before this step; `scale` multiplies the spring and the dashpot
/// coefficients (the stability guard of `damping.rs`).
#[inline(always)]
pub fn normal_parts(
    law: &ContactLaw,
    wet: Option<&WetPair>,
    cp: &ContactPoint,
    before: PairHistory,
    dt: f64,
    scale: GuardScale,
    treatment: DampingTreatment,
) -> NormalParts {
    normal_parts_applied(law, wet, cp, before, dt, scale, treatment).0
}

#[inline(always)]
fn normal_parts_applied(
    law: &ContactLaw,
    wet: Option<&WetPair>,
    cp: &ContactPoint,
    before: PairHistory,
    dt: f64,
    scale: GuardScale,
    treatment: DampingTreatment,
) -> (NormalParts, AppliedDamping) {
    let stable = treatment == DampingTreatment::Stable;
    let touching = cp.gap < 0.0;
    let bridge = match wet {
        Some(w) => w.bridge_after(cp.gap, before.bridge),
        None => false,
    };
    let elastic = law.elastic.force(cp.gap);
    let mut c_n = if touching {
        law.damping.applied(cp.gap, law.m_eff, dt, stable)
    } else {
        0.0
    };
    let (k_t, c_t) = law.tangential.coefficients(cp.gap, law.m_eff, dt, stable);
    let mut c_lub = 0.0;
    let mut capillary = 0.0;
    if let (Some(w), true) = (wet, bridge) {
        capillary = w.capillary.normal(cp.gap).force;
        let lub = w.lubrication.normal(cp.gap).damping;
        let gamma_n = if touching {
            law.damping.raw(cp.gap)
        } else {
            0.0
        };
        // Exact decay of the pair's total normal damping, split in proportion.
        let total = if stable {
            exact_decay_coefficient(gamma_n + lub, law.m_eff, dt)
        } else {
            gamma_n + lub
        };
        if gamma_n + lub > 0.0 {
            c_n = total * gamma_n / (gamma_n + lub);
            c_lub = total * lub / (gamma_n + lub);
        }
    }
    let applied = if treatment == DampingTreatment::Swept {
        // The dashpot sweep adds every dashpot afterwards (`physics::sweep`).
        AppliedDamping {
            k_t: k_t * scale.spring,
            ..AppliedDamping::default()
        }
    } else {
        AppliedDamping {
            normal: c_n * scale.dashpot,
            tangential: c_t * scale.dashpot,
            lubrication: c_lub * scale.dashpot,
            k_t: k_t * scale.spring,
        }
    };
    let v_n = cp.n.dot(&cp.v_rel);
    let contact = if touching {
        clipped_normal_force(scale.spring * elastic, applied.normal, v_n)
    } else {
        0.0
    };
    let parts = NormalParts {
        contact,
        capillary,
        lubrication: -applied.lubrication * v_n,
        bridge,
    };
    (parts, applied)
}

/// One contact point through every slot: [`normal_parts`] plus the
/// incremental tangential spring with Coulomb friction (eq. 3), and the
/// contact's stability share.
#[inline(always)]
pub fn evaluate(
    law: &ContactLaw,
    wet: Option<&WetPair>,
    cp: &ContactPoint,
    before: PairHistory,
    dt: f64,
    scale: GuardScale,
    treatment: DampingTreatment,
) -> ContactResult {
    let (parts, applied) = normal_parts_applied(law, wet, cp, before, dt, scale, treatment);
    let touching = cp.gap < 0.0;
    let v_n = cp.n.dot(&cp.v_rel);
    let v_t = cp.v_rel - cp.n * v_n;
    let mut spring = before.spring;
    // Swept: the cap applies to spring plus dashpot, so the sweep caps.
    let limit = if treatment == DampingTreatment::Swept {
        f64::INFINITY
    } else {
        law.friction * parts.contact
    };
    let f_t = if touching {
        tangential_force(
            &mut spring,
            &cp.n,
            &v_t,
            dt,
            applied.k_t,
            applied.tangential,
            limit,
        )
    } else {
        spring = Vec3::zeros();
        Vec3::zeros()
    };
    let f_n = parts.contact + parts.capillary + parts.lubrication;
    let k_n = if touching {
        scale.spring * law.elastic.stiffness(cp.gap)
    } else {
        0.0
    };
    let force = PairForce {
        force: cp.n * f_n + f_t,
        n_cross_ft: cp.n.cross(&f_t),
    };
    ContactResult {
        force,
        spring,
        bridge: parts.bridge,
        share: stability_share(
            applied.normal + applied.lubrication,
            applied.tangential,
            k_n,
            applied.k_t,
            dt,
        ),
        spring_share: spring_share(k_n, applied.k_t, dt),
    }
}

/// The dashpot sweep's visit of one contact (`physics::sweep`,
/// [`DampingTreatment::Swept`]): what its dashpots change in its force,
/// with their exact-decay coefficients and never scaled, acting on
/// `cp.v_rel`, the relative velocity the sweep has reached (the half-step
/// velocity plus the impulses of the contacts visited before). The explicit
/// pass applied the springs (the elastic force at this step's overlap, the
/// trial spring rot(xi) + v_t dt, not capped) and the capillary force; the
/// visit adds the normal dashpot and lubrication (eqs. 2, 9-10), the
/// tangential dashpot (eq. 3), and what the law's bounds on the total then
/// take away: the clip of the normal contact force at zero and the Coulomb
/// cap on spring plus dashpot. `after` is the contact's history of this
/// step from the explicit pass (its bridge and trial spring),
/// `spring_scale` the guard's factor on the springs. Returns what to add to
/// the explicit force on i (j gets the opposite), and sets `spring` to the
/// spring after the cap.
///
/// A contact visited first, or alone, gets exactly the explicit update's
/// force (with the exact-decay coefficients, unscaled): its relative normal
/// velocity u_n becomes u_n exp(-c_n dt / m_eff) and its tangential one u_t
/// exp(-c_t dt / m_t) under its dashpots, the closed form of m du/dt = -c u.
/// At rest every correction is zero, so static loads are carried by the
/// springs alone, as in the law. Capped, the spring is reset to carry the
/// capped force alone, -f / k_t, not -(f + c_t u_t) / k_t as in the
/// explicit update: c_t u_t is here the impulse of a decay within the step
/// (up to m_t u_t / dt), which a spring should not store.
#[inline]
pub fn swept_correction(
    law: &ContactLaw,
    wet: Option<&WetPair>,
    cp: &ContactPoint,
    after: PairHistory,
    dt: f64,
    spring_scale: f64,
    spring: &mut Vec3,
) -> PairForce {
    let scale = GuardScale {
        spring: spring_scale,
        dashpot: 1.0,
    };
    // `after.bridge` gives the same bridge as the state before the step did.
    let (parts, applied) =
        normal_parts_applied(law, wet, cp, after, dt, scale, DampingTreatment::Stable);
    let v_n = cp.n.dot(&cp.v_rel);
    let v_t = cp.v_rel - cp.n * v_n;
    *spring = after.spring;
    let (normal, tangential) = if cp.gap < 0.0 {
        // The explicit pass's spring forces, as it computed them.
        let elastic = spring_scale * law.elastic.force(cp.gap);
        let explicit = -(*spring * applied.k_t);
        let total = coulomb_capped(
            spring,
            explicit - v_t * applied.tangential,
            &Vec3::zeros(),
            applied.k_t,
            0.0,
            law.friction * parts.contact,
        );
        (
            parts.contact - elastic + parts.lubrication,
            total - explicit,
        )
    } else {
        (parts.lubrication, Vec3::zeros())
    };
    PairForce {
        force: cp.n * normal + tangential,
        n_cross_ft: cp.n.cross(&tangential),
    }
}
