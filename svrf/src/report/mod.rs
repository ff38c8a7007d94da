//! Reports for people: the one-page HTML report ([`html`]), the plots
//! ([`plot`]) and the gradient-check suite's report ([`gradcheck`]). The plotting dependencies live here and nowhere else; each
//! experiment's own markdown report is beside it (`crate::experiment`).

pub mod gradcheck;
pub mod html;
pub mod plot;
