//! Contact laws, split into their normal and tangential parts.
//!
//! * [`cd`]: contact dynamics' local problem at one contact point — unilateral contact
//!   (Signorini, in velocities with gap anticipation) and exact Coulomb friction, solved
//!   exactly for a general 2×2 local Delassus matrix.
//! * [`md`]: molecular dynamics' linear spring–dashpot normal law and incremental
//!   tangential spring capped by Coulomb's law.
//!
//! A law works on one contact point in its local frame `(n, t = perp(n))`; it maps the
//! local kinematics (gap, relative velocity, stored history) to a local force or
//! impulse, and knows nothing of bodies, walls or the order in which a solver visits
//! the points, which belong to `solver`.

pub mod cd;
pub mod md;
