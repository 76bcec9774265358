//! Error against run time, log–log, one point per method, per family (SVG).
//!
//! A family's figure has two panels, the `t` error and the disagreements
//! with the exact answer, each against ns per ray; a legend column that
//! names every method once (so no label lies over a point or another
//! label); and, when the family has several shapes, one small plot of the
//! `t` error per shape, since a p99 pooled over shapes is the worst shape's.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::catalog::{Family, Kind};
use super::report::{Report, Row};
use crate::method::Method;

/// Where a method with no disagreement is drawn on the (log) disagreement
/// axis, per 1,000 rays: below the smallest non-zero count any run of up to
/// 1,000 rays can have, on a dashed line the legend names.
const NO_DISAGREEMENT: f64 = 0.3;

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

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

/// (method, ns per ray, p99 of the t error in ulps) for the rows with a
/// measured error and time.
fn error_points<'a>(rows: impl Iterator<Item = &'a Row>) -> Vec<(Method, f64, f64)> {
    rows.filter(|r| r.stats.t_ulps.count > 0 && r.stats.ns_per_ray > 0.0)
        .map(|r| (r.method, r.stats.ns_per_ray, r.stats.t_ulps.p99.max(1e-3)))
        .collect()
}

/// (method, ns per ray, disagreements per 1,000 decided rays), a method
/// with none at [`NO_DISAGREEMENT`].
fn disagreement_points<'a>(rows: impl Iterator<Item = &'a Row>) -> Vec<(Method, f64, f64)> {
    rows.filter(|r| r.stats.ns_per_ray > 0.0 && r.stats.cases > r.stats.undecided)
        .map(|r| {
            let decided = (r.stats.cases - r.stats.undecided) as f64;
            let per_mille = 1000.0 * r.stats.disagreements() as f64 / decided;
            let y = if per_mille > 0.0 {
                per_mille
            } else {
                NO_DISAGREEMENT
            };
            (r.method, r.stats.ns_per_ray, y)
        })
        .collect()
}

/// The x and y ranges that hold the points, with room around them.
fn extent(pts: &[(Method, f64, f64)], y_floor: f64) -> (f64, f64, f64, f64) {
    let Some((_, x, y)) = pts.first() else {
        return (1.0, 10.0, y_floor.min(1.0), 10.0);
    };
    let (mut x0, mut x1, mut y0, mut y1) = (*x, *x, *y, *y);
    for (_, x, y) in pts {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    (x0 / 1.5, x1 * 1.5, (y0 / 3.0).min(y_floor), y1 * 3.0)
}

/// Tick values for a log axis over `[lo, hi]` drawn `px` pixels long:
/// powers of ten first, then 2 and 5 times them, then the other digits, each
/// kept only if it lies at least 40 pixels from every tick kept before it
/// (the finer steps only while fewer than three are kept),
/// so that no two tick labels touch.
fn log_ticks(lo: f64, hi: f64, px: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi.is_finite() && lo < hi) {
        return Vec::new();
    }
    // f64 exponents lie in ±308, so the casts are exact
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let at = |v: f64| px * (v / lo).ln() / (hi / lo).ln();
    let mut kept: Vec<f64> = Vec::new();
    for steps in [&[1.0][..], &[2.0, 5.0], &[3.0, 4.0, 6.0, 7.0, 8.0, 9.0]] {
        for k in k0..=k1 {
            for s in steps {
                let v = s * 10f64.powi(k);
                if (lo..=hi).contains(&v) && kept.iter().all(|w| (at(v) - at(*w)).abs() >= 40.0) {
                    kept.push(v);
                }
            }
        }
        if kept.len() >= 3 {
            break;
        }
    }
    kept.sort_by(f64::total_cmp);
    kept
}

/// A tick's label: an integer where it is one, else three significant
/// digits, and powers of ten past 10⁵ or below 10⁻².
fn tick_label(v: f64) -> String {
    if v >= 1e5 || (v > 0.0 && v < 1e-2) {
        format!("{v:.0e}")
    } else if v >= 1.0 && v.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// The marker of a method: a circle for a quadric method, a triangle for a
/// triangle method, in the method's colour.
fn draw_marker(area: &Area<'_>, m: Method, at: (i32, i32), size: i32) {
    let c = method_colour(m);
    if m.is_triangle_method() {
        let _ = area.draw(&TriangleMarker::new(at, size + 1, c.filled()));
    } else {
        let _ = area.draw(&Circle::new(at, size, c.filled()));
    }
}

/// What a panel draws.
struct Panel<'a> {
    caption: String,
    x_desc: &'a str,
    y_desc: &'a str,
    pts: Vec<(Method, f64, f64)>,
    /// The y of the "no disagreement" line, if the panel has one.
    zero_line: Option<f64>,
    /// Font size of the caption (small multiples use a smaller one).
    caption_size: u32,
}

/// One log–log panel: the points, the Pareto front as a line, and the
/// dashed "none" line where the panel has one. No labels beside points.
fn draw_panel(area: &Area<'_>, panel: &Panel<'_>) {
    if panel.pts.is_empty() {
        let (w, h) = area.dim_in_pixel();
        let (w, h) = (i32::try_from(w).unwrap_or(0), i32::try_from(h).unwrap_or(0));
        let font = ("sans-serif", panel.caption_size).into_font();
        let _ = area.draw(&Text::new(panel.caption.clone(), (w / 2 - 60, 10), font));
        let note = ("sans-serif", 12).into_font();
        let _ = area.draw(&Text::new(
            "no ray hit: nothing to plot",
            (w / 2 - 80, h / 2),
            note,
        ));
        return;
    }
    let (x0, x1, y0, y1) = extent(
        &panel.pts,
        panel.zero_line.map_or(f64::INFINITY, |z| z / 1.5),
    );
    let small = panel.caption_size < 16;
    let (w, h) = area.dim_in_pixel();
    let (px_w, px_h) = (
        f64::from(w) - if small { 66.0 } else { 92.0 },
        f64::from(h) - if small { 70.0 } else { 100.0 },
    );
    let chart = ChartBuilder::on(area)
        .caption(&panel.caption, ("sans-serif", panel.caption_size))
        .margin(if small { 8 } else { 16 })
        .x_label_area_size(if small { 30 } else { 40 })
        .y_label_area_size(if small { 50 } else { 60 })
        .build_cartesian_2d(
            (x0..x1)
                .log_scale()
                .with_key_points(log_ticks(x0, x1, px_w)),
            (y0..y1)
                .log_scale()
                .with_key_points(log_ticks(y0, y1, px_h)),
        );
    let Ok(mut chart) = chart else { return };
    let _ = chart
        .configure_mesh()
        .x_desc(panel.x_desc)
        .y_desc(panel.y_desc)
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .draw();
    if let Some(z) = panel.zero_line {
        let _ = chart.draw_series(DashedLineSeries::new(
            [(x0, z), (x1, z)],
            6,
            4,
            RGBColor(120, 120, 120).stroke_width(1),
        ));
    }
    let front = pareto(&panel.pts);
    if front.len() > 1 {
        let _ = chart.draw_series(LineSeries::new(
            front.iter().map(|(_, x, y)| (*x, *y)),
            BLACK.stroke_width(1),
        ));
    }
    let size = if small { 4 } else { 5 };
    for (m, x, y) in &panel.pts {
        let c = method_colour(*m);
        if m.is_triangle_method() {
            let _ = chart.draw_series(std::iter::once(TriangleMarker::new(
                (*x, *y),
                size + 1,
                c.filled(),
            )));
        } else {
            let _ = chart.draw_series(std::iter::once(Circle::new((*x, *y), size, c.filled())));
        }
    }
}

/// The legend column: every method of the figure once, with its marker,
/// then the Pareto front's line and the dashed "no disagreement" line.
fn draw_legend(area: &Area<'_>, methods: &[Method]) {
    let font = ("sans-serif", 13).into_font();
    let _ = area.draw(&Text::new("method", (10, 40), font.clone()));
    let mut y = 64;
    for m in methods {
        draw_marker(area, *m, (18, y), 5);
        let _ = area.draw(&Text::new(m.name(), (34, y - 7), font.clone()));
        y += 22;
    }
    y += 8;
    let _ = area.draw(&PathElement::new(
        vec![(8, y), (28, y)],
        BLACK.stroke_width(1),
    ));
    let _ = area.draw(&Text::new("Pareto front", (34, y - 7), font.clone()));
    y += 22;
    let _ = area.draw(&PathElement::new(
        vec![(8, y), (14, y)],
        RGBColor(120, 120, 120).stroke_width(1),
    ));
    let _ = area.draw(&PathElement::new(
        vec![(20, y), (28, y)],
        RGBColor(120, 120, 120).stroke_width(1),
    ));
    let _ = area.draw(&Text::new("no disagreement", (34, y - 7), font));
}

/// The shapes a family has rows for, in [`Kind`] order.
fn kinds_of(report: &Report, family: Family) -> Vec<Kind> {
    Kind::QUADRICS
        .into_iter()
        .chain([Kind::Mesh, Kind::Surfels, Kind::Csg])
        .filter(|k| {
            report
                .rows
                .iter()
                .any(|r| r.family == family && r.kind == Some(*k))
        })
        .collect()
}

/// The figure of one family (see the module's docs): x = ns per ray (this
/// run), y = the p99 of the t error in ulps (left) and the disagreements
/// with the exact answer per 1,000 rays (right), each method in its own
/// colour and marker, the Pareto front a line; small multiples of the t
/// error per shape below when the family has more than one shape. Methods
/// with no measured error (every ray disagreed or missed) are left out of
/// the error panels.
#[must_use]
pub fn family_svg(report: &Report, family: Family) -> String {
    let kinds = kinds_of(report, family);
    let multiples = if kinds.len() > 1 { kinds.len() } else { 0 };
    let cols = 3;
    let rows_of_multiples = multiples.div_ceil(cols);
    let (top_h, small_h, width) = (440u32, 250u32, 1280u32);
    let height = top_h + small_h * rows_of_multiples as u32;
    let errors = error_points(report.pooled(family));
    let disagreements = disagreement_points(report.pooled(family));
    let methods: Vec<Method> = Method::ALL
        .into_iter()
        .filter(|m| disagreements.iter().chain(&errors).any(|p| p.0 == *m))
        .collect();
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width, height)).into_drawing_area();
        let _ = root.fill(&WHITE);
        let (top, bottom) = root.split_vertically(top_h);
        let (left, rest) = top.split_horizontally(520);
        let (middle, legend) = rest.split_horizontally(520);
        draw_panel(
            &left,
            &Panel {
                caption: format!("{}: t error, all shapes", family.name()),
                x_desc: "ns per ray (one intersect call, this run)",
                y_desc: "p99 |t - t_exact| (f32 ulps)",
                pts: errors,
                zero_line: None,
                caption_size: 18,
            },
        );
        draw_panel(
            &middle,
            &Panel {
                caption: format!("{}: disagreements, all shapes", family.name()),
                x_desc: "ns per ray (one intersect call, this run)",
                y_desc: "hit/miss, root, clip, primitive per 1000 rays",
                pts: disagreements,
                zero_line: Some(NO_DISAGREEMENT),
                caption_size: 18,
            },
        );
        draw_legend(&legend, &methods);
        if multiples > 0 {
            let (grid, _) = bottom.split_horizontally(1040);
            let cells = grid.split_evenly((rows_of_multiples, cols));
            for (cell, kind) in cells.iter().zip(&kinds) {
                let rows = report
                    .rows
                    .iter()
                    .filter(|r| r.family == family && r.kind == Some(*kind));
                draw_panel(
                    cell,
                    &Panel {
                        caption: format!("{}: t error", kind.name()),
                        x_desc: "ns per ray",
                        y_desc: "p99 (ulps)",
                        pts: error_points(rows),
                        zero_line: None,
                        caption_size: 14,
                    },
                );
            }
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
    use crate::verify::report::{Stats, Summary};

    fn row(method: Method, kind: Option<Kind>, p99: f64, wrong: usize, ns: f64) -> Row {
        Row {
            family: Family::Random,
            kind,
            method,
            stats: Stats {
                cases: 400,
                false_hits: wrong,
                t_ulps: Summary {
                    count: 400 - wrong,
                    median: p99,
                    p99,
                    max: p99,
                },
                ns_per_ray: ns,
                ..Stats::default()
            },
        }
    }

    /// A text element of an SVG: its approximate box (x0, y0, x1, y1) and
    /// its content. The width is 0.6 em a character (wider than any
    /// sans-serif digit or letter on average), the height one em; plotters
    /// writes the anchor and the baseline shift it used, and a rotation by
    /// 270° for the vertical axis titles.
    fn text_boxes(svg: &str) -> Vec<((f64, f64, f64, f64), String)> {
        let attr = |tag: &str, name: &str| -> Option<String> {
            let start = tag.find(&format!(" {name}=\""))? + name.len() + 3;
            let len = tag[start..].find('"')?;
            Some(tag[start..start + len].to_string())
        };
        let mut out = Vec::new();
        for piece in svg.split("<text").skip(1) {
            let (tag, rest) = piece.split_once('>').expect("a text tag ends");
            let content = rest
                .split("</text>")
                .next()
                .unwrap_or("")
                .trim()
                .to_string();
            let num = |name: &str| attr(tag, name).and_then(|v| v.parse::<f64>().ok());
            let (x, y, fs) = (
                num("x").expect("x"),
                num("y").expect("y"),
                num("font-size").expect("font-size"),
            );
            let w = 0.6 * fs * content.chars().count() as f64;
            let (mut x0, mut y0) = match attr(tag, "text-anchor").as_deref() {
                Some("middle") => (x - w / 2.0, y),
                Some("end") => (x - w, y),
                _ => (x, y),
            };
            y0 -= match attr(tag, "dy").as_deref() {
                Some("0.76em") => 0.0,
                Some("0.5ex") => fs / 2.0,
                Some("-0.5ex") => fs,
                _ => 0.8 * fs,
            };
            let (mut x1, mut y1) = (x0 + w, y0 + fs);
            if attr(tag, "transform").is_some_and(|t| t.starts_with("rotate(270")) {
                // about (x, y): the box turns on its side
                (x0, y0, x1, y1) = (x + (y0 - y), y - (x1 - x), x + (y1 - y), y - (x0 - x));
            }
            out.push(((x0, y0, x1, y1), content));
        }
        out
    }

    fn report() -> Report {
        let mut rows = Vec::new();
        for kind in [
            None,
            Some(Kind::Sphere),
            Some(Kind::Cylinder),
            Some(Kind::Cone),
        ] {
            let k = if kind.is_some() { 2.0 } else { 1.0 };
            rows.extend([
                row(Method::Textbook, kind, 40.0 * k, 12, 80.0),
                row(Method::QForm, kind, 30.0 * k, 9, 81.0),
                row(Method::Geometric, kind, 31.0, 9, 81.5),
                row(Method::F64QForm, kind, 0.5, 0, 95.0),
                row(Method::Interval, kind, 20.0, 1, 320.0),
                row(Method::Watertight, kind, 2.0, 0, 85.0),
            ]);
        }
        Report {
            rows,
            ..Report::default()
        }
    }

    /// One figure: every method of the table has its marker in each of the
    /// two panels and each small multiple (a circle for a quadric method, a
    /// triangle for a triangle method) and is named once, in the legend;
    /// the Pareto front and the "no disagreement" line are named; there is
    /// one small plot per shape; no two labels' boxes overlap (method names,
    /// tick labels, captions, axis titles); the same input gives the same SVG.
    #[test]
    fn a_figure_names_and_marks_every_method_once_and_no_labels_overlap() {
        let report = report();
        let svg = family_svg(&report, Family::Random);
        let texts = text_boxes(&svg);
        let named = |s: &str| texts.iter().filter(|(_, t)| t == s).count();
        for m in [
            Method::Textbook,
            Method::QForm,
            Method::Geometric,
            Method::F64QForm,
            Method::Interval,
            Method::Watertight,
        ] {
            assert_eq!(named(m.name()), 1, "{}", m.name());
        }
        for kind in [Kind::Sphere, Kind::Cylinder, Kind::Cone] {
            assert_eq!(named(&format!("{}: t error", kind.name())), 1);
        }
        assert_eq!(named("random: t error, all shapes"), 1);
        assert_eq!(named("random: disagreements, all shapes"), 1);
        assert_eq!(named("Pareto front"), 1);
        assert_eq!(named("no disagreement"), 1);
        // five quadric methods, one triangle method: a marker in the legend,
        // the two panels and the three small multiples (2 + 3 = 5 plots)
        assert_eq!(svg.matches("<circle").count(), 5 * (1 + 5));
        assert_eq!(svg.matches("<polygon").count(), 1 + 5);
        for (i, (a, ta)) in texts.iter().enumerate() {
            for (b, tb) in &texts[i + 1..] {
                let apart = a.2 <= b.0 || b.2 <= a.0 || a.3 <= b.1 || b.3 <= a.1;
                assert!(apart, "'{ta}' {a:?} overlaps '{tb}' {b:?}");
            }
        }
        assert_eq!(svg, family_svg(&report, Family::Random));
    }

    /// The disagreement panel places each method at its count per 1,000
    /// decided rays, and a method with none on the "no disagreement" line.
    #[test]
    fn disagreements_are_per_thousand_decided_rays() {
        let mut r = row(Method::QForm, None, 1.0, 6, 50.0);
        r.stats.undecided = 100;
        let z = row(Method::Watertight, None, 1.0, 0, 40.0);
        let pts = disagreement_points([&r, &z].into_iter());
        assert_eq!(pts[0], (Method::QForm, 50.0, 20.0));
        assert_eq!(pts[1], (Method::Watertight, 40.0, NO_DISAGREEMENT));
    }

    /// Log ticks: powers of ten where the range spans decades, finer steps
    /// where it does not, never two within 40 pixels.
    #[test]
    fn log_ticks_are_spread_and_labelled() {
        assert_eq!(log_ticks(0.5, 2e4, 400.0), [1.0, 10.0, 100.0, 1e3, 1e4]);
        let narrow = log_ticks(70.0, 330.0, 280.0);
        assert!(
            narrow.contains(&100.0) && narrow.contains(&200.0),
            "{narrow:?}"
        );
        let at = |v: f64| 280.0 * (v / 70.0f64).ln() / (330.0f64 / 70.0).ln();
        for w in narrow.windows(2) {
            assert!(at(w[1]) - at(w[0]) >= 40.0, "{narrow:?}");
        }
        assert_eq!(tick_label(1e4), "10000");
        assert_eq!(tick_label(1e6), "1e6");
        assert_eq!(tick_label(0.5), "0.5");
        assert_eq!(tick_label(2e-3), "2e-3");
    }
}
