//! Figures with `plotters`: training curves (mean line and +-std band per series, one panel per
//! task) and scatter plots (t-SNE embeddings), panels in a grid (three columns fit six tasks), one
//! colour per label shared by every panel, a legend under the panels. Each figure is saved as PNG
//! and, beside it, as SVG for papers. Text is set in DejaVu Sans, embedded in the binary (no system
//! font needed).

mod glyphs;

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;

/// Distinct line colours (Okabe-Ito first, then darker ones).
pub const PALETTE: [(u8, u8, u8); 12] = [
    (0, 114, 178),
    (213, 94, 0),
    (0, 158, 115),
    (204, 121, 167),
    (230, 159, 0),
    (86, 180, 233),
    (120, 120, 120),
    (0, 0, 0),
    (140, 40, 40),
    (100, 60, 160),
    (150, 150, 0),
    (0, 90, 60),
];

const FONT: &str = "sans-serif";
const PANEL_W: u32 = 440;
const PANEL_H: u32 = 320;
const LEGEND_ROW: u32 = 26;
const LEGEND_ENTRY_MIN: u32 = 150;

/// DejaVu Sans, embedded.
const FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Registers the embedded font with plotters (once per process).
fn fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold] {
            if plotters::style::register_font(FONT, style, FONT_BYTES).is_err() {
                tracing::warn!("the embedded font did not load; figures will have no text");
            }
        }
    });
}

/// One line of a panel: its label and (x, y, band low, band high) points; the band is drawn
/// shaded around the line (a mean's ± std, or a confidence interval).
#[derive(Clone)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// (x, mean, std) points as [`Series`] points with a ± std band.
pub fn std_band(points: impl IntoIterator<Item = (f64, f64, f64)>) -> Vec<(f64, f64, f64, f64)> {
    points
        .into_iter()
        .map(|(x, m, sd)| (x, m, m - sd, m + sd))
        .collect()
}

/// One group of points of a scatter panel.
#[derive(Clone)]
pub struct Points {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// A labelled tick value: 1500000 -> "1.5M", 20000 -> "20k".
pub fn tick_label(v: f64) -> String {
    let a = v.abs();
    let (x, unit) = if a >= 1e6 {
        (v / 1e6, "M")
    } else if a >= 1e4 {
        (v / 1e3, "k")
    } else {
        (v, "")
    };
    let s = if (x - x.round()).abs() < 1e-9 {
        format!("{}", x.round() as i64)
    } else if a < 1.0 {
        // Three decimals at most, no trailing zeros: 0.8, 0.025.
        format!("{x:.3}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        format!("{x:.1}")
    };
    format!("{s}{unit}")
}

enum Kind {
    Curves {
        panels: Vec<(String, Vec<Series>)>,
        x_label: String,
        y_label: String,
        log_x: bool,
    },
    Scatter {
        panels: Vec<(String, Vec<Points>)>,
    },
}

/// A figure, ready to save.
pub struct Figure {
    kind: Kind,
    columns: usize,
    labels: Vec<String>,
}

/// Panels in a grid (up to three per row), each with its series: the mean as a line, +-std as a
/// band; series with the same label share a colour across panels.
pub fn curves(panels: &[(String, Vec<Series>)], x_label: &str, y_label: &str) -> Figure {
    let labels = unique(panels.iter().flat_map(|(_, s)| s.iter().map(|s| &s.label)));
    let panels = panels.to_vec();
    Figure {
        columns: panels.len().clamp(1, 3),
        kind: Kind::Curves {
            panels,
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_x: false,
        },
        labels,
    }
}

/// Scatter panels in a grid of `columns`, a dot per point, one colour per label.
pub fn scatter(panels: &[(String, Vec<Points>)], columns: usize) -> Figure {
    let labels = unique(panels.iter().flat_map(|(_, g)| g.iter().map(|g| &g.label)));
    let panels = panels.to_vec();
    Figure {
        columns: columns.clamp(1, panels.len().max(1)),
        kind: Kind::Scatter { panels },
        labels,
    }
}

/// Labels in first-seen order, each once.
fn unique<'a>(labels: impl Iterator<Item = &'a String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for l in labels {
        if !out.contains(l) {
            out.push(l.clone());
        }
    }
    out
}

/// The (min, max) of finite values, widened when they are all equal (or there are none).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        (hi - lo) * 0.04
    } else {
        lo.abs().max(1.0) * 0.5
    };
    (lo - pad, hi + pad)
}

impl Figure {
    /// The curves' x axis on a log scale (points at x <= 0 are left out): for quantities that span
    /// orders of magnitude, such as training seconds of on- and off-policy runs side by side.
    pub fn log_x(mut self) -> Self {
        if let Kind::Curves { log_x, .. } = &mut self.kind {
            *log_x = true;
        }
        self
    }

    fn panel_count(&self) -> usize {
        match &self.kind {
            Kind::Curves { panels, .. } => panels.len(),
            Kind::Scatter { panels } => panels.len(),
        }
    }

    fn colour(&self, label: &str) -> RGBColor {
        let i = self.labels.iter().position(|l| l == label).unwrap_or(0);
        let (r, g, b) = PALETTE[i % PALETTE.len()];
        RGBColor(r, g, b)
    }

    /// Legend entries per row and rows, for a figure `width` wide.
    fn legend_layout(&self, width: u32) -> (u32, u32, u32) {
        let longest = self
            .labels
            .iter()
            .map(|l| l.chars().count())
            .max()
            .unwrap_or(0) as u32;
        let entry = (40 + 8 * longest).max(LEGEND_ENTRY_MIN);
        let per_row = ((width - 40) / entry).max(1);
        let rows = (self.labels.len() as u32).div_ceil(per_row);
        (entry, per_row, rows)
    }

    /// The figure's size in pixels.
    pub fn size(&self) -> (u32, u32) {
        let cols = self.columns as u32;
        let rows = self.panel_count().div_ceil(self.columns).max(1) as u32;
        let width = cols * PANEL_W;
        let (_, _, legend_rows) = self.legend_layout(width);
        (width, rows * PANEL_H + legend_rows * LEGEND_ROW + 16)
    }

    /// Writes the figure as PNG at `png` and as SVG beside it (same name, `.svg`).
    pub fn save(&self, png: &Path) -> Result<()> {
        fonts();
        let size = self.size();
        {
            let root = glyphs::Bearings(BitMapBackend::new(png, size)).into_drawing_area();
            self.draw(&root)
                .map_err(|e| anyhow!("cannot draw {}: {e}", png.display()))?;
        }
        let svg = png.with_extension("svg");
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        self.draw(&root)
            .map_err(|e| anyhow!("cannot draw {}: {e}", svg.display()))?;
        Ok(())
    }

    /// The figure as SVG text (what [`save`](Self::save) writes beside the PNG).
    pub fn svg(&self) -> Result<String> {
        fonts();
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, self.size()).into_drawing_area();
            self.draw(&root).map_err(|e| anyhow!("cannot draw: {e}"))?;
        }
        Ok(out)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let (width, height) = self.size();
        let (entry, per_row, legend_rows) = self.legend_layout(width);
        let (grid, legend) = root.split_vertically(height - legend_rows * LEGEND_ROW - 16);
        let rows = self.panel_count().div_ceil(self.columns).max(1);
        let cells = grid.split_evenly((rows, self.columns));
        match &self.kind {
            Kind::Curves {
                panels,
                x_label,
                y_label,
                log_x,
            } => {
                for ((title, series), cell) in panels.iter().zip(&cells) {
                    self.curve_panel(cell, title, series, (x_label, y_label), *log_x)?;
                }
            }
            Kind::Scatter { panels } => {
                for ((title, groups), cell) in panels.iter().zip(&cells) {
                    self.scatter_panel(cell, title, groups)?;
                }
            }
        }
        // The legend: a line (or dot) in the label's colour, then the label.
        for (i, label) in self.labels.iter().enumerate() {
            let (row, col) = (i as u32 / per_row, i as u32 % per_row);
            let (x, y) = (
                (20 + col * entry) as i32,
                (8 + row * LEGEND_ROW) as i32 + 10,
            );
            let colour = self.colour(label);
            match self.kind {
                Kind::Curves { .. } => legend.draw(&PathElement::new(
                    vec![(x, y), (x + 24, y)],
                    colour.stroke_width(3),
                ))?,
                Kind::Scatter { .. } => {
                    legend.draw(&Circle::new((x + 12, y), 5, colour.filled()))?
                }
            }
            legend.draw(&Text::new(
                label.clone(),
                (x + 32, y - 8),
                (FONT, 16).into_font().color(&BLACK),
            ))?;
        }
        root.present()
    }

    fn curve_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        title: &str,
        series: &[Series],
        labels: (&str, &str),
        log_x: bool,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        // Only the points the axis can show: finite, and positive on a log axis.
        let series: Vec<Series> = series
            .iter()
            .map(|s| Series {
                label: s.label.clone(),
                points: s
                    .points
                    .iter()
                    .copied()
                    .filter(|p| [p.0, p.1, p.2, p.3].iter().all(|v| v.is_finite()))
                    .filter(|p| !log_x || p.0 > 0.0)
                    .collect(),
            })
            .collect();
        let pts = || series.iter().flat_map(|s| s.points.iter());
        let y = range(pts().flat_map(|p| [p.2, p.3]));
        let mut builder = ChartBuilder::on(area);
        builder
            .caption(title, (FONT, 19).into_font())
            .margin(10)
            .x_label_area_size(44)
            .y_label_area_size(64);
        if log_x {
            let (lo, hi) = pts().fold((f64::INFINITY, 0.0_f64), |(lo, hi), p| {
                (lo.min(p.0), hi.max(p.0))
            });
            let (lo, hi) = if lo.is_finite() && hi > lo {
                (lo / 1.1, hi * 1.1)
            } else {
                (1.0, 10.0)
            };
            let chart = builder.build_cartesian_2d((lo..hi).log_scale(), y.0..y.1)?;
            self.curve_lines(chart, &series, labels)
        } else {
            let x = range(pts().map(|p| p.0));
            let chart = builder.build_cartesian_2d(x.0..x.1, y.0..y.1)?;
            self.curve_lines(chart, &series, labels)
        }
    }

    /// A curve panel's mesh, then each series' band and line.
    fn curve_lines<DB: DrawingBackend, X>(
        &self,
        mut chart: ChartContext<'_, DB, Cartesian2d<X, RangedCoordf64>>,
        series: &[Series],
        (x_label, y_label): (&str, &str),
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
    where
        X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    {
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_labels(5)
            .y_labels(6)
            .x_label_formatter(&|v| tick_label(*v))
            .y_label_formatter(&|v| tick_label(*v))
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()?;
        for s in series {
            let colour = self.colour(&s.label);
            let mut band: Vec<(f64, f64)> = s.points.iter().map(|p| (p.0, p.3)).collect();
            band.extend(s.points.iter().rev().map(|p| (p.0, p.2)));
            chart.draw_series(std::iter::once(Polygon::new(
                band,
                colour.mix(0.18).filled(),
            )))?;
            chart.draw_series(LineSeries::new(
                s.points.iter().map(|p| (p.0, p.1)),
                colour.stroke_width(2),
            ))?;
        }
        Ok(())
    }

    fn scatter_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        title: &str,
        groups: &[Points],
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let pts = || groups.iter().flat_map(|g| g.points.iter());
        let x = range(pts().map(|p| p.0));
        let y = range(pts().map(|p| p.1));
        let mut chart = ChartBuilder::on(area)
            .caption(title, (FONT, 17).into_font())
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(44)
            .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
        chart
            .configure_mesh()
            .x_labels(4)
            .y_labels(4)
            .x_label_formatter(&|v| tick_label(*v))
            .y_label_formatter(&|v| tick_label(*v))
            .label_style((FONT, 12))
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(220, 220, 220))
            .draw()?;
        for g in groups {
            let colour = self.colour(&g.label).mix(0.6);
            chart.draw_series(
                g.points
                    .iter()
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .map(|&p| Circle::new(p, 2, colour.filled())),
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_read_well() {
        assert_eq!(tick_label(1_500_000.0), "1.5M");
        assert_eq!(tick_label(20_000.0), "20k");
        assert_eq!(tick_label(250.0), "250");
        assert_eq!(tick_label(-3.5), "-3.5");
        assert_eq!(tick_label(0.025), "0.025");
        assert_eq!(tick_label(0.8), "0.8");
        assert_eq!(tick_label(-0.2), "-0.2");
    }

    fn two_series() -> Vec<Series> {
        vec![
            Series {
                label: "aeirl".into(),
                points: std_band(vec![
                    (0.0, 0.0, 0.0),
                    (5e5, 2000.0, 300.0),
                    (1e6, 3000.0, 200.0),
                ]),
            },
            Series {
                label: "gail".into(),
                points: std_band(vec![(0.0, 100.0, 50.0), (1e6, 1000.0, 100.0)]),
            },
        ]
    }

    #[test]
    fn curves_save_a_png_with_lines_and_bands_and_an_svg_with_the_labels_as_text() {
        let panels: Vec<(String, Vec<Series>)> = [
            "hopper",
            "walker2d",
            "halfcheetah",
            "ant",
            "swimmer",
            "humanoid",
        ]
        .iter()
        .map(|t| (t.to_string(), two_series()))
        .collect();
        let fig = curves(&panels, "env steps", "return");
        // Six tasks: a 3 x 2 grid.
        let (w, h) = fig.size();
        assert_eq!(w, 3 * PANEL_W);
        assert!(h > 2 * PANEL_H);
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("c.png");
        fig.save(&file).unwrap();
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&file).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        assert_eq!((reader.info().width, reader.info().height), (w, h));
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        let pixels: Vec<&[u8]> = buf[..info.buffer_size()].chunks(3).collect();
        let has = |c: (u8, u8, u8)| pixels.iter().any(|p| p[..] == [c.0, c.1, c.2]);
        assert!(has(PALETTE[0]) && has(PALETTE[1]), "both lines drawn");
        // A band pixel: a light tint of the first colour (18% over white).
        let tint = |v: u8| (255.0 * 0.82 + v as f64 * 0.18).round() as i32;
        let band = pixels.iter().any(|p| {
            (p[0] as i32 - tint(PALETTE[0].0)).abs() <= 1
                && (p[1] as i32 - tint(PALETTE[0].1)).abs() <= 1
                && (p[2] as i32 - tint(PALETTE[0].2)).abs() <= 1
        });
        assert!(band, "a +-std band");
        let svg = std::fs::read_to_string(file.with_extension("svg")).unwrap();
        for text in [
            "hopper",
            "humanoid",
            "env steps",
            "return",
            "aeirl",
            "gail",
            "1M",
        ] {
            assert!(
                svg.contains(&format!(">\n{text}\n</text>")),
                "the SVG has the text {text}"
            );
        }
    }

    #[test]
    fn a_log_x_axis_spans_orders_of_magnitude_and_leaves_out_zero() {
        let s = vec![
            Series {
                label: "on-policy".into(),
                points: std_band(vec![
                    (0.0, 900.0, 0.0),
                    (3.0, 1000.0, 5.0),
                    (300.0, 3000.0, 50.0),
                ]),
            },
            Series {
                label: "off-policy".into(),
                points: std_band(vec![(60.0, 1200.0, 10.0), (6000.0, 3500.0, 20.0)]),
            },
        ];
        let fig = curves(&[("hopper".into(), s)], "training seconds", "return").log_x();
        let svg = fig.svg().unwrap();
        // Ticks at powers of ten across the four decades, none at 0 (which a log axis cannot show;
        // the returns stay away from 0, so no y tick is one either).
        for tick in ["10", "100", "1000"] {
            assert!(svg.contains(&format!(">\n{tick}\n</text>")), "tick {tick}");
        }
        assert!(!svg.contains(">\n0\n</text>"), "no tick at 0");
        assert!(svg.contains("training seconds") && svg.contains("off-policy"));
        // The linear figure of the same data has a tick at 0.
        let s = vec![Series {
            label: "a".into(),
            points: std_band(vec![(0.0, 1000.0, 0.0), (6000.0, 3500.0, 20.0)]),
        }];
        let linear = curves(&[("hopper".into(), s)], "training seconds", "return");
        assert!(linear.svg().unwrap().contains(">\n0\n</text>"));
    }

    #[test]
    fn legends_make_room_for_long_labels() {
        let long = "aeirl optimizer.gamma=0.9999";
        let s = vec![
            Series {
                label: "bc".into(),
                points: std_band(vec![(0.0, 1.0, 0.0)]),
            },
            Series {
                label: long.into(),
                points: std_band(vec![(0.0, 2.0, 0.0)]),
            },
        ];
        let fig = curves(&[("hopper".into(), s)], "env steps", "return");
        let (entry, per_row, rows) = fig.legend_layout(fig.size().0);
        assert!(entry >= 8 * long.len() as u32, "{entry}");
        assert_eq!(
            (per_row, rows),
            (1, 2),
            "one entry per row in a one-panel figure"
        );
        assert!(fig.svg().unwrap().contains(long));
    }

    #[test]
    fn scatter_panels_fill_a_grid_with_one_colour_per_group() {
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
        let fig = scatter(&panels, 2);
        let (w, h) = fig.size();
        assert_eq!(w, 2 * PANEL_W);
        assert!(h > 2 * PANEL_H, "two rows");
        let svg = fig.svg().unwrap();
        assert!(svg.contains("p2") && svg.contains("expert") && svg.contains("policy"));
        assert!(
            svg.matches("<circle").count() >= 3 * 40,
            "every point drawn"
        );
    }
}
