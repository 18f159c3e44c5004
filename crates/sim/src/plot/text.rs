//! Correct glyph placement for PNG text: a [`DrawingBackend`] wrapper that draws every text
//! itself with the embedded DejaVu Sans and delegates everything else.
//!
//! plotters 0.3.7 draws each glyph of a bitmap text at the whole-pixel part of its pen position
//! and forgets the glyph's left side bearing (`ab_glyph`'s `px_bounds().min.x`): glyphs with a
//! wide bearing (`1`, `D`, `L`) sit a pixel too far left and the fraction of every advance is
//! lost, so at 11–12 px the gaps go wrong: "S10" read "S1 0" and "front DLC" read "frontDLC".
//! [`GlyphText`] lays a text out like plotters measures it (advance plus kerning, in `f32`),
//! rasterises each glyph at its sub-pixel pen position and puts its coverage where
//! `px_bounds` says. Text extents ([`DrawingBackend::estimate_text_size`]) are plotters' own, so
//! layouts are unchanged; only the pixels move.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

/// A backend whose texts are drawn with correct glyph placement in `font` (all other drawing
/// is the inner backend's).
pub struct GlyphText<B> {
    inner: B,
    font: FontRef<'static>,
}

impl<B: DrawingBackend> GlyphText<B> {
    /// Wraps `inner`; `font` is the TrueType font every text is drawn in.
    ///
    /// # Panics
    /// If `font` is not a TrueType/OpenType font (the embedded font always is).
    pub fn new(inner: B, font: &'static [u8]) -> Self {
        Self {
            inner,
            font: FontRef::try_from_slice(font).expect("the embedded font parses"),
        }
    }
}

/// The pen position of every glyph of `text` (advance plus kerning) and the total advance, px.
pub fn pen_positions(font: &impl Font, size_px: f32, text: &str) -> (Vec<f32>, f32) {
    let font = font.as_scaled(PxScale::from(size_px));
    let mut x = 0f32;
    let mut prev = None;
    let mut out = Vec::with_capacity(text.len());
    for c in text.chars() {
        let id = font.glyph_id(c);
        if let Some(p) = prev {
            x += font.kern(p, id);
        }
        out.push(x);
        x += font.h_advance(id);
        prev = Some(id);
    }
    (out, x)
}

impl<B: DrawingBackend> DrawingBackend for GlyphText<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.present()
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        self.inner.estimate_text_size(text, style)
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let size = style.size() as f32;
        // The box plotters measured (and laid the chart out with): advance width × size/1.24.
        let ((min_x, min_y), (max_x, max_y)) = style
            .layout_box(text)
            .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
        let (width, height) = (max_x - min_x, max_y - min_y);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => -width,
            HPos::Center => -width / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -height / 2,
            VPos::Bottom => -height,
        };
        let trans = style.transform();
        let (w, h) = self.get_size();
        let scaled = self.font.as_scaled(PxScale::from(size));
        let (pens, _) = pen_positions(&self.font, size, text);
        let mut pixels = Vec::new();
        for (c, pen) in text.chars().zip(pens) {
            let glyph = scaled
                .glyph_id(c)
                .with_scale_and_position(PxScale::from(size), point(pen, 0.0));
            let Some(outline) = self.font.outline_glyph(glyph) else {
                continue; // a space: no outline, only its advance
            };
            let b = outline.px_bounds();
            // The baseline sits size/2 below the top, as plotters places it.
            let (x0, y0) = (b.min.x as i32, (size / 2.0 + b.min.y) as i32);
            outline.draw(|x, y, coverage| {
                if coverage > 0.0 {
                    pixels.push((x0 + x as i32, y0 + y as i32, coverage));
                }
            });
        }
        for (x, y, coverage) in pixels {
            let (x, y) = trans.transform(x + dx - min_x, y + dy - min_y);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if x >= 0 && x < w as i32 && y >= 0 && y < h as i32 {
                let c = BackendColor {
                    alpha: color.alpha * f64::from(coverage.min(1.0)),
                    rgb: color.rgb,
                };
                self.inner.draw_pixel((x, y), c)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pen positions are monotone and a space advances the pen by the space's width: the
    /// layout that the PNG text is drawn with keeps every gap.
    #[test]
    fn pen_positions_keep_spaces_and_order() {
        let font = FontRef::try_from_slice(super::super::FONT_TTF).unwrap();
        let (pens, total) = pen_positions(&font, 12.0, "front DLC");
        assert_eq!(pens.len(), 9);
        assert!(pens.windows(2).all(|p| p[1] > p[0]), "{pens:?}");
        let space = font
            .as_scaled(PxScale::from(12.0))
            .h_advance(font.glyph_id(' '));
        assert!(space > 3.0, "space {space} px");
        // 'D' starts one advance of 't' plus the space after 't'.
        assert!(pens[6] - pens[4] > space, "{pens:?}");
        assert!(total > pens[8]);
    }

    /// Widest run of blank pixel columns between the first and last inked column of `text`
    /// drawn black at 12 px on white, px (with `fixed`: through [`GlyphText`], else plotters').
    fn widest_gap(text: &str, fixed: bool) -> usize {
        use plotters::prelude::*;
        super::super::register_font();
        let (w, h) = (120u32, 24u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let font = ("sans-serif", 12).into_font().color(&BLACK);
            if fixed {
                let root = GlyphText::new(
                    BitMapBackend::with_buffer(&mut buf, (w, h)),
                    super::super::FONT_TTF,
                )
                .into_drawing_area();
                root.draw(&Text::new(text, (4, 4), font)).unwrap();
                root.present().unwrap();
            } else {
                let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
                root.draw(&Text::new(text, (4, 4), font)).unwrap();
                root.present().unwrap();
            }
        }
        let inked: Vec<bool> = (0..w as usize)
            .map(|x| (0..h as usize).any(|y| buf[(y * w as usize + x) * 3] < 160))
            .collect();
        let first = inked.iter().position(|&i| i).expect("some ink");
        let last = inked.iter().rposition(|&i| i).unwrap();
        let (mut best, mut run) = (0, 0);
        for &i in &inked[first..=last] {
            run = if i { 0 } else { run + 1 };
            best = best.max(run);
        }
        best
    }

    /// The issue-14 defects, on pixels: inside "S10" no gap reads as a space (plotters' own
    /// placement left 3 px between the 1 and the 0, as wide as its space in "front DLC", which
    /// read "frontDLC"); a word space is wider than any in-word gap.
    #[test]
    fn png_text_spacing() {
        for word in ["S10", "S12", "-10.0"] {
            let inner = widest_gap(word, true);
            assert!(inner <= 2, "{word}: a {inner} px gap inside a word");
            for words in ["front DLC", "lift-off fraction"] {
                let space = widest_gap(words, true);
                assert!(
                    space > inner,
                    "{words}: the space ({space} px) must be wider than the gaps in {word} ({inner} px)"
                );
            }
        }
        for t in ["S10", "front DLC", "lift-off fraction"] {
            eprintln!(
                "widest gap in {t}: {} px (plotters' placement: {} px)",
                widest_gap(t, true),
                widest_gap(t, false)
            );
        }
    }
}
