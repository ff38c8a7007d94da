//! `svrf fit`'s modes beyond a plain pixel fit (`nerf::fit`): with the
//! adversarial loss ([`adversarial`], Fig. 2), with a learned prior
//! ([`prior`]) and from a drawing ([`drawing`]).

pub mod adversarial;
pub mod drawing;
pub mod prior;
