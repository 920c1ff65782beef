//! Plots of a run's granule series with the fitted curves (after the paper's
//! Figs. 6 and 8), PNG and SVG, and the font every figure uses. Text is drawn with DejaVu Sans from the system
//! (Debian's `fonts-dejavu-core`).

use super::figure::{model_line, save, Curve, Figure, PALETTE};
use super::{Analysis, Series};
use plotters::prelude::*;
use std::path::Path;

const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

pub fn register_font() -> Result<(), String> {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        let bytes = FONT_PATHS
            .iter()
            .find_map(|p| std::fs::read(p).ok())
            .ok_or_else(|| format!("no font for the plots: install Debian's fonts-dejavu-core (looked in {FONT_PATHS:?})"))?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| "cannot load DejaVuSans.ttf".to_string())
    })
    .clone()
}

/// `granule_size` (eq. 16 on N_g) and `accretion_erosion` (eqs. 17-18), PNG and SVG.
pub fn plots(run_dir: &Path, a: &Analysis, s: &Series) -> Result<(), String> {
    let m = a.model;
    let g = &a.growth_eq16;
    let (gp, gm) = (g.k_plus.unwrap_or(f64::NAN), g.k_minus);
    let x_max = s.n_r.iter().copied().fold(1e-9, f64::max);
    let points =
        |ys: &[f64]| -> Vec<(f64, f64)> { s.n_r.iter().copied().zip(ys.iter().copied()).collect() };
    let n_r = "N_r (rotations since wetting)".to_string();
    save(
        &run_dir.join("granule_size"),
        &Figure {
            title: format!("Granule size, eq. (16): k+ = {gp:.3}, k- = {gm:.3}"),
            x_desc: n_r.clone(),
            y_desc: "N_g".into(),
            curves: vec![Curve::markers("N_g", PALETTE[0], points(&s.n_g))
                .with_line(model_line(x_max, |x| m.granule_size(x, gp, gm)), false)],
            frontier: Vec::new(),
        },
    )?;
    let ap = a.accretion_eq18.k_plus.unwrap_or(f64::NAN);
    let am = a.accretion_eq18.k_minus;
    let em = a.erosion_eq17.k_minus;
    save(
        &run_dir.join("accretion_erosion"),
        &Figure {
            title: format!("Accretion (18): k+ = {ap:.3}; erosion (17): k- = {em:.3}"),
            x_desc: n_r,
            y_desc: "cumulative events".into(),
            curves: vec![
                Curve::markers("N+ (accretions)", PALETTE[3], points(&s.n_plus))
                    .with_line(model_line(x_max, |x| m.accretions(x, ap, am)), false),
                Curve::markers("N- (erosions)", PALETTE[0], points(&s.n_minus))
                    .with_line(model_line(x_max, |x| m.erosions(x, em)), true)
                    .open(),
            ],
            frontier: Vec::new(),
        },
    )?;
    Ok(())
}
