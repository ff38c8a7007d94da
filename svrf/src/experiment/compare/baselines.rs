//! The three baselines in the comparison's rows (`shuffled-input`,
//! `nearest-train-car`, `mean-car`; `heldout::fleet`), on the same cars,
//! truth and inputs as every other row.

use super::{CompareConfig, Method, MethodRun};
use crate::error::{ExperimentError, Result};
use crate::experiment::heldout::baseline_view;
use crate::experiment::heldout::fleet::Fleet;
use crate::experiment::paper_report::RunResult;
use crate::output::{create_dir, upscale, write};
use geometry::image::Image;
use geometry::rig::Rig;
use nerf::prior::model::PriorModel;
use nerf::prior::sketch::InputStyle;
use nerf::prior::train::load_prior;
use scene::dataset::cars::{input_view, Split};
use std::path::Path;
use std::time::Instant;

/// What the baseline rows share: the default prior's training fleet, the
/// default prior, and every car's input (for `shuffled-input`).
pub(super) struct Baselines {
    fleet: Fleet,
    rig: Rig,
    default: PriorModel,
    inputs: Vec<Image>,
    pose_deg: f32,
}

impl Baselines {
    /// None when `c` runs no baseline.
    pub(super) fn new(c: &CompareConfig, split: &Split, cars: &[String], data: &Path) -> Result<Option<Baselines>> {
        if !c.methods.iter().any(|m| m.is_baseline()) {
            return Ok(None);
        }
        if c.input == InputStyle::Sketch {
            return Err(ExperimentError::Config(
                "the baselines take photo-style inputs: drop them with --input sketch".into(),
            ));
        }
        let (default, meta) = load_prior(&c.prior_finetune)?;
        if meta.image_size as u32 != split.rig.out_size {
            return Err(ExperimentError::Config(format!(
                "the baselines run the default prior {}, which takes {} px inputs, on a {} px dataset",
                c.prior_finetune.display(),
                meta.image_size,
                split.rig.out_size
            )));
        }
        let fleet = Fleet::procedural(meta.dataset_seed, &meta.cars, &split.rig)
            .map_err(|e| ExperimentError::Config(format!("{}: {e}", c.prior_finetune.display())))?;
        let inputs = cars.iter().map(|n| input_view(data, n, c.input_pose)).collect::<std::result::Result<_, _>>()?;
        Ok(Some(Baselines { fleet, rig: split.rig.clone(), default, inputs, pose_deg: c.input_pose }))
    }

    /// Baseline `m` on car `k`: evaluated like every row, its metrics and
    /// its view row (`views.png`) written to the run's folder.
    pub(super) fn run(&self, m: Method, k: usize, run: &MethodRun) -> Result<RunResult> {
        let t0 = Instant::now();
        let camera = self.rig.camera(self.pose_deg);
        let shuffled = &self.inputs[(k + 1) % self.inputs.len()];
        let render = baseline_view(m, &self.fleet, &self.rig, &self.default, run.input, shuffled, camera);
        let t = run.target;
        let eval = nerf::eval::evaluate_with(&*render, &t.truth, Some(&t.canonical), &[0.0, 180.0])
            .with_widths(&*render, t.width.as_deref());
        create_dir(run.dir)?;
        let tiles: Vec<Image> = t.truth.iter().map(|(cam, _)| upscale(&render(cam), 4)).collect();
        Image::grid(&tiles, tiles.len()).save_png(&run.dir.join("views.png"))?;
        let result = RunResult { kind: m.name().into(), steps: 0, seconds: t0.elapsed().as_secs_f64(), eval };
        write(&run.dir.join("metrics.json"), serde_json::to_string_pretty(&result).expect("serialisable").as_bytes())?;
        Ok(result)
    }
}
