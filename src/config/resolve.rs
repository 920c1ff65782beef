//! Resolution of a [`Config`] into [`Params`]: every derived number, in SI,
//! computed once and never changed during a run.
//!
//! Plain data only: the physics builds its contact laws, their reach and the
//! stability bounds from `Params` (`physics::contact`, `physics::stability`);
//! nothing here depends on the engine.

use super::error::{check_open_low, check_range, ConfigError};
use super::schema::{BridgeVolume, CapillaryLaw, Config, ContactModel, DampingModel, GuardMode};
use serde::Serialize;
use std::f64::consts::PI;

/// One of the three size classes of section 2.3.
#[derive(Debug, Clone, Serialize)]
pub struct SizeClass {
    pub diameter: f64,
    pub radius: f64,
    pub count: usize,
    pub mass: f64,
    /// Moment of inertia of a solid sphere, 2/5 m r^2 [kg m^2].
    pub inertia: f64,
}

/// Coefficients of one kind of contact (class a with class b, or class a with a wall).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PairCoefficients {
    /// Effective mass m_a m_b / (m_a + m_b), or m_a for a wall [kg].
    pub m_eff: f64,
    /// Effective radius R* = r_a r_b / (r_a + r_b), or r_a for a wall [m].
    pub r_eff: f64,
    /// Coulomb friction coefficient mu, eq. (3).
    pub friction: f64,
    /// The contact law's own coefficients (`contact.model`).
    pub law: PairLaw,
}

/// The coefficients of `contact.model` for one kind of contact.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum PairLaw {
    /// Linear spring-dashpot, eqs. (2)-(3).
    Linear {
        k_n: f64,
        k_t: f64,
        /// Normal dashpot gamma_n [N s/m], eq. (2).
        gamma_n: f64,
        /// Tangential dashpot gamma_t [N s/m], eq. (3).
        gamma_t: f64,
    },
    /// Hertz-Mindlin with restitution damping (LIGGGHTS `hertz`, `tangential history`).
    HertzMindlin {
        /// Effective Young's modulus E* = Y / (2 (1 - nu^2)) for one material [Pa].
        e_star: f64,
        /// Effective shear modulus G* = Y / (4 (2 - nu)(1 + nu)) for one material [Pa].
        g_star: f64,
        /// beta = ln e / sqrt(ln^2 e + pi^2) (negative; 0 for e = 1).
        beta: f64,
    },
}

impl PairCoefficients {
    /// Linear normal stiffness k_n [N/m]; `None` for Hertz-Mindlin, whose
    /// stiffness grows with the overlap.
    pub fn linear_k_n(&self) -> Option<f64> {
        match self.law {
            PairLaw::Linear { k_n, .. } => Some(k_n),
            PairLaw::HertzMindlin { .. } => None,
        }
    }

    /// Largest overlap of a head-on undamped collision at speed `v` [m]:
    /// (m* v^2 / k_n)^(1/2) (linear), (15 m* v^2 / (16 E* sqrt(R*)))^(2/5) (Hertz).
    pub fn peak_overlap(&self, v: f64) -> f64 {
        match self.law {
            PairLaw::Linear { k_n, .. } => (self.m_eff * v * v / k_n).sqrt(),
            PairLaw::HertzMindlin { e_star, .. } => {
                (15.0 * self.m_eff * v * v / (16.0 * e_star * self.r_eff.sqrt())).powf(0.4)
            }
        }
    }

    /// Undamped collision time [s]: pi sqrt(m* / k_n) (linear), or Hertz's
    /// 2.868 (m*^2 / (R* E*^2 v))^(1/5) at impact speed `v`.
    pub fn collision_time(&self, v: f64) -> f64 {
        match self.law {
            PairLaw::Linear { k_n, .. } => PI * (self.m_eff / k_n).sqrt(),
            PairLaw::HertzMindlin { e_star, .. } => {
                2.868 * (self.m_eff * self.m_eff / (self.r_eff * e_star * e_star * v)).powf(0.2)
            }
        }
    }

    /// Normal and tangential stiffness at overlap `delta` [N/m]: k_n, k_t
    /// (linear), or dF/ddelta = 2 E* sqrt(R* delta) and 8 G* sqrt(R* delta) (Hertz-Mindlin).
    pub fn stiffness_at(&self, delta: f64) -> (f64, f64) {
        match self.law {
            PairLaw::Linear { k_n, k_t, .. } => (k_n, k_t),
            PairLaw::HertzMindlin { e_star, g_star, .. } => {
                let a = (self.r_eff * delta).sqrt();
                (2.0 * e_star * a, 8.0 * g_star * a)
            }
        }
    }
}

/// How fast the explicit integrator has to be to resolve a collision (the
/// physics adds the damping ratios and the guard bound: `physics::stability`).
#[derive(Debug, Clone, Serialize)]
pub struct TimeScales {
    /// Impact speed the Hertz collision time and the peak overlap refer to:
    /// a fall of one drum diameter, sqrt(2 g d_c) [m/s].
    pub impact_speed: f64,
    /// Undamped collision time of the smallest pair (or particle-wall contact)
    /// [s]; for Hertz at `impact_speed`.
    pub collision_time_min: f64,
    /// sqrt(k_n/m_eff) dt of the smallest pair (Hertz: tangent stiffness at
    /// the peak overlap); velocity-Verlet needs < 2.
    pub normal_spring_ratio: f64,
    /// sqrt(k_t/m_t) dt with the tangential effective mass m_t = 2/7 m_eff; needs < 2.
    pub tangential_spring_ratio: f64,
    /// omega dt [rad per step].
    pub omega_dt: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct DrumGeometryParams {
    /// Vertex-circle diameter d_c of the polygonal prism [m].
    pub diameter: f64,
    pub radius: f64,
    pub length: f64,
    pub sides: u32,
    /// omega = sqrt(2 g Fr / d_c), eq. (12) [rad/s].
    pub omega: f64,
    pub period: f64,
    pub gravity: f64,
    /// True if the size came from N, s_f, L/d_c and the packing fraction.
    pub sized_from_fill: bool,
}

/// The binding liquid, resolved per class pair.
#[derive(Debug, Clone, Serialize)]
pub struct LiquidParams {
    pub surface_tension: f64,
    /// theta [rad].
    pub contact_angle: f64,
    pub viscosity: f64,
    pub liquid_content: f64,
    /// delta_n0 [m], eq. (9).
    pub asperity: f64,
    pub capillary: CapillaryLaw,
    pub bridge_volume: BridgeVolume,
    /// Bridge volume V_b per class pair, `bridge_volumes[a * n_classes + b]` [m^3].
    pub bridge_volumes: Vec<f64>,
    /// c of eq. (7), the decay length prefactor.
    pub decay_length_prefactor: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct WettingParams {
    pub after_rotations: f64,
    pub seed_granule: usize,
    pub free_wet: usize,
}

/// The time step and guard a run changes to at the wetting (`time.wet_dt`,
/// `time.wet_guard`), present only when one of them differs from `dt` and
/// `guard`: the dry rotations prepare the bed, the wet flow is resolved at
/// the finer step (`simulation::Run` makes the change as a `--dt` resume would).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WetPhase {
    pub dt: f64,
    #[serde(skip_serializing_if = "GuardMode::is_uniform")]
    pub guard: GuardMode,
}

#[derive(Debug, Clone, Serialize)]
pub struct Params {
    pub classes: Vec<SizeClass>,
    pub d_min: f64,
    pub d_max: f64,
    /// Mean diameter of eq. (11) [m].
    pub d_mean: f64,
    pub solid_volume: f64,
    pub mean_mass: f64,
    pub drum: DrumGeometryParams,
    pub dt: f64,
    /// How the stability guard splits its budget (`time.guard`; the default
    /// `uniform` is not printed).
    #[serde(skip_serializing_if = "GuardMode::is_uniform")]
    pub guard: GuardMode,
    /// Steps per drum rotation, period / dt (not an integer in general).
    pub steps_per_rotation: f64,
    /// `pairs[a * n_classes + b]`.
    pub pairs: Vec<PairCoefficients>,
    /// `walls[a]`.
    pub walls: Vec<PairCoefficients>,
    pub skin: f64,
    pub time_scales: TimeScales,
    /// Settling: kinetic energy per particle threshold [J].
    pub settle_ke_per_particle: f64,
    pub settle_min_time: f64,
    pub settle_max_time: f64,
    pub surface_bin: f64,
    pub rotations: f64,
    /// Trajectory frames per rotation (0: none).
    pub frames_per_rotation: u64,
    /// Steps between granule membership samples (1: every step, where only
    /// steps whose bridges changed need one).
    pub granule_interval_steps: u64,
    pub liquid: Option<LiquidParams>,
    pub wetting: Option<WettingParams>,
    /// Another dt or guard from the wetting on (absent: `dt` and `guard` throughout).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wet_phase: Option<WetPhase>,
}

impl Params {
    pub fn n_classes(&self) -> usize {
        self.classes.len()
    }
    pub fn n_particles(&self) -> usize {
        self.classes.iter().map(|c| c.count).sum()
    }
    pub fn pair(&self, a: usize, b: usize) -> &PairCoefficients {
        &self.pairs[a * self.classes.len() + b]
    }
}

/// Damping ratio zeta of a linear spring-dashpot with restitution e.
pub fn damping_ratio_for_restitution(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let l = e.ln();
    -l / (PI * PI + l * l).sqrt()
}

/// Most steps a configuration may ask for (see the check in [`resolve`]).
pub const MAX_RUN_STEPS: f64 = 1e11;

/// beta = ln e / sqrt(ln^2 e + pi^2) of the Hertz-Mindlin dashpots (0 for e = 1).
pub fn hertz_beta(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let l = e.ln();
    l / (l * l + PI * PI).sqrt()
}

/// Effective radius R* = r_a r_b / (r_a + r_b) of two spheres [m].
fn pair_radius(ra: f64, rb: f64) -> f64 {
    ra * rb / (ra + rb)
}

/// Restitution of a head-on linear spring-dashpot collision whose total
/// normal force is clipped at >= 0, as a function of the damping ratio zeta
/// alone. Underdamped: e = exp(-zeta (pi - 2 asin zeta) / sqrt(1 - zeta^2));
/// critical: e^-2; overdamped (s = sqrt(zeta^2 - 1), roots r1,2 = -zeta +- s):
/// the force k d + c d' vanishes at t = ln((1 + 2 zeta r2)/(1 + 2 zeta r1)) / (2 s)
/// (time in units of 1/omega_0), and e = -d'(t) / v0.
pub fn clipped_restitution(zeta: f64) -> f64 {
    if zeta <= 0.0 {
        return 1.0;
    }
    if zeta < 1.0 {
        return (-zeta * (PI - 2.0 * zeta.asin()) / (1.0 - zeta * zeta).sqrt()).exp();
    }
    if zeta == 1.0 {
        return (-2.0f64).exp();
    }
    let s = (zeta * zeta - 1.0).sqrt();
    let (r1, r2) = (-zeta + s, -zeta - s);
    let t = ((1.0 + 2.0 * zeta * r2) / (1.0 + 2.0 * zeta * r1)).ln() / (2.0 * s);
    -(r1 * (r1 * t).exp() - r2 * (r2 * t).exp()) / (2.0 * s)
}

/// The damping ratio zeta whose clipped collision has restitution `e`
/// (bisection on the monotonic [`clipped_restitution`], to 1e-14 in zeta).
pub fn damping_ratio_for_clipped_restitution(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while clipped_restitution(hi) > e {
        hi *= 2.0;
    }
    while hi - lo > 1e-14 * hi {
        let mid = 0.5 * (lo + hi);
        if clipped_restitution(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Area of a circular segment of height `s * r` in a circle of radius r, over r^2.
fn segment_area_fraction(s: f64) -> f64 {
    let c = 1.0 - s;
    c.acos() - c * (1.0 - c * c).max(0.0).sqrt()
}

/// Steps between two granule membership samples for
/// `run.granule_samples_per_rotation` = `samples` (0: every step) at
/// `steps_per_rotation`; also what `drum analyze --resample` rebuilds.
pub fn granule_interval_steps(samples: u64, steps_per_rotation: f64) -> u64 {
    if samples == 0 {
        1
    } else {
        ((steps_per_rotation / samples as f64).round() as u64).max(1)
    }
}

pub fn resolve(config: &Config) -> Result<Params, ConfigError> {
    if config.name.is_empty()
        || !config
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
    {
        return Err(ConfigError::new(
            "name",
            format!(
                "value {:?} must be non-empty and use only ASCII letters, digits, '-', '_', '.'",
                config.name
            ),
        ));
    }
    let p = &config.particles;
    if p.count < 2 || p.count > 10_000_000 {
        return Err(ConfigError::new(
            "particles.count",
            format!(
                "value {} is out of the allowed range [2, 10000000]",
                p.count
            ),
        ));
    }
    let alpha = check_range("particles.size_ratio", p.size_ratio, 1.0, 20.0)?;
    let density = check_range("particles.density", p.density, 1.0, 1e5)?;
    let d_min = match (p.d_min_um, p.d_mean_um) {
        (Some(d), None) => check_range("particles.d_min_um", d, 0.1, 1e5)? * 1e-6,
        (None, Some(dm)) => {
            let dm = check_range("particles.d_mean_um", dm, 0.1, 1e5)? * 1e-6;
            dm * (1.0 + alpha) / (2.0 * alpha)
        }
        _ => {
            return Err(ConfigError::new(
                "particles.d_min_um",
                "give exactly one of `d_min_um` and `d_mean_um`",
            ))
        }
    };
    let d_max = alpha * d_min;
    let d_mean = d_min * 2.0 * alpha / (1.0 + alpha);
    let diameters = [d_min, 0.5 * (d_min + d_max), d_max];
    let weights: Vec<f64> = diameters.iter().map(|d| 1.0 / (d * d * d)).collect();
    let wsum: f64 = weights.iter().sum();
    let n = p.count as usize;
    let mut counts: Vec<usize> = weights
        .iter()
        .map(|w| (n as f64 * w / wsum).round() as usize)
        .collect();
    let assigned: usize = counts.iter().sum();
    counts[0] = (counts[0] + n).saturating_sub(assigned);
    let classes: Vec<SizeClass> = diameters
        .iter()
        .zip(&counts)
        .map(|(&d, &count)| {
            let mass = density * PI / 6.0 * d * d * d;
            SizeClass {
                diameter: d,
                radius: 0.5 * d,
                count,
                mass,
                inertia: 0.4 * mass * 0.25 * d * d,
            }
        })
        .collect();
    let solid_volume: f64 = classes
        .iter()
        .map(|c| c.count as f64 * PI / 6.0 * c.diameter.powi(3))
        .sum();
    let total_mass: f64 = classes.iter().map(|c| c.count as f64 * c.mass).sum();

    // Drum.
    let dc = &config.drum;
    let froude = check_range("drum.froude", dc.froude, 1e-4, 10.0)?;
    let gravity = check_range("drum.gravity", dc.gravity, 1e-3, 1000.0)?;
    let sides = dc.sides;
    if !(6..=1024).contains(&sides) {
        return Err(ConfigError::new(
            "drum.sides",
            format!("value {sides} is out of the allowed range [6, 1024]"),
        ));
    }
    let fill = check_range("drum.fill_level", dc.fill_level, 0.05, 0.95)?;
    let aspect = check_range("drum.length_to_diameter", dc.length_to_diameter, 0.05, 20.0)?;
    let packing = check_range("drum.packing_fraction", dc.packing_fraction, 0.1, 0.74)?;
    let (diameter, sized_from_fill) = match dc.diameter {
        Some(d) => (check_range("drum.diameter", d, 1e-5, 100.0)?, false),
        None => {
            let bulk = solid_volume / packing;
            let r3 = bulk / (2.0 * aspect * segment_area_fraction(fill));
            (2.0 * r3.cbrt(), true)
        }
    };
    let length = match dc.length {
        Some(l) => check_range("drum.length", l, 1e-5, 100.0)?,
        None => aspect * diameter,
    };
    if diameter < 4.0 * d_max || length < 2.0 * d_max {
        return Err(ConfigError::new(
            "drum.diameter",
            format!(
                "drum {diameter:.4e} m x {length:.4e} m is too small for particles of {d_max:.4e} m (need d_c >= 4 d_max and L >= 2 d_max)"
            ),
        ));
    }
    let omega = (2.0 * gravity * froude / diameter).sqrt();
    let period = 2.0 * PI / omega;

    // Contact coefficients.
    let c = &config.contact;
    let mu = check_range("contact.friction", c.friction, 0.0, 10.0)?;
    let mu_wall = check_range(
        "contact.wall_friction",
        c.wall_friction.unwrap_or(mu),
        0.0,
        10.0,
    )?;
    let model_name = match c.model {
        ContactModel::Linear => "linear",
        ContactModel::HertzMindlin => "hertz_mindlin",
    };
    let need = |key: &str, v: Option<f64>, why: &str| -> Result<f64, ConfigError> {
        v.ok_or_else(|| ConfigError::new(key, format!("is required when {why}")))
    };
    let refuse = |key: &str, v: Option<f64>| -> Result<(), ConfigError> {
        match v {
            Some(_) => Err(ConfigError::new(
                key,
                format!("does not apply to contact.model = \"{model_name}\"; remove it"),
            )),
            None => Ok(()),
        }
    };
    let nc = classes.len();
    let mut pairs = Vec::with_capacity(nc * nc);
    let mut walls = Vec::with_capacity(nc);
    let model_why = format!("contact.model = \"{model_name}\"");
    match c.model {
        ContactModel::Linear => {
            refuse("contact.youngs_modulus", c.youngs_modulus)?;
            refuse("contact.poisson_ratio", c.poisson_ratio)?;
            let k_n = check_range(
                "contact.k_n",
                need("contact.k_n", c.k_n, &model_why)?,
                1e-6,
                1e12,
            )?;
            let k_t = check_range(
                "contact.k_t",
                need("contact.k_t", c.k_t, &model_why)?,
                0.0,
                1e12,
            )?;
            let damping = c.damping.ok_or_else(|| {
                ConfigError::new(
                    "contact.damping",
                    "is required when contact.model = \"linear\": constant, restitution or class_series",
                )
            })?;
            let damping_name = match damping {
                DampingModel::Constant => "constant",
                DampingModel::Restitution => "restitution",
                DampingModel::RestitutionClipped => "restitution_clipped",
                DampingModel::ClassSeries => "class_series",
            };
            let damping_why = format!("contact.damping = \"{damping_name}\"");
            let (gn_const, gt_const, zeta) = match damping {
                DampingModel::Constant => {
                    let gn = check_range(
                        "contact.gamma_n",
                        need("contact.gamma_n", c.gamma_n, &damping_why)?,
                        0.0,
                        1e6,
                    )?;
                    let gt = check_range(
                        "contact.gamma_t",
                        need("contact.gamma_t", c.gamma_t, &damping_why)?,
                        0.0,
                        1e6,
                    )?;
                    (gn, gt, 0.0)
                }
                DampingModel::Restitution
                | DampingModel::ClassSeries
                | DampingModel::RestitutionClipped => {
                    let e = check_open_low(
                        "contact.restitution",
                        need("contact.restitution", c.restitution, &damping_why)?,
                        0.0,
                        1.0,
                    )?;
                    if damping == DampingModel::RestitutionClipped && e < 1e-3 {
                        return Err(ConfigError::new(
                            "contact.restitution",
                            format!("value {e:?} is out of the allowed range [0.001, 1] for contact.damping = \"restitution_clipped\""),
                        ));
                    }
                    let zeta = if damping == DampingModel::RestitutionClipped {
                        damping_ratio_for_clipped_restitution(e)
                    } else {
                        damping_ratio_for_restitution(e)
                    };
                    (0.0, 0.0, zeta)
                }
            };
            let class_c: Vec<f64> = classes
                .iter()
                .map(|cl| 2.0 * zeta * (2.0 * k_n * cl.mass).sqrt())
                .collect();
            let linear = |gamma_n: f64, gamma_t: f64| PairLaw::Linear {
                k_n,
                k_t,
                gamma_n,
                gamma_t,
            };
            for a in 0..nc {
                for b in 0..nc {
                    let (ma, mb) = (classes[a].mass, classes[b].mass);
                    let m_eff = ma * mb / (ma + mb);
                    let (gamma_n, gamma_t) = match damping {
                        DampingModel::Constant => (gn_const, gt_const),
                        DampingModel::Restitution | DampingModel::RestitutionClipped => {
                            (2.0 * zeta * (k_n * m_eff).sqrt(), 0.0)
                        }
                        DampingModel::ClassSeries => {
                            let s = class_c[a] + class_c[b];
                            (
                                if s > 0.0 {
                                    class_c[a] * class_c[b] / s
                                } else {
                                    0.0
                                },
                                0.0,
                            )
                        }
                    };
                    pairs.push(PairCoefficients {
                        m_eff,
                        r_eff: pair_radius(classes[a].radius, classes[b].radius),
                        friction: mu,
                        law: linear(gamma_n, gamma_t),
                    });
                }
                let m_eff = classes[a].mass;
                let (gamma_n, gamma_t) = match damping {
                    DampingModel::Constant => (gn_const, gt_const),
                    DampingModel::Restitution | DampingModel::RestitutionClipped => {
                        (2.0 * zeta * (k_n * m_eff).sqrt(), 0.0)
                    }
                    DampingModel::ClassSeries => (class_c[a], 0.0),
                };
                walls.push(PairCoefficients {
                    m_eff,
                    r_eff: classes[a].radius,
                    friction: mu_wall,
                    law: linear(gamma_n, gamma_t),
                });
            }
        }
        ContactModel::HertzMindlin => {
            refuse("contact.k_n", c.k_n)?;
            refuse("contact.k_t", c.k_t)?;
            refuse("contact.gamma_n", c.gamma_n)?;
            refuse("contact.gamma_t", c.gamma_t)?;
            if !matches!(c.damping, None | Some(DampingModel::Restitution)) {
                return Err(ConfigError::new(
                    "contact.damping",
                    "contact.model = \"hertz_mindlin\" takes its damping from contact.restitution; remove contact.damping or set it to \"restitution\"",
                ));
            }
            let y = check_range(
                "contact.youngs_modulus",
                need("contact.youngs_modulus", c.youngs_modulus, &model_why)?,
                1e3,
                1e13,
            )?;
            let nu = check_range(
                "contact.poisson_ratio",
                need("contact.poisson_ratio", c.poisson_ratio, &model_why)?,
                0.0,
                0.5,
            )?;
            let e = check_open_low(
                "contact.restitution",
                need("contact.restitution", c.restitution, &model_why)?,
                0.0,
                1.0,
            )?;
            let law = PairLaw::HertzMindlin {
                e_star: y / (2.0 * (1.0 - nu * nu)),
                g_star: y / (4.0 * (2.0 - nu) * (1.0 + nu)),
                beta: hertz_beta(e),
            };
            for a in 0..nc {
                for b in 0..nc {
                    let (ma, mb) = (classes[a].mass, classes[b].mass);
                    pairs.push(PairCoefficients {
                        m_eff: ma * mb / (ma + mb),
                        r_eff: pair_radius(classes[a].radius, classes[b].radius),
                        friction: mu,
                        law,
                    });
                }
                walls.push(PairCoefficients {
                    m_eff: classes[a].mass,
                    r_eff: classes[a].radius,
                    friction: mu_wall,
                    law,
                });
            }
        }
    }

    // Time step: the collision time of the smallest pair (or wall contact).
    let impact_speed = (2.0 * gravity * diameter).sqrt();
    let smallest = pairs
        .iter()
        .chain(walls.iter())
        .min_by(|x, y| x.m_eff.total_cmp(&y.m_eff))
        .copied()
        .expect("at least one pair");
    let collision_time_min = smallest.collision_time(impact_speed);
    let t = &config.time;
    let dt = match t.dt {
        Some(dt) => check_range("time.dt", dt, 1e-12, 1.0)?,
        None => {
            check_range(
                "time.dt_per_collision_time",
                t.dt_per_collision_time,
                1e-4,
                0.5,
            )? * collision_time_min
        }
    };
    let liquid = match &config.liquid {
        None => None,
        Some(l) => {
            let gs = check_range("liquid.surface_tension", l.surface_tension, 0.0, 10.0)?;
            let theta = check_range("liquid.contact_angle_deg", l.contact_angle_deg, 0.0, 89.0)?
                .to_radians();
            let eta = check_range("liquid.viscosity", l.viscosity, 0.0, 1e3)?;
            let w = check_range("liquid.liquid_content", l.liquid_content, 1e-6, 1.0)?;
            let c_lambda = check_range(
                "liquid.decay_length_prefactor",
                l.decay_length_prefactor,
                1e-3,
                100.0,
            )?;
            let asperity =
                check_range("liquid.asperity_per_d_min", l.asperity_per_d_min, 1e-8, 1.0)? * d_min;
            let mut bridge_volumes = Vec::with_capacity(nc * nc);
            for a in 0..nc {
                for b in 0..nc {
                    let (ra, rb) = (classes[a].radius, classes[b].radius);
                    let vol = |r: f64| 4.0 / 3.0 * PI * r * r * r;
                    let v_g = match l.bridge_volume {
                        BridgeVolume::Smaller => vol(ra.min(rb)),
                        BridgeVolume::Mean => 0.5 * (vol(ra) + vol(rb)),
                    };
                    bridge_volumes.push(w * v_g);
                }
            }
            Some(LiquidParams {
                surface_tension: gs,
                contact_angle: theta,
                viscosity: eta,
                liquid_content: w,
                asperity,
                capillary: l.capillary,
                bridge_volume: l.bridge_volume,
                bridge_volumes,
                decay_length_prefactor: c_lambda,
            })
        }
    };
    let wetting = match &config.wetting {
        None => None,
        Some(wc) => {
            if liquid.is_none() {
                return Err(ConfigError::new(
                    "liquid",
                    "a [liquid] table is required when [wetting] is given",
                ));
            }
            let after = check_range("wetting.after_rotations", wc.after_rotations, 0.0, 1e6)?;
            if wc.seed_granule < 1 || wc.seed_granule > n as u64 {
                return Err(ConfigError::new(
                    "wetting.seed_granule",
                    format!(
                        "value {} is out of the allowed range [1, {n}] (particles.count)",
                        wc.seed_granule
                    ),
                ));
            }
            if wc.seed_granule + wc.free_wet > n as u64 {
                return Err(ConfigError::new(
                    "wetting.free_wet",
                    format!(
                        "value {} is out of the allowed range [0, {}] (particles.count {n} - wetting.seed_granule {})",
                        wc.free_wet,
                        n as u64 - wc.seed_granule,
                        wc.seed_granule
                    ),
                ));
            }
            Some(WettingParams {
                after_rotations: after,
                seed_granule: wc.seed_granule as usize,
                free_wet: wc.free_wet as usize,
            })
        }
    };
    let m_t = 2.0 / 7.0 * smallest.m_eff;
    let (k_n_ref, k_t_ref) = smallest.stiffness_at(smallest.peak_overlap(impact_speed));
    let normal_spring_ratio = (k_n_ref / smallest.m_eff).sqrt() * dt;
    let tangential_spring_ratio = (k_t_ref / m_t).sqrt() * dt;
    let omega_dt = omega * dt;
    if normal_spring_ratio >= 2.0 {
        return Err(ConfigError::new(
            "time.dt",
            format!(
                "value {dt:.3e} s gives sqrt(k_n/m_eff) dt = {normal_spring_ratio:.3} for the smallest pair, over the velocity-Verlet limit 2 (collision time {collision_time_min:.3e} s); use dt < {:.3e} s",
                2.0 * smallest.m_eff.sqrt() / k_n_ref.sqrt()
            ),
        ));
    }
    if tangential_spring_ratio >= 2.0 {
        return Err(ConfigError::new(
            "time.dt",
            format!(
                "value {dt:.3e} s gives sqrt(k_t/m_t) dt = {tangential_spring_ratio:.3} (m_t = 2/7 m_eff) for the smallest pair, over the velocity-Verlet limit 2; lower dt or contact.k_t"
            ),
        ));
    }
    if omega_dt > 1e-2 {
        return Err(ConfigError::new(
            "time.dt",
            format!("value {dt:.3e} s turns the drum by omega dt = {omega_dt:.3e} rad per step; the allowed range is (0, 1e-2]"),
        ));
    }
    let time_scales = TimeScales {
        impact_speed,
        collision_time_min,
        normal_spring_ratio,
        tangential_spring_ratio,
        omega_dt,
    };

    let r = &config.run;
    let rotations = check_open_low("run.rotations", r.rotations, 0.0, 1e6)?;
    let skin = check_range("run.skin_per_d_min", r.skin_per_d_min, 0.01, 5.0)? * d_min;
    let settle_fraction = check_open_low("run.settle_ke_fraction", r.settle_ke_fraction, 0.0, 1.0)?;
    let settle_min = check_range("run.settle_min_falls", r.settle_min_falls, 0.0, 1e4)?;
    let settle_max = check_range("run.settle_max_falls", r.settle_max_falls, 0.0, 1e5)?;
    if settle_max < settle_min {
        return Err(ConfigError::new(
            "run.settle_max_falls",
            format!("value {settle_max} must be >= run.settle_min_falls = {settle_min}"),
        ));
    }
    let surface_bin = check_range(
        "run.surface_bin_per_d_min",
        r.surface_bin_per_d_min,
        0.1,
        100.0,
    )? * d_min;
    let fall_time = (2.0 * diameter / gravity).sqrt();
    let frames_per_rotation = r.frames_per_rotation;
    if frames_per_rotation as f64 > period / dt {
        return Err(ConfigError::new(
            "run.frames_per_rotation",
            format!("value {frames_per_rotation} is out of the allowed range [0, {:.0}] (steps per rotation)", period / dt),
        ));
    }
    let mean_mass = total_mass / n as f64;
    let samples = r.granule_samples_per_rotation;
    if samples as f64 > period / dt {
        return Err(ConfigError::new(
            "run.granule_samples_per_rotation",
            format!(
                "value {samples} is out of the allowed range [0, {:.0}] (steps per rotation; 0 samples every step)",
                period / dt
            ),
        ));
    }
    let granule_interval_steps = granule_interval_steps(samples, period / dt);
    let wet_phase = resolve_wet_phase(t, dt, wetting.as_ref())?;
    // The most steps a run of this configuration can take (settling at its
    // longest, then the rotations, those after the wetting at its dt):
    // refused above MAX_RUN_STEPS, which no machine finishes (10^11 steps of
    // 5000 particles at 10^7 particle-steps per second is 1.6 years).
    let (wet_rotations, wet_dt) = match (&wetting, &wet_phase) {
        (Some(w), Some(phase)) => ((rotations - w.after_rotations).max(0.0), phase.dt),
        _ => (0.0, dt),
    };
    let max_steps = (settle_max * fall_time + (rotations - wet_rotations) * period) / dt
        + wet_rotations * period / wet_dt;
    if max_steps.is_nan() || max_steps > MAX_RUN_STEPS {
        return Err(ConfigError::new(
            "time.dt",
            format!(
                "value {dt:.3e} s needs up to {max_steps:.3e} steps ({:.3e} per rotation, run.rotations = {rotations}, settling up to {:.3e} s), over the limit {MAX_RUN_STEPS:.0e}: check the units of particles.d_min_um / d_mean_um (micrometres), time.dt and drum.froude",
                period / dt,
                settle_max * fall_time
            ),
        ));
    }

    Ok(Params {
        classes,
        d_min,
        d_max,
        d_mean,
        solid_volume,
        mean_mass,
        drum: DrumGeometryParams {
            diameter,
            radius: 0.5 * diameter,
            length,
            sides,
            omega,
            period,
            gravity,
            sized_from_fill,
        },
        dt,
        guard: config.time.guard,
        steps_per_rotation: period / dt,
        pairs,
        walls,
        skin,
        time_scales,
        settle_ke_per_particle: settle_fraction * mean_mass * gravity * d_mean,
        settle_min_time: settle_min * fall_time,
        settle_max_time: settle_max * fall_time,
        surface_bin,
        rotations,
        frames_per_rotation,
        granule_interval_steps,
        liquid,
        wetting,
        wet_phase,
    })
}

/// `time.wet_dt` and `time.wet_guard`: only with a `[wetting]` table, and a
/// wet dt in (0, dt] (the wet flow is the part to resolve finer); `None`
/// when neither changes anything.
fn resolve_wet_phase(
    t: &crate::config::schema::TimeConfig,
    dt: f64,
    wetting: Option<&WettingParams>,
) -> Result<Option<WetPhase>, ConfigError> {
    let key = match (t.wet_dt, t.wet_guard) {
        (None, None) => return Ok(None),
        (Some(_), _) => "time.wet_dt",
        (None, Some(_)) => "time.wet_guard",
    };
    if wetting.is_none() {
        return Err(ConfigError::new(
            key,
            "applies from the wetting on, and this configuration has no [wetting] table",
        ));
    }
    let wet_dt = match t.wet_dt {
        Some(v) => check_open_low("time.wet_dt", v, 0.0, dt)?,
        None => dt,
    };
    let guard = t.wet_guard.unwrap_or(t.guard);
    Ok((wet_dt != dt || guard != t.guard).then_some(WetPhase { dt: wet_dt, guard }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The clipped closed form against a fine explicit integration of
    /// d'' = -(d + 2 zeta d') (omega_0 = 1, v0 = 1), stopped when the force
    /// d + 2 zeta d' reaches zero; and its inverse.
    #[test]
    fn clipped_restitution_matches_the_integrated_collision_and_inverts() {
        for zeta in [0.05, 0.3, 0.59, 0.9, 1.0, 1.24, 2.0, 4.0] {
            let dt = 1e-6;
            let (mut d, mut v) = (0.0f64, 1.0f64);
            loop {
                // velocity-Verlet with the force at the half-step velocity
                let a = -(d + 2.0 * zeta * v);
                let vh = v + 0.5 * dt * a;
                d += vh * dt;
                let a2 = -(d + 2.0 * zeta * vh);
                v = vh + 0.5 * dt * a2;
                if d > 0.0 && d + 2.0 * zeta * v <= 0.0 {
                    break;
                }
            }
            let e = clipped_restitution(zeta);
            assert!(
                (-v - e).abs() < 2e-5,
                "zeta {zeta}: integrated {}, closed form {e}",
                -v
            );
            let back = damping_ratio_for_clipped_restitution(e);
            assert!(
                (back - zeta).abs() < 1e-9 * zeta.max(1.0),
                "zeta {zeta} -> {back}"
            );
        }
        assert!((clipped_restitution(1.0 - 1e-9) - clipped_restitution(1.0 + 1e-9)).abs() < 1e-6);
    }
}
