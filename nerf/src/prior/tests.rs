//! The prior's unit tests on a tiny dataset (3 cars at 16×16): files round
//! trip, resuming continues bit for bit, and bad input names the problem.

use super::data::{PriorData, Subset};
use super::fitted::{load_renderer, PriorFit};
use super::train::{load_prior, PriorTrainer};
use super::{CondFieldConfig, Conditioning, EncoderConfig, EncoderNorm, PriorConfig, PriorTrainConfig};
use geometry::image::Image;
use geometry::rig::Rig;
use scene::dataset::cars::{generate, DatasetConfig};
use std::path::{Path, PathBuf};

fn tiny_dataset(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("svrf-prior-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = DatasetConfig {
        cars: 3,
        views: 2,
        held_out: 1,
        rig: Rig { render_size: 64, crop: 8, out_size: 16 },
        ..DatasetConfig::default()
    };
    generate(&dir, &cfg, |_, _| {}).unwrap();
    dir
}

fn tiny_config(c: Conditioning) -> PriorConfig {
    PriorConfig {
        conditioning: c,
        encoder: EncoderConfig { widths: vec![8, 8], norm: EncoderNorm::Instance, latent: 8 },
        field: CondFieldConfig { depth: 2, width: 16, l_xyz: 4 },
        samples: 8,
        background: [0.0; 3],
        zero_init_head: true,
        input: super::sketch::InputStyle::Photo,
    }
}

fn tiny_train() -> PriorTrainConfig {
    PriorTrainConfig { steps: 4, cars_per_step: 2, rays_per_car: 32, ..PriorTrainConfig::default() }
}

fn params_of(t: &PriorTrainer) -> Vec<Vec<f32>> {
    t.model.params.ids().map(|id| t.model.params.value(id).iter().copied().collect()).collect()
}

#[test]
fn resuming_continues_bit_for_bit_and_the_prior_file_round_trips() {
    let dir = tiny_dataset("resume");
    let data = PriorData::train_cars(&dir, Subset::default()).unwrap();
    assert_eq!(data.names(), ["car0000-sedan", "car0001-hatchback"].map(String::from).to_vec());
    for c in [Conditioning::Global, Conditioning::Pixel] {
        let mut straight = PriorTrainer::new(tiny_config(c), tiny_train(), &data).unwrap();
        let mut interrupted = PriorTrainer::new(tiny_config(c), tiny_train(), &data).unwrap();
        let losses: Vec<f32> = (0..4).map(|_| straight.step(&data).unwrap().loss).collect();
        assert!(losses.iter().all(|l| l.is_finite() && *l > 0.0), "{losses:?}");
        interrupted.step(&data).unwrap();
        interrupted.step(&data).unwrap();
        let run = dir.join(format!("run-{}", c.name()));
        std::fs::create_dir_all(&run).unwrap();
        interrupted.save_checkpoint(&run).unwrap();
        drop(interrupted);
        let mut resumed = PriorTrainer::resume(&run).unwrap();
        let tail: Vec<f32> = (0..2).map(|_| resumed.step(&data).unwrap().loss).collect();
        assert_eq!(tail, losses[2..], "{c:?}: the resumed losses differ");
        assert_eq!(params_of(&resumed), params_of(&straight), "{c:?}: the resumed weights differ");
        // The weights-only file renders exactly what the trainer renders.
        let file = run.join("prior.safetensors");
        straight.save_prior(&file).unwrap();
        let (loaded, meta) = load_prior(&file).unwrap();
        assert_eq!(meta.cars, data.names());
        let input = data.cars[0].inputs[0].clone();
        let cam = Rig { render_size: 64, crop: 8, out_size: 16 }.camera(90.0);
        assert_eq!(loaded.render(&input, &cam).image.data, straight.model.render(&input, &cam).image.data);
    }
}

#[test]
fn a_prior_fit_is_a_checkpoint_that_render_and_eval_open() {
    let dir = tiny_dataset("fit");
    let data = PriorData::train_cars(&dir, Subset::default()).unwrap();
    let mut t = PriorTrainer::new(tiny_config(Conditioning::Pixel), tiny_train(), &data).unwrap();
    t.step(&data).unwrap();
    let file = dir.join("p.safetensors");
    t.save_prior(&file).unwrap();
    let (model, meta) = load_prior(&file).unwrap();
    let rig = Rig::with_out_size(16);
    let image = data.cars[1].inputs[0].image.clone();
    // An image of the wrong size is refused with both sizes named.
    let (m2, meta2) = load_prior(&file).unwrap();
    let e = PriorFit::new(m2, meta2, Image::new(32, 32), 0.0, &rig).err().unwrap().to_string();
    assert!(e.contains("32×32") && e.contains("16×16"), "{e}");
    let fit = PriorFit::new(model, meta, image, 30.0, &rig).unwrap();
    let out = dir.join("fit");
    std::fs::create_dir_all(&out).unwrap();
    fit.save(&out).unwrap();
    let back = load_renderer(&out).unwrap();
    let cam = rig.camera(200.0);
    assert_eq!(back.render(&cam).image.data, crate::render::Render::render(&fit, &cam).image.data);
}

fn error_of(path: &Path) -> String {
    load_prior(path).err().map(|e| e.to_string()).unwrap_or_default()
}

#[test]
fn bad_prior_files_and_datasets_are_named_errors() {
    let dir = tiny_dataset("bad");
    let missing = dir.join("nope.safetensors");
    assert!(error_of(&missing).contains("nope.safetensors: no such prior file"), "{}", error_of(&missing));
    let corrupt = dir.join("corrupt.safetensors");
    std::fs::write(&corrupt, b"\x10\0\0\0\0\0\0\0{not json").unwrap();
    assert!(error_of(&corrupt).contains("corrupt.safetensors: not a readable prior"), "{}", error_of(&corrupt));
    // A fit checkpoint is safetensors, but not a prior.
    let fit = crate::train::Trainer::new(crate::config::FitConfig::default());
    fit.save(&dir).unwrap();
    let ckpt = dir.join(crate::checkpoint::FILE);
    assert!(error_of(&ckpt).contains("not an svrf prior"), "{}", error_of(&ckpt));
    // A prior of another configuration: its tensors do not fit.
    let data = PriorData::train_cars(&dir, Subset::default()).unwrap();
    let t = PriorTrainer::new(tiny_config(Conditioning::Global), tiny_train(), &data).unwrap();
    let mut tampered = t.meta.clone();
    tampered.config.field.width = 32;
    let file = dir.join("other.safetensors");
    t.save_prior(&file).unwrap();
    let mut tf = autodiff::io::TensorFile::<f32>::load(&file).unwrap();
    tf.metadata.insert("prior".into(), serde_json::to_string(&tampered).unwrap());
    tf.save(&file).unwrap();
    assert!(error_of(&file).contains("shape"), "{}", error_of(&file));
    // A dataset whose cars are all held out.
    let split = dir.join("split.json");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&split).unwrap()).unwrap();
    v["train"] = serde_json::json!([]);
    std::fs::write(&split, serde_json::to_string(&v).unwrap()).unwrap();
    let e = PriorData::train_cars(&dir, Subset::default()).err().unwrap().to_string();
    assert!(e.contains("split.json: the dataset has no train cars"), "{e}");
}
