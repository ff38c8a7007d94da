//! Optimizers and learning-rate schedules. Both optimizers keep their state
//! per parameter, allocated once at the first step and updated in place.

pub mod adam;
pub mod schedule;
pub mod sgd;

pub use adam::Adam;
pub use schedule::LrSchedule;
pub use sgd::Sgd;
