//! Layers, initialisers and the parameter store.
//!
//! A layer holds only [`ParamId`]s; the values live in a [`ParamStore`], so
//! one store holds a whole model and saves it to one safetensors file.

pub mod conv;
pub mod init;
pub mod linear;
pub mod norm;

pub use crate::params::{ParamId, ParamStore};
pub use conv::Conv2d;
pub use init::Init;
pub use linear::{Linear, Mlp, MlpBuilder};
pub use norm::{BatchNorm2d, InstanceNorm2d, LeakyRelu};
