//! Line-and-marker figures written as PNG and SVG (the plots of `drum
//! analyze` and of `drum sweep collect`). Text is drawn with DejaVu Sans
//! (`plot::register_font`).

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// A curve of a figure: markers at `points` (with optional vertical error
/// bars) and an optional line.
pub struct Curve {
    pub label: String,
    pub color: RGBColor,
    pub points: Vec<(f64, f64)>,
    pub errors: Vec<f64>,
    pub line: Vec<(f64, f64)>,
    pub dashed: bool,
    pub filled: bool,
}

impl Curve {
    /// Filled markers at `points`, no error bars, no line.
    pub fn markers(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Curve {
        Curve {
            label: label.into(),
            color,
            points,
            errors: Vec::new(),
            line: Vec::new(),
            dashed: false,
            filled: true,
        }
    }

    pub fn with_line(mut self, line: Vec<(f64, f64)>, dashed: bool) -> Curve {
        self.line = line;
        self.dashed = dashed;
        self
    }

    pub fn with_errors(mut self, errors: Vec<f64>) -> Curve {
        self.errors = errors;
        self
    }

    pub fn open(mut self) -> Curve {
        self.filled = false;
        self
    }
}

pub struct Figure {
    pub title: String,
    pub x_desc: String,
    pub y_desc: String,
    pub curves: Vec<Curve>,
    /// Segments drawn in black (the phase diagram's frontier), each a polyline.
    pub frontier: Vec<Vec<(f64, f64)>>,
}

pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.06 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1.0)
    };
    (lo - pad, hi + pad)
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, f: &Figure) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: &dyn std::fmt::Display| format!("figure {}: {e}", f.title);
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let xs = f
        .curves
        .iter()
        .flat_map(|c| c.points.iter().chain(c.line.iter()).map(|p| p.0))
        .chain(f.frontier.iter().flatten().map(|p| p.0));
    let (x0, x1) = range(xs);
    let ys = f
        .curves
        .iter()
        .flat_map(|c| {
            c.points
                .iter()
                .zip(c.errors.iter().chain(std::iter::repeat(&0.0)))
                .flat_map(|(p, e)| {
                    let e = if e.is_finite() { *e } else { 0.0 };
                    [p.1 - e, p.1 + e]
                })
                .chain(c.line.iter().map(|p| p.1))
                .collect::<Vec<_>>()
        })
        .chain(f.frontier.iter().flatten().map(|p| p.1));
    let (y0, y1) = range(ys);
    let mut ch = ChartBuilder::on(&root)
        .caption(&f.title, ("sans-serif", 22))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| err(&e))?;
    ch.configure_mesh()
        .x_desc(f.x_desc.as_str())
        .y_desc(f.y_desc.as_str())
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| err(&e))?;
    for c in &f.curves {
        let color = c.color;
        let filled = c.filled;
        let marker = move |(x, y): (f64, f64)| {
            if filled {
                Circle::new((x, y), 4, color.filled())
            } else {
                Circle::new((x, y), 4, color.stroke_width(2))
            }
        };
        let anno = ch
            .draw_series(c.points.iter().map(|&p| marker(p)))
            .map_err(|e| err(&e))?;
        if !c.label.is_empty() {
            anno.label(c.label.as_str())
                .legend(move |(x, y)| marker_legend(x, y, color, filled));
        }
        let bars: Vec<_> = c
            .points
            .iter()
            .zip(&c.errors)
            .filter(|(_, e)| e.is_finite() && **e > 0.0)
            .map(|(&(x, y), &e)| {
                ErrorBar::new_vertical(x, y - e, y, y + e, color.stroke_width(1), 8)
            })
            .collect();
        ch.draw_series(bars).map_err(|e| err(&e))?;
        if c.line.len() > 1 {
            if c.dashed {
                ch.draw_series(DashedLineSeries::new(
                    c.line.iter().copied(),
                    8,
                    6,
                    color.stroke_width(2),
                ))
                .map_err(|e| err(&e))?;
            } else {
                ch.draw_series(LineSeries::new(
                    c.line.iter().copied(),
                    color.stroke_width(2),
                ))
                .map_err(|e| err(&e))?;
            }
        }
    }
    if !f.frontier.is_empty() {
        ch.draw_series(
            f.frontier
                .iter()
                .map(|seg| PathElement::new(seg.clone(), BLACK.stroke_width(3))),
        )
        .map_err(|e| err(&e))?
        .label("frontier (cell edges between survived and vanished)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(3)));
    }
    ch.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

fn marker_legend(x: i32, y: i32, color: RGBColor, filled: bool) -> Circle<(i32, i32), i32> {
    if filled {
        Circle::new((x, y), 4, color.filled())
    } else {
        Circle::new((x, y), 4, color.stroke_width(2))
    }
}

/// Writes `stem.png` and `stem.svg`.
pub fn save(stem: &Path, f: &Figure) -> Result<Vec<PathBuf>, String> {
    super::plot::register_font()?;
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    draw(BitMapBackend::new(&png, (1000, 650)).into_drawing_area(), f)?;
    draw(SVGBackend::new(&svg, (1000, 650)).into_drawing_area(), f)?;
    Ok(vec![png, svg])
}

/// N_r points of a model curve from 0 to `n_r_max`.
pub fn model_line(n_r_max: f64, f: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
    (0..=100)
        .map(|k| {
            let x = n_r_max * k as f64 / 100.0;
            (x, f(x))
        })
        .collect()
}
