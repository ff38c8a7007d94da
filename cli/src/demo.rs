//! `svrf demo`: the main job on built-in defaults. Generates a small car
//! dataset, holds one car out, fits it from its single canonical view with
//! the pixel loss alone, then continues that fit with the adversarial loss
//! added (so the two differ only by the adversarial steps), and writes
//! Fig. 8 grids, GIF turntables, loss CSVs, per-angle metrics and a short
//! markdown report.

use anyhow::{Context, Result};
use nerf::dataset::cars::{generate, DatasetConfig, Split};
use nerf::dataset::nerf_synthetic;
use nerf::fit::{FitConfig, TrainView, Trainer};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// Output folder.
    #[arg(long, default_value = "out/demo")]
    out: PathBuf,
    /// Procedural cars in the dataset (the last one is held out).
    #[arg(long, default_value_t = 40)]
    cars: usize,
    /// Pixel-loss steps.
    #[arg(long, default_value_t = 1000)]
    steps: u64,
    /// Adversarial steps (pixel + adversarial loss).
    #[arg(long, default_value_t = 400)]
    adv_steps: u64,
    /// Weight λ of the adversarial generator loss, eq. (1).
    #[arg(long, default_value_t = 0.05)]
    adv_weight: f64,
    /// A tiny run for smoke tests (3 cars, 20 + 5 steps).
    #[arg(long)]
    quick: bool,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

const ANGLES: [f32; 6] = [0.0, 45.0, 90.0, 180.0, 225.0, 270.0];

pub fn run(a: &Args) -> Result<()> {
    let (cars, steps, adv_steps) = if a.quick { (3, 20, 5) } else { (a.cars.max(2), a.steps, a.adv_steps) };
    let t0 = Instant::now();
    let data = a.out.join("cars");
    eprintln!("1/4 rendering {cars} cars …");
    let cfg = DatasetConfig { cars, seed: a.seed, ..DatasetConfig::default() };
    let bar = crate::progress::bar(cars as u64, "cars");
    generate(&data, &cfg, |d, _| bar.set_position(d as u64)).with_context(|| format!("writing {}", data.display()))?;
    bar.finish_and_clear();
    let split = Split::load(&data)?;
    let held = split.held_out.first().context("the dataset has no held-out car")?.clone();
    let canonical = nerf_synthetic::read(&data.join(&held).join("canonical"), true)?.remove(0).image.expect("loaded");
    let truth = nerf_synthetic::read(&data.join(&held).join("eval"), true)?;
    let reals = crate::fit::real_views(&data)?;

    eprintln!("2/4 fitting {held} from its canonical view, pixel loss ({steps} steps) …");
    let pipe = nerf::dataset::cars::ImagePipeline::default();
    let mut fit = FitConfig::preset("fast")?;
    fit.seed = a.seed;
    fit.steps = steps;
    let views = vec![
        TrainView::new(&pipe.final_camera(0.0), &canonical, None),
        TrainView::new(&pipe.final_camera(180.0), &canonical.mirrored(), None),
    ];
    let mut tr = Trainer::new(fit.clone());
    let bar = crate::progress::bar(steps, "steps");
    let mut csv = String::from("step,pixel_loss\n");
    let tp = Instant::now();
    while tr.step < steps {
        let s = tr.step(&views)?;
        writeln!(csv, "{},{}", tr.step, s.loss)?;
        bar.set_position(tr.step);
        bar.set_message(format!("loss {:.5} PSNR {:.2} dB", s.loss, s.psnr));
    }
    bar.finish_and_clear();
    let pixel_secs = tp.elapsed().as_secs_f64();
    let pdir = a.out.join("pixel");
    tr.save(&pdir)?;
    autodiff::io::atomic_write(&pdir.join("losses.csv"), csv.as_bytes())?;
    crate::render::write_views(
        &tr.model,
        &ANGLES,
        &pdir.join("views.png"),
        true,
        Some(&pdir.join("turntable.gif")),
        4,
    )?;
    let (pm, pmd) = crate::eval::evaluate(&tr.model, &truth);
    autodiff::io::atomic_write(&pdir.join("metrics.md"), pmd.as_bytes())?;

    eprintln!("3/4 fitting with the adversarial loss ({adv_steps} steps) …");
    let mut adv_fit = fit;
    adv_fit.steps = steps + adv_steps;
    let adv_cfg = gan::train::AdvConfig { adv_weight: a.adv_weight, ..gan::train::AdvConfig::default() };
    let mut at = gan::train::AdversarialTrainer::new(adv_fit, adv_cfg)?;
    // Start from the pixel fit and continue its learning-rate schedule.
    for id in tr.model.params.ids() {
        let name = tr.model.params.name(id);
        let dst = at.model.params.id(name).context("the generators have one layout")?;
        *at.model.params.value_mut(dst) = tr.model.params.value(id).clone();
    }
    at.step = steps;
    let bar = crate::progress::bar(adv_steps, "steps");
    let mut csv = String::from("step,pixel_loss,generator_loss,discriminator_loss\n");
    let ta = Instant::now();
    while at.step < steps + adv_steps {
        let s = at.step(&canonical, &reals)?;
        let d = if s.discriminator.is_finite() { s.discriminator.to_string() } else { String::new() };
        writeln!(csv, "{},{},{},{d}", at.step, s.pixel, s.generator)?;
        bar.set_position(at.step - steps);
        bar.set_message(format!("pixel {:.5} G {:.3} D {:.3}", s.pixel, s.generator, s.discriminator));
    }
    bar.finish_and_clear();
    let adv_secs = ta.elapsed().as_secs_f64();
    let adir = a.out.join("adversarial");
    at.save_generator(&adir)?;
    autodiff::io::atomic_write(&adir.join("losses.csv"), csv.as_bytes())?;
    crate::render::write_views(
        &at.model,
        &ANGLES,
        &adir.join("views.png"),
        true,
        Some(&adir.join("turntable.gif")),
        4,
    )?;
    let (am, amd) = crate::eval::evaluate(&at.model, &truth);
    autodiff::io::atomic_write(&adir.join("metrics.md"), amd.as_bytes())?;

    eprintln!("4/4 writing the report …");
    let novel = |m: &serde_json::Value| {
        let v: Vec<f64> = m["views"]
            .as_array()
            .into_iter()
            .flatten()
            .filter(|r| r["angle_deg"].as_f64() != Some(0.0))
            .filter_map(|r| r["psnr"].as_f64())
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let canon_psnr = |m: &serde_json::Value| m["views"][0]["psnr"].as_f64().unwrap_or(f64::NAN);
    let (pn, an) = (novel(&pm), novel(&am));
    let mut report = String::new();
    writeln!(report, "# svrf demo\n")?;
    writeln!(report, "Held-out car `{held}`, fitted from its single canonical view (32×32), `fast` preset, symmetry assumption on; the discriminator saw {} real views of {} other cars.\n", reals.len(), split.train.len())?;
    writeln!(report, "| run | steps | time | canonical PSNR | mean novel-view PSNR |\n|---|---|---|---|---|")?;
    writeln!(report, "| pixel loss | {steps} | {pixel_secs:.0} s | {:.2} dB | {pn:.2} dB |", canon_psnr(&pm))?;
    writeln!(
        report,
        "| pixel fit + {adv_steps} steps with the adversarial loss | {} | +{adv_secs:.0} s | {:.2} dB | {an:.2} dB |\n",
        steps + adv_steps,
        canon_psnr(&am)
    )?;
    let verdict = if an > pn + 0.5 {
        format!("The adversarial loss improved the novel views by {:.2} dB on average.", an - pn)
    } else if an < pn - 0.5 {
        format!("The adversarial loss did **not** help here: novel views are {:.2} dB worse on average than with the pixel loss alone (the discriminator is not yet balanced against the pixel loss; see README).", pn - an)
    } else {
        "The adversarial loss made no measurable difference to the novel views (within 0.5 dB).".to_string()
    };
    writeln!(report, "{verdict}\n\n## Pixel loss\n\n![views](pixel/views.png)\n\n{pmd}\n## Pixel + adversarial loss\n\n![views](adversarial/views.png)\n\n{amd}")?;
    writeln!(report, "Rows of the grids: colour, depth, opacity at 0, 45, 90, 180, 225, 270°. Loss curves: `pixel/losses.csv`, `adversarial/losses.csv`. Total {:.0} s.", t0.elapsed().as_secs_f64())?;
    let rp = a.out.join("report.md");
    autodiff::io::atomic_write(&rp, report.as_bytes())?;
    println!("{verdict}");
    println!(
        "report: {}\ngrids: {} and {}\nturntables: {} and {}",
        rp.display(),
        pdir.join("views.png").display(),
        adir.join("views.png").display(),
        pdir.join("turntable.gif").display(),
        adir.join("turntable.gif").display()
    );
    Ok(())
}
