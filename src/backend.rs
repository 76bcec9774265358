//! Who answers a ray on the command line's `--method`: one of this crate's
//! `f32` methods, the exact reference itself, or Embree in one of its
//! configurations. The names are those `ulpray methods` lists, and three
//! more for Embree.

use std::fmt;
use std::str::FromStr;

use crate::method::Method;

/// What `--method` names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// One of this crate's `f32` methods.
    F32(Method),
    /// The exact reference answering every ray (slow: for small runs).
    Reference,
    /// Embree, as configured.
    Embree(EmbreeFlavor),
}

/// Which Embree: plain, with `RTC_SCENE_FLAG_ROBUST`, or with Catmull–Clark
/// surfaces as Embree's own subdivision surfaces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EmbreeFlavor {
    /// Embree's defaults (`embree`).
    Plain,
    /// `RTC_SCENE_FLAG_ROBUST` (`embree-robust`).
    Robust,
    /// Catmull–Clark surfaces as Embree's subdivision surfaces, tessellated
    /// at [`EMBREE_SURFACE_RATE`] (`embree-surface`).
    Surface,
}

/// The tessellation rate of Embree's subdivision surfaces under
/// `--method embree-surface` (on every edge; the rate of the report's
/// convergence measurement).
pub const EMBREE_SURFACE_RATE: u16 = 128;

impl EmbreeFlavor {
    /// Every flavour, with its `--method` name.
    pub const ALL: [(EmbreeFlavor, &'static str); 3] = [
        (EmbreeFlavor::Plain, "embree"),
        (EmbreeFlavor::Robust, "embree-robust"),
        (EmbreeFlavor::Surface, "embree-surface"),
    ];

    /// The `--method` name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            EmbreeFlavor::Plain => "embree",
            EmbreeFlavor::Robust => "embree-robust",
            EmbreeFlavor::Surface => "embree-surface",
        }
    }

    /// The Embree scene configuration of this flavour.
    #[cfg(feature = "embree")]
    #[must_use]
    pub fn config(self) -> crate::embree::SceneConfig {
        crate::embree::SceneConfig {
            robust: self == EmbreeFlavor::Robust,
            subdivision_surfaces: (self == EmbreeFlavor::Surface).then_some(EMBREE_SURFACE_RATE),
            ..crate::embree::SceneConfig::default()
        }
    }

    /// The Embree scene of `scene` in this flavour, on a new device.
    ///
    /// # Errors
    /// The device's or the scene's error, as text.
    #[cfg(feature = "embree")]
    pub fn scene(
        self,
        scene: &crate::scene::Scene,
    ) -> Result<crate::embree::EmbreeScene<'_>, String> {
        let device = crate::embree::Device::new().map_err(|e| e.to_string())?;
        crate::embree::EmbreeScene::new(scene, &device, self.config()).map_err(|e| e.to_string())
    }
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Backend::F32(m) => write!(f, "{m}"),
            Backend::Reference => f.write_str("reference"),
            Backend::Embree(e) => f.write_str(e.name()),
        }
    }
}

impl FromStr for Backend {
    type Err = String;

    /// A method's name, `reference`, or an Embree flavour's name; an error
    /// listing them otherwise.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "reference" {
            return Ok(Backend::Reference);
        }
        if let Some((e, _)) = EmbreeFlavor::ALL.iter().find(|(_, n)| *n == s) {
            return Ok(Backend::Embree(*e));
        }
        s.parse::<Method>()
            .map(Backend::F32)
            .map_err(|e| format!("{e}, reference, embree, embree-robust or embree-surface"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every backend's name parses back to it, and an unknown name is an
    /// error that lists the Embree names too.
    #[test]
    fn names_round_trip() {
        let all = Method::ALL
            .iter()
            .map(|&m| Backend::F32(m))
            .chain([Backend::Reference])
            .chain(EmbreeFlavor::ALL.iter().map(|&(e, _)| Backend::Embree(e)));
        for b in all {
            assert_eq!(b.to_string().parse::<Backend>(), Ok(b), "{b}");
        }
        let e = "embree3".parse::<Backend>().unwrap_err();
        assert!(e.contains("embree-surface"), "{e}");
    }
}
