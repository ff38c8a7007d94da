//! The scene file: lights, effects and image settings, as TOML or JSON.
//! Only what a scene declares is simulated: no `shadows` means no shadow
//! rays, no `specular` means no specular term, no `ambient` means no
//! ambient term.
//!
//! ```toml
//! background = [0.0, 0.0, 0.0]
//! supersample = 2          # n×n samples per pixel
//! shadows = true
//! specular = true          # Blinn-Phong on materials that have it
//! ambient = 0.04           # optional
//! [[lights]]               # Fig. 3: spotlights above the car, aimed at the origin
//! position = [-2.2, 2.6, 2.2]
//! target = [0.0, 0.0, 0.0]
//! intensity = 9.0
//! cone_deg = 30.0
//! falloff_deg = 10.0
//! [sketch]                 # optional: a line drawing on white instead (scene::sketch)
//! stroke_px = 1.5
//! wobble_px = 0.8
//! fills = false
//! ```

use super::SceneError;
use geometry::error::FileError;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A spotlight (pbrt-v3's model): intensity `I·falloff(θ)/d²`, full inside
/// `cone − falloff`, fading as `δ⁴` to zero at `cone` from its axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpotLight {
    pub position: [f32; 3],
    #[serde(default)]
    pub target: [f32; 3],
    pub intensity: f32,
    #[serde(default = "default_color")]
    pub color: [f32; 3],
    pub cone_deg: f32,
    #[serde(default = "default_falloff")]
    pub falloff_deg: f32,
}

fn default_color() -> [f32; 3] {
    [1.0; 3]
}
fn default_falloff() -> f32 {
    10.0
}
fn default_supersample() -> u32 {
    1
}

/// What a scene declares.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneConfig {
    #[serde(default)]
    pub background: [f32; 3],
    #[serde(default = "default_supersample")]
    pub supersample: u32,
    #[serde(default)]
    pub shadows: bool,
    #[serde(default)]
    pub specular: bool,
    #[serde(default)]
    pub ambient: Option<f32>,
    #[serde(default)]
    pub lights: Vec<SpotLight>,
    /// Draw the view as a line drawing instead of shading it (`scene::sketch`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sketch: Option<super::sketch::SketchStyle>,
}

impl Default for SceneConfig {
    /// The paper's setup (Fig. 3): two spotlights above the car in front-left
    /// and rear-right, aimed at the origin; black background; with shadows,
    /// specular, a faint ambient term and 2×2 supersampling.
    fn default() -> Self {
        let light = |x: f32, z: f32| SpotLight {
            position: [x, 2.6, z],
            target: [0.0; 3],
            intensity: 9.0,
            color: [1.0; 3],
            cone_deg: 30.0,
            falloff_deg: 10.0,
        };
        SceneConfig {
            background: [0.0; 3],
            supersample: 2,
            shadows: true,
            specular: true,
            ambient: Some(0.04),
            lights: vec![light(-2.2, 2.2), light(2.2, -2.2)],
            sketch: None,
        }
    }
}

impl SceneConfig {
    /// No lights, a full ambient term: each surface shows its own colour,
    /// for meshes whose colours already carry their lighting (a field's
    /// export, whose colours are the radiance the field learned).
    pub fn unlit() -> Self {
        SceneConfig {
            shadows: false,
            specular: false,
            ambient: Some(1.0),
            lights: Vec::new(),
            ..SceneConfig::default()
        }
    }

    /// The paper's effects with two spotlights mirrored under z → −z (ours):
    /// one above each side of the car (x = 0, as far from the y axis as
    /// Fig. 3's, 3.11), aimed at the origin, so both sides are lit alike and
    /// the front and rear obliquely. A car symmetric under z → −z then looks,
    /// from 180°, exactly like its canonical view mirrored: the symmetry
    /// assumption (Sec. 2.8) holds for the lighting too. Fig. 3's own pair
    /// (front-left, rear-right) is only symmetric under a 180° turn.
    pub fn mirror_symmetric() -> Self {
        let mut s = SceneConfig::default();
        let first = s.lights[0].clone();
        let r = first.position[0].hypot(first.position[2]);
        let side = |z: f32| SpotLight { position: [0.0, first.position[1], z], ..first.clone() };
        s.lights = vec![side(r), side(-r)];
        s
    }

    /// Reads a scene file (`.toml` or `.json`), naming the file in errors.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::from(FileError::io(path, source)))?;
        let fail = |msg: String| SceneError::from(FileError::format(path, msg));
        let cfg: SceneConfig = match path.extension().and_then(|e| e.to_str()) {
            Some("json") => serde_json::from_str(&text).map_err(|e| fail(format!("malformed scene JSON: {e}")))?,
            Some("toml") => toml::from_str(&text).map_err(|e| fail(format!("malformed scene TOML: {e}")))?,
            other => return Err(fail(format!("scene files are .toml or .json, not {other:?}"))),
        };
        cfg.validate().map_err(fail)?;
        Ok(cfg)
    }

    /// Checks values a renderer cannot use.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=16).contains(&self.supersample) {
            return Err(format!("supersample must be 1..=16, got {}", self.supersample));
        }
        if self.ambient.is_some_and(|a| !(a.is_finite() && a >= 0.0)) {
            return Err("ambient must be a finite non-negative number".into());
        }
        if let Some(style) = &self.sketch {
            style.validate()?;
        } else if self.lights.is_empty() && self.ambient.is_none() {
            return Err("the scene has no lights, no ambient term and no [sketch]: it would render black".into());
        }
        for (i, l) in self.lights.iter().enumerate() {
            let finite = l.position.iter().chain(&l.target).chain(&l.color).all(|v| v.is_finite());
            if !(finite && l.intensity.is_finite() && l.intensity >= 0.0) {
                return Err(format!("light {i}: non-finite or negative values"));
            }
            if !(l.cone_deg > 0.0 && l.cone_deg < 90.0 && l.falloff_deg >= 0.0 && l.falloff_deg <= l.cone_deg) {
                return Err(format!("light {i}: need 0 < cone_deg < 90 and 0 ≤ falloff_deg ≤ cone_deg"));
            }
            if Vec3::from(l.position).distance(Vec3::from(l.target)) < 1e-6 {
                return Err(format!("light {i}: position and target coincide"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loads_toml_and_json_and_names_the_file_on_errors() {
        let dir = std::env::temp_dir().join(format!("svrf-scene-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let t = dir.join("s.toml");
        std::fs::write(
            &t,
            "supersample = 3\nshadows = true\n[[lights]]\nposition = [0, 3, 1]\nintensity = 2\ncone_deg = 20\n",
        )
        .unwrap();
        let cfg = SceneConfig::load(&t).unwrap();
        assert_eq!(cfg.supersample, 3);
        assert!(cfg.shadows && !cfg.specular && cfg.ambient.is_none());
        let j = dir.join("s.json");
        std::fs::write(&j, serde_json::to_string(&SceneConfig::default()).unwrap()).unwrap();
        assert_eq!(SceneConfig::load(&j).unwrap(), SceneConfig::default());
        std::fs::write(&j, "{\"lights\": [ {\"position\": [1,2]} ]").unwrap();
        let e = SceneConfig::load(&j).unwrap_err().to_string();
        assert!(e.contains("s.json") && e.contains("malformed"), "{e}");
        std::fs::write(&t, "supersample = 0\nlights = []\n").unwrap();
        assert!(SceneConfig::load(&t).unwrap_err().to_string().contains("supersample"));
        std::fs::write(&t, "shadowz = true\nlights = []\n").unwrap();
        assert!(SceneConfig::load(&t).unwrap_err().to_string().contains("unknown field"));
        assert!(SceneConfig::load(&dir.join("missing.toml")).is_err());
        // A sketch scene needs no lights; a bad stroke or a scene that would render black is an error.
        std::fs::write(&t, "[sketch]\nstroke_px = 2\nfills = true\n").unwrap();
        assert!(SceneConfig::load(&t).unwrap().sketch.is_some_and(|s| s.fills && s.stroke_px == 2.0));
        std::fs::write(&t, "[sketch]\nstroke_px = 0\n").unwrap();
        let e = SceneConfig::load(&t).unwrap_err().to_string();
        assert!(e.contains("s.toml") && e.contains("stroke_px"), "{e}");
        std::fs::write(&t, "shadows = true\n").unwrap();
        assert!(SceneConfig::load(&t).unwrap_err().to_string().contains("render black"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
