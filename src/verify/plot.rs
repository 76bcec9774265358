//! Error against run time, log–log, one point per method, per family (SVG).

use plotters::prelude::*;

use super::catalog::Family;
use super::report::Report;

/// The plot of one family: x = ns per ray, y = the p99 of the t error in ulps
/// (pooled over the shapes), one labelled point per method. Methods with no
/// measured error (every ray disagreed or missed) are left out.
#[must_use]
pub fn family_svg(report: &Report, family: Family) -> String {
    let pts: Vec<(String, f64, f64)> = report
        .pooled(family)
        .filter(|r| r.stats.t_ulps.count > 0 && r.stats.ns_per_ray > 0.0)
        .map(|r| {
            (
                r.method.name().to_string(),
                r.stats.ns_per_ray,
                r.stats.t_ulps.p99.max(1e-3),
            )
        })
        .collect();
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (720, 480)).into_drawing_area();
        let _ = root.fill(&WHITE);
        let (mut x0, mut x1, mut y0, mut y1) = (1.0f64, 10.0f64, 1.0f64, 10.0f64);
        if let Some((_, x, y)) = pts.first() {
            (x0, x1, y0, y1) = (*x, *x, *y, *y);
        }
        for (_, x, y) in &pts {
            x0 = x0.min(*x);
            x1 = x1.max(*x);
            y0 = y0.min(*y);
            y1 = y1.max(*y);
        }
        let chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "{}: t error (p99, f32 ulps) against ns per ray",
                    family.name()
                ),
                ("sans-serif", 18),
            )
            .margin(20)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(
                (x0 / 1.5..x1 * 1.5).log_scale(),
                (y0 / 3.0..y1 * 3.0).log_scale(),
            );
        if let Ok(mut chart) = chart {
            let _ = chart
                .configure_mesh()
                .x_desc("ns per ray (intersect, this run)")
                .y_desc("p99 |t - t_exact| in ulps")
                .draw();
            let _ = chart.draw_series(pts.iter().map(|(name, x, y)| {
                EmptyElement::at((*x, *y))
                    + Circle::new((0, 0), 4, BLUE.filled())
                    + Text::new(name.clone(), (6, -6), ("sans-serif", 13))
            }));
        }
        let _ = root.present();
    }
    out
}

/// The Catmull–Clark convergence plot: the median `|Δt|` over the size
/// (log scale) against the level, one line per control mesh.
#[must_use]
pub fn convergence_svg(series: &[(String, Vec<(u32, f64)>)]) -> String {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (720, 480)).into_drawing_area();
        let _ = root.fill(&WHITE);
        let ys: Vec<f64> = series
            .iter()
            .flat_map(|(_, p)| p.iter().map(|&(_, y)| y))
            .filter(|y| *y > 0.0)
            .collect();
        let (y0, y1) = ys
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &y| (a.min(y), b.max(y)));
        let (y0, y1) = if y0.is_finite() {
            (y0 / 3.0, y1 * 3.0)
        } else {
            (1e-6, 1.0)
        };
        let chart = ChartBuilder::on(&root)
            .caption(
                "Catmull–Clark: level k against Embree's surface",
                ("sans-serif", 18),
            )
            .margin(20)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.5f64..6.5f64, (y0..y1).log_scale());
        if let Ok(mut chart) = chart {
            let _ = chart
                .configure_mesh()
                .x_desc("level k")
                .y_desc("median |t - t_embree| |d| / size")
                .draw();
            for (i, (name, pts)) in series.iter().enumerate() {
                let colour = Palette99::pick(i).to_rgba();
                let line: Vec<(f64, f64)> = pts
                    .iter()
                    .filter(|p| p.1 > 0.0)
                    .map(|&(k, y)| (k as f64, y))
                    .collect();
                if let Ok(ann) =
                    chart.draw_series(LineSeries::new(line.clone(), colour.stroke_width(2)))
                {
                    ann.label(name.clone()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
                }
                let _ = chart.draw_series(line.iter().map(|&p| Circle::new(p, 4, colour.filled())));
            }
            let _ = chart
                .configure_series_labels()
                .border_style(BLACK)
                .background_style(WHITE)
                .draw();
        }
        let _ = root.present();
    }
    out
}
