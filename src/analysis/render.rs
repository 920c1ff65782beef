//! `drum render`: the drum's cross-section as the paper's Figs. 3-4 draw it,
//! from a run's `trajectory.h5`. Particles are drawn to scale, projected on
//! the plane normal to the drum axis (z) and painted back to front along z:
//! dry particles grey, free wet particles blue, granule particles red; the
//! drum's outline is its end-cap polygon at the frame's angle. The caption
//! gives the rotation (the drum angle over 2 pi), N_g and the free wet count.

use crate::io::trajectory::{Frame, TrajectoryReader};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Image side [pixels].
pub const SIZE: u32 = 900;

const DRY: RGBColor = RGBColor(200, 200, 200);
const FREE_WET: RGBColor = RGBColor(31, 119, 180);
const GRANULE: RGBColor = RGBColor(214, 39, 40);

/// The end-cap polygon of the drum (vertices off the axis at the largest z),
/// ordered by angle; empty for a trajectory without the drum.
fn outline(frame: &Frame) -> Vec<(f64, f64)> {
    let z_max = frame
        .drum
        .iter()
        .map(|v| v[2])
        .fold(f64::NEG_INFINITY, f64::max);
    let mut ring: Vec<(f64, f64)> = frame
        .drum
        .iter()
        .filter(|v| {
            (v[2] - z_max).abs() <= 1e-9 * z_max.abs().max(1e-300) && (v[0] != 0.0 || v[1] != 0.0)
        })
        .map(|v| (v[0], v[1]))
        .collect();
    ring.sort_by(|a, b| a.1.atan2(a.0).total_cmp(&b.1.atan2(b.0)));
    ring.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-15 && (a.1 - b.1).abs() < 1e-15);
    if let Some(&first) = ring.first() {
        ring.push(first);
    }
    ring
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    radius: &[f64],
    frame: &Frame,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: &dyn std::fmt::Display| format!("render: {e}");
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let ring = outline(frame);
    let extent = ring
        .iter()
        .map(|p| p.0.hypot(p.1))
        .chain(
            frame
                .position
                .iter()
                .zip(radius)
                .map(|(p, r)| p[0].hypot(p[1]) + r),
        )
        .fold(0.0, f64::max)
        * 1.04;
    let n_g = frame.granule.iter().filter(|&&g| g != 0).count();
    let wet = frame.wet.iter().filter(|&&w| w != 0).count();
    let caption = format!(
        "{title}: rotation {:.2}, t = {:.4e} s, N_g = {n_g}, free wet {}",
        frame.drum_angle / std::f64::consts::TAU,
        frame.time,
        wet - n_g.min(wet)
    );
    let mut ch = ChartBuilder::on(root)
        .caption(caption, ("sans-serif", 20))
        .margin(10)
        .build_cartesian_2d(-extent..extent, -extent..extent)
        .map_err(|e| err(&e))?;
    let plot_px = ch.plotting_area().dim_in_pixel();
    let px_per_m = plot_px.0.min(plot_px.1) as f64 / (2.0 * extent);
    let mut order: Vec<usize> = (0..frame.position.len()).collect();
    order.sort_by(|&a, &b| frame.position[a][2].total_cmp(&frame.position[b][2]));
    ch.draw_series(order.iter().map(|&i| {
        let p = frame.position[i];
        let color = if frame.granule[i] != 0 {
            GRANULE
        } else if frame.wet[i] != 0 {
            FREE_WET
        } else {
            DRY
        };
        let r = ((radius[i] * px_per_m).round() as i32).max(1);
        EmptyElement::at((p[0], p[1]))
            + Circle::new((0, 0), r, color.filled())
            + Circle::new((0, 0), r, RGBColor(90, 90, 90).stroke_width(1))
    }))
    .map_err(|e| err(&e))?;
    if ring.len() > 1 {
        ch.draw_series(std::iter::once(PathElement::new(
            ring,
            BLACK.stroke_width(2),
        )))
        .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// Which frames to draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Frames {
    /// The last frame.
    Last,
    /// The frame nearest to this many rotations since spin-up.
    Rotation(f64),
    /// Every frame, and an animated GIF of them.
    All,
}

/// Draws `run_dir/trajectory.h5` into `out` (default `run_dir/render/`):
/// `frame_NNNN.png` per frame and, for [`Frames::All`], `animation.gif`.
pub fn render(run_dir: &Path, which: Frames, out: Option<&Path>) -> Result<Vec<PathBuf>, String> {
    super::plot::register_font()?;
    let traj = TrajectoryReader::open(&run_dir.join("trajectory.h5"))?;
    if traj.frames == 0 {
        return Err(format!(
            "{}: the trajectory has no frames",
            run_dir.display()
        ));
    }
    let title = run_dir
        .file_name()
        .map_or("run".to_string(), |n| n.to_string_lossy().into_owned());
    let out = out.map_or_else(|| run_dir.join("render"), Path::to_path_buf);
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let picks: Vec<usize> = match which {
        Frames::Last => vec![traj.frames - 1],
        Frames::All => (0..traj.frames).collect(),
        Frames::Rotation(r) => {
            let mut best = (f64::INFINITY, 0);
            for k in 0..traj.frames {
                let f = traj.frame(k)?;
                let d = (f.drum_angle / std::f64::consts::TAU - r).abs();
                if d < best.0 {
                    best = (d, k);
                }
            }
            if !best.0.is_finite() {
                return Err(
                    "this trajectory (schema 1) has no drum angle: use --all or no option".into(),
                );
            }
            vec![best.1]
        }
    };
    let mut files = Vec::new();
    for &k in &picks {
        let frame = traj.frame(k)?;
        let path = out.join(format!("frame_{k:04}.png"));
        draw(
            &BitMapBackend::new(&path, (SIZE, SIZE)).into_drawing_area(),
            &title,
            &traj.radius,
            &frame,
        )?;
        files.push(path);
    }
    if which == Frames::All {
        let path = out.join("animation.gif");
        let area = BitMapBackend::gif(&path, (SIZE / 2 + 100, SIZE / 2 + 100), 120)
            .map_err(|e| format!("cannot create {}: {e}", path.display()))?
            .into_drawing_area();
        for &k in &picks {
            draw(&area, &title, &traj.radius, &traj.frame(k)?)?;
        }
        files.push(path);
    }
    Ok(files)
}
