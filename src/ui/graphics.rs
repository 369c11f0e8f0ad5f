//! The packing drawn with the terminal's own pixels, where it has a graphics protocol
//! (kitty, sixel, iTerm2), through `ratatui-image`: the same tiny-skia picture as the
//! PNG snapshots, rendered at the panel's size in pixels (cells × the font's cell
//! size) so that nothing is rescaled, and encoded again only when the state, the
//! colours, the selection or the panel changed. Elsewhere (tmux, plain terminals, CI)
//! the half-block view ([`super::packing`]) is used; [`choose`] decides, and `V`
//! switches between the two where graphics work.
//!
//! The terminal is asked what it supports once, before the event reader starts (its
//! answer comes on standard input). This module holds the protocol's state for the
//! event loop; the model only says which view is wanted.

use super::packing::PackingWidget;
use crate::render::RgbaImage;
use ratatui::Frame;
use ratatui::layout::{Rect, Size};
use ratatui_image::picker::{Picker, ProtocolType};
use ratatui_image::protocol::Protocol;
use ratatui_image::{FontSize, Image, Resize};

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
    /// Colour mode (index), selection and panel.
    pub view: (usize, Option<usize>, Rect),
}

/// The graphics protocol and the last picture encoded for it.
pub struct Graphics {
    picker: Picker,
    last: Option<(DrawKey, Protocol)>,
    /// Pictures encoded so far (each change of state, colours or size).
    pub encoded: u64,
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
    pub fn detect() -> Option<Graphics> {
        let picker = Picker::from_query_stdio().ok()?;
        choose(ViewChoice::Auto, Some(picker.protocol_type()))
            .ok()
            .filter(|&g| g)
            .map(|_| Graphics::with(picker))
    }

    /// The graphics of a given picker (tests build one for a protocol).
    pub fn with(picker: Picker) -> Graphics {
        Graphics {
            picker,
            last: None,
            encoded: 0,
        }
    }

    /// The protocol in use.
    pub fn protocol(&self) -> ProtocolType {
        self.picker.protocol_type()
    }

    /// Draws the widget's picture into `area`, encoding it only if `key` changed.
    pub fn draw(&mut self, f: &mut Frame, widget: &PackingWidget, key: DrawKey, area: Rect) {
        let fresh = self.last.as_ref().is_some_and(|(k, _)| *k == key);
        if !fresh {
            let Some(img) = panel_picture(widget, area, self.picker.font_size()) else {
                return;
            };
            let Some(buffer) = image::RgbaImage::from_raw(img.width, img.height, img.data) else {
                return;
            };
            let protocol = self.picker.new_protocol(
                image::DynamicImage::ImageRgba8(buffer),
                Size::new(area.width, area.height),
                Resize::Fit(None),
            );
            match protocol {
                Ok(p) => {
                    self.last = Some((key, p));
                    self.encoded += 1;
                }
                Err(_) => return,
            }
        }
        if let Some((_, p)) = &self.last {
            f.render_widget(Image::new(p), area);
        }
    }
}
