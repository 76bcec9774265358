//! The camera: rays from raster positions, for the renderer and for the
//! choice of refinement levels by screen size.

use glam::Vec3;

use super::{CameraDesc, FilmDesc};
use crate::geometry::{Ray, Transform};

/// pbrt-v3's perspective camera: looks down +z of camera space, `fov` across
/// the shorter image axis, raster y pointing down.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    camera_to_world: Transform,
    world_to_camera: Transform,
    tan_half: f32,
    screen: [f32; 4],
    xres: u32,
    yres: u32,
}

impl Camera {
    /// The camera for a description and a film.
    #[must_use]
    pub fn new(desc: &CameraDesc, film: &FilmDesc) -> Camera {
        let frame = desc
            .frame_aspect
            .unwrap_or(film.xres as f32 / film.yres as f32);
        let screen = desc.screen_window.unwrap_or(if frame > 1.0 {
            [-frame, frame, -1.0, 1.0]
        } else {
            [-1.0, 1.0, -1.0 / frame, 1.0 / frame]
        });
        Camera {
            camera_to_world: desc.world_to_camera.inverse(),
            world_to_camera: desc.world_to_camera,
            tan_half: (desc.fov.to_radians() * 0.5).tan(),
            screen,
            xres: film.xres,
            yres: film.yres,
        }
    }

    /// How many pixels a world-space length at `p`, seen face-on, spans on
    /// the image: the shorter image side over the screen window's extent
    /// along it, over `z·tan(fov/2)` for `p`'s depth `z`; `None` behind the
    /// camera.
    #[must_use]
    pub fn pixels_per_unit(&self, p: Vec3) -> Option<f32> {
        let z = self.world_to_camera.point(p).z;
        if !(z > 0.0) {
            return None;
        }
        let [x0, x1, y0, y1] = self.screen;
        let per_screen = (self.xres as f32 / (x1 - x0)).max(self.yres as f32 / (y1 - y0));
        Some(per_screen / (z * self.tan_half))
    }

    /// The ray through raster position `(x, y)` (pixel corners at integers),
    /// with a unit direction.
    #[must_use]
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        let [x0, x1, y0, y1] = self.screen;
        let sx = x0 + x / self.xres as f32 * (x1 - x0);
        let sy = y1 - y / self.yres as f32 * (y1 - y0);
        let d = Vec3::new(sx * self.tan_half, sy * self.tan_half, 1.0);
        let o = self.camera_to_world.point(Vec3::ZERO);
        let d = self.camera_to_world.vector(d).normalize_or_zero();
        Ray::new(o, d)
    }

    /// One ray through the centre of every pixel of the film, row by row
    /// from the top left (what `ulpray diff` traces by default).
    #[must_use]
    pub fn pixel_centre_rays(&self) -> Vec<Ray> {
        let (w, h) = (self.xres, self.yres);
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| self.ray(x as f32 + 0.5, y as f32 + 0.5))
            .collect()
    }
}
