//! Contact laws, split into their normal and tangential parts.
//!
//! * [`cd`]: contact dynamics' local problem at one contact point — unilateral contact
//!   (Signorini, in velocities with gap anticipation) and exact Coulomb friction, solved
//!   exactly for a general 2×2 local Delassus matrix.
//!
//! A law works on one contact point in its local frame `(n, t = perp(n))`; it knows
//! nothing of bodies, walls or the order in which a solver visits the points.

pub mod cd;
