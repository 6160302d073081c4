//! Text in the PNGs, set glyph by glyph with each glyph's left side bearing.
//!
//! plotters' ab_glyph text path (0.3.7) places every glyph's bitmap at the pen position, dropping the
//! offset of the glyph's ink from it (its left side bearing): glyphs with a large bearing shift left,
//! those with none stay, and "env steps" reads "en v steps". [`Bearings`] wraps a backend and draws
//! text itself, at the same layout (anchors, rotation, size) that plotters computes, with the ink
//! where the font puts it. Everything else goes to the wrapped backend unchanged. SVGs carry text as
//! text and need none of this.

use ab_glyph::{Font, FontRef, ScaleFont, point};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

/// The embedded font, parsed once.
fn font() -> &'static FontRef<'static> {
    static FONT: std::sync::OnceLock<FontRef<'static>> = std::sync::OnceLock::new();
    FONT.get_or_init(|| {
        FontRef::try_from_slice(super::FONT_BYTES).expect("the embedded DejaVu Sans parses")
    })
}

/// Calls `put(x, y, coverage)` for every inked pixel of `text` at `size` px, the pen starting at
/// x = 0 and the glyphs' vertical placement plotters' (the top of the em box near y = 0).
pub fn rasterize(text: &str, size: f32, mut put: impl FnMut(i32, i32, f32)) {
    let font = font().as_scaled(size);
    let mut pen = 0f32;
    let mut prev = None;
    for c in text.chars() {
        let id = font.glyph_id(c);
        if let Some(p) = prev {
            pen += font.kern(p, id);
        }
        prev = Some(id);
        let mut glyph = font.scaled_glyph(c);
        glyph.position = point(pen, 0.0);
        if let Some(outline) = font.outline_glyph(glyph) {
            let bounds = outline.px_bounds();
            // plotters' vertical placement, kept so that the layout does not move.
            let (x0, y0) = (bounds.min.x as i32, (size / 2.0 + bounds.min.y) as i32);
            outline.draw(|x, y, coverage| put(x0 + x as i32, y0 + y as i32, coverage));
        }
        pen += font.h_advance(id);
    }
}

/// A backend whose text is drawn by [`rasterize`]; every other call goes to the inner backend.
pub struct Bearings<B>(pub B);

impl<B: DrawingBackend> DrawingBackend for Bearings<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.present()
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<TStyle: BackendTextStyle>(
        &self,
        text: &str,
        style: &TStyle,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        self.0.estimate_text_size(text, style)
    }

    /// plotters' own text drawing (its layout box, anchor and transform), with the glyphs from
    /// [`rasterize`].
    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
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
        let transform = style.transform();
        let (w, h) = self.get_size();
        let mut result = Ok(());
        rasterize(text, style.size() as f32, |x, y, coverage| {
            if result.is_err() {
                return;
            }
            let (x, y) = transform.transform(x + dx - min_x, y + dy - min_y);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if x >= 0 && x < w as i32 && y >= 0 && y < h as i32 {
                let ink = BackendColor {
                    alpha: color.alpha * coverage as f64,
                    rgb: color.rgb,
                };
                result = self.0.draw_pixel((x, y), ink);
            }
        });
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The columns a text's ink covers.
    fn ink_columns(text: &str) -> Vec<i32> {
        let mut cols = std::collections::BTreeSet::new();
        rasterize(text, 16.0, |x, _, c| {
            if c > 0.3 {
                cols.insert(x);
            }
        });
        cols.into_iter().collect()
    }

    /// The blank runs between inked columns, in pixels.
    fn gaps(text: &str) -> Vec<i32> {
        let cols = ink_columns(text);
        cols.windows(2)
            .map(|w| w[1] - w[0] - 1)
            .filter(|&g| g > 0)
            .collect()
    }

    #[test]
    fn glyphs_keep_their_bearings_so_letters_are_evenly_spaced() {
        // Set at the pen without their bearings (plotters' ab_glyph path), "env" at 16 px has e and
        // n touching and 3 blank columns before v ("en v"), "aeirl-d10" two touching pairs. With
        // them, every pair of letters has a blank column between, and a word's are even.
        for text in ["env", "aeirl-d10", "steps"] {
            let g = gaps(text);
            assert_eq!(g.len(), text.chars().count() - 1, "{text}: gaps {g:?}");
        }
        let g = gaps("env");
        assert!(
            g.iter().max().unwrap() - g.iter().min().unwrap() <= 1,
            "env: {g:?}"
        );
        // And a space is wider than any gap inside a word.
        let spaced = gaps("en v");
        assert!(
            *spaced.iter().max().unwrap() >= g.iter().max().unwrap() + 3,
            "{spaced:?}"
        );
    }
}
