//! Error against run time, log–log, one point per method, per family (SVG).

use plotters::prelude::*;

use super::catalog::Family;
use super::report::Report;
use crate::method::Method;

/// One colour per method, the same in every figure (by the method's place in
/// [`Method::ALL`]).
fn method_colour(m: Method) -> RGBColor {
    const PALETTE: [RGBColor; 11] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
        RGBColor(0, 0, 0),
    ];
    let k = Method::ALL.iter().position(|x| *x == m).unwrap_or(0);
    PALETTE[k % PALETTE.len()]
}

/// The methods no other beats on both time and error (the Pareto front),
/// by increasing time.
#[must_use]
pub fn pareto(points: &[(Method, f64, f64)]) -> Vec<(Method, f64, f64)> {
    let mut front: Vec<(Method, f64, f64)> = points
        .iter()
        .filter(|(_, x, y)| {
            !points
                .iter()
                .any(|(_, a, b)| a <= x && b <= y && (a < x || b < y))
        })
        .copied()
        .collect();
    front.sort_by(|a, b| a.1.total_cmp(&b.1));
    front
}

/// The plot of one family: x = ns per ray, y = the p99 of the t error in
/// ulps (pooled over the shapes), one point per method in its own colour
/// and marker (a circle, or a triangle for the triangle methods), named in
/// the legend rather than beside the point (so no two labels overlap), and
/// the Pareto front drawn as a line. Methods with no measured error (every
/// ray disagreed or missed) are left out.
#[must_use]
pub fn family_svg(report: &Report, family: Family) -> String {
    let pts: Vec<(Method, f64, f64)> = report
        .pooled(family)
        .filter(|r| r.stats.t_ulps.count > 0 && r.stats.ns_per_ray > 0.0)
        .map(|r| (r.method, r.stats.ns_per_ray, r.stats.t_ulps.p99.max(1e-3)))
        .collect();
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (760, 480)).into_drawing_area();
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
                .x_desc("ns per ray (one intersect call, this run)")
                .y_desc("p99 |t - t_exact| (f32 ulps)")
                .draw();
            let front = pareto(&pts);
            if front.len() > 1 {
                if let Ok(series) = chart.draw_series(LineSeries::new(
                    front.iter().map(|(_, x, y)| (*x, *y)),
                    BLACK.stroke_width(1),
                )) {
                    series.label("Pareto front").legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], BLACK.stroke_width(1))
                    });
                }
            }
            for (m, x, y) in &pts {
                let c = method_colour(*m);
                if m.is_triangle_method() {
                    let marker = TriangleMarker::new((*x, *y), 6, c.filled());
                    if let Ok(series) = chart.draw_series(std::iter::once(marker)) {
                        series.label(m.name()).legend(move |(lx, ly)| {
                            TriangleMarker::new((lx + 8, ly), 5, c.filled())
                        });
                    }
                } else {
                    let marker = Circle::new((*x, *y), 5, c.filled());
                    if let Ok(series) = chart.draw_series(std::iter::once(marker)) {
                        series
                            .label(m.name())
                            .legend(move |(lx, ly)| Circle::new((lx + 8, ly), 4, c.filled()));
                    }
                }
            }
            let _ = chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 12))
                .draw();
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::verify::report::{Row, Stats, Summary};

    fn row(method: Method, p99: f64, ns: f64) -> Row {
        Row {
            family: Family::Random,
            kind: None,
            method,
            stats: Stats {
                cases: 10,
                t_ulps: Summary {
                    count: 10,
                    median: p99,
                    p99,
                    max: p99,
                },
                ns_per_ray: ns,
                ..Stats::default()
            },
        }
    }

    /// One figure: every method of the table has its marker (a circle for
    /// a quadric method, a triangle for a triangle method) and is named once,
    /// in the legend, not beside its point (so no label overlaps another);
    /// the Pareto front is drawn and named; the same input gives the same SVG.
    #[test]
    fn a_figure_names_and_marks_every_method_once() {
        let report = Report {
            rows: vec![
                row(Method::Textbook, 40.0, 80.0),
                row(Method::QForm, 30.0, 81.0),
                row(Method::F64QForm, 0.5, 95.0),
                row(Method::Interval, 20.0, 300.0),
                row(Method::Watertight, 2.0, 60.0),
            ],
            ..Report::default()
        };
        let svg = family_svg(&report, Family::Random);
        for m in [
            Method::Textbook,
            Method::QForm,
            Method::F64QForm,
            Method::Interval,
            Method::Watertight,
        ] {
            let named = svg.matches(&format!("\n{}\n</text>", m.name())).count();
            assert_eq!(named, 1, "{}", m.name());
        }
        // a marker at the point and one in the legend
        assert_eq!(svg.matches("<circle").count(), 2 * 4);
        assert_eq!(svg.matches("<polygon").count(), 2);
        assert_eq!(svg.matches("\nPareto front\n</text>").count(), 1);
        let front: Vec<Method> = pareto(&[
            (Method::Textbook, 80.0, 40.0),
            (Method::QForm, 81.0, 30.0),
            (Method::F64QForm, 95.0, 0.5),
            (Method::Watertight, 60.0, 2.0),
        ])
        .into_iter()
        .map(|p| p.0)
        .collect();
        assert_eq!(front, [Method::Watertight, Method::F64QForm]);
        assert_eq!(svg, family_svg(&report, Family::Random));
    }
}
