//! What each renderer effect costs in time and what it changes in the
//! image ("the renderer's trade-off"): for each setting, the
//! median time of one dataset image (256×256 render → crop → 32×32) over
//! some cars and angles, its ratio to the plain render, the rays it cast,
//! and the mean absolute difference of the final 32×32 image from the
//! reference (every effect on, 4×4 supersampling). Effects a scene does not
//! declare cost nothing (their rays are never cast), which the ray counts show.

use crate::config::SceneConfig;
use crate::dataset::cars::render_view;
use crate::render::PreparedMesh;
use geometry::image::Image;
use geometry::rig::Rig;
use std::time::Instant;

/// One measured renderer setting.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TradeoffRow {
    pub setting: String,
    pub median_ms: f64,
    pub ratio_to_plain: f64,
    pub rays_per_image: u64,
    /// Mean absolute difference from the reference, in 0–255 units.
    pub diff_255: f64,
}

/// The settings measured: plain, each effect alone, supersampling, all.
pub fn settings() -> Vec<(String, SceneConfig)> {
    let plain =
        SceneConfig { shadows: false, specular: false, ambient: None, supersample: 1, ..SceneConfig::default() };
    vec![
        ("plain (diffuse, 1×1)".into(), plain.clone()),
        ("+ shadows".into(), SceneConfig { shadows: true, ..plain.clone() }),
        ("+ specular".into(), SceneConfig { specular: true, ..plain.clone() }),
        ("+ ambient".into(), SceneConfig { ambient: Some(0.04), ..plain.clone() }),
        ("supersample 2×2".into(), SceneConfig { supersample: 2, ..plain.clone() }),
        ("supersample 4×4".into(), SceneConfig { supersample: 4, ..plain.clone() }),
        ("all effects, 1×1 (dataset default)".into(), SceneConfig { supersample: 1, ..SceneConfig::default() }),
        ("all effects, 2×2".into(), SceneConfig { supersample: 2, ..SceneConfig::default() }),
        ("all effects, 4×4 (reference)".into(), reference()),
    ]
}

/// The drawing styles against the plain render: a sketch pays
/// one primary ray per sample and no shading, at its 2×2 minimum.
pub fn style_settings() -> Vec<(String, SceneConfig)> {
    use crate::sketch::SketchStyle;
    let plain = settings().remove(0).1;
    let sketch = |style: SketchStyle| SceneConfig { supersample: 2, sketch: Some(style), ..plain.clone() };
    let k = 196.0 / 32.0; // strokes in final (32 px) pixels, drawn at the 256 px render
    let lines = SketchStyle { stroke_px: k, ..SketchStyle::default() };
    vec![
        ("plain (diffuse, 1×1)".into(), plain.clone()),
        ("sketch (lines, 2×2)".into(), sketch(lines.clone())),
        ("sketch + waver".into(), sketch(SketchStyle { wobble_px: 0.3 * k, ..lines.clone() })),
        ("sketch + fills".into(), sketch(SketchStyle { fills: true, ..lines })),
    ]
}

/// Style rows as a markdown table (no difference column: a drawing is not
/// an approximation of the shaded reference).
pub fn styles_markdown(rows: &[TradeoffRow]) -> String {
    let mut md = String::from("| style | median ms / image | × plain | rays / image |\n|---|---|---|---|\n");
    for r in rows {
        md += &format!("| {} | {:.2} | {:.2} | {} |\n", r.setting, r.median_ms, r.ratio_to_plain, r.rays_per_image);
    }
    md
}

/// Every effect on, 4×4 supersampling.
pub fn reference() -> SceneConfig {
    SceneConfig { supersample: 4, ..SceneConfig::default() }
}

/// Mean absolute RGB difference of two images, in 0–255 units.
pub fn mean_abs_diff_255(a: &Image, b: &Image) -> f64 {
    255.0
        * a.data
            .iter()
            .zip(&b.data)
            .map(|(p, q)| (0..3).map(|c| (p[c] - q[c]).abs() as f64).sum::<f64>() / 3.0)
            .sum::<f64>()
        / a.data.len().max(1) as f64
}

/// Measures `settings` on `scenes` × `angles`.
pub fn measure(scenes: &[PreparedMesh], angles: &[f32], settings: &[(String, SceneConfig)]) -> Vec<TradeoffRow> {
    let rig = Rig::default();
    let refs: Vec<Image> = scenes
        .iter()
        .flat_map(|s| {
            angles.iter().map(|&a| render_view(&rig, s, a, &reference(), String::new()).0.image.expect("rendered"))
        })
        .collect();
    let mut rows: Vec<TradeoffRow> = Vec::new();
    for (name, cfg) in settings {
        let (mut times, mut diff, mut rays, mut k) = (Vec::new(), 0.0, 0u64, 0usize);
        for s in scenes {
            for &a in angles {
                let t = Instant::now();
                let (view, stats) = render_view(&rig, s, a, cfg, String::new());
                times.push(t.elapsed().as_secs_f64() * 1e3);
                rays += stats.primary_rays + stats.shadow_rays;
                diff += mean_abs_diff_255(view.image.as_ref().expect("rendered"), &refs[k]);
                k += 1;
            }
        }
        times.sort_by(f64::total_cmp);
        let median_ms = times[times.len() / 2];
        let plain = rows.first().map_or(median_ms, |r| r.median_ms);
        rows.push(TradeoffRow {
            setting: name.clone(),
            median_ms,
            ratio_to_plain: median_ms / plain,
            rays_per_image: rays / k.max(1) as u64,
            diff_255: diff / k.max(1) as f64,
        });
    }
    rows
}

/// The rows as a markdown table.
pub fn markdown(rows: &[TradeoffRow]) -> String {
    let mut md = String::from(
        "| setting | median ms / image | × plain | rays / image | mean abs diff vs reference (32×32, 0–255) |\n|---|---|---|---|---|\n",
    );
    for r in rows {
        md += &format!(
            "| {} | {:.2} | {:.2} | {} | {:.2} |\n",
            r.setting, r.median_ms, r.ratio_to_plain, r.rays_per_image, r.diff_255
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::procedural::car;

    /// The reference differs from itself by nothing, undeclared effects cast
    /// no rays (shadows add shadow rays; supersampling multiplies primaries).
    #[test]
    fn rows_are_consistent() {
        let scenes = [PreparedMesh::new(car(0, 1).1).unwrap()];
        let s = settings();
        let pick: Vec<_> = [0, 1, 4, 8].iter().map(|&i| s[i].clone()).collect();
        let rows = measure(&scenes, &[30.0], &pick);
        assert_eq!(rows[3].diff_255, 0.0);
        assert!(rows[1].rays_per_image > rows[0].rays_per_image, "shadow rays are cast only with shadows");
        assert_eq!(rows[2].rays_per_image, 4 * rows[0].rays_per_image, "2×2 supersampling casts 4× primaries");
        assert!(rows[0].diff_255 > 0.0 && rows.iter().all(|r| r.median_ms > 0.0));
        assert!(markdown(&rows).lines().count() == 6);
    }
}
