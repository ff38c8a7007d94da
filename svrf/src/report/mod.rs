//! Reports for people: the paper experiment's report and figures
//! ([`paper`], Figs. 8–11), the one-page HTML report ([`html`]) and the
//! plots ([`plot`]). The plotting dependencies live here and nowhere else.

pub mod html;
pub mod paper;
pub mod plot;
