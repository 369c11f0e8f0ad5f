//! Contact laws, split into normal and tangential parts.
//!
//! * `md`: molecular dynamics' linear spring–dashpot normal law and incremental
//!   tangential spring capped by Coulomb's law.
//!
//! A law maps the local kinematics of one contact point (overlap, relative velocity,
//! stored history) to a local force or impulse; it knows nothing about bodies, walls or
//! the integration scheme, which belong to `solver`.

pub mod md;
