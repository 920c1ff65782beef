//! Quantities measured from a two-particle time series (columns of
//! [`crate::scenario::pair::CSV_HEADER`]), the same way for our series and
//! a reference code's, so that both sides of a comparison share one method.

use super::reference::{interpolate, Table};

/// The scalar quantities a pair series yields.
pub const SERIES_QUANTITIES: &[&str] = &[
    "rupture_gap_m",
    "contact_force_N",
    "restitution",
    "contact_time_s",
];

/// Measures `quantity` from a pair series.
pub fn series_scalar(series: &Table, quantity: &str) -> Result<f64, String> {
    let gap = series.column("gap_m")?;
    match quantity {
        // The largest gap at which the bridge still existed.
        "rupture_gap_m" => {
            let bridge = series.column("bridge")?;
            gap.iter()
                .zip(&bridge)
                .filter(|(_, &b)| b > 0.5)
                .map(|(&g, _)| g)
                .reduce(f64::max)
                .ok_or_else(|| format!("{}: the bridge never existed", series.path.display()))
        }
        // Magnitude of the capillary force at the first overlapping row.
        "contact_force_N" => {
            let f = series.column("f_capillary_N")?;
            gap.iter()
                .zip(&f)
                .find(|(&g, _)| g < 0.0)
                .map(|(_, &f)| -f)
                .ok_or_else(|| format!("{}: no overlapping row", series.path.display()))
        }
        // -v_n after / v_n before, from the last and first rows.
        "restitution" => {
            let v = series.column("v_n_m_s")?;
            match (v.first(), v.last()) {
                (Some(&a), Some(&b)) if a < 0.0 => Ok(-b / a),
                _ => Err(format!(
                    "{}: the series does not start with an approach",
                    series.path.display()
                )),
            }
        }
        // Time with gap < 0, the crossings interpolated linearly.
        "contact_time_s" => {
            let t = series.column("t_s")?;
            let crossing = |k: usize| {
                let (g0, g1) = (gap[k - 1], gap[k]);
                t[k - 1] + (t[k] - t[k - 1]) * g0 / (g0 - g1)
            };
            let start = (1..gap.len()).find(|&k| gap[k - 1] >= 0.0 && gap[k] < 0.0);
            let end =
                start.and_then(|s| (s + 1..gap.len()).find(|&k| gap[k - 1] < 0.0 && gap[k] >= 0.0));
            match (start, end) {
                (Some(s), Some(e)) => Ok(crossing(e) - crossing(s)),
                _ => Err(format!(
                    "{}: no complete contact (gap crossing below 0 and back)",
                    series.path.display()
                )),
            }
        }
        _ => Err(format!(
            "unknown series quantity {quantity:?}; known: {SERIES_QUANTITIES:?}"
        )),
    }
}

/// Window and adjustments of a curve comparison.
#[derive(Debug, Clone, Copy)]
pub struct CurveWindow {
    pub gap_min: f64,
    pub gap_max: f64,
    /// Only rows whose bridge exists (capillary and lubrication curves).
    pub bridged_only: bool,
    /// Multiply our force by (gap + delta_n0) / gap, removing the
    /// regularisation of eq. (9) to compare with a law that has none [m].
    pub remove_asperity: Option<f64>,
}

/// The largest deviation of our `column` from the reference curve in the
/// window, relative to the largest reference magnitude there, and the
/// number of points compared.
pub fn curve_deviation(
    ours: &Table,
    reference: &Table,
    column: &str,
    window: CurveWindow,
) -> Result<(f64, usize), String> {
    let (g, f) = (ours.column("gap_m")?, ours.column(column)?);
    let bridge = ours.column("bridge").unwrap_or_else(|_| vec![1.0; g.len()]);
    let (mut rg, mut rf) = (reference.column("gap_m")?, reference.column(column)?);
    if let Ok(rb) = reference.column("bridge") {
        let keep: Vec<bool> = rb
            .iter()
            .map(|&b| !window.bridged_only || b > 0.5)
            .collect();
        rg = rg
            .iter()
            .zip(&keep)
            .filter(|(_, &k)| k)
            .map(|(&x, _)| x)
            .collect();
        rf = rf
            .iter()
            .zip(&keep)
            .filter(|(_, &k)| k)
            .map(|(&x, _)| x)
            .collect();
    }
    // The reference as a function of the gap, ascending.
    let mut order: Vec<usize> = (0..rg.len()).collect();
    order.sort_by(|&a, &b| rg[a].total_cmp(&rg[b]));
    let rg: Vec<f64> = order.iter().map(|&k| rg[k]).collect();
    let rf: Vec<f64> = order.iter().map(|&k| rf[k]).collect();
    let in_window = |x: f64| x >= window.gap_min && x <= window.gap_max;
    let scale = rg
        .iter()
        .zip(&rf)
        .filter(|(&x, _)| in_window(x))
        .map(|(_, &y)| y.abs())
        .fold(0.0, f64::max);
    if scale == 0.0 {
        return Err(format!(
            "{}: {column} is zero over gaps [{:e}, {:e}] m",
            reference.path.display(),
            window.gap_min,
            window.gap_max
        ));
    }
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for k in 0..g.len() {
        if !in_window(g[k]) || (window.bridged_only && bridge[k] < 0.5) {
            continue;
        }
        let Some(r) = interpolate(&rg, &rf, g[k]) else {
            continue;
        };
        let mut value = f[k];
        if let Some(d0) = window.remove_asperity {
            value *= (g[k] + d0) / g[k];
        }
        worst = worst.max((value - r).abs() / scale);
        compared += 1;
    }
    if compared == 0 {
        return Err(format!(
            "no point of our series falls inside gaps [{:e}, {:e}] m covered by {}",
            window.gap_min,
            window.gap_max,
            reference.path.display()
        ));
    }
    Ok((worst, compared))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn series(rows: &str) -> Table {
        let text = format!("{}\n{rows}", crate::scenario::pair::CSV_HEADER);
        Table::parse(&text, Path::new("s.csv")).unwrap()
    }

    #[test]
    fn collision_quantities() {
        let s = series("0,1,-2,0,0,0,0\n1,-1,-1,0,0,0,0\n2,-1,0,0,0,0,0\n3,1,0.5,0,0,0,0\n");
        assert_eq!(series_scalar(&s, "restitution").unwrap(), 0.25);
        // Crossings at t = 0.5 and t = 2.5.
        assert_eq!(series_scalar(&s, "contact_time_s").unwrap(), 2.0);
        assert!(series_scalar(&s, "rupture_gap_m").is_err());
    }

    #[test]
    fn curve_deviation_is_relative_to_the_reference_scale() {
        let ours = series("0,0,0,0,-1.0,0,1\n0,1,0,0,-0.6,0,1\n0,2,0,0,-0.1,0,0\n");
        let reference = Table::parse("gap_m,f_capillary_N\n0,-1\n2,0\n", Path::new("r")).unwrap();
        let w = CurveWindow {
            gap_min: 0.0,
            gap_max: 2.0,
            bridged_only: true,
            remove_asperity: None,
        };
        let (dev, n) = curve_deviation(&ours, &reference, "f_capillary_N", w).unwrap();
        assert_eq!(n, 2);
        assert!((dev - 0.1).abs() < 1e-12);
    }
}
