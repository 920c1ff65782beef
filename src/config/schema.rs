//! The TOML configuration as the user writes it. Every key is SI unless its
//! name carries its unit (`d_min_um`). Unknown keys are refused
//! (`deny_unknown_fields`) so that a typo never silently falls back to a default.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Run name; outputs go to `runs/<name>/` unless `--out` is given.
    pub name: String,
    /// Seed of the counter-based RNG (filling positions, wet particle choice).
    #[serde(default = "default_seed")]
    pub seed: u64,
    pub particles: ParticlesConfig,
    pub drum: DrumConfig,
    pub contact: ContactConfig,
    #[serde(default)]
    pub time: TimeConfig,
    #[serde(default)]
    pub run: RunConfig,
    /// Binding liquid of the wet particles (section 2.2); needed when `wetting` is given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub liquid: Option<LiquidConfig>,
    /// When and which particles are wetted (section 2.3); absent: a dry run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wetting: Option<WettingConfig>,
}

/// Capillary bridge law between two wet particles.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CapillaryLaw {
    /// Richefeu et al.'s exponential law, eqs. (4)-(7), the paper's.
    Richefeu,
    /// Willett et al. (2000) analytic form, as in YADE's `Willett_analytic`.
    Willett,
    /// Lambert et al. (2008) / Rabinovich (2005) form, as in YADE's `Lambert`.
    Lambert,
}

/// Which particle volume V_g sets the bridge volume V_b = w V_g of an unequal pair.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum BridgeVolume {
    /// The smaller particle's volume (default): no bridge holds more than its smaller wet unit carries.
    Smaller,
    /// The mean of the two volumes.
    Mean,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LiquidConfig {
    /// Liquid-vapour surface tension gamma_s [N/m].
    pub surface_tension: f64,
    /// Particle-liquid-gas contact angle theta [degree].
    pub contact_angle_deg: f64,
    /// Liquid viscosity eta [Pa s] (lubrication, eqs. 9-10).
    pub viscosity: f64,
    /// Liquid content w = V_l / V_g of a wet particle (section 2.3).
    #[serde(default = "default_liquid_content")]
    pub liquid_content: f64,
    #[serde(default = "default_bridge_volume")]
    pub bridge_volume: BridgeVolume,
    #[serde(default = "default_capillary")]
    pub capillary: CapillaryLaw,
    /// Prefactor c of the decay length, eq. (7).
    #[serde(default = "default_lambda_c")]
    pub decay_length_prefactor: f64,
    /// Asperity length delta_n0 / d_min of the regularised lubrication, eq. (9).
    #[serde(default = "default_asperity")]
    pub asperity_per_d_min: f64,
}

fn default_liquid_content() -> f64 {
    0.09
}
fn default_bridge_volume() -> BridgeVolume {
    BridgeVolume::Smaller
}
fn default_capillary() -> CapillaryLaw {
    CapillaryLaw::Richefeu
}
fn default_lambda_c() -> f64 {
    0.9
}
fn default_asperity() -> f64 {
    5e-4
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WettingConfig {
    /// Rotations of dry flow before wetting (the paper: steady after about 4).
    #[serde(default = "default_wet_after")]
    pub after_rotations: f64,
    /// N_g0: particles wetted inside the spherical probe at the bed centre (the seed granule).
    #[serde(default = "default_seed_size")]
    pub seed_granule: u64,
    /// N_w - N_g0: further particles wetted at random over the bed.
    #[serde(default = "default_free_wet")]
    pub free_wet: u64,
}

fn default_wet_after() -> f64 {
    4.0
}
fn default_seed_size() -> u64 {
    100
}
fn default_free_wet() -> u64 {
    200
}

fn default_seed() -> u64 {
    1
}

/// Three size classes d_min, (d_min+d_max)/2, d_max of equal total volume (section 2.3).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ParticlesConfig {
    /// Number of particles N_p.
    pub count: u64,
    /// Smallest diameter d_min [um]; give this or `d_mean_um`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub d_min_um: Option<f64>,
    /// Mean diameter <d> of eq. (11) [um]; give this or `d_min_um`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub d_mean_um: Option<f64>,
    /// Size ratio alpha = d_max / d_min (1 gives a monodisperse sample).
    pub size_ratio: f64,
    /// Particle density rho [kg/m^3].
    pub density: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DrumConfig {
    /// Froude number Fr = omega^2 d_c / (2 g), eq. (12).
    pub froude: f64,
    /// Target filling level s_f = 2H/d_c used to size the drum (ignored if `diameter` is given).
    #[serde(default = "default_fill")]
    pub fill_level: f64,
    /// Drum length over diameter L/d_c (ignored if `length` is given).
    #[serde(default = "default_aspect")]
    pub length_to_diameter: f64,
    /// Packing fraction assumed when sizing the drum from the solid volume.
    #[serde(default = "default_packing")]
    pub packing_fraction: f64,
    /// Number of sides of the polygonal prism (two triangles per side).
    #[serde(default = "default_sides")]
    pub sides: u32,
    /// Explicit drum diameter d_c [m] (vertex circle of the polygon); overrides the sizing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diameter: Option<f64>,
    /// Explicit drum length L [m] between the end caps; overrides the sizing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
    /// Gravitational acceleration g [m/s^2], perpendicular to the drum axis.
    #[serde(default = "default_gravity")]
    pub gravity: f64,
}

fn default_fill() -> f64 {
    0.56
}
fn default_aspect() -> f64 {
    0.8
}
fn default_packing() -> f64 {
    0.6
}
fn default_sides() -> u32 {
    48
}
fn default_gravity() -> f64 {
    9.81
}

/// How the normal and tangential dashpot coefficients of a pair are obtained.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum DampingModel {
    /// `gamma_n`, `gamma_t` [N s/m] for every pair and wall (Table 1).
    Constant,
    /// gamma_n = 2 zeta sqrt(k_n m_eff) per pair, zeta from `restitution` for
    /// the unclipped force; gamma_t = 0. With the force clipped at >= 0 the
    /// real restitution is higher (0.253 for a target of 0.1).
    Restitution,
    /// As `restitution`, but zeta solved so that the clipped force (drum's
    /// rule: a contact never pulls) gives the target e, for every pair of
    /// classes and for walls; gamma_t = 0. Targets below e^-2 = 0.135 need
    /// an overdamped contact (zeta > 1).
    RestitutionClipped,
    /// LIGGGHTS/YADE style: c_i = 2 zeta sqrt(2 k_n m_i) per class, combined in series
    /// c_ij = c_i c_j / (c_i + c_j); a wall contact takes c_i; gamma_t = 0.
    ClassSeries,
}

/// The contact law (`contact.model`): which sub-models fill the normal,
/// damping and tangential slots of `physics::contact`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ContactModel {
    /// Linear spring-dashpot with Coulomb friction, eqs. (2)-(3) of the paper.
    #[default]
    Linear,
    /// Hertz normal force, Mindlin tangential stiffness, damping from a
    /// restitution coefficient (LIGGGHTS `model hertz tangential history`).
    HertzMindlin,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactConfig {
    /// `linear` (eqs. 2-3, the paper's) or `hertz_mindlin`.
    #[serde(default)]
    pub model: ContactModel,
    /// Normal stiffness k_n [N/m] (linear).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_n: Option<f64>,
    /// Tangential stiffness k_t [N/m] (linear).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_t: Option<f64>,
    /// Young's modulus Y [Pa] of particles and walls (hertz_mindlin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub youngs_modulus: Option<f64>,
    /// Poisson's ratio nu of particles and walls (hertz_mindlin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub poisson_ratio: Option<f64>,
    pub friction: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_friction: Option<f64>,
    /// How the dashpots are set (linear; hertz_mindlin always uses `restitution`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<DampingModel>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma_n: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma_t: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restitution: Option<f64>,
}

/// How the guard shares the stability budget between springs and dashpots
/// (`time.guard`; `physics::damping` applies it).
///
/// - `Uniform`: every coefficient of the contact by L / max(s_i, s_j); simple,
///   but at d_min = 10 um it softens the springs whenever the (saturated)
///   dashpots alone exceed the budget, which changes contact durations and
///   restitution.
/// - `DashpotsFirst`: the dashpots give way first. A saturated dashpot
///   (c dt / m >> 1) relaxes the relative velocity within a step, faster than
///   the step resolves; scaled to a share D' of the budget it still relaxes it
///   by a fraction D' per step, so the springs, which set contact durations
///   and restitution, are scaled only when their own share K_i exceeds what
///   the dashpots leave: D' = min(D_i, max(L - K_i, L / 2)), K' = L - D'.
///   The dashpots keep at least half the budget, so a contact never turns
///   elastic to save its springs.
/// - `DashpotSweep`: no dashpot is ever scaled. Every contact's dashpots
///   (normal, tangential, lubrication; pairs and facets) leave the explicit
///   update and act in a sweep over the contacts in a fixed order, each
///   applying its exact pair decay to the velocities the sweep has reached
///   (`physics::sweep`): unconditionally stable whatever c dt / m, so the
///   budget holds the springs alone, which are scaled only where their own
///   share exceeds the limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GuardMode {
    #[default]
    Uniform,
    DashpotsFirst,
    DashpotSweep,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TimeConfig {
    /// Explicit time step [s]; when absent dt = `dt_per_collision_time` * t_c(smallest pair).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    #[serde(default = "default_dt_fraction")]
    pub dt_per_collision_time: f64,
    /// How the stability guard splits its budget between springs and
    /// dashpots; written only when not the default, so that older
    /// configurations (and their hashes) stay as they were.
    #[serde(default, skip_serializing_if = "GuardMode::is_uniform")]
    pub guard: GuardMode,
    /// Time step [s] from the wetting on; absent: `dt` throughout. The
    /// convergence study's protocol: the dry rotations at `dt`, the wet flow
    /// at this finer step (the run changes dt at `wetting.after_rotations`
    /// as `drum resume --dt` does, and says so in its log).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wet_dt: Option<f64>,
    /// Stability guard from the wetting on; absent: `guard` throughout.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wet_guard: Option<GuardMode>,
}

impl GuardMode {
    pub const ALL: [GuardMode; 3] = [
        GuardMode::Uniform,
        GuardMode::DashpotsFirst,
        GuardMode::DashpotSweep,
    ];

    pub fn is_uniform(&self) -> bool {
        *self == GuardMode::Uniform
    }

    /// The name used in configuration files.
    pub fn name(&self) -> &'static str {
        match self {
            GuardMode::Uniform => "uniform",
            GuardMode::DashpotsFirst => "dashpots_first",
            GuardMode::DashpotSweep => "dashpot_sweep",
        }
    }

    pub fn from_name(name: &str) -> Option<GuardMode> {
        GuardMode::ALL.into_iter().find(|g| g.name() == name)
    }
}

impl Default for TimeConfig {
    fn default() -> Self {
        TimeConfig {
            dt: None,
            dt_per_collision_time: default_dt_fraction(),
            guard: GuardMode::default(),
            wet_dt: None,
            wet_guard: None,
        }
    }
}

fn default_dt_fraction() -> f64 {
    0.05
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Drum rotations to run, counted from the start of rotation.
    #[serde(default = "default_rotations")]
    pub rotations: f64,
    /// Settling ends when the mean kinetic energy per particle falls below
    /// this fraction of m_mean g d_mean (and after the minimum settling time).
    #[serde(default = "default_settle_ke")]
    pub settle_ke_fraction: f64,
    /// Minimum settling time, in free-fall times sqrt(2 d_c / g) across the drum.
    #[serde(default = "default_settle_min")]
    pub settle_min_falls: f64,
    /// Maximum settling time, in free-fall times; the run fails beyond it.
    #[serde(default = "default_settle_max")]
    pub settle_max_falls: f64,
    /// Verlet skin of the neighbour list, in units of d_min.
    #[serde(default = "default_skin")]
    pub skin_per_d_min: f64,
    /// Trajectory-free observables: bin width of the free-surface fit, in units of d_min.
    #[serde(default = "default_surface_bin")]
    pub surface_bin_per_d_min: f64,
    /// Trajectory frames per drum rotation (0: no trajectory).
    #[serde(default = "default_frames")]
    pub frames_per_rotation: u64,
    /// How often per rotation granule membership is sampled for accretion
    /// and erosion events (0: every step, the raw count).
    #[serde(default = "default_granule_samples")]
    pub granule_samples_per_rotation: u64,
}

fn default_granule_samples() -> u64 {
    0
}

fn default_frames() -> u64 {
    10
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            rotations: default_rotations(),
            settle_ke_fraction: default_settle_ke(),
            settle_min_falls: default_settle_min(),
            settle_max_falls: default_settle_max(),
            skin_per_d_min: default_skin(),
            surface_bin_per_d_min: default_surface_bin(),
            frames_per_rotation: default_frames(),
            granule_samples_per_rotation: default_granule_samples(),
        }
    }
}

fn default_rotations() -> f64 {
    5.0
}
fn default_settle_ke() -> f64 {
    1e-4
}
fn default_settle_min() -> f64 {
    3.0
}
fn default_settle_max() -> f64 {
    60.0
}
fn default_skin() -> f64 {
    0.25
}
fn default_surface_bin() -> f64 {
    2.0
}
