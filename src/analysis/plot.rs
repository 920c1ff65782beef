//! PNG plots of the granule series with the fitted curves (after the paper's
//! Figs. 6 and 8). Text is drawn with DejaVu Sans from the system
//! (Debian's `fonts-dejavu-core`).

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

type Curve<'a> = (&'a str, &'a [f64], RGBColor, Box<dyn Fn(f64) -> f64 + 'a>);

fn chart(
    path: &Path,
    title: &str,
    y_label: &str,
    n_r: &[f64],
    curves: &[Curve],
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("plot {}: {e}", path.display());
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let x_max = n_r.iter().copied().fold(1e-9, f64::max);
    let y_max = curves
        .iter()
        .flat_map(|c| c.1.iter().copied())
        .fold(1.0, f64::max)
        * 1.1;
    let mut ch = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 26))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x_max * 1.02, 0.0..y_max)
        .map_err(|e| err(&e))?;
    ch.configure_mesh()
        .x_desc("N_r (rotations since wetting)")
        .y_desc(y_label)
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(|e| err(&e))?;
    for (name, ys, color, model) in curves {
        let color = *color;
        ch.draw_series(
            n_r.iter()
                .zip(ys.iter())
                .map(|(&x, &y)| Circle::new((x, y), 4, color.filled())),
        )
        .map_err(|e| err(&e))?
        .label(*name)
        .legend(move |(x, y)| Circle::new((x, y), 4, color.filled()));
        let steps = 200;
        ch.draw_series(LineSeries::new(
            (0..=steps).map(|k| {
                let x = x_max * k as f64 / steps as f64;
                (x, model(x))
            }),
            color.stroke_width(2),
        ))
        .map_err(|e| err(&e))?;
    }
    ch.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

pub fn plots(run_dir: &Path, a: &Analysis, s: &Series) -> Result<(), String> {
    register_font()?;
    let m = a.model;
    let g = &a.growth_eq16;
    let (gp, gm) = (g.k_plus.unwrap_or(f64::NAN), g.k_minus);
    chart(
        &run_dir.join("granule_size.png"),
        &format!("Granule size, eq. (16): k+ = {gp:.3}, k- = {gm:.3}"),
        "N_g",
        &s.n_r,
        &[(
            "N_g",
            &s.n_g,
            BLUE,
            Box::new(move |x| m.granule_size(x, gp, gm)),
        )],
    )?;
    let ap = a.accretion_eq18.k_plus.unwrap_or(f64::NAN);
    let am = a.accretion_eq18.k_minus;
    let em = a.erosion_eq17.k_minus;
    chart(
        &run_dir.join("accretion_erosion.png"),
        &format!("Accretion (18): k+ = {ap:.3}; erosion (17): k- = {em:.3}"),
        "cumulative events",
        &s.n_r,
        &[
            (
                "N+ (accretions)",
                &s.n_plus,
                RED,
                Box::new(move |x| m.accretions(x, ap, am)),
            ),
            (
                "N- (erosions)",
                &s.n_minus,
                BLACK,
                Box::new(move |x| m.erosions(x, em)),
            ),
        ],
    )
}
