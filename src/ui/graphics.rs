//! The packing drawn with the terminal's own pixels, where it has a graphics protocol
//! (kitty, sixel, iTerm2), through `ratatui-image`: the same tiny-skia picture as the
//! PNG snapshots, rendered at the panel's size in pixels (cells × the font's cell
//! size) so that nothing is rescaled, and encoded again only when the state, the
//! colours, the selection or the panel changed. Elsewhere (tmux, plain terminals, CI)
//! the half-block view ([`super::packing`]) is used; [`choose`] decides, and `V`
//! switches between the two where graphics work.
//!
//! Painting and encoding a picture of thousands of grains (sixel above all) takes far
//! longer than a frame, so in the explorer both run on a thread of their own: a frame
//! shows the last picture encoded (the half-block view until the first one, and after
//! the panel changed size) and asks for the new one, and the event loop redraws when it
//! arrives; keys are answered meanwhile. The half-block view's small picture (two
//! pixels per cell) is painted on the same thread ([`Graphics::draw_half_blocks`];
//! [`Graphics::half_blocks_aside`] where the terminal has no graphics), since even it
//! costs a few microseconds a grain. [`Graphics::with`] encodes in the frame instead,
//! which tests use.
//!
//! The terminal is asked what it supports once, before the event reader starts (its
//! answer comes on standard input). This module holds the protocol's state for the
//! event loop; the model only says which view is wanted.

use super::packing::{PackingWidget, half_blocks};
use crate::draw::{ColourMode, ForceSegment};
use crate::render::RgbaImage;
use crate::render::overlay::StateOverlay;
use crate::sim::Snapshot;
use ratatui::Frame;
use ratatui::layout::{Rect, Size};
use ratatui_image::picker::{Picker, ProtocolType};
use ratatui_image::protocol::Protocol;
use ratatui_image::protocol::sixel::Sixel;
use ratatui_image::{FontSize, Image, Resize};
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};

/// Which view the packing panel uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ViewChoice {
    /// Graphics where the terminal has them, half blocks elsewhere.
    #[default]
    Auto,
    /// Always half blocks (two pixels per character cell).
    Halfblocks,
    /// The terminal's graphics protocol (refused where it has none).
    Graphics,
}

/// The view to use for a choice, given the protocol the terminal answered with
/// (`None`: it was not asked, or did not answer). `Err` says why graphics cannot be
/// had when they were asked for.
pub fn choose(choice: ViewChoice, detected: Option<ProtocolType>) -> Result<bool, String> {
    let graphics = matches!(
        detected,
        Some(ProtocolType::Kitty | ProtocolType::Sixel | ProtocolType::Iterm2)
    );
    match choice {
        ViewChoice::Halfblocks => Ok(false),
        ViewChoice::Auto => Ok(graphics),
        ViewChoice::Graphics if graphics => Ok(true),
        ViewChoice::Graphics => Err(
            "--view graphics: this terminal answered with no graphics protocol (kitty, sixel or iTerm2); inside tmux graphics pass only when tmux is built and set for them. Use --view halfblocks or auto".into(),
        ),
    }
}

/// Why a terminal that answered with `protocol` cannot show the pictures, given its
/// answer to XTVERSION (`name(version)`, e.g. `kitty(0.26.5)`), or `None` if it can.
/// ratatui-image places kitty pictures through Unicode characters that stand for the
/// picture's cells (the protocol's "Unicode placement"), which kitty draws from
/// version 0.28 on; an older kitty shows those characters' glyphs instead.
pub fn unusable(protocol: ProtocolType, version: Option<&str>) -> Option<String> {
    if protocol != ProtocolType::Kitty {
        return None;
    }
    let v = version?.strip_prefix("kitty(")?.strip_suffix(')')?;
    let mut parts = v.split('.').map(|p| p.parse::<u32>().ok());
    let (major, minor) = (parts.next()??, parts.next()??);
    ((major, minor) < (0, 28)).then(|| {
        format!(
            "kitty {v} cannot show the packing's picture: its pictures are placed by Unicode characters, which kitty draws from 0.28 on"
        )
    })
}

/// The terminal's answer to XTVERSION (`CSI > q`), e.g. `kitty(0.26.5)` or
/// `XTerm(379)`; `None` if it gives none within a second. A primary device-attributes
/// query follows it, which every terminal answers, so that one that ignores
/// XTVERSION is not waited for. Asked in raw mode, before the event reader starts.
fn terminal_version() -> Option<String> {
    use std::io::Write;
    ratatui::crossterm::terminal::enable_raw_mode().ok()?;
    let answer = (|| {
        let mut out = std::io::stdout();
        out.write_all(b"\x1b[>q\x1b[c").ok()?;
        out.flush().ok()?;
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(1);
        let mut buf = Vec::new();
        while !device_attributes_end(&buf) {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            let mut fd = libc::pollfd {
                fd: libc::STDIN_FILENO,
                events: libc::POLLIN,
                revents: 0,
            };
            // SAFETY: one valid pollfd, and a buffer of the length given to read.
            let ready = unsafe { libc::poll(&mut fd, 1, left.as_millis() as libc::c_int) };
            if ready <= 0 {
                break;
            }
            let mut chunk = [0u8; 256];
            let n =
                unsafe { libc::read(libc::STDIN_FILENO, chunk.as_mut_ptr().cast(), chunk.len()) };
            if n <= 0 {
                break;
            }
            buf.extend_from_slice(&chunk[..n as usize]);
        }
        xtversion(&buf)
    })();
    let _ = ratatui::crossterm::terminal::disable_raw_mode();
    answer
}

/// True once `buf` holds the end of a device-attributes answer (`CSI ? … c`).
fn device_attributes_end(buf: &[u8]) -> bool {
    buf.windows(3)
        .rposition(|w| w == b"\x1b[?")
        .is_some_and(|i| buf[i..].contains(&b'c'))
}

/// The text of an XTVERSION answer (`DCS > | text ST`) in `buf`.
pub fn xtversion(buf: &[u8]) -> Option<String> {
    let start = buf.windows(4).position(|w| w == b"\x1bP>|")? + 4;
    let len = buf[start..].windows(2).position(|w| w == b"\x1b\\")?;
    String::from_utf8(buf[start..start + len].to_vec()).ok()
}

/// The picture the graphics view hands to the terminal for a panel of `area` cells
/// with cells of `font` pixels: the PNG painter's picture at exactly that size.
pub fn panel_picture(widget: &PackingWidget, area: Rect, font: FontSize) -> Option<RgbaImage> {
    let w = area.width as u32 * font.width as u32;
    let h = area.height as u32 * font.height as u32;
    widget.picture(w, h)
}

/// What decides whether the encoded picture can be shown again as it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrawKey {
    /// The state's step and time (bits), family, η (bits) and particle count.
    pub state: (u64, u64, u8, u64, usize),
    /// Colour mode (index), selection, panel, and whether the overlay (the colours'
    /// data) had arrived.
    pub view: (usize, Option<usize>, Rect, bool),
}

/// What a [`PackingWidget`] draws, owned, to be painted on the encoder's thread.
struct OwnedWidget {
    snapshot: Snapshot,
    overlay: Option<StateOverlay>,
    colour: ColourMode,
    highlight: Option<(usize, Vec<ForceSegment>)>,
}

impl OwnedWidget {
    fn of(w: &PackingWidget) -> OwnedWidget {
        OwnedWidget {
            snapshot: w.snapshot.clone(),
            overlay: w.overlay.cloned(),
            colour: w.colour,
            highlight: w.highlight.map(|(i, s)| (i, s.to_vec())),
        }
    }

    fn widget(&self) -> PackingWidget<'_> {
        PackingWidget {
            snapshot: &self.snapshot,
            overlay: self.overlay.as_ref(),
            colour: self.colour,
            highlight: self.highlight.as_ref().map(|(i, s)| (*i, s.as_slice())),
        }
    }
}

/// Which picture a job asks for.
#[derive(Clone, Copy, Debug)]
enum Kind {
    /// At the panel's pixel size, encoded for the picker's protocol.
    Protocol,
    /// At two pixels per cell, for the half-block view.
    HalfBlocks,
}

/// A picture to paint and encode, for a panel.
struct Job {
    key: DrawKey,
    kind: Kind,
    widget: OwnedWidget,
    area: Rect,
}

/// A job's picture (`None` if the panel was too small to paint or the protocol
/// refused the picture).
enum Painted {
    Protocol(Option<Protocol>),
    HalfBlocks(Option<RgbaImage>),
}

/// The encoder's thread: jobs in, pictures out.
struct Encoder {
    jobs: Sender<Job>,
    done: Receiver<(DrawKey, Painted, f64)>,
    /// The picture being encoded.
    in_flight: Option<DrawKey>,
}

impl Encoder {
    fn start(picker: Picker, bare: bool) -> Option<Encoder> {
        let (jobs, rx) = channel::<Job>();
        let (tx, done) = channel();
        std::thread::Builder::new()
            .name("grains-graphics".into())
            .spawn(move || {
                while let Ok(job) = rx.recv() {
                    let t = std::time::Instant::now();
                    let w = job.widget.widget();
                    let p = match job.kind {
                        Kind::Protocol => Painted::Protocol(encode(&picker, bare, &w, job.area)),
                        Kind::HalfBlocks => Painted::HalfBlocks(w.half_block_picture(job.area)),
                    };
                    let ms = 1e3 * t.elapsed().as_secs_f64();
                    if tx.send((job.key, p, ms)).is_err() {
                        return;
                    }
                }
            })
            .ok()?;
        Some(Encoder {
            jobs,
            done,
            in_flight: None,
        })
    }
}

/// The widget's picture for `area`, painted and encoded for the picker's protocol
/// (`bare`: [`bare_sixel`] of the picker, asked once).
fn encode(picker: &Picker, bare: bool, widget: &PackingWidget, area: Rect) -> Option<Protocol> {
    let img = panel_picture(widget, area, picker.font_size())?;
    if bare {
        return sixel(&img, picker.font_size(), area);
    }
    let buffer = image::RgbaImage::from_raw(img.width, img.height, img.data)?;
    picker
        .new_protocol(
            image::DynamicImage::ImageRgba8(buffer),
            Size::new(area.width, area.height),
            Resize::Fit(None),
        )
        .ok()
}

/// True if the picker speaks sixel straight to the terminal (not through tmux's
/// passthrough, which ratatui-image wraps and which is left to it).
fn bare_sixel(picker: &Picker) -> bool {
    if picker.protocol_type() != ProtocolType::Sixel {
        return false;
    }
    let dot = image::DynamicImage::ImageRgba8(image::RgbaImage::new(1, 1));
    matches!(
        picker.new_protocol(dot, Size::new(1, 1), Resize::Fit(None)),
        Ok(Protocol::Sixel(s)) if !s.is_tmux
    )
}

/// The panel's picture as a sixel sequence, encoded here rather than by ratatui-image,
/// for two reasons. The picture is flat colours with antialiased edges, so it is
/// quantised without dithering: the default error diffusion sprinkles noise that
/// multiplies the colour runs of every six-pixel band, the size of the sequence and
/// the terminal's time to parse it. And it is opaque and covers its cells, so it is
/// sent without the erase ratatui-image puts before a sixel picture, which blanks the
/// panel until the terminal has parsed the new one (flicker at N = 5 000).
pub fn sixel(img: &RgbaImage, font: FontSize, area: Rect) -> Option<Protocol> {
    let opts = icy_sixel::EncodeOptions {
        diffusion: 0.0,
        ..icy_sixel::EncodeOptions::default()
    };
    let data =
        icy_sixel::sixel_encode(&img.data, img.width as usize, img.height as usize, &opts).ok()?;
    let cells = |px: u32, cell: u16| px.div_ceil(u32::from(cell.max(1))) as u16;
    let size = Size::new(
        cells(img.width, font.width).min(area.width),
        cells(img.height, font.height).min(area.height),
    );
    Some(Protocol::Sixel(Sixel {
        data,
        size,
        is_tmux: false,
    }))
}

/// The graphics protocol and the last picture encoded for it.
pub struct Graphics {
    picker: Picker,
    /// The picker speaks sixel straight to the terminal ([`bare_sixel`]).
    bare_sixel: bool,
    last: Option<(DrawKey, Protocol)>,
    /// The last half-block picture (two pixels per cell) painted off the frame.
    last_half: Option<(DrawKey, RgbaImage)>,
    /// Pictures encoded so far (each change of state, colours or size).
    pub encoded: u64,
    /// The thread that encodes, if pictures are encoded off the frame.
    encoder: Option<Encoder>,
    /// The last picture's painting and encoding time on the encoder's thread (ms).
    pub picture_ms: Option<f64>,
}

impl std::fmt::Debug for Graphics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Graphics")
            .field("protocol", &self.picker.protocol_type())
            .field("font", &self.picker.font_size())
            .field("encoded", &self.encoded)
            .finish()
    }
}

impl Graphics {
    /// Asks the terminal (once; before any event is read) and returns its graphics,
    /// or `None` where it has none to offer.
    /// With `None`, the reason when the terminal offers a protocol that cannot show
    /// the pictures ([`unusable`]).
    pub fn detect() -> (Option<Graphics>, Option<String>) {
        let Ok(picker) = Picker::from_query_stdio() else {
            return (None, None);
        };
        let protocol = picker.protocol_type();
        if protocol == ProtocolType::Kitty
            && let Some(why) = unusable(protocol, terminal_version().as_deref())
        {
            return (None, Some(why));
        }
        let g = choose(ViewChoice::Auto, Some(protocol))
            .ok()
            .filter(|&g| g)
            .map(|_| Graphics::encoding_aside(picker));
        (g, None)
    }

    /// The graphics of a given picker, encoding in the frame that asks (tests build
    /// one for a protocol).
    pub fn with(picker: Picker) -> Graphics {
        Graphics {
            bare_sixel: bare_sixel(&picker),
            picker,
            last: None,
            last_half: None,
            encoded: 0,
            encoder: None,
            picture_ms: None,
        }
    }

    /// No graphics protocol, only the half-block pictures painted on a thread of
    /// their own (the explorer's in a terminal without graphics).
    pub fn half_blocks_aside() -> Graphics {
        Graphics::encoding_aside(Picker::halfblocks())
    }

    /// The graphics of a given picker, encoding on a thread of their own (the
    /// explorer's; in the frame if the thread cannot start).
    pub fn encoding_aside(picker: Picker) -> Graphics {
        let g = Graphics::with(picker);
        Graphics {
            encoder: Encoder::start(g.picker.clone(), g.bare_sixel),
            ..g
        }
    }

    /// Takes a picture the encoder finished, if any: true if there is a new one to
    /// show (the event loop then draws again).
    pub fn poll(&mut self) -> bool {
        let Some(enc) = &mut self.encoder else {
            return false;
        };
        let mut fresh = false;
        loop {
            match enc.done.try_recv() {
                Ok((key, p, ms)) => {
                    enc.in_flight = None;
                    self.picture_ms = Some(ms);
                    match p {
                        Painted::Protocol(Some(p)) => self.last = Some((key, p)),
                        Painted::HalfBlocks(Some(img)) => self.last_half = Some((key, img)),
                        Painted::Protocol(None) | Painted::HalfBlocks(None) => continue,
                    }
                    self.encoded += 1;
                    fresh = true;
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    // The thread is gone: encode in the frame from now on.
                    self.encoder = None;
                    break;
                }
            }
        }
        fresh
    }

    /// True while a picture is being encoded.
    pub fn busy(&self) -> bool {
        self.encoder.as_ref().is_some_and(|e| e.in_flight.is_some())
    }

    /// The protocol in use.
    pub fn protocol(&self) -> ProtocolType {
        self.picker.protocol_type()
    }

    /// Draws the widget's picture into `area`, encoding it only if `key` changed: in
    /// the frame, or on the encoder's thread, showing meanwhile the last picture (or,
    /// if it was for another panel size or there is none yet, the half-block view).
    pub fn draw(&mut self, f: &mut Frame, widget: &PackingWidget, key: DrawKey, area: Rect) {
        self.poll();
        let fresh = self.last.as_ref().is_some_and(|(k, _)| *k == key);
        if !fresh
            && !self.ask(Kind::Protocol, widget, key, area)
            && let Some(p) = encode(&self.picker, self.bare_sixel, widget, area)
        {
            self.last = Some((key, p));
            self.encoded += 1;
        }
        match &self.last {
            Some((k, p)) if k.view.2 == area => f.render_widget(Image::new(p), area),
            _ => f.render_widget(*widget, area),
        }
    }

    /// Draws the widget in half blocks into `area`, as [`PackingWidget`] does, from a
    /// picture painted on the encoder's thread: the last one while the next is
    /// painted, and in the frame itself when there is none for this panel size (the
    /// first frame, a resize) or no thread.
    pub fn draw_half_blocks(
        &mut self,
        f: &mut Frame,
        widget: &PackingWidget,
        key: DrawKey,
        area: Rect,
    ) {
        self.poll();
        let fresh = self.last_half.as_ref().is_some_and(|(k, _)| *k == key);
        if !fresh {
            self.ask(Kind::HalfBlocks, widget, key, area);
        }
        match &self.last_half {
            Some((k, img)) if k.view.2 == area => half_blocks(img, area, f.buffer_mut()),
            _ => f.render_widget(*widget, area),
        }
    }

    /// Sends the encoder a job for this picture unless it is busy with one: false if
    /// there is no encoder (the caller paints in the frame).
    fn ask(&mut self, kind: Kind, widget: &PackingWidget, key: DrawKey, area: Rect) -> bool {
        let Some(enc) = &mut self.encoder else {
            return false;
        };
        // While one is being painted, it is shown when it comes and the next frame
        // asks for this one.
        if enc.in_flight.is_none() {
            let job = Job {
                key,
                kind,
                widget: OwnedWidget::of(widget),
                area,
            };
            if enc.jobs.send(job).is_ok() {
                enc.in_flight = Some(key);
            }
        }
        true
    }
}
