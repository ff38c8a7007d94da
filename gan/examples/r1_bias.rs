//! The finite-difference R1 estimate against the exact R1, on the training
//! setup: the paper-layout D (batch norm in training mode) after 30
//! iterations of `svrf`'s default adversarial training, a batch of 16 real
//! pairs, γ = 1. The estimate E[(D(x+σn) − D(x))²]/σ² is drawn 64 times at
//! each σ; its mean shows the bias, its spread the noise of the one draw a
//! step uses. Also the D step's cost with each.
//!
//! `cargo run --release -p gan --features examples --example r1_bias -- DATASET OUT.json`

use autodiff::Tape;
use gan::config::{AdvConfig, R1};
use gan::loss::{r1_exact, r1_penalty};
use gan::pairing::stack;
use gan::pairing::to_nchw;
use gan::reals::real_views;
use gan::train::AdversarialTrainer;
use nerf::config::{FitConfig, Preset};
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use scene::dataset::cars::{canonical_view, Split};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let data = std::path::PathBuf::from(args.get(1).ok_or("usage: r1_bias DATASET OUT.json")?);
    let out = args.get(2).ok_or("usage: r1_bias DATASET OUT.json")?;
    let split = Split::load(&data)?;
    let reals = real_views(&data)?;
    let canonical = canonical_view(&data, &split.held_out[0])?;
    let mut timings = serde_json::Map::new();
    let mut trainer = None;
    for est in [R1::FiniteDifference, R1::Exact] {
        let adv = AdvConfig { r1: est, rig: split.rig.clone(), ..AdvConfig::default() };
        let mut tr = AdversarialTrainer::new(FitConfig::preset(Preset::Fast), adv)?;
        let mut times = Vec::new();
        for _ in 0..30 {
            let t = Instant::now();
            tr.step(&canonical, &reals)?;
            times.push(t.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        timings.insert(format!("{est:?}"), serde_json::json!({"median_iteration_s": times[times.len() / 2]}));
        println!("{est:?}: median iteration {:.3} s (D step + G step, batch 16)", times[times.len() / 2]);
        trainer = Some(tr);
    }
    let mut tr = trainer.expect("ran");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let picks: Vec<usize> = (0..16).map(|_| rng.gen_range(0..reals.len())).collect();
    let x = stack(&picks.iter().map(|&k| to_nchw(&reals[k].image)).collect::<Vec<_>>());
    let c = stack(&picks.iter().map(|&k| to_nchw(&reals[k].canonical)).collect::<Vec<_>>());
    let mut t = Tape::new();
    let (xv, cv) = (t.leaf(x.clone()), t.constant(c.clone()));
    let z = tr.disc.forward(&mut t, &mut tr.d_params, xv, cv, true)?;
    let r1 = r1_exact(&mut t, z, xv, 1.0)?;
    let exact = t.value(r1)[[]] as f64;
    println!("exact R1 (γ = 1): {exact:.6}");
    let mut rows = Vec::new();
    for sigma in [1e-3, 1e-2, 3e-2] {
        let draws: Vec<f64> = (0..64)
            .map(|_| {
                let mut t = Tape::new();
                let noise = x.mapv(|_| {
                    let n: f32 = StandardNormal.sample(&mut rng);
                    sigma as f32 * n
                });
                let (xv, pv, cv) = (t.constant(x.clone()), t.constant(&x + &noise), t.constant(c.clone()));
                let zr = tr.disc.forward(&mut t, &mut tr.d_params, xv, cv, true).expect("shapes");
                let zp = tr.disc.forward(&mut t, &mut tr.d_params, pv, cv, true).expect("shapes");
                let r1 = r1_penalty(&mut t, zr, zp, sigma, 1.0);
                t.value(r1)[[]] as f64
            })
            .collect();
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        let sd = (draws.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (draws.len() - 1) as f64).sqrt();
        println!(
            "σ = {sigma:e}: FD estimate mean {mean:.6} (bias {:+.1} %), one draw's std {sd:.6} ({:.0} % of exact)",
            100.0 * (mean / exact - 1.0),
            100.0 * sd / exact
        );
        rows.push(
            serde_json::json!({"sigma": sigma, "fd_mean": mean, "fd_std_one_draw": sd, "bias_rel": mean / exact - 1.0}),
        );
    }
    let doc = serde_json::json!({
        "what": "finite-difference R1 estimate vs exact R1 (gamma 1) on the paper-layout D after 30 default adversarial iterations (fast preset, batch 16, batch norm in training mode); 64 draws per sigma; iteration times while another run shared the 2 cores",
        "command": format!("cargo run --release -p gan --features examples --example r1_bias -- {} {out}", data.display()),
        "dataset": data, "seed": "FitConfig fast default (0); draws seed 5", "exact": exact, "estimates": rows, "timings": timings,
        "commit": std::env::var("SVRF_COMMIT").unwrap_or_default(), "date": std::env::var("SVRF_DATE").unwrap_or_default(),
    });
    autodiff::io::atomic_write(std::path::Path::new(out), serde_json::to_string_pretty(&doc)?.as_bytes())?;
    Ok(())
}
