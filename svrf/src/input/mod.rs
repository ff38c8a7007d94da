//! A user's inputs made into training views: a photo on any background
//! ([`photo`]), with the object found by its alpha, a mask, a box or
//! GrabCut ([`segment`]). Drawings are read by `nerf::prior::drawing`, below the
//! sketch prior that needs them.

pub mod photo;
pub mod segment;
