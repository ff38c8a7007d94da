//! The CS236 variant on a tiny dataset (3 cars at 16×16): it resumes bit
//! for bit (prior, D and both streams), and its adversarial term reaches the
//! prior's weights.

use crate::prior::across_cars::{AcrossCars, AcrossCarsRun};
use geometry::rig::Rig;
use nerf::prior::data::{PriorData, Subset};
use nerf::prior::train::PriorTrainer;
use nerf::prior::{
    AdversarialPrior, CondFieldConfig, Conditioning, EncoderConfig, EncoderNorm, PriorConfig, PriorTrainConfig,
};
use nerf::run::Steps;
use scene::dataset::cars::{generate, DatasetConfig};
use std::path::PathBuf;

fn tiny_dataset(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("svrf-cs236-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let rig = Rig { render_size: 64, crop: 8, out_size: 16 };
    generate(&dir, &DatasetConfig { cars: 3, views: 2, held_out: 1, rig, ..DatasetConfig::default() }, |_, _| {})
        .unwrap();
    dir
}

/// A prior small enough for a test to train in seconds (global conditioning).
pub(crate) fn tiny_config() -> PriorConfig {
    PriorConfig {
        conditioning: Conditioning::Global,
        encoder: EncoderConfig { widths: vec![8, 8], norm: EncoderNorm::None, latent: 8 },
        field: CondFieldConfig { depth: 2, width: 16, l_xyz: 4 },
        samples: 8,
        background: [0.0; 3],
        zero_init_head: true,
        input: nerf::prior::sketch::InputStyle::Photo,
    }
}

fn trainer(data: &PriorData, adv_weight: f64) -> (PriorTrainer, AcrossCars) {
    let config = tiny_config();
    let adversarial = AdversarialPrior { adv_weight, fake_samples: 4, ..AdversarialPrior::default() };
    let train = PriorTrainConfig {
        steps: 6,
        cars_per_step: 2,
        rays_per_car: 32,
        warmup_steps: 0,
        adversarial: Some(adversarial.clone()),
        ..PriorTrainConfig::default()
    };
    let t = PriorTrainer::new(config, train, data).unwrap();
    let d = AcrossCars::new(adversarial, data, 0).unwrap();
    (t, d)
}

fn params_of(t: &PriorTrainer) -> Vec<f32> {
    t.model.params.ids().flat_map(|id| t.model.params.value(id).iter().copied().collect::<Vec<_>>()).collect()
}

#[test]
fn the_cs236_variant_resumes_bit_for_bit() {
    autodiff::set_threads_to_cores();
    let dir = tiny_dataset("resume");
    let data = PriorData::train_cars(&dir, Subset::default()).unwrap();
    let pixel = data.canonical_only();
    let (mut t1, mut d1) = trainer(&data, 0.05);
    let mut straight = AcrossCarsRun { trainer: &mut t1, cs236: &mut d1, pixel: &pixel };
    let losses: Vec<String> = (0..6)
        .map(|_| {
            let s = straight.step().unwrap();
            straight.csv_cells(&s)
        })
        .collect();
    let (mut t2, mut d2) = trainer(&data, 0.05);
    let mut first = AcrossCarsRun { trainer: &mut t2, cs236: &mut d2, pixel: &pixel };
    for _ in 0..3 {
        first.step().unwrap();
    }
    let run = dir.join("run");
    std::fs::create_dir_all(&run).unwrap();
    first.save(&run).unwrap();
    let (t3, file) = PriorTrainer::resume_with(&run).unwrap();
    let (mut t3, mut d3) = crate::prior::across_cars::across_cars_trainers(
        t3,
        &data,
        Some((&file, run.join("checkpoint.safetensors").as_path())),
    )
    .unwrap();
    let mut resumed = AcrossCarsRun { trainer: &mut t3, cs236: &mut d3, pixel: &pixel };
    let after: Vec<String> = (0..3)
        .map(|_| {
            let s = resumed.step().unwrap();
            resumed.csv_cells(&s)
        })
        .collect();
    assert_eq!(after, losses[3..], "the logged losses (pixel, D, R1, G, D(real), D(fake)) after resuming");
    assert_eq!(params_of(&t1), params_of(&t3), "the prior's weights after resuming");
    std::fs::remove_dir_all(&dir).ok();
}

/// With λ > 0 the weights leave the λ = 0 twin's path (same batches, same
/// first pixel loss), and without other views the variant refuses to start.
#[test]
fn the_adversarial_term_reaches_the_prior_and_needs_other_views() {
    autodiff::set_threads_to_cores();
    let dir = tiny_dataset("term");
    let data = PriorData::train_cars(&dir, Subset::default()).unwrap();
    let pixel = data.canonical_only();
    let (mut ta, mut da) = trainer(&data, 0.5);
    let (mut tb, mut db) = trainer(&data, 0.0);
    let mut with = AcrossCarsRun { trainer: &mut ta, cs236: &mut da, pixel: &pixel };
    let la: Vec<f32> = (0..3).map(|_| with.step().unwrap().0.loss).collect();
    let mut without = AcrossCarsRun { trainer: &mut tb, cs236: &mut db, pixel: &pixel };
    let lb: Vec<f32> = (0..3).map(|_| without.step().unwrap().0.loss).collect();
    assert_eq!(la[0], lb[0], "the first pixel loss comes before any update");
    let gap = params_of(&ta).iter().zip(params_of(&tb)).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    assert!(gap > 1e-6, "λ changed no weight (max gap {gap})");
    let err = AcrossCars::new(AdversarialPrior::default(), &pixel, 0).err().unwrap().to_string();
    assert!(err.contains("views other than the canonical one"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
