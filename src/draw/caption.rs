//! The words shown with a picture of a packing: [`Caption`], its items, and
//! [`state_caption`], the one caption of a simulation state that every picture of one
//! carries (the explorer's `p` key, `grains snapshot`, `grains replay`'s frames and
//! GIF). It takes plain values ([`StateFacts`], the gauges, a note), so `draw` needs no
//! simulation type; it decides which fields a caption shows, `render` how they look.

use crate::math::Real;
use crate::measure::Gauges;
use crate::shape::{ETA0, Family};

/// The numbers and words shown with a picture; each field is optional and only the
/// present ones are written, in this order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Caption {
    /// Particle family.
    pub family: Option<Family>,
    /// Shape parameter η.
    pub eta: Option<Real>,
    /// Number of particles.
    pub particles: Option<usize>,
    /// Method, e.g. "CD" or "MD".
    pub method: Option<String>,
    /// Phase, e.g. "compaction" or "shear".
    pub phase: Option<String>,
    /// Vertical strain ε (dimensionless).
    pub strain: Option<Real>,
    /// Shear strength sin φ.
    pub sin_phi: Option<Real>,
    /// Packing fraction ρ.
    pub rho: Option<Real>,
    /// Coordination number Z.
    pub z: Option<Real>,
    /// Free text at the end (e.g. "reference deposit, seed 1").
    pub note: Option<String>,
}

impl Caption {
    /// The caption of a packing's particles: family, η (not for disks, where it is
    /// always 0) and N, every other field empty.
    pub fn packing(family: Family, eta: Real, particles: usize) -> Caption {
        Caption {
            family: Some(family),
            // A disk's η is 0 by definition; a polygon has none.
            eta: (family != Family::Disk && family.has_eta()).then_some(eta),
            particles: Some(particles),
            ..Caption::default()
        }
    }

    /// The caption's pieces as text, e.g. `["A trimer", "η = 0.300", "N = 400"]`; a
    /// renderer joins them with separators and may wrap between them.
    pub fn items(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(f) = self.family {
            v.push(match f {
                Family::Disk => "disks".to_string(),
                Family::Polygon => "polygons".to_string(),
                _ => format!("{} {}", f.letter(), f.name()),
            });
        }
        if let Some(eta) = self.eta {
            if (eta - ETA0).abs() < 1e-12 {
                v.push("η = η₀ ≈ 0.134".to_string());
            } else {
                v.push(format!("η = {eta:.3}"));
            }
        }
        if let Some(n) = self.particles {
            v.push(format!("N = {n}"));
        }
        if let Some(m) = &self.method {
            v.push(m.clone());
        }
        if let Some(p) = &self.phase {
            v.push(p.clone());
        }
        if let Some(e) = self.strain {
            v.push(format!("ε = {e:.3}"));
        }
        if let Some(s) = self.sin_phi {
            // NaN: no force-bearing contact, so no stress and no sin φ.
            v.push(if s.is_nan() {
                "sin φ = —".to_string()
            } else {
                format!("sin φ = {s:.3}")
            });
        }
        if let Some(r) = self.rho {
            v.push(format!("ρ = {r:.3}"));
        }
        if let Some(z) = self.z {
            v.push(format!("Z = {z:.2}"));
        }
        if let Some(n) = &self.note {
            v.push(n.clone());
        }
        v
    }
}

/// What a caption says of a simulation state besides its gauges, as plain values (the
/// explorer and the commands fill it from their snapshot).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateFacts<'a> {
    /// Particle family.
    pub family: Family,
    /// Shape parameter η.
    pub eta: Real,
    /// Number of particles.
    pub particles: usize,
    /// Method name, e.g. "cd" (the caption writes it in capitals).
    pub method: &'a str,
    /// Phase name, e.g. "compaction" or "shear".
    pub phase: &'a str,
    /// Vertical strain εyy since the shear began, given in shear only (a caption shows
    /// strain only there: in compaction it is not the quantity studied).
    pub shear_strain: Option<Real>,
}

/// The caption of a simulation state, shared by every picture of one: family, η (not
/// for disks), N, method, phase, strain (in shear), sin φ, ρ, Z and a note.
pub fn state_caption(s: &StateFacts, g: &Gauges, note: String) -> Caption {
    Caption {
        method: Some(s.method.to_uppercase()),
        phase: Some(s.phase.to_string()),
        strain: s.shear_strain,
        sin_phi: Some(if g.z > 0.0 { g.sin_phi } else { Real::NAN }),
        rho: Some(g.packing_fraction),
        z: Some(g.z),
        note: Some(note),
        ..Caption::packing(s.family, s.eta, s.particles)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_undefined_sin_phi_reads_as_a_dash() {
        let c = Caption {
            sin_phi: Some(Real::NAN),
            ..Caption::default()
        };
        assert_eq!(c.items(), vec!["sin φ = —"]);
    }

    #[test]
    fn caption_writes_only_present_fields_with_greek() {
        let c = Caption {
            family: Some(Family::Trimer),
            eta: Some(0.3),
            sin_phi: Some(0.4123),
            rho: Some(0.8),
            ..Caption::default()
        };
        assert_eq!(
            c.items(),
            vec!["A trimer", "η = 0.300", "sin φ = 0.412", "ρ = 0.800"]
        );
        assert!(Caption::default().items().is_empty());
    }
}
