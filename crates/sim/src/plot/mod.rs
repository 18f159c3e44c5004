//! Plots: a figure implements [`Figure`] once, generic over the
//! plotters backend, and [`save`] renders it as SVG or PNG (chosen by the file extension),
//! atomically. PNG text uses the DejaVu Sans font embedded in the binary (assets/), so no system
//! font is needed, drawn by [`text::GlyphText`] (plotters misplaces bitmap glyphs); SVG text is
//! left to the viewer's sans-serif font.

pub mod chart;
pub mod heatmap;
pub mod psd;
pub mod text;

use crate::error::{SimError, SimResult};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// The embedded font used for PNG text (DejaVu Sans, see assets/DejaVu-LICENSE.txt).
const FONT_TTF: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

static REGISTER_FONT: Once = Once::new();

fn register_font() {
    REGISTER_FONT.call_once(|| {
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            // The embedded font is a valid TrueType file; failure would only lose PNG text.
            let _ = plotters::style::register_font("sans-serif", style, FONT_TTF);
        }
    });
}

/// Result type of drawing into a plotters area.
pub type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A figure that can be drawn on any plotters backend.
pub trait Figure {
    /// Size in pixels (width, height).
    fn size(&self) -> (u32, u32);
    /// Draws the figure on `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// The image format of a plot path, from its extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Scalable vector graphics.
    Svg,
    /// Portable network graphics.
    Png,
}

/// The format of `path` from its extension (`.svg` or `.png`).
///
/// # Errors
/// Any other extension.
pub fn format_of(path: &Path) -> SimResult<Format> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("svg") => Ok(Format::Svg),
        Some("png") => Ok(Format::Png),
        _ => Err(SimError::Format {
            what: format!("plot file {}", path.display()),
            message: "must end in .svg or .png".into(),
        }),
    }
}

/// Renders `fig` to `path` (SVG or PNG by extension), writing atomically.
///
/// # Errors
/// An unknown extension, a drawing error or an unwritable path.
pub fn save(path: &Path, fig: &impl Figure) -> SimResult<()> {
    let draw_err = |e: String| SimError::Format {
        what: format!("drawing {}", path.display()),
        message: e,
    };
    let size = fig.size();
    // Text layout (axis labels) needs font metrics for SVG too.
    register_font();
    match format_of(path)? {
        Format::Svg => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
                fig.draw(&root).map_err(|e| draw_err(e.to_string()))?;
                root.present().map_err(|e| draw_err(e.to_string()))?;
            }
            crate::output::write_atomic(path, text.as_bytes())
        }
        Format::Png => {
            register_font();
            crate::output::check_output_folder(path)?;
            let tmp = crate::output::temp_path_for(path).with_extension("png");
            let result = (|| -> SimResult<()> {
                let root = text::GlyphText::new(BitMapBackend::new(&tmp, size), FONT_TTF)
                    .into_drawing_area();
                fig.draw(&root).map_err(|e| draw_err(e.to_string()))?;
                root.present().map_err(|e| SimError::Format {
                    what: format!("cannot write output file {}", path.display()),
                    message: e.to_string(),
                })?;
                drop(root);
                std::fs::rename(&tmp, path).map_err(|e| {
                    SimError::io(format!("cannot write output file {}", path.display()), e)
                })
            })();
            if result.is_err() {
                let _ = std::fs::remove_file(&tmp);
            }
            result
        }
    }
}

/// A perceptually ordered colour map (viridis, 9 anchor points, linear in between); `t` in [0, 1].
pub fn viridis(t: f64) -> RGBColor {
    const ANCHORS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.5
    };
    let x = t * (ANCHORS.len() - 1) as f64;
    let i = (x.floor() as usize).min(ANCHORS.len() - 2);
    let f = x - i as f64;
    let lerp = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (ANCHORS[i], ANCHORS[i + 1]);
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

/// A qualitative palette for series (tire sets): 12 distinct colours.
pub fn series_color(i: usize) -> RGBColor {
    const P: [(u8, u8, u8); 12] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
        (0, 0, 128),
        (128, 0, 0),
    ];
    let c = P[i % P.len()];
    RGBColor(c.0, c.1, c.2)
}
