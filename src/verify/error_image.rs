//! Error images: per pixel, how far a method's `t` is from the exact `t`
//! (ulps, as a heat map) and where its classification differs.

use glam::Vec3;

use super::tracer::scene_reference;
use super::ulp_f32;
use crate::method::Method;
use crate::render::{Camera, Image};
use crate::scene::Scene;

/// What an error image counted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ErrorStats {
    /// Pixels where both hit the same shape.
    pub compared: usize,
    /// Pixels where hit/miss or the shape differs.
    pub differ: usize,
    /// Pixels the reference could not decide (grey).
    pub undecided: usize,
    /// The largest t error in ulps.
    pub max_ulps: f64,
    /// The mean of log10(1 + ulps) over compared pixels.
    pub mean_log_ulps: f64,
}

/// The heat map's scale: 10⁰ to 10⁶ ulps.
pub const DECADES: f64 = 6.0;

/// Colour of `log10(1 + ulps)` on the scale: black (exact) through blue,
/// green and yellow to red at 10⁶ ulps and beyond.
#[must_use]
pub fn heat(log_ulps: f64) -> Vec3 {
    let x = (log_ulps / DECADES).clamp(0.0, 1.0) as f32;
    let stops = [
        (0.0, Vec3::new(0.02, 0.02, 0.1)),
        (0.2, Vec3::new(0.1, 0.2, 0.8)),
        (0.45, Vec3::new(0.1, 0.75, 0.3)),
        (0.7, Vec3::new(0.95, 0.85, 0.1)),
        (1.0, Vec3::new(0.95, 0.1, 0.05)),
    ];
    for w in stops.windows(2) {
        let ((a, ca), (b, cb)) = (w[0], w[1]);
        if x <= b {
            return ca.lerp(cb, (x - a) / (b - a));
        }
    }
    stops[stops.len() - 1].1
}

/// Magenta: the method's classification differs from the exact one.
pub const DIFFER: Vec3 = Vec3::new(1.0, 0.0, 1.0);

/// Renders the error of `method` against the reference at `width`×`height`,
/// one ray through each pixel centre. The bottom 8 rows are the legend: the
/// heat scale from 10⁰ (left) to 10⁶ ulps (right), with a white tick at each
/// decade.
#[must_use]
pub fn error_image(scene: &Scene, method: Method, width: u32, height: u32) -> (Image, ErrorStats) {
    let mut film = scene.film.clone();
    film.xres = width;
    film.yres = height;
    let cam = Camera::new(&scene.camera.unwrap_or_default(), &film);
    let legend = 8.min(height / 4);
    let row = |y: u32| -> Vec<(Vec3, Option<f64>, bool, bool)> {
        (0..width)
            .map(|x| {
                if y >= height - legend {
                    let span = (width.max(2) - 1) as f64;
                    let f = x as f64 / span;
                    let tick = (0..=DECADES as u32)
                        .any(|k| x == (k as f64 / DECADES * span).round() as u32);
                    return (
                        if tick { Vec3::ONE } else { heat(f * DECADES) },
                        None,
                        false,
                        false,
                    );
                }
                let ray = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
                let got = scene.intersect(&ray, method);
                match scene_reference(scene, &ray) {
                    Err(_) => (Vec3::splat(0.5), None, false, true),
                    Ok(exact) => match (got, exact) {
                        (None, None) => (Vec3::ZERO, None, false, false),
                        (Some((i, h)), Some((j, a))) if i == j && h.dg.prim == a.hit.dg.prim => {
                            let te = a.t64;
                            let ulps = (h.t as f64 - te).abs() / ulp_f32(te);
                            (heat((1.0 + ulps).log10()), Some(ulps), false, false)
                        }
                        _ => (DIFFER, None, true, false),
                    },
                }
            })
            .collect()
    };
    #[cfg(feature = "parallel")]
    let rows: Vec<_> = {
        use rayon::prelude::*;
        (0..height).into_par_iter().map(row).collect()
    };
    #[cfg(not(feature = "parallel"))]
    let rows: Vec<_> = (0..height).map(row).collect();
    let mut stats = ErrorStats::default();
    let mut pixels = Vec::with_capacity((width * height) as usize);
    let mut log_sum = 0.0;
    for r in rows {
        for (c, ulps, differ, undecided) in r {
            pixels.push(c);
            if let Some(u) = ulps {
                stats.compared += 1;
                stats.max_ulps = stats.max_ulps.max(u);
                log_sum += (1.0 + u).log10();
            }
            stats.differ += differ as usize;
            stats.undecided += undecided as usize;
        }
    }
    stats.mean_log_ulps = log_sum / stats.compared.max(1) as f64;
    (
        Image {
            width,
            height,
            pixels,
        },
        stats,
    )
}
