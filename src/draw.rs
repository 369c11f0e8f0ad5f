//! What a picture of a packing contains, independent of how it is rasterised.
//!
//! One [`Painter`] trait (world coordinates, y up) and one walk, [`paint_packing`], that
//! both the PNG renderer and the terminal view use, so the two can never disagree about
//! what is drawn. This module chooses colours, geometry and the words of captions and
//! legends ([`Caption::items`], [`legend`]); it does not know about pixels, fonts or
//! files (that is `render`), and it computes no physics: pressures, rattlers, contact
//! counts and forces are supplied by the caller in an [`Overlay`].
//!
//! Every palette is colour-blind-safe: categorical colours from Okabe & Ito (2008),
//! the pressure map is viridis (perceptually uniform, readable in grey and by all
//! common colour-vision deficiencies), and force-chain kinds differ in lightness as
//! well as hue.

use crate::math::{Real, Vec2};
use crate::shape::{ETA0, Family, Outline, Segment, Shape};

/// An sRGB colour with straight (not premultiplied) alpha.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rgba {
    /// Red.
    pub r: u8,
    /// Green.
    pub g: u8,
    /// Blue.
    pub b: u8,
    /// Alpha (255 = opaque).
    pub a: u8,
}

impl Rgba {
    /// An opaque colour.
    pub const fn rgb(r: u8, g: u8, b: u8) -> Rgba {
        Rgba { r, g, b, a: 255 }
    }

    /// The colour scaled towards black (`f < 1`) or white (`f > 1`).
    pub fn shade(self, f: Real) -> Rgba {
        let m = |c: u8| -> u8 {
            let c = c as Real;
            let v = if f <= 1.0 {
                c * f
            } else {
                c + (255.0 - c) * (f - 1.0)
            };
            v.round().clamp(0.0, 255.0) as u8
        };
        Rgba {
            r: m(self.r),
            g: m(self.g),
            b: m(self.b),
            a: self.a,
        }
    }

    /// Linear interpolation between two colours in sRGB components, `t` in [0, 1].
    pub fn mix(self, other: Rgba, t: Real) -> Rgba {
        let t = t.clamp(0.0, 1.0);
        let m = |a: u8, b: u8| (a as Real + (b as Real - a as Real) * t).round() as u8;
        Rgba {
            r: m(self.r, other.r),
            g: m(self.g, other.g),
            b: m(self.b, other.b),
            a: m(self.a, other.a),
        }
    }
}

/// Background of every picture.
pub const BACKGROUND: Rgba = Rgba::rgb(250, 250, 247);
/// Wall colour.
pub const WALL: Rgba = Rgba::rgb(60, 60, 66);
/// Particle edge colour.
pub const EDGE: Rgba = Rgba::rgb(40, 40, 48);
/// Text colour of captions and legends.
pub const TEXT: Rgba = Rgba::rgb(25, 25, 30);
/// Fill of particles that are context, not subject (rattler and force-chain modes).
pub const MUTED: Rgba = Rgba::rgb(214, 214, 210);
/// Edge of muted particles.
pub const MUTED_EDGE: Rgba = Rgba::rgb(165, 165, 160);
/// Fill of rattlers in [`ColourMode::Rattlers`] (Okabe–Ito vermillion).
pub const RATTLER: Rgba = Rgba::rgb(213, 94, 0);
/// Force-chain colour of a point contact (near black: the darkest, most visible line).
pub const CHAIN_POINT: Rgba = Rgba::rgb(25, 25, 30);
/// Force-chain colour of a side-to-side contact (Okabe–Ito vermillion: differs from
/// [`CHAIN_POINT`] in lightness too, so it stays distinct without colour vision).
pub const CHAIN_SIDE: Rgba = Rgba::rgb(213, 94, 0);

/// The base colour of a family (colour-blind-safe palette, Okabe–Ito).
pub fn family_colour(f: Family) -> Rgba {
    match f {
        Family::Disk => Rgba::rgb(86, 180, 233),
        Family::Trimer => Rgba::rgb(230, 159, 0),
        Family::RoundedRectangle => Rgba::rgb(0, 158, 115),
        Family::TruncatedTriangle => Rgba::rgb(204, 121, 167),
        Family::ElongatedHexagon => Rgba::rgb(213, 94, 0),
    }
}

/// Colours of [`ColourMode::Contacts`] for 0, 1, 2, 3, 4, 5 and 6 or more contacts:
/// grey for none (a loose particle), then Okabe–Ito yellow, orange, sky blue, bluish
/// green, blue and reddish purple.
pub const CONTACT_COLOURS: [Rgba; 7] = [
    Rgba::rgb(190, 190, 190),
    Rgba::rgb(240, 228, 66),
    Rgba::rgb(230, 159, 0),
    Rgba::rgb(86, 180, 233),
    Rgba::rgb(0, 158, 115),
    Rgba::rgb(0, 114, 178),
    Rgba::rgb(204, 121, 167),
];

/// The colour of a particle with `n` contacts in [`ColourMode::Contacts`].
pub fn contact_colour(n: u32) -> Rgba {
    CONTACT_COLOURS[(n as usize).min(CONTACT_COLOURS.len() - 1)]
}

/// Viridis (matplotlib's default map by van der Walt and Smith), sampled at 11 evenly
/// spaced stops; [`viridis`] interpolates linearly between them (the error against the
/// full 256-entry table is below 2 levels per channel).
const VIRIDIS: [Rgba; 11] = [
    Rgba::rgb(0x44, 0x01, 0x54),
    Rgba::rgb(0x48, 0x24, 0x75),
    Rgba::rgb(0x41, 0x44, 0x87),
    Rgba::rgb(0x35, 0x5f, 0x8d),
    Rgba::rgb(0x2a, 0x78, 0x8e),
    Rgba::rgb(0x21, 0x91, 0x8c),
    Rgba::rgb(0x22, 0xa8, 0x84),
    Rgba::rgb(0x44, 0xbf, 0x70),
    Rgba::rgb(0x7a, 0xd1, 0x51),
    Rgba::rgb(0xbd, 0xdf, 0x26),
    Rgba::rgb(0xfd, 0xe7, 0x25),
];

/// The viridis colour at `t` in [0, 1] (dark purple at 0, yellow at 1; clamped).
pub fn viridis(t: Real) -> Rgba {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (VIRIDIS.len() - 1) as Real;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    VIRIDIS[i].mix(VIRIDIS[i + 1], x - i as Real)
}

/// The top of the pressure colour scale, in units of the mean pressure: `p / ⟨p⟩` from 0
/// to this value spans the map, higher values saturate. Two: particle pressures in a
/// packing spread roughly exponentially about their mean, so about nine in ten
/// particles fall on the scale and the strongest ones stand out in yellow.
pub const PRESSURE_SCALE_MAX: Real = 2.0;

/// The default force-chain threshold: a segment is drawn when its normal force exceeds
/// this multiple of the mean normal force. One half: the "strong network" of
/// Radjai et al. (1998) is `f_n > ⟨f_n⟩`; showing from ½⟨f_n⟩ keeps the chains connected
/// while still hiding the weak network's clutter.
pub const DEFAULT_FORCE_THRESHOLD: Real = 0.5;

/// Width of a force-chain line carrying the mean normal force, as a fraction of the
/// mean circumradius ⟨R⟩. A quarter: a chain at 4⟨f_n⟩ is then one radius wide, as
/// wide as a line can get before it hides its particles.
pub const CHAIN_WIDTH_AT_MEAN: Real = 0.25;

/// Force (in units of ⟨f_n⟩) above which force-chain lines stop widening: four, so the
/// widest line is one mean radius wide ([`CHAIN_WIDTH_AT_MEAN`]). Without a cap, the one
/// or two chains at 8–10 ⟨f_n⟩ that polygons carry in shear were two diameters wide and
/// hid the particles and chains around them.
pub const CHAIN_WIDTH_MAX_FORCE: Real = 4.0;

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

/// A force drawn as a segment: centre to centre (the branch vector of a particle pair)
/// or centre to the contact point on a wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceSegment {
    /// One end (a particle centre).
    pub a: Vec2,
    /// The other end (the other centre, or the contact point on a wall).
    pub b: Vec2,
    /// Normal force of the pair, summed over its contact points (force; any unit, only
    /// ratios to the mean are drawn).
    pub normal_force: Real,
    /// True for a side-to-side contact (two contact points sharing one normal).
    pub side_to_side: bool,
}

/// Per-particle and per-contact data a caller may add to a picture. Indices follow
/// [`PackingView::shapes`]. Only the data the chosen [`ColourMode`] needs must be
/// present ([`Overlay::check`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct Overlay<'a> {
    /// Particle pressure `p = tr(σ_p)/2` or any non-negative scalar (its unit cancels:
    /// the map shows `p / ⟨p⟩`).
    pub pressure: Option<&'a [Real]>,
    /// True for a rattler (a floating particle carrying no force).
    pub rattlers: Option<&'a [bool]>,
    /// Number of contacts of each particle (the caller chooses: force-bearing contacts,
    /// geometric contacts, side-to-side counted twice or not; the legend says which if
    /// the caller names it in [`Overlay::contacts_label`]).
    pub contacts: Option<&'a [u32]>,
    /// What the contact counts are, for the legend's title after "number of" (e.g.
    /// "force-bearing contacts per particle"); default "contacts per particle".
    pub contacts_label: Option<&'a str>,
    /// Normal forces as segments.
    pub forces: Option<&'a [ForceSegment]>,
}

/// Why an overlay cannot serve a colour mode.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum OverlayError {
    /// The mode needs data the overlay does not have.
    #[error("colour mode '{mode}' needs {what}, which was not supplied")]
    Missing {
        /// The mode's name.
        mode: &'static str,
        /// The missing data.
        what: &'static str,
    },
    /// A per-particle array has the wrong length.
    #[error("{what} has {got} entries but the packing has {expected} particles")]
    Length {
        /// The array.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The number of particles.
        expected: usize,
    },
}

impl Overlay<'_> {
    /// Checks that the data `mode` needs are present and that every per-particle array
    /// has one entry per particle of `view`.
    pub fn check(&self, view: &PackingView, mode: ColourMode) -> Result<(), OverlayError> {
        let n = view.shapes.len();
        let len = |what: &'static str, got: usize| {
            if got == n {
                Ok(())
            } else {
                Err(OverlayError::Length {
                    what,
                    got,
                    expected: n,
                })
            }
        };
        if let Some(p) = self.pressure {
            len("pressure", p.len())?;
        }
        if let Some(r) = self.rattlers {
            len("rattler flags", r.len())?;
        }
        if let Some(c) = self.contacts {
            len("contact counts", c.len())?;
        }
        let missing = |what| {
            Err(OverlayError::Missing {
                mode: mode.name(),
                what,
            })
        };
        match mode {
            ColourMode::Family => Ok(()),
            ColourMode::Pressure if self.pressure.is_none() => missing("particle pressures"),
            ColourMode::Rattlers if self.rattlers.is_none() => missing("rattler flags"),
            ColourMode::Contacts if self.contacts.is_none() => missing("contact counts"),
            ColourMode::ForceChains if self.forces.is_none() => missing("force segments"),
            _ => Ok(()),
        }
    }
}

/// How particles are coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ColourMode {
    /// By family, each particle slightly lighter or darker (by a hash of its index) so
    /// that neighbours stay distinguishable.
    #[default]
    Family,
    /// By pressure on the viridis map, `p / ⟨p⟩` from 0 to [`PRESSURE_SCALE_MAX`].
    Pressure,
    /// Rattlers in vermillion, the other particles muted.
    Rattlers,
    /// By number of contacts, one category each for 0 to 5 and one for 6 or more.
    Contacts,
    /// Muted particles under their normal forces: a line between centres whose width is
    /// proportional to `f_n / ⟨f_n⟩`, drawn when above the threshold.
    ForceChains,
}

impl ColourMode {
    /// Every mode, in the order a viewer cycles through them.
    pub const ALL: [ColourMode; 5] = [
        ColourMode::Family,
        ColourMode::Pressure,
        ColourMode::Rattlers,
        ColourMode::Contacts,
        ColourMode::ForceChains,
    ];

    /// The mode's name on the command line: `family`, `pressure`, `rattlers`,
    /// `contacts`, `forces`.
    pub fn name(self) -> &'static str {
        match self {
            ColourMode::Family => "family",
            ColourMode::Pressure => "pressure",
            ColourMode::Rattlers => "rattlers",
            ColourMode::Contacts => "contacts",
            ColourMode::ForceChains => "forces",
        }
    }
}

impl std::str::FromStr for ColourMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim().to_ascii_lowercase();
        ColourMode::ALL
            .into_iter()
            .find(|m| m.name() == t || (t == "force-chains" && *m == ColourMode::ForceChains))
            .ok_or_else(|| {
                format!(
                    "unknown colour mode '{s}': allowed family, pressure, rattlers, contacts, forces"
                )
            })
    }
}

/// What a picture shows and how: everything [`paint_packing`] needs besides the data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Style {
    /// How particles are coloured.
    pub mode: ColourMode,
    /// Draw particle edges (a thin dark outline). Off for measuring areas in pixels.
    pub edges: bool,
    /// [`ColourMode::ForceChains`] draws a segment only when `f_n > force_threshold ⟨f_n⟩`
    /// (dimensionless; default [`DEFAULT_FORCE_THRESHOLD`]).
    pub force_threshold: Real,
}

impl Default for Style {
    fn default() -> Self {
        Style {
            mode: ColourMode::Family,
            edges: true,
            force_threshold: DEFAULT_FORCE_THRESHOLD,
        }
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
fn mean_pressure(p: &[Real]) -> Real {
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
    /// The caption's pieces as text, e.g. `["A trimer", "η = 0.300", "N = 400"]`; a
    /// renderer joins them with separators and may wrap between them.
    pub fn items(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(f) = self.family {
            v.push(match f {
                Family::Disk => "disks".to_string(),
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
            v.push(format!("sin φ = {s:.3}"));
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

/// One entry of a legend.
#[derive(Clone, Debug, PartialEq)]
pub enum LegendItem {
    /// A filled square of a colour and its meaning.
    Swatch {
        /// The colour.
        colour: Rgba,
        /// What it means.
        label: String,
    },
    /// A continuous colour bar: `colours` evenly spaced from left to right, with tick
    /// labels at positions in [0, 1] along the bar.
    ColourBar {
        /// Colours sampled evenly along the bar.
        colours: Vec<Rgba>,
        /// Tick positions in [0, 1] and their labels.
        ticks: Vec<(Real, String)>,
    },
    /// A sample line of the given width (world length, at the picture's scale).
    Line {
        /// The colour.
        colour: Rgba,
        /// Width in world length.
        width: Real,
        /// What it means.
        label: String,
    },
}

/// What explains the current colour mode: a title and entries.
#[derive(Clone, Debug, PartialEq)]
pub struct Legend {
    /// One line saying what the colours or lines mean.
    pub title: String,
    /// The entries, in reading order.
    pub items: Vec<LegendItem>,
}

/// A number with three significant digits, in plain notation between 0.001 and 10⁴ and
/// in scientific notation (`1.23e-5`) outside.
pub fn significant(x: Real) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() {
        format!("{x}")
    } else if (1e-3..1e4).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.2e}")
    }
}

/// The legend of `style.mode` for this view and overlay.
pub fn legend(view: &PackingView, overlay: &Overlay, style: &Style) -> Legend {
    match style.mode {
        ColourMode::Family => {
            let mut items = Vec::new();
            for f in Family::ALL {
                if view.shapes.iter().any(|s| s.family() == f) {
                    items.push(LegendItem::Swatch {
                        colour: family_colour(f),
                        label: match f {
                            Family::Disk => "disk".to_string(),
                            _ => format!("{} {}", f.letter(), f.name()),
                        },
                    });
                }
            }
            Legend {
                title: "colour: particle family (shade varies only to separate neighbours)"
                    .to_string(),
                items,
            }
        }
        ColourMode::Pressure => {
            let mean_p = overlay.pressure.map_or(0.0, mean_pressure);
            let colours = (0..=32).map(|k| viridis(k as Real / 32.0)).collect();
            let steps = (PRESSURE_SCALE_MAX / 0.5).round() as usize;
            let ticks = (0..=steps)
                .map(|k| {
                    let v = k as Real * 0.5;
                    let label = if k == steps {
                        format!("≥ {v}")
                    } else {
                        format!("{v}")
                    };
                    (v / PRESSURE_SCALE_MAX, label)
                })
                .collect();
            Legend {
                title: format!(
                    "colour: particle pressure p / ⟨p⟩   (⟨p⟩ = {})",
                    significant(mean_p)
                ),
                items: vec![LegendItem::ColourBar { colours, ticks }],
            }
        }
        ColourMode::Rattlers => {
            let n = overlay
                .rattlers
                .map_or(0, |r| r.iter().filter(|&&x| x).count());
            let total = view.shapes.len();
            Legend {
                title: "colour: rattlers (particles carrying no force)".to_string(),
                items: vec![
                    LegendItem::Swatch {
                        colour: RATTLER,
                        label: format!("rattler ({n} of {total})"),
                    },
                    LegendItem::Swatch {
                        colour: MUTED,
                        label: "force-bearing".to_string(),
                    },
                ],
            }
        }
        ColourMode::Contacts => {
            let what = overlay.contacts_label.unwrap_or("contacts per particle");
            let mut counts = [0usize; 7];
            if let Some(c) = overlay.contacts {
                for &k in c {
                    counts[(k as usize).min(6)] += 1;
                }
            }
            let items = (0..7)
                .map(|k| LegendItem::Swatch {
                    colour: CONTACT_COLOURS[k],
                    label: if k == 6 {
                        format!("6+ ({})", counts[k])
                    } else {
                        format!("{k} ({})", counts[k])
                    },
                })
                .collect();
            Legend {
                title: format!("colour: number of {what}   (in brackets: how many particles)"),
                items,
            }
        }
        ColourMode::ForceChains => {
            let unit = CHAIN_WIDTH_AT_MEAN * view.mean_radius();
            let t = style.force_threshold;
            let mut items: Vec<LegendItem> = [0.5, 1.0, 2.0, 4.0]
                .into_iter()
                .filter(|&m| m > t)
                .map(|m| LegendItem::Line {
                    colour: CHAIN_POINT,
                    width: unit * m.min(CHAIN_WIDTH_MAX_FORCE),
                    label: if m >= CHAIN_WIDTH_MAX_FORCE {
                        format!("≥ {m} ⟨fₙ⟩")
                    } else {
                        format!("{m} ⟨fₙ⟩")
                    },
                })
                .collect();
            // Only where there is one to explain (disks and trimers never touch side
            // to side).
            if overlay
                .forces
                .is_some_and(|f| f.iter().any(|s| s.side_to_side))
            {
                items.push(LegendItem::Line {
                    colour: CHAIN_SIDE,
                    width: unit,
                    label: "side-to-side contact".to_string(),
                });
            }
            Legend {
                title: format!(
                    "force chains between centres: width ∝ fₙ / ⟨fₙ⟩ up to {} ⟨fₙ⟩, shown above {t} ⟨fₙ⟩",
                    CHAIN_WIDTH_MAX_FORCE
                ),
                items,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_significant_digits() {
        assert_eq!(significant(2.5013), "2.50");
        assert_eq!(significant(0.012345), "0.0123");
        assert_eq!(significant(123.4), "123");
        assert_eq!(significant(1.5e-6), "1.50e-6");
        assert_eq!(significant(0.0), "0");
    }

    #[test]
    fn viridis_ends_and_middle() {
        assert_eq!(viridis(0.0), Rgba::rgb(0x44, 0x01, 0x54));
        assert_eq!(viridis(1.0), Rgba::rgb(0xfd, 0xe7, 0x25));
        assert_eq!(viridis(0.5), Rgba::rgb(0x21, 0x91, 0x8c));
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis(Real::NAN), viridis(0.0));
    }

    #[test]
    fn contact_categories_saturate_at_six() {
        assert_eq!(contact_colour(6), contact_colour(11));
        assert_ne!(contact_colour(5), contact_colour(6));
        for (i, a) in CONTACT_COLOURS.iter().enumerate() {
            assert!(!CONTACT_COLOURS[..i].contains(a), "colour {i} repeats");
        }
    }

    #[test]
    fn mode_names_round_trip() {
        for m in ColourMode::ALL {
            assert_eq!(m.name().parse::<ColourMode>(), Ok(m));
        }
        assert!("heat".parse::<ColourMode>().is_err());
    }

    fn one_disk() -> (Vec<Shape>, Vec<Vec2>, Vec<Real>) {
        (
            vec![Shape::new(Family::Disk, 0.0, 1.0).unwrap()],
            vec![Vec2::new(2.0, 2.0)],
            vec![0.0],
        )
    }

    #[test]
    fn overlay_check_names_missing_data_and_bad_lengths() {
        let (s, c, a) = one_disk();
        let view = PackingView {
            shapes: &s,
            centres: &c,
            angles: &a,
            frame_min: Vec2::zeros(),
            frame_max: Vec2::new(4.0, 4.0),
        };
        let empty = Overlay::default();
        assert!(empty.check(&view, ColourMode::Family).is_ok());
        for m in &ColourMode::ALL[1..] {
            assert!(
                matches!(empty.check(&view, *m), Err(OverlayError::Missing { .. })),
                "{m:?}"
            );
        }
        let p = [1.0, 2.0];
        let bad = Overlay {
            pressure: Some(&p),
            ..Overlay::default()
        };
        assert_eq!(
            bad.check(&view, ColourMode::Pressure),
            Err(OverlayError::Length {
                what: "pressure",
                got: 2,
                expected: 1
            })
        );
    }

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
