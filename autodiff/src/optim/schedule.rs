//! Learning-rate schedules.

/// A learning rate as a function of the step (0-based).
#[derive(Clone, Debug, PartialEq)]
pub enum LrSchedule {
    /// Always `lr`.
    Constant { lr: f64 },
    /// `lr·γ^(step/decay_steps)`.
    Exponential { lr: f64, gamma: f64, decay_steps: u64 },
    /// JaxNeRF's `learning_rate_decay` (jaxnerf/nerf/utils.py): log-linear
    /// from `lr_init` to `lr_final` over `max_steps`,
    /// `exp((1−t)·ln lr_init + t·ln lr_final)` with t = clip(step/max_steps, 0, 1),
    /// times an optional warm-up `mult + (1−mult)·sin(½π·clip(step/delay_steps, 0, 1))`.
    LogLinear { lr_init: f64, lr_final: f64, max_steps: u64, delay_steps: u64, delay_mult: f64 },
}

impl LrSchedule {
    /// JaxNeRF's defaults for a run of `max_steps`: 5e-4 → 5e-6, no warm-up.
    pub fn jaxnerf(max_steps: u64) -> Self {
        LrSchedule::LogLinear { lr_init: 5e-4, lr_final: 5e-6, max_steps, delay_steps: 0, delay_mult: 1.0 }
    }

    /// The learning rate at `step`.
    pub fn at(&self, step: u64) -> f64 {
        match *self {
            LrSchedule::Constant { lr } => lr,
            LrSchedule::Exponential { lr, gamma, decay_steps } => {
                lr * gamma.powf(step as f64 / decay_steps.max(1) as f64)
            }
            LrSchedule::LogLinear { lr_init, lr_final, max_steps, delay_steps, delay_mult } => {
                let delay = if delay_steps > 0 {
                    let s = (step as f64 / delay_steps as f64).clamp(0.0, 1.0);
                    delay_mult + (1.0 - delay_mult) * (0.5 * std::f64::consts::PI * s).sin()
                } else {
                    1.0
                };
                let t = (step as f64 / max_steps.max(1) as f64).clamp(0.0, 1.0);
                delay * (lr_init.ln() * (1.0 - t) + lr_final.ln() * t).exp()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_linear_endpoints_midpoint_and_warmup() {
        let s = LrSchedule::jaxnerf(1000);
        approx::assert_relative_eq!(s.at(0), 5e-4, max_relative = 1e-12);
        approx::assert_relative_eq!(s.at(1000), 5e-6, max_relative = 1e-12);
        approx::assert_relative_eq!(s.at(5000), 5e-6, max_relative = 1e-12);
        approx::assert_relative_eq!(s.at(500), (5e-4f64 * 5e-6).sqrt(), max_relative = 1e-12); // geometric mean
        let w =
            LrSchedule::LogLinear { lr_init: 1e-3, lr_final: 1e-3, max_steps: 100, delay_steps: 10, delay_mult: 0.01 };
        approx::assert_relative_eq!(w.at(0), 1e-5, max_relative = 1e-12);
        approx::assert_relative_eq!(w.at(10), 1e-3, max_relative = 1e-12);
        assert!(w.at(5) > w.at(2));
        let e = LrSchedule::Exponential { lr: 1.0, gamma: 0.1, decay_steps: 10 };
        approx::assert_relative_eq!(e.at(20), 0.01, max_relative = 1e-12);
        assert_eq!(LrSchedule::Constant { lr: 0.3 }.at(99), 0.3);
    }
}
