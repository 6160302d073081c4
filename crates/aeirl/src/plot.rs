//! Line plots as PNG with no font or system dependency: an RGB canvas, lines, translucent bands, and a
//! built-in 5x7 pixel font for labels. Enough for training curves (mean line, +-std band, one panel per
//! task, one colour per algorithm) and scatter plots (t-SNE embeddings).

use anyhow::{Context, Result};
use std::path::Path;

pub type Rgb = [u8; 3];

/// Distinct line colours.
pub const PALETTE: [Rgb; 12] = [
    [0, 114, 178],
    [213, 94, 0],
    [0, 158, 115],
    [204, 121, 167],
    [230, 159, 0],
    [86, 180, 233],
    [120, 120, 120],
    [0, 0, 0],
    [140, 40, 40],
    [100, 60, 160],
    [150, 150, 0],
    [0, 90, 60],
];

pub struct Canvas {
    pub width: usize,
    pub height: usize,
    pixels: Vec<Rgb>,
}

impl Canvas {
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            pixels: vec![[255, 255, 255]; width * height],
        }
    }

    pub fn get(&self, x: usize, y: usize) -> Rgb {
        self.pixels[y * self.width + x]
    }

    /// Blends `c` over the pixel with opacity `alpha` (clipped to the canvas).
    pub fn blend(&mut self, x: i64, y: i64, c: Rgb, alpha: f32) {
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return;
        }
        let p = &mut self.pixels[y as usize * self.width + x as usize];
        for k in 0..3 {
            p[k] = (p[k] as f32 * (1.0 - alpha) + c[k] as f32 * alpha).round() as u8;
        }
    }

    /// A line two pixels wide from (x0, y0) to (x1, y1).
    pub fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: Rgb) {
        let n = (x1 - x0).abs().max((y1 - y0).abs()).ceil().max(1.0) as usize;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let (x, y) = (x0 + (x1 - x0) * t, y0 + (y1 - y0) * t);
            for (dx, dy) in [(0, 0), (1, 0), (0, 1)] {
                self.blend(x.round() as i64 + dx, y.round() as i64 + dy, c, 1.0);
            }
        }
    }

    /// Fills the vertical span between `lo` and `hi` at every column from `x0` to `x1`, with the
    /// bounds interpolated linearly (a band between two polylines' consecutive points).
    pub fn band(
        &mut self,
        x0: f64,
        x1: f64,
        (lo0, hi0): (f64, f64),
        (lo1, hi1): (f64, f64),
        c: Rgb,
    ) {
        let (a, b) = (x0.round() as i64, x1.round() as i64);
        // The right end column belongs to the next segment, so adjacent bands do not overlap.
        let last = if a == b { a } else { a.max(b) - 1 };
        for x in a.min(b)..=last {
            let t = if b == a {
                0.0
            } else {
                (x - a) as f64 / (b - a) as f64
            };
            let (lo, hi) = (lo0 + (lo1 - lo0) * t, hi0 + (hi1 - hi0) * t);
            for y in lo.min(hi).round() as i64..=lo.max(hi).round() as i64 {
                self.blend(x, y, c, 0.2);
            }
        }
    }

    pub fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        for x in x0..=x1 {
            self.blend(x, y0, c, 1.0);
            self.blend(x, y1, c, 1.0);
        }
        for y in y0..=y1 {
            self.blend(x0, y, c, 1.0);
            self.blend(x1, y, c, 1.0);
        }
    }

    /// A translucent dot of radius 2 centred at (x, y).
    pub fn dot(&mut self, x: f64, y: f64, c: Rgb) {
        let (cx, cy) = (x.round() as i64, y.round() as i64);
        for dy in -2i64..=2 {
            for dx in -2i64..=2 {
                if dx * dx + dy * dy <= 4 {
                    self.blend(cx + dx, cy + dy, c, 0.6);
                }
            }
        }
    }

    /// Text in the built-in 5x7 font (lower-cased; unknown characters become boxes), top-left at (x, y).
    pub fn text(&mut self, x: i64, y: i64, s: &str, c: Rgb) {
        for (i, ch) in s.chars().enumerate() {
            let rows = glyph(ch.to_ascii_lowercase());
            for (r, bits) in rows.iter().enumerate() {
                for col in 0..5 {
                    if bits & (0b10000 >> col) != 0 {
                        self.blend(x + i as i64 * 6 + col, y + r as i64, c, 1.0);
                    }
                }
            }
        }
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        let file = std::fs::File::create(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        let mut encoder = png::Encoder::new(
            std::io::BufWriter::new(file),
            self.width as u32,
            self.height as u32,
        );
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        let data: Vec<u8> = self.pixels.iter().flatten().copied().collect();
        writer.write_image_data(&data)?;
        Ok(())
    }
}

/// The width in pixels of a label.
pub fn text_width(s: &str) -> i64 {
    s.chars().count() as i64 * 6
}

/// 5x7 glyphs, one row per entry, bit 4 = leftmost column.
fn glyph(c: char) -> [u8; 7] {
    match c {
        '0' => [14, 17, 19, 21, 25, 17, 14],
        '1' => [4, 12, 4, 4, 4, 4, 14],
        '2' => [14, 17, 1, 2, 4, 8, 31],
        '3' => [30, 1, 1, 14, 1, 1, 30],
        '4' => [2, 6, 10, 18, 31, 2, 2],
        '5' => [31, 16, 30, 1, 1, 17, 14],
        '6' => [6, 8, 16, 30, 17, 17, 14],
        '7' => [31, 1, 2, 4, 8, 8, 8],
        '8' => [14, 17, 17, 14, 17, 17, 14],
        '9' => [14, 17, 17, 15, 1, 2, 12],
        'a' => [0, 0, 14, 1, 15, 17, 15],
        'b' => [16, 16, 22, 25, 17, 17, 30],
        'c' => [0, 0, 14, 16, 16, 17, 14],
        'd' => [1, 1, 13, 19, 17, 17, 15],
        'e' => [0, 0, 14, 17, 31, 16, 14],
        'f' => [6, 9, 8, 28, 8, 8, 8],
        'g' => [0, 15, 17, 17, 15, 1, 14],
        'h' => [16, 16, 22, 25, 17, 17, 17],
        'i' => [4, 0, 12, 4, 4, 4, 14],
        'j' => [2, 0, 6, 2, 2, 18, 12],
        'k' => [16, 16, 18, 20, 24, 20, 18],
        'l' => [12, 4, 4, 4, 4, 4, 14],
        'm' => [0, 0, 26, 21, 21, 17, 17],
        'n' => [0, 0, 22, 25, 17, 17, 17],
        'o' => [0, 0, 14, 17, 17, 17, 14],
        'p' => [0, 0, 30, 17, 30, 16, 16],
        'q' => [0, 0, 13, 19, 15, 1, 1],
        'r' => [0, 0, 22, 25, 16, 16, 16],
        's' => [0, 0, 14, 16, 14, 1, 30],
        't' => [8, 8, 28, 8, 8, 9, 6],
        'u' => [0, 0, 17, 17, 17, 19, 13],
        'v' => [0, 0, 17, 17, 17, 10, 4],
        'w' => [0, 0, 17, 17, 21, 21, 10],
        'x' => [0, 0, 17, 10, 4, 10, 17],
        'y' => [0, 0, 17, 17, 15, 1, 14],
        'z' => [0, 0, 31, 2, 4, 8, 31],
        '-' => [0, 0, 0, 31, 0, 0, 0],
        '_' => [0, 0, 0, 0, 0, 0, 31],
        '.' => [0, 0, 0, 0, 0, 12, 12],
        '+' => [0, 4, 4, 31, 4, 4, 0],
        '=' => [0, 0, 31, 0, 31, 0, 0],
        '(' => [2, 4, 8, 8, 8, 4, 2],
        ')' => [8, 4, 2, 2, 2, 4, 8],
        ':' => [0, 12, 12, 0, 12, 12, 0],
        ' ' => [0; 7],
        _ => [31, 17, 17, 17, 17, 17, 31],
    }
}

/// One line of a panel: its label and (x, mean, std) points.
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64, f64)>,
}

/// A labelled tick value: 1500000 -> "1.5m", 20000 -> "20k".
pub fn tick_label(v: f64) -> String {
    let a = v.abs();
    let (x, unit) = if a >= 1e6 {
        (v / 1e6, "m")
    } else if a >= 1e4 {
        (v / 1e3, "k")
    } else {
        (v, "")
    };
    let s = if (x - x.round()).abs() < 1e-9 {
        format!("{}", x.round() as i64)
    } else {
        format!("{x:.1}")
    };
    format!("{s}{unit}")
}

const PANEL_W: usize = 360;
const PANEL_H: usize = 260;
const MARGIN: usize = 50;
const LEGEND_COLUMN: usize = 140;
/// Pixels from a legend entry's start to its label (the line or dot sits in between).
const LEGEND_MARKER: usize = 20;

/// One panel's box and data ranges: maps data to pixels and draws the frame, title and ticks.
struct Frame {
    x0: f64,
    y0: f64,
    x: (f64, f64),
    y: (f64, f64),
}

impl Frame {
    /// The panel at grid cell (`col`, `row`) over the data ranges, or None without finite data.
    fn new(col: usize, row: usize, x: (f64, f64), y: (f64, f64)) -> Option<Self> {
        if !(x.0.is_finite() && x.1.is_finite() && y.0.is_finite() && y.1.is_finite()) {
            return None;
        }
        let pad = |(lo, hi): (f64, f64)| {
            if hi - lo > 1e-9 {
                (lo, hi)
            } else {
                (lo - 0.5, hi + 0.5)
            }
        };
        Some(Self {
            x0: (MARGIN + col * (PANEL_W + MARGIN)) as f64,
            y0: (MARGIN + row * (PANEL_H + MARGIN)) as f64,
            x: pad(x),
            y: pad(y),
        })
    }

    fn sx(&self, x: f64) -> f64 {
        self.x0 + (x - self.x.0) / (self.x.1 - self.x.0) * PANEL_W as f64
    }

    fn sy(&self, y: f64) -> f64 {
        self.y0 + PANEL_H as f64 - (y - self.y.0) / (self.y.1 - self.y.0) * PANEL_H as f64
    }

    fn draw(&self, c: &mut Canvas, title: &str, x_label: &str) {
        let black = [0, 0, 0];
        let (x0, y0, bottom) = (
            self.x0 as i64,
            self.y0 as i64,
            (self.y0 + PANEL_H as f64) as i64,
        );
        c.rect(x0, y0, x0 + PANEL_W as i64, bottom, black);
        c.text(
            x0 + (PANEL_W as i64 - text_width(title)) / 2,
            y0 - 14,
            title,
            black,
        );
        for k in 0..=4 {
            let f = k as f64 / 4.0;
            let xv = self.x.0 + f * (self.x.1 - self.x.0);
            let yv = self.y.0 + f * (self.y.1 - self.y.0);
            let xl = tick_label(xv);
            c.text(
                self.sx(xv) as i64 - text_width(&xl) / 2,
                bottom + 4,
                &xl,
                black,
            );
            let yl = tick_label(yv);
            c.text(x0 - text_width(&yl) - 3, self.sy(yv) as i64 - 3, &yl, black);
        }
        c.text(
            x0 + (PANEL_W as i64 - text_width(x_label)) / 2,
            bottom + 16,
            x_label,
            black,
        );
    }
}

/// The sorted distinct labels of some panels' series, and the colour of each.
struct Legend {
    labels: Vec<String>,
}

impl Legend {
    fn new(labels: impl Iterator<Item = String>) -> Self {
        let mut labels: Vec<String> = labels.collect();
        labels.sort();
        labels.dedup();
        Self { labels }
    }

    fn colour(&self, label: &str) -> Rgb {
        PALETTE[self.labels.iter().position(|l| l == label).unwrap_or(0) % PALETTE.len()]
    }

    /// Rows the legend takes at a canvas width.
    fn rows(&self, width: usize) -> usize {
        self.labels.len().div_ceil(self.columns(width))
    }

    /// The width of an entry: the marker, the longest label and a gap, at least `LEGEND_COLUMN`.
    fn column_width(&self) -> usize {
        let longest = self.labels.iter().map(|l| text_width(l)).max().unwrap_or(0);
        (LEGEND_MARKER + longest as usize + 12).max(LEGEND_COLUMN)
    }

    fn columns(&self, width: usize) -> usize {
        ((width - MARGIN) / self.column_width()).max(1)
    }

    /// Draws the entries from pixel row `top`: a short line (or a dot) and the label.
    fn draw(&self, c: &mut Canvas, top: i64, dots: bool) {
        let (columns, column_width) = (self.columns(c.width), self.column_width() as i64);
        for (k, label) in self.labels.iter().enumerate() {
            let x = MARGIN as i64 + (k % columns) as i64 * column_width;
            let y = top + (k / columns) as i64 * 12;
            let col = self.colour(label);
            if dots {
                c.dot(x as f64 + 7.0, y as f64 + 3.0, col);
            } else {
                c.line(
                    (x as f64, y as f64 + 3.0),
                    (x as f64 + 14.0, y as f64 + 3.0),
                    col,
                );
            }
            c.text(x + LEGEND_MARKER as i64, y, label, [0, 0, 0]);
        }
    }
}

/// A canvas for `cols` x `rows` panels and a legend.
fn canvas_for(cols: usize, rows: usize, legend: &Legend) -> Canvas {
    let width = cols.max(1) * (PANEL_W + MARGIN) + MARGIN;
    let height = rows.max(1) * (PANEL_H + MARGIN) + MARGIN + 12 * legend.rows(width) + 10;
    Canvas::new(width, height)
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// Panels side by side (one per title), each with its series: the mean as a line and +-std as a band,
/// a shared legend under the panels. Series with the same label share a colour across panels.
pub fn curves(panels: &[(String, Vec<Series>)], x_label: &str, y_label: &str) -> Canvas {
    let legend = Legend::new(
        panels
            .iter()
            .flat_map(|(_, s)| s.iter().map(|s| s.label.clone())),
    );
    let mut c = canvas_for(panels.len(), 1, &legend);
    for (i, (title, series)) in panels.iter().enumerate() {
        let pts = || series.iter().flat_map(|s| s.points.iter());
        let Some(frame) = Frame::new(
            i,
            0,
            range(pts().map(|p| p.0)),
            (
                range(pts().map(|p| p.1 - p.2)).0,
                range(pts().map(|p| p.1 + p.2)).1,
            ),
        ) else {
            continue;
        };
        frame.draw(&mut c, title, x_label);
        if i == 0 {
            c.text(2, 2, y_label, [0, 0, 0]);
        }
        for s in series {
            let col = legend.colour(&s.label);
            for w in s.points.windows(2) {
                let (a, b) = (w[0], w[1]);
                c.band(
                    frame.sx(a.0),
                    frame.sx(b.0),
                    (frame.sy(a.1 - a.2), frame.sy(a.1 + a.2)),
                    (frame.sy(b.1 - b.2), frame.sy(b.1 + b.2)),
                    col,
                );
            }
            for w in s.points.windows(2) {
                c.line(
                    (frame.sx(w[0].0), frame.sy(w[0].1)),
                    (frame.sx(w[1].0), frame.sy(w[1].1)),
                    col,
                );
            }
        }
    }
    legend.draw(&mut c, (PANEL_H + 2 * MARGIN) as i64, false);
    c
}

/// One group of points of a scatter panel.
pub struct Points {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// Scatter panels in a grid of `columns`, a dot per point, one colour per label (shared legend).
pub fn scatter(panels: &[(String, Vec<Points>)], columns: usize) -> Canvas {
    let legend = Legend::new(
        panels
            .iter()
            .flat_map(|(_, g)| g.iter().map(|g| g.label.clone())),
    );
    let columns = columns.clamp(1, panels.len().max(1));
    let rows = panels.len().div_ceil(columns);
    let mut c = canvas_for(columns, rows, &legend);
    for (i, (title, groups)) in panels.iter().enumerate() {
        let pts = || groups.iter().flat_map(|g| g.points.iter());
        let Some(frame) = Frame::new(
            i % columns,
            i / columns,
            range(pts().map(|p| p.0)),
            range(pts().map(|p| p.1)),
        ) else {
            continue;
        };
        frame.draw(&mut c, title, "");
        for g in groups {
            let col = legend.colour(&g.label);
            for &(x, y) in &g.points {
                c.dot(frame.sx(x), frame.sy(y), col);
            }
        }
    }
    legend.draw(&mut c, (rows * (PANEL_H + MARGIN) + MARGIN) as i64, true);
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_read_well() {
        assert_eq!(tick_label(1_500_000.0), "1.5m");
        assert_eq!(tick_label(20_000.0), "20k");
        assert_eq!(tick_label(250.0), "250");
        assert_eq!(tick_label(-3.5), "-3.5");
    }

    #[test]
    fn curves_draw_lines_bands_and_labels_and_save_as_png() {
        let series = vec![
            Series {
                label: "aeirl".into(),
                points: vec![(0.0, 0.0, 0.0), (1e6, 3000.0, 200.0)],
            },
            Series {
                label: "gail".into(),
                points: vec![(0.0, 100.0, 50.0), (1e6, 1000.0, 100.0)],
            },
        ];
        let c = curves(&[("hopper".into(), series)], "env steps", "return");
        let coloured = |rgb: Rgb| (0..c.height).any(|y| (0..c.width).any(|x| c.get(x, y) == rgb));
        assert!(
            coloured(PALETTE[0]) && coloured(PALETTE[1]),
            "both lines drawn"
        );
        // A band pixel: a light tint of a palette colour, neither white nor the full colour.
        let tinted = (0..c.height).any(|y| {
            (0..c.width).any(|x| {
                let p = c.get(x, y);
                p != [255, 255, 255] && p != PALETTE[0] && p[2] > 200 && p[0] < 255
            })
        });
        assert!(tinted, "a +-std band");
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("c.png");
        c.save(&file).unwrap();
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&file).unwrap()));
        let reader = decoder.read_info().unwrap();
        assert_eq!(
            (reader.info().width as usize, reader.info().height as usize),
            (c.width, c.height)
        );
    }

    #[test]
    fn legend_entries_are_wide_enough_for_their_longest_label() {
        let short = Legend::new(["aeirl".to_string(), "gail".to_string()].into_iter());
        assert_eq!(short.column_width(), LEGEND_COLUMN);
        let long_label = "aeirl optimizer.gamma=0.9999";
        let long = Legend::new(["bc".to_string(), long_label.to_string()].into_iter());
        // The marker and the label fit before the next entry starts.
        assert!(long.column_width() as i64 > (LEGEND_MARKER as i64) + text_width(long_label));
        assert_eq!(
            long.rows(MARGIN + long.column_width()),
            2,
            "one entry per row"
        );
    }

    #[test]
    fn scatter_draws_each_group_in_its_colour_in_a_grid() {
        let group = |label: &str, at: f64| Points {
            label: label.into(),
            points: (0..20).map(|i| (at + i as f64, at - i as f64)).collect(),
        };
        let panels: Vec<(String, Vec<Points>)> = (0..3)
            .map(|k| {
                (
                    format!("p{k}"),
                    vec![group("expert", 0.0), group("policy", 50.0)],
                )
            })
            .collect();
        let c = scatter(&panels, 2);
        // Two columns, two rows of panels.
        assert_eq!(c.width, 2 * (PANEL_W + MARGIN) + MARGIN);
        assert!(c.height > 2 * (PANEL_H + MARGIN));
        // A dot pixel drawn once: the colour at opacity 0.6 over white.
        let near = |rgb: Rgb| {
            let tint: Rgb = rgb.map(|v| (255.0 * 0.4 + v as f32 * 0.6).round() as u8);
            (0..c.height).any(|y| (0..c.width).any(|x| c.get(x, y) == tint))
        };
        assert!(near(PALETTE[0]) && near(PALETTE[1]), "both groups drawn");
    }
}
