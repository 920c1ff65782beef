//! The start-up stability report: what the explicit integrator can and cannot
//! hold at this time step, and whether the stiff-damping guard of
//! `physics::damping` can act at all.

use super::contact::{ContactLaw, ContactModel};
use super::damping::STABILITY_LIMIT;
use crate::config::resolve::TimeScales;
use crate::config::Params;
use serde::Serialize;

/// Printed at start and written to `resolved.toml` (`[stability]`).
#[derive(Debug, Clone, Serialize)]
pub struct StabilityReport {
    #[serde(flatten)]
    pub time_scales: TimeScales,
    /// gamma_n dt / m_eff of the smallest pair (explicit limit 2; 0 for Hertz-Mindlin,
    /// whose dashpot vanishes at first contact).
    pub normal_damping_ratio: f64,
    /// gamma_t dt / m_t of the smallest pair (explicit limit 2).
    pub tangential_damping_ratio: f64,
    /// Lubrication at contact, c_max dt / m_eff, for the smallest wet pair (0 when dry).
    pub lubrication_damping_ratio: f64,
    /// Upper bound of the per-particle stability sum s_i (see `physics::damping`);
    /// only above `STABILITY_LIMIT` can the guard scale any contact. Infinite
    /// for a law without an a-priori bound (Hertz-Mindlin).
    pub damping_guard_bound: f64,
    pub damping_guard: bool,
}

/// Largest number of non-overlapping spheres of radius `r` that can touch a sphere
/// of radius `big`: the solid-angle bound 2 / (1 - cos theta), sin theta = r / (big + r).
pub fn kissing_bound(big: f64, r: f64) -> f64 {
    let s = r / (big + r);
    2.0 / (1.0 - (1.0 - s * s).sqrt())
}

/// A-priori upper bound of s_i over all particles, with the largest number of
/// spheres of each class that can touch one sphere (solid-angle bound), three
/// wall facets, and `extra_normal(a, b)` added to each class pair's normal
/// damping (the largest lubrication coefficient of wet pairs). Under the
/// dashpot sweep (`time.guard = "dashpot_sweep"`) the sums hold the springs
/// alone, and so does this bound. The guard can only act if this exceeds
/// [`STABILITY_LIMIT`].
pub fn guard_bound(
    params: &Params,
    model: &ContactModel,
    extra_normal: &dyn Fn(usize, usize) -> f64,
) -> f64 {
    let nc = params.n_classes();
    let dt = params.dt;
    let share = |law: &ContactLaw, extra: f64| law.max_guarded_share(params.guard, extra, dt);
    let mut bound: f64 = 0.0;
    for a in 0..nc {
        let class = &params.classes[a];
        let worst_pair = (0..nc)
            .map(|b| {
                kissing_bound(class.radius, params.classes[b].radius)
                    * share(&model.pairs[a * nc + b], extra_normal(a, b))
            })
            .fold(0.0, f64::max);
        bound = bound.max((worst_pair + 3.0 * share(&model.walls[a], 0.0)) / class.mass);
    }
    bound
}

/// The report for a resolved configuration.
pub fn report(params: &Params) -> StabilityReport {
    let model = ContactModel::new(params);
    let dt = params.dt;
    let nc = params.n_classes();
    let (k, smallest) = params
        .pairs
        .iter()
        .chain(params.walls.iter())
        .enumerate()
        .min_by(|x, y| x.1.m_eff.total_cmp(&y.1.m_eff))
        .expect("at least one pair");
    let law = if k < params.pairs.len() {
        &model.pairs[k]
    } else {
        &model.walls[k - params.pairs.len()]
    };
    let m_t = 2.0 / 7.0 * smallest.m_eff;
    let wet_run = params.wetting.is_some();
    let lubrication_max = model.lubrication_max();
    let extra = |a: usize, b: usize| {
        if wet_run {
            lubrication_max[a * nc + b]
        } else {
            0.0
        }
    };
    let damping_guard_bound = guard_bound(params, &model, &extra);
    StabilityReport {
        time_scales: params.time_scales.clone(),
        normal_damping_ratio: law.gamma_n_at_contact().unwrap_or(0.0) * dt / smallest.m_eff,
        tangential_damping_ratio: law.gamma_t().unwrap_or(0.0) * dt / m_t,
        lubrication_damping_ratio: extra(0, 0) * dt / params.pairs[0].m_eff,
        damping_guard_bound,
        damping_guard: damping_guard_bound > STABILITY_LIMIT,
    }
}
