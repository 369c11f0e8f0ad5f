//! A shape's outline cut into pieces: the one flattening of [`Outline`]s, used by the
//! PNG renderer (each arc piece becomes a cubic Bézier) and the VTK export (each piece
//! ends at a polygon vertex). An arc of sweep θ is cut into `⌈θ / max_arc⌉` equal
//! pieces (at least one), whose end angles are computed from the arc's start, not
//! accumulated, so that a piece's end does not depend on rounding in the pieces
//! before it. Lines stay whole. Nothing here knows pixels or files.

use crate::math::{Real, Vec2};
use crate::shape::{Outline, Segment};

/// One piece of an outline's boundary, in the outline's order; it begins where the
/// previous piece ends (the first at [`Outline::start`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Piece {
    /// A straight line to `to`.
    Line {
        /// End point.
        to: Vec2,
    },
    /// A counter-clockwise arc about `centre`, from the unit direction `from` to the
    /// unit direction `to` (each `(cos θ, sin θ)` of its polar angle θ).
    Arc {
        /// Centre.
        centre: Vec2,
        /// Radius (length).
        radius: Real,
        /// Unit direction from the centre to the piece's start.
        from: Vec2,
        /// Unit direction from the centre to the piece's end.
        to: Vec2,
        /// The piece's sweep (rad): the arc's sweep over its number of pieces.
        sweep: Real,
    },
}

impl Piece {
    /// Where the piece ends.
    pub fn end(&self) -> Vec2 {
        match *self {
            Piece::Line { to } => to,
            Piece::Arc {
                centre, radius, to, ..
            } => centre + to * radius,
        }
    }
}

/// The unit direction `(cos θ, sin θ)` of the polar angle `θ` (rad).
pub fn direction(angle: Real) -> Vec2 {
    let (s, c) = angle.sin_cos();
    Vec2::new(c, s)
}

/// The outline's segments in order, each arc cut into equal pieces of at most
/// `max_arc` (rad, positive).
pub fn pieces(outline: &Outline, max_arc: Real) -> Pieces<'_> {
    Pieces {
        segments: outline.segments.iter(),
        max_arc,
        arc: None,
    }
}

/// The iterator of [`pieces`]: no allocation, as a renderer walks every particle of
/// every frame.
#[derive(Clone, Debug)]
pub struct Pieces<'a> {
    segments: std::slice::Iter<'a, Segment>,
    max_arc: Real,
    arc: Option<ArcCut>,
}

/// The arc being cut: `done` of its `count` pieces handed out, the next starting at
/// the direction `from`.
#[derive(Clone, Copy, Debug)]
struct ArcCut {
    centre: Vec2,
    radius: Real,
    start: Real,
    sweep: Real,
    count: usize,
    done: usize,
    from: Vec2,
}

impl Iterator for Pieces<'_> {
    type Item = Piece;

    fn next(&mut self) -> Option<Piece> {
        loop {
            if let Some(a) = self.arc.as_mut() {
                if a.done < a.count {
                    a.done += 1;
                    let n = a.count as Real;
                    let to = direction(a.start + a.sweep * a.done as Real / n);
                    let piece = Piece::Arc {
                        centre: a.centre,
                        radius: a.radius,
                        from: a.from,
                        to,
                        sweep: a.sweep / n,
                    };
                    a.from = to;
                    return Some(piece);
                }
                self.arc = None;
            }
            match *self.segments.next()? {
                Segment::Line { to } => return Some(Piece::Line { to }),
                Segment::Arc {
                    centre,
                    radius,
                    start,
                    sweep,
                } => {
                    self.arc = Some(ArcCut {
                        centre,
                        radius,
                        start,
                        sweep,
                        count: (sweep.abs() / self.max_arc).ceil().max(1.0) as usize,
                        done: 0,
                        from: direction(start),
                    })
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::{Family, Shape};

    #[test]
    fn arcs_are_cut_into_equal_pieces_that_join() {
        let o = Shape::new(Family::RoundedRectangle, 0.5, 1.0)
            .unwrap()
            .outline()
            .placed(Vec2::new(1.0, 2.0), 0.3);
        let p: Vec<Piece> = pieces(&o, std::f64::consts::FRAC_PI_2).collect();
        // Two half-circle caps of two pieces each, two lines.
        assert_eq!(p.len(), 6);
        let mut at = o.start;
        for q in &p {
            if let Piece::Arc {
                centre,
                radius,
                from,
                to,
                sweep,
            } = *q
            {
                assert!((centre + from * radius - at).norm() < 1e-12);
                let turn = from.x * to.y - from.y * to.x;
                assert!((turn - sweep.sin()).abs() < 1e-12 && sweep <= std::f64::consts::FRAC_PI_2);
            }
            at = q.end();
        }
        assert!(
            (at - o.start).norm() < 1e-12,
            "the pieces close the outline"
        );
    }
}
