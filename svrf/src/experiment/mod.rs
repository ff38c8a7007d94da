//! Experiments built on the trainers: the paper's experiment on K held-out
//! cars ([`paper`]), every method on held-out cars ([`compare`]), the main
//! job ([`demo`]) and the measured accuracy/time sweep ([`sweep`]); with the
//! settings and the errors they share. Their reports are `crate::report`'s.

pub mod compare;
pub mod demo;
pub mod heldout;
pub mod paper;
pub mod paper_report;
pub mod sweep;

use gan::config::{AdvConfig, AdvInit};
use nerf::config::Preset;
use std::path::PathBuf;

/// Every setting of the experiment, with its defaults.
#[derive(Clone, Debug)]
pub struct PaperConfig {
    /// Held-out cars to fit (the paper: 1); metrics are averaged over them.
    pub cars: usize,
    /// Held-out cars passed over before the `cars` that are fitted (car k
    /// still uses seed + k): one car of a larger experiment at a time.
    pub skip_cars: usize,
    /// A dataset from `svrf dataset` (None: generate one into OUT/cars).
    pub dataset: Option<PathBuf>,
    /// Cars to generate when no dataset is given (train + held out; the paper: 317).
    pub dataset_cars: usize,
    pub preset: Preset,
    /// Steps of run (a), pixel loss only.
    pub pixel_steps: u64,
    /// Steps of run (b), pixel + adversarial loss.
    pub adv_steps: u64,
    pub adv_init: AdvInit,
    pub adv: AdvConfig,
    pub checkpoint_every: u64,
    /// Random seed (car k uses seed + k).
    pub seed: u64,
    pub out: PathBuf,
}

impl Default for PaperConfig {
    fn default() -> Self {
        PaperConfig {
            cars: 3,
            skip_cars: 0,
            dataset: None,
            dataset_cars: 60,
            preset: Preset::Fast,
            pixel_steps: 2000,
            adv_steps: 400,
            adv_init: AdvInit::Scratch,
            adv: AdvConfig::default(),
            checkpoint_every: 100,
            seed: 0,
            out: PathBuf::from("out/experiment"),
        }
    }
}
