//! The one walk over a packing: [`Painter`] (world coordinates, y up), the
//! [`PackingView`] it walks, and [`paint_packing`], which the PNG renderer and the
//! terminal view both use, so the two can never disagree about what is drawn: walls
//! outside the frame, every particle with its true shape and fill colour, and the
//! force chains kept inside the frame.

use super::colour::{
    CHAIN_POINT, CHAIN_SIDE, EDGE, HIGHLIGHT, MUTED, MUTED_EDGE, RATTLER, Rgba, WALL,
    contact_colour, family_colour, viridis,
};
use super::overlay::{ForceSegment, Overlay};
use super::style::{
    CHAIN_WIDTH_AT_MEAN, CHAIN_WIDTH_MAX_FORCE, ColourMode, PRESSURE_SCALE_MAX, Style,
};
use crate::math::{Real, Vec2};
use crate::shape::{Outline, Segment, Shape};

/// Where a painter draws: world coordinates, y pointing up.
pub trait Painter {
    /// Fills a closed outline and strokes its edge (`edge_width` in world length; 0 = none).
    fn fill_outline(&mut self, outline: &Outline, fill: Rgba, edge: Rgba, edge_width: Real);
    /// A straight line of the given width (world length), round caps.
    fn line(&mut self, a: Vec2, b: Vec2, width: Real, colour: Rgba);
}

/// The particles of a packing and the frame around them, as a picture needs them.
#[derive(Clone, Copy, Debug)]
pub struct PackingView<'a> {
    /// Particle shapes.
    pub shapes: &'a [Shape],
    /// Particle centres.
    pub centres: &'a [Vec2],
    /// Particle orientations (rad).
    pub angles: &'a [Real],
    /// Lower-left corner of the walls' inner frame.
    pub frame_min: Vec2,
    /// Upper-right corner of the walls' inner frame.
    pub frame_max: Vec2,
}

impl PackingView<'_> {
    /// The region a camera should show: the frame with a margin of 4 % of its size
    /// (the walls are drawn in that margin, outside the frame).
    pub fn bounds(&self) -> (Vec2, Vec2) {
        let size = self.frame_max - self.frame_min;
        let m = 0.04 * size.x.max(size.y);
        (
            self.frame_min - Vec2::new(m, m),
            self.frame_max + Vec2::new(m, m),
        )
    }

    /// Wall thickness drawn outside the frame: 0.6 % of the frame's larger side.
    pub fn wall_thickness(&self) -> Real {
        let size = self.frame_max - self.frame_min;
        0.006 * size.x.max(size.y)
    }

    /// Mean circumradius ⟨R⟩ of the particles (length; 0 for an empty view).
    pub fn mean_radius(&self) -> Real {
        if self.shapes.is_empty() {
            return 0.0;
        }
        self.shapes.iter().map(|s| s.circumradius()).sum::<Real>() / self.shapes.len() as Real
    }
}

/// The mean of the positive values (0 if there is none).
fn positive_mean(values: impl Iterator<Item = Real>) -> Real {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in values {
        if v.is_finite() && v > 0.0 {
            sum += v;
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { sum / n as Real }
}

/// Mean pressure over all particles, negative or non-finite values counted as 0
/// (particles without contacts have zero pressure and belong in the mean).
pub(super) fn mean_pressure(p: &[Real]) -> Real {
    if p.is_empty() {
        return 0.0;
    }
    p.iter()
        .map(|&v| if v.is_finite() { v.max(0.0) } else { 0.0 })
        .sum::<Real>()
        / p.len() as Real
}

/// The fill colour of particle `i` under `mode` (the overlay must pass [`Overlay::check`]).
/// `mean_p` is the mean particle pressure the pressure map is normalised by (used in
/// [`ColourMode::Pressure`] only; [`paint_packing`] passes the overlay's mean, with
/// negative values counted as zero).
pub fn particle_colour(
    view: &PackingView,
    overlay: &Overlay,
    mode: ColourMode,
    i: usize,
    mean_p: Real,
) -> Rgba {
    match mode {
        ColourMode::Family => {
            let h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 59;
            family_colour(view.shapes[i].family()).shade(0.86 + 0.02 * h as Real)
        }
        ColourMode::Pressure => {
            let p = overlay.pressure.map_or(0.0, |p| p[i]);
            let t = if mean_p > 0.0 {
                p / mean_p / PRESSURE_SCALE_MAX
            } else {
                0.0
            };
            viridis(t)
        }
        ColourMode::Rattlers => {
            if overlay.rattlers.is_some_and(|r| r[i]) {
                RATTLER
            } else {
                MUTED
            }
        }
        ColourMode::Contacts => contact_colour(overlay.contacts.map_or(0, |c| c[i])),
        ColourMode::ForceChains => MUTED,
    }
}

/// Paints the walls (outside the frame, so the frame's interior is only particles and
/// background), every particle with its true shape and, in
/// [`ColourMode::ForceChains`], the force segments above the threshold, weakest first so
/// the strong chains lie on top, kept inside the frame ([`inside_frame`]).
///
/// The overlay must pass [`Overlay::check`] for `style.mode`; missing data are drawn as
/// zero rather than panicking.
pub fn paint_packing(p: &mut impl Painter, view: &PackingView, overlay: &Overlay, style: &Style) {
    let w = view.wall_thickness();
    let (a, b) = (view.frame_min, view.frame_max);
    let rect = |x0: Real, y0: Real, x1: Real, y1: Real| Outline {
        start: Vec2::new(x0, y0),
        segments: vec![
            Segment::Line {
                to: Vec2::new(x1, y0),
            },
            Segment::Line {
                to: Vec2::new(x1, y1),
            },
            Segment::Line {
                to: Vec2::new(x0, y1),
            },
            Segment::Line {
                to: Vec2::new(x0, y0),
            },
        ],
    };
    for wall in [
        rect(a.x - w, a.y - w, b.x + w, a.y),
        rect(a.x - w, b.y, b.x + w, b.y + w),
        rect(a.x - w, a.y, a.x, b.y),
        rect(b.x, a.y, b.x + w, b.y),
    ] {
        p.fill_outline(&wall, WALL, WALL, 0.0);
    }
    let mean_p = overlay.pressure.map_or(0.0, mean_pressure);
    let muted = matches!(style.mode, ColourMode::Rattlers | ColourMode::ForceChains);
    let edge = if muted { MUTED_EDGE } else { EDGE };
    for (i, shape) in view.shapes.iter().enumerate() {
        let outline = shape.outline().placed(view.centres[i], view.angles[i]);
        let fill = particle_colour(view, overlay, style.mode, i, mean_p);
        let edge_w = if style.edges {
            (0.04 * shape.inradius().max(shape.circumradius() * 0.3)).min(0.05)
        } else {
            0.0
        };
        p.fill_outline(&outline, fill, edge, edge_w);
    }
    if style.mode == ColourMode::ForceChains
        && let Some(forces) = overlay.forces
    {
        for (s, width) in chain_segments(view, forces, style.force_threshold) {
            let colour = if s.side_to_side {
                CHAIN_SIDE
            } else {
                CHAIN_POINT
            };
            if let Some((a, b, width)) = inside_frame(view, s.a, s.b, width) {
                p.line(a, b, width, colour);
            }
        }
    }
    if let Some(h) = overlay.highlight
        && h.particle < view.shapes.len()
    {
        let i = h.particle;
        let shape = &view.shapes[i];
        let outline = shape.outline().placed(view.centres[i], view.angles[i]);
        let fill = particle_colour(view, overlay, style.mode, i, mean_p);
        let r = view.mean_radius();
        p.fill_outline(&outline, fill, HIGHLIGHT, 0.25 * r);
        for s in h.contacts {
            if let Some((a, b, width)) = inside_frame(view, s.a, s.b, 0.18 * r) {
                p.line(a, b, width, HIGHLIGHT);
            }
        }
    }
}

/// A chain line `a`–`b` of `width` (round caps) shortened so that all its ink stays
/// inside the frame: the segment clipped to the frame shrunk by half the width, the
/// width first reduced, if need be, to twice the distance from `a` (a particle centre)
/// to the frame. Without this, a wall contact's line (centre to contact point) would
/// paint its cap over the wall, and a strong chain beside a wall would cross it.
/// `None` if `a` lies outside the frame.
pub fn inside_frame(
    view: &PackingView,
    a: Vec2,
    b: Vec2,
    width: Real,
) -> Option<(Vec2, Vec2, Real)> {
    let (lo, hi) = (view.frame_min, view.frame_max);
    let inset = (a.x - lo.x).min(hi.x - a.x).min(a.y - lo.y).min(hi.y - a.y);
    if inset.is_nan() || inset < 0.0 {
        return None;
    }
    let h = (0.5 * width).min(inset);
    let (lo, hi) = (lo + Vec2::new(h, h), hi - Vec2::new(h, h));
    // Liang–Barsky: keep the parameters t in [0, 1] of a + t (b − a) inside [lo, hi].
    let d = b - a;
    let (mut t0, mut t1): (Real, Real) = (0.0, 1.0);
    for (p, q) in [
        (-d.x, a.x - lo.x),
        (d.x, hi.x - a.x),
        (-d.y, a.y - lo.y),
        (d.y, hi.y - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then(|| (a + d * t0, a + d * t1, 2.0 * h))
}

/// The force segments [`paint_packing`] draws, with their widths (world length), in
/// drawing order (weakest first): those with `f_n > threshold ⟨f_n⟩`, where ⟨f_n⟩ is
/// the mean over all segments with a positive force, and width
/// `CHAIN_WIDTH_AT_MEAN ⟨R⟩ min(f_n / ⟨f_n⟩, CHAIN_WIDTH_MAX_FORCE)`.
pub fn chain_segments<'f>(
    view: &PackingView,
    forces: &'f [ForceSegment],
    threshold: Real,
) -> Vec<(&'f ForceSegment, Real)> {
    let mean_f = positive_mean(forces.iter().map(|s| s.normal_force));
    if mean_f <= 0.0 {
        return Vec::new();
    }
    let unit = CHAIN_WIDTH_AT_MEAN * view.mean_radius();
    let mut out: Vec<(&ForceSegment, Real)> = forces
        .iter()
        .filter(|s| s.normal_force.is_finite() && s.normal_force > threshold * mean_f)
        .map(|s| {
            let w = unit * (s.normal_force / mean_f).min(CHAIN_WIDTH_MAX_FORCE);
            (s, w)
        })
        .collect();
    // Stable sort by force (not width, which saturates): equal forces keep the
    // caller's order, so the picture is deterministic.
    out.sort_by(|x, y| x.0.normal_force.total_cmp(&y.0.normal_force));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::draw::style::DEFAULT_FORCE_THRESHOLD;
    use crate::draw::testing::one_disk;

    #[test]
    fn chains_keep_only_forces_above_threshold_weakest_first() {
        let (s, c, a) = one_disk();
        let view = PackingView {
            shapes: &s,
            centres: &c,
            angles: &a,
            frame_min: Vec2::zeros(),
            frame_max: Vec2::new(4.0, 4.0),
        };
        let seg = |f: Real| ForceSegment {
            a: Vec2::zeros(),
            b: Vec2::new(1.0, 0.0),
            normal_force: f,
            side_to_side: false,
        };
        // Mean of the positive forces is 1; 0.2 is below the default threshold 0.5.
        let forces = [seg(2.0), seg(0.2), seg(0.8), seg(0.0)];
        let drawn = chain_segments(&view, &forces, DEFAULT_FORCE_THRESHOLD);
        let f: Vec<Real> = drawn.iter().map(|(s, _)| s.normal_force).collect();
        assert_eq!(f, vec![0.8, 2.0]);
        assert!((drawn[1].1 - 2.0 * CHAIN_WIDTH_AT_MEAN).abs() < 1e-12);
        // Widths stop growing at CHAIN_WIDTH_MAX_FORCE ⟨f_n⟩; order stays by force.
        // Mean (30 + 20 + 30 × 1) / 32 = 2.5: the ones are below threshold, 20 and 30
        // are 8 and 12 times the mean.
        let mut forces = vec![seg(30.0), seg(20.0)];
        forces.extend(std::iter::repeat_n(seg(1.0), 30));
        let drawn = chain_segments(&view, &forces, DEFAULT_FORCE_THRESHOLD);
        let f: Vec<Real> = drawn.iter().map(|(s, _)| s.normal_force).collect();
        assert_eq!(f, vec![20.0, 30.0]);
        let cap = CHAIN_WIDTH_MAX_FORCE * CHAIN_WIDTH_AT_MEAN;
        assert!(drawn.iter().all(|(_, w)| (w - cap).abs() < 1e-12));
    }

    #[test]
    fn chain_lines_stay_inside_the_frame() {
        let (s, c, a) = one_disk();
        let view = PackingView {
            shapes: &s,
            centres: &c,
            angles: &a,
            frame_min: Vec2::zeros(),
            frame_max: Vec2::new(4.0, 4.0),
        };
        // A wall contact: centre (1, 2) to the contact point on the left wall; the
        // round cap of half-width 0.25 must end at x = 0, so the line ends at 0.25.
        let (p, q, w) = inside_frame(&view, Vec2::new(1.0, 2.0), Vec2::new(0.0, 2.0), 0.5).unwrap();
        assert_eq!((p, w), (Vec2::new(1.0, 2.0), 0.5));
        assert!((q - Vec2::new(0.25, 2.0)).norm() < 1e-12);
        // A line wider than twice the centre's distance to the wall is thinned.
        let (_, q, w) = inside_frame(&view, Vec2::new(0.2, 2.0), Vec2::new(0.0, 2.0), 1.0).unwrap();
        assert!((w - 0.4).abs() < 1e-12 && (q - Vec2::new(0.2, 2.0)).norm() < 1e-12);
        // A centre-to-centre line well inside is untouched.
        let (a0, b0) = (Vec2::new(1.0, 1.0), Vec2::new(3.0, 2.0));
        assert_eq!(inside_frame(&view, a0, b0, 0.2), Some((a0, b0, 0.2)));
        assert_eq!(inside_frame(&view, Vec2::new(-1.0, 1.0), b0, 0.2), None);
    }
}
