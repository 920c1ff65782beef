//! Interaction laws, one file per law, each citing its equation in Vo et al. (2019).
//!
//! As in LAMMPS' GRANULAR package, every normal law answers one question through
//! [`NormalLaw`]: at this gap, what explicit force does it exert along the normal
//! and what linear damping coefficient does it put on the relative normal
//! velocity? `physics::contact` composes the laws into one contact model (its
//! module doc says how to add a law); `physics::damping` integrates the damping
//! coefficients stably. The same laws serve particle pairs and particle-wall
//! contacts.
//!
//! | file | law | paper |
//! |---|---|---|
//! | `spring_dashpot.rs` | linear spring-dashpot, Coulomb friction | eqs. (2)-(3) |
//! | `hertz_mindlin.rs` | Hertz normal, Mindlin tangential (LIGGGHTS' default) | (not in the paper) |
//! | `capillary_richefeu.rs` | Richefeu capillary bridge | eqs. (4)-(7) |
//! | `capillary_willett.rs`, `capillary_lambert.rs` | YADE's capillary laws | (alternatives) |
//! | `lubrication.rs` | regularised lubrication | eqs. (9)-(10) |

pub mod capillary_lambert;
pub mod capillary_richefeu;
pub mod capillary_willett;
pub mod hertz_mindlin;
pub mod lubrication;
pub mod spring_dashpot;

/// What a normal law contributes at a given gap.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NormalResponse {
    /// Force along the normal n (pointing from j to i) [N]; positive is repulsive.
    pub force: f64,
    /// Coefficient c [N s/m] of a force -c v_n on the relative normal velocity v_n.
    pub damping: f64,
}

pub trait NormalLaw {
    /// `gap` is the paper's delta_n [m]: the surface separation, negative in overlap.
    fn normal(&self, gap: f64) -> NormalResponse;
}

/// The capillary law of a wet pair, chosen in the config (`liquid.capillary`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Capillary {
    Richefeu(capillary_richefeu::Richefeu),
    Willett(capillary_willett::Willett),
    Lambert(capillary_lambert::Lambert),
}

impl Capillary {
    /// Gap beyond which the bridge breaks [m].
    pub fn rupture(&self) -> f64 {
        match self {
            Capillary::Richefeu(l) => l.rupture,
            Capillary::Willett(l) => l.rupture,
            Capillary::Lambert(l) => l.rupture,
        }
    }
}

impl NormalLaw for Capillary {
    #[inline]
    fn normal(&self, gap: f64) -> NormalResponse {
        match self {
            Capillary::Richefeu(l) => l.normal(gap),
            Capillary::Willett(l) => l.normal(gap),
            Capillary::Lambert(l) => l.normal(gap),
        }
    }
}
