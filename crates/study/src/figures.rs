//! Figures of points with error bars, curves and bands, optionally coloured by a value (the
//! inertial number, as the paper colours its points), drawn to PNG or SVG; and beside each
//! figure the CSV of what it plots, so that a reader (or a test) can check the picture's
//! data against the table it came from.

use anyhow::{anyhow, Result};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;
use std::path::Path;

use crate::plot::{bounds, save, Draw};

/// One plotted point: its value, its errors (0 for none) and the value it is coloured by
/// (NaN: the series' colour).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub x_err: f64,
    pub y_err: f64,
    pub colour_value: f64,
}

impl Point {
    pub fn new(x: f64, y: f64) -> Point {
        Point {
            x,
            y,
            x_err: 0.0,
            y_err: 0.0,
            colour_value: f64::NAN,
        }
    }

    pub fn errors(self, x_err: f64, y_err: f64) -> Point {
        Point {
            x_err: if x_err.is_finite() { x_err } else { 0.0 },
            y_err: if y_err.is_finite() { y_err } else { 0.0 },
            ..self
        }
    }

    pub fn coloured(self, value: f64) -> Point {
        Point {
            colour_value: value,
            ..self
        }
    }
}

/// Points of one kind.
pub struct Series {
    pub label: String,
    pub points: Vec<Point>,
    pub colour: RGBColor,
    /// Open circles (a prediction beside a measurement).
    pub hollow: bool,
    /// Dots instead of markers (a time series of many samples).
    pub dots: bool,
    /// The marker's shape: one per geometry where several share a figure.
    pub marker: Marker,
}

/// A point's shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
}

impl Marker {
    /// Shapes in the order series take them.
    pub const ALL: [Marker; 4] = [
        Marker::Circle,
        Marker::Square,
        Marker::Triangle,
        Marker::Diamond,
    ];

    /// The outline of this marker of half-size `r` pixels about `(0, 0)` (none: a circle).
    fn outline(self, r: i32) -> Option<Vec<(i32, i32)>> {
        match self {
            Marker::Circle => None,
            Marker::Square => Some(vec![(-r, -r), (r, -r), (r, r), (-r, r)]),
            Marker::Triangle => Some(vec![(0, -r - 1), (r + 1, r), (-r - 1, r)]),
            Marker::Diamond => Some(vec![(0, -r - 1), (r + 1, 0), (0, r + 1), (-r - 1, 0)]),
        }
    }
}

impl Series {
    /// Filled blue circles: what the figures plot as measured.
    pub fn filled(label: impl Into<String>, points: Vec<Point>) -> Series {
        Series {
            label: label.into(),
            points,
            colour: BLUE,
            hollow: false,
            dots: false,
            marker: Marker::Circle,
        }
    }
}

/// A line through `xy`.
pub struct Curve {
    pub label: String,
    pub xy: Vec<(f64, f64)>,
    pub colour: RGBColor,
    pub dashed: bool,
}

/// A shaded band: `(x, low, high)`.
pub struct Band {
    pub label: String,
    pub xs: Vec<(f64, f64, f64)>,
}

/// One chart.
#[derive(Default)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub curves: Vec<Curve>,
    pub bands: Vec<Band>,
    /// The name of the value points are coloured by, for the colour bar.
    pub colour_label: Option<String>,
    /// The y axis's range where the data's own would not do (points beyond are cut off).
    pub y_range: Option<(f64, f64)>,
    /// A logarithmic x axis (the size ratio's, as the paper draws it); x must be positive.
    pub log_x: bool,
}

/// Charts side by side, `columns` to a row.
pub struct Panels {
    pub title: String,
    pub figures: Vec<Figure>,
    pub columns: usize,
}

impl Figure {
    fn colour_range(&self) -> Option<(f64, f64)> {
        let (lo, hi) = bounds(
            self.series
                .iter()
                .flat_map(|s| &s.points)
                .map(|p| p.colour_value)
                .filter(|v| v.is_finite()),
        );
        (lo <= hi).then_some((lo, if hi > lo { hi } else { lo + 1.0 }))
    }

    /// Axis ranges over every point with its errors, curve and band, padded by 5 %.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let xs = self
            .series
            .iter()
            .flat_map(|s| &s.points)
            .flat_map(|p| [p.x - p.x_err, p.x + p.x_err])
            .chain(self.curves.iter().flat_map(|c| c.xy.iter().map(|p| p.0)))
            .chain(self.bands.iter().flat_map(|b| b.xs.iter().map(|p| p.0)));
        let ys = self
            .series
            .iter()
            .flat_map(|s| &s.points)
            .flat_map(|p| [p.y - p.y_err, p.y + p.y_err])
            .chain(self.curves.iter().flat_map(|c| c.xy.iter().map(|p| p.1)))
            .chain(
                self.bands
                    .iter()
                    .flat_map(|b| b.xs.iter().flat_map(|p| [p.1, p.2])),
            );
        let pad = |(lo, hi): (f64, f64)| {
            if lo > hi {
                return (0.0, 1.0);
            }
            let span = (hi - lo).max(1e-12 * lo.abs().max(hi.abs())).max(1e-300);
            (lo - 0.05 * span, hi + 0.05 * span)
        };
        let x_range = if self.log_x {
            let (lo, hi) = bounds(xs.filter(|v| v.is_finite() && *v > 0.0));
            if lo > hi {
                (0.1, 10.0)
            } else {
                let factor = (hi / lo).powf(0.05).max(1.05);
                (lo / factor, hi * factor)
            }
        } else {
            pad(bounds(xs.filter(|v| v.is_finite())))
        };
        (
            x_range,
            self.y_range
                .unwrap_or_else(|| pad(bounds(ys.filter(|v| v.is_finite())))),
        )
    }

    fn draw_on<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, text: u32) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let failed = |error: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{error}");
        let colours = self.colour_range();
        let (chart_area, bar_area) = match colours {
            Some(_) => {
                let (w, _) = area.dim_in_pixel();
                let (a, b) = area.split_horizontally(w.saturating_sub(170));
                (a, Some(b))
            }
            None => (area.clone(), None),
        };
        let ((x0, x1), y_range) = self.ranges();
        if self.log_x {
            self.draw_chart(
                &chart_area,
                (x0..x1).log_scale(),
                (x0, x1),
                y_range,
                text,
                colours,
            )?;
        } else {
            self.draw_chart(&chart_area, x0..x1, (x0, x1), y_range, text, colours)?;
        }
        if let (Some(bar), Some((lo, hi))) = (bar_area, colours) {
            let bar_ticks = TickFormat::for_axis(lo, hi);
            let mut scale = ChartBuilder::on(&bar)
                .margin_top(60)
                .margin_bottom(text * 3 + 15)
                .margin_right(40)
                .y_label_area_size(75)
                .caption(
                    self.colour_label.as_deref().unwrap_or(""),
                    ("sans-serif", text - 5),
                )
                .build_cartesian_2d(0.0..1.0, lo..hi)
                .map_err(failed)?;
            scale
                .configure_mesh()
                .disable_x_mesh()
                .disable_x_axis()
                .y_label_style(("sans-serif", text - 4))
                .y_label_formatter(&|v| bar_ticks.format(*v))
                .draw()
                .map_err(failed)?;
            let steps = 64;
            scale
                .draw_series((0..steps).map(|k| {
                    let a = lo + (hi - lo) * k as f64 / steps as f64;
                    let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
                    Rectangle::new(
                        [(0.0, a), (1.0, b)],
                        ViridisRGB::get_color_normalized(0.5 * (a + b), lo, hi).filled(),
                    )
                }))
                .map_err(failed)?;
        }
        Ok(())
    }

    /// The chart itself on `chart_area`, its x axis by `x_spec` (linear or logarithmic
    /// over `x0..x1`): bands, curves, points with their errors, the typeset axis labels and
    /// the legend.
    fn draw_chart<DB, XS>(
        &self,
        chart_area: &DrawingArea<DB, Shift>,
        x_spec: XS,
        (x0, x1): (f64, f64),
        (y0, y1): (f64, f64),
        text: u32,
        colours: Option<(f64, f64)>,
    ) -> Result<()>
    where
        DB: DrawingBackend,
        DB::ErrorType: 'static,
        XS: AsRangedCoord<Value = f64>,
        XS::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    {
        let failed = |error: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{error}");
        let mut chart = ChartBuilder::on(chart_area)
            .margin(15)
            // Room above the plot for the y axis's label, which reads horizontally there.
            .margin_top(text * 2)
            .x_label_area_size(text * 3)
            .y_label_area_size(text * 4)
            .build_cartesian_2d(x_spec, y0..y1)
            .map_err(failed)?;
        let (x_ticks, y_ticks) = (TickFormat::for_axis(x0, x1), TickFormat::for_axis(y0, y1));
        chart
            .configure_mesh()
            .light_line_style(TRANSPARENT)
            .bold_line_style(BLACK.mix(0.08))
            .label_style(("sans-serif", text - 3))
            .x_label_formatter(&|v| x_ticks.format(*v))
            .y_label_formatter(&|v| y_ticks.format(*v))
            .draw()
            .map_err(failed)?;
        let mut legend: Vec<(Swatch, &str)> = Vec::new();
        let band_colour = BLUE.mix(0.2);
        for band in &self.bands {
            let mut outline: Vec<(f64, f64)> = band.xs.iter().map(|p| (p.0, p.2)).collect();
            outline.extend(band.xs.iter().rev().map(|p| (p.0, p.1)));
            chart
                .draw_series([Polygon::new(outline, band_colour.filled())])
                .map_err(failed)?;
            legend.push((Swatch::Band, &band.label));
        }
        for curve in &self.curves {
            let style = curve.colour.stroke_width(2);
            if curve.dashed {
                chart
                    .draw_series(DashedLineSeries::new(curve.xy.iter().copied(), 8, 6, style))
                    .map_err(failed)?;
            } else {
                chart
                    .draw_series(LineSeries::new(curve.xy.iter().copied(), style))
                    .map_err(failed)?;
            }
            // A curve without a label (a second mark of the same kind) stays out of the legend.
            if !curve.label.is_empty() {
                let (colour, dashed) = (curve.colour, curve.dashed);
                legend.push((Swatch::Line { colour, dashed }, &curve.label));
            }
        }
        let colour_of = |s: &Series, p: &Point| -> RGBColor {
            match colours {
                Some((lo, hi)) if p.colour_value.is_finite() => {
                    ViridisRGB::get_color_normalized(p.colour_value, lo, hi)
                }
                _ => s.colour,
            }
        };
        // Points beyond a set y range are left out, and counted in the legend: plotters would
        // draw them on the axis's edge, where they would read as values.
        let in_range = |p: &&Point| self.y_range.is_none_or(|(lo, hi)| (lo..=hi).contains(&p.y));
        let off_scale = self
            .series
            .iter()
            .flat_map(|s| &s.points)
            .filter(|p| !in_range(p))
            .count();
        let off_scale_note = format!("{off_scale} points off the scale (in the figure's CSV)");
        for series in &self.series {
            let points: Vec<&Point> = series.points.iter().filter(in_range).collect();
            let bars = points.iter().flat_map(|p| {
                let style = colour_of(series, p).mix(0.6).stroke_width(1);
                [
                    PathElement::new([(p.x - p.x_err, p.y), (p.x + p.x_err, p.y)], style),
                    PathElement::new([(p.x, p.y - p.y_err), (p.x, p.y + p.y_err)], style),
                ]
            });
            chart.draw_series(bars).map_err(failed)?;
            let (hollow, dots, marker) = (series.hollow, series.dots, series.marker);
            let style = |p: &Point| {
                let colour = colour_of(series, p);
                if hollow {
                    colour.stroke_width(2)
                } else {
                    colour.filled()
                }
            };
            match marker.outline(4).filter(|_| !dots) {
                None => chart
                    .draw_series(
                        points
                            .iter()
                            .map(|p| Circle::new((p.x, p.y), if dots { 1 } else { 4 }, style(p))),
                    )
                    .map_err(failed)?,
                Some(outline) => chart
                    .draw_series(points.iter().map(|p| {
                        EmptyElement::at((p.x, p.y)) + Polygon::new(outline.clone(), style(p))
                    }))
                    .map_err(failed)?,
            };
            // Points coloured by a value take a neutral swatch: their shape is what it names.
            let by_value =
                colours.is_some() && series.points.iter().any(|p| p.colour_value.is_finite());
            let colour = if by_value {
                RGBColor(90, 90, 90)
            } else {
                series.colour
            };
            legend.push((
                Swatch::Marker {
                    colour,
                    hollow,
                    marker,
                },
                &series.label,
            ));
        }
        if off_scale > 0 {
            legend.push((Swatch::Note, &off_scale_note));
        }
        // Axis labels and legend, typeset (subscripts), on the chart's area.
        let base = chart_area.get_base_pixel();
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        let (xr, yr) = (
            xr.start - base.0..xr.end - base.0,
            yr.start - base.1..yr.end - base.1,
        );
        let x_label_width = rich_width(chart_area, &self.x_label, text)?;
        let at = (
            (xr.start + xr.end - x_label_width) / 2,
            yr.end + 2 * text as i32,
        );
        draw_rich(chart_area, &self.x_label, at, text)?;
        let at = (
            (xr.start - 4 * text as i32).max(2),
            yr.start - 7 * text as i32 / 4,
        );
        draw_rich(chart_area, &self.y_label, at, text)?;
        let data: Vec<(i32, i32)> = self
            .series
            .iter()
            .flat_map(|s| &s.points)
            .filter(in_range)
            .map(|p| (p.x, p.y))
            .chain(self.curves.iter().flat_map(|c| c.xy.iter().copied()))
            .chain(
                self.bands
                    .iter()
                    .flat_map(|b| b.xs.iter().map(|p| (p.0, p.1))),
            )
            .map(|xy| chart.backend_coord(&xy))
            .map(|(x, y)| (x - base.0, y - base.1))
            .collect();
        draw_legend(chart_area, &legend, (xr, yr), &data, text - 3)?;
        Ok(())
    }

    /// The plotted points, one row each: series, x, y and their errors, the colour value.
    fn data_rows(&self) -> Vec<String> {
        self.series
            .iter()
            .flat_map(|s| {
                s.points.iter().map(move |p| {
                    format!(
                        "{},{:e},{:e},{:e},{:e},{:e}",
                        s.label.replace(',', ";"),
                        p.x,
                        p.y,
                        p.x_err,
                        p.y_err,
                        p.colour_value
                    )
                })
            })
            .collect()
    }
}

/// How an axis writes its ticks: one format for all of them, fixed decimals where the
/// values are of everyday size, else a mantissa with the axis's common power of ten.
struct TickFormat {
    decimals: usize,
    /// The power of ten the ticks are written in (`2.5e-3`), or none.
    exponent: Option<i32>,
}

impl TickFormat {
    /// The format for an axis from `lo` to `hi`, with decimals enough for its tick spacing
    /// (plotters puts about ten ticks on an axis, on 1-, 2- or 5-steps).
    fn for_axis(lo: f64, hi: f64) -> TickFormat {
        let largest = lo.abs().max(hi.abs());
        let step = ((hi - lo) / 10.0).abs().max(f64::MIN_POSITIVE);
        let exponent = (!(1e-2..1e4).contains(&largest) && largest > 0.0)
            .then(|| largest.log10().floor() as i32);
        let scaled_step = step / 10f64.powi(exponent.unwrap_or(0));
        let decimals = (-scaled_step.log10().floor()).clamp(0.0, 6.0) as usize;
        TickFormat { decimals, exponent }
    }

    fn format(&self, v: f64) -> String {
        let scale = 10f64.powi(self.exponent.unwrap_or(0));
        let mut text = format!("{:.*}", self.decimals, v / scale);
        // Sums that should cancel leave -0.00 where the axis crosses zero.
        if text
            .trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
        {
            text = format!("{:.*}", self.decimals, 0.0);
        }
        // A typeset minus, not a hyphen.
        let text = text.replace('-', "−");
        match self.exponent {
            Some(e) => format!("{text}e{e}").replace('-', "−"),
            None => text,
        }
    }
}

/// A legend entry's sample of what it names.
enum Swatch {
    /// A line of text alone.
    Note,
    Band,
    Line {
        colour: RGBColor,
        dashed: bool,
    },
    Marker {
        colour: RGBColor,
        hollow: bool,
        marker: Marker,
    },
}

/// The text of `label` in pieces, each with whether it is a subscript: `F_seg`, `m_i g_z`,
/// `V_{i,j}` as the paper typesets them (`_` then letters and digits, or `_{...}`).
fn subscripts(label: &str) -> Vec<(String, bool)> {
    let mut pieces: Vec<(String, bool)> = vec![(String::new(), false)];
    let mut chars = label.chars().peekable();
    while let Some(c) = chars.next() {
        let starts = c == '_'
            && chars
                .peek()
                .is_some_and(|n| n.is_alphanumeric() || *n == '{');
        if !starts {
            pieces.last_mut().expect("one piece").0.push(c);
            continue;
        }
        let mut sub = String::new();
        if chars.peek() == Some(&'{') {
            chars.next();
            sub.extend(chars.by_ref().take_while(|&n| n != '}'));
        } else {
            while let Some(&n) = chars.peek().filter(|n| n.is_alphanumeric()) {
                sub.push(n);
                chars.next();
            }
        }
        pieces.push((sub, true));
        pieces.push((String::new(), false));
    }
    pieces.retain(|(text, _)| !text.is_empty());
    pieces
}

/// The combining dot above of `γ̇`.
const OVERDOT: char = '\u{307}';

fn font(size: u32, subscript: bool) -> TextStyle<'static> {
    ("sans-serif", if subscript { size * 7 / 10 } else { size })
        .into_font()
        .color(&BLACK)
}

/// The width in pixels of `label` typeset at `size`.
fn rich_width<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    label: &str,
    size: u32,
) -> Result<i32>
where
    DB::ErrorType: 'static,
{
    let mut width = 0;
    for (text, sub) in subscripts(label) {
        let bare: String = text.chars().filter(|&c| c != OVERDOT).collect();
        let (w, _) = area
            .estimate_text_size(&bare, &font(size, sub))
            .map_err(|e| anyhow!("{e}"))?;
        width += w as i32;
    }
    Ok(width)
}

/// Draws `label` typeset at `size` with its top left at `at`. A combining overdot (U+0307,
/// as in `γ̇`) is drawn over the glyph before it: the font renderer does not place marks.
fn draw_rich<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    label: &str,
    at: (i32, i32),
    size: u32,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let failed = |error: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{error}");
    let width = |text: &str, style: &TextStyle| -> Result<i32> {
        Ok(area.estimate_text_size(text, style).map_err(failed)?.0 as i32)
    };
    let mut x = at.0;
    for (text, sub) in subscripts(label) {
        let style = font(size, sub);
        let piece_size = if sub { size * 7 / 10 } else { size };
        let y = at.1 + if sub { (size * 7 / 20) as i32 } else { 0 };
        // Widths are the glyphs' advances, spaces included.
        let bare: String = text.chars().filter(|&c| c != OVERDOT).collect();
        area.draw_text(&bare, &style, (x, y)).map_err(failed)?;
        // Each overdot sits over the middle of the glyph it follows.

        for (k, _) in text.match_indices(OVERDOT) {
            let before: String = text[..k].chars().filter(|&c| c != OVERDOT).collect();
            let mut base = before.clone();
            base.pop();
            let centre = x + (width(&before, &style)? + width(&base, &style)?) / 2;
            // plotters draws a text's top a little above `y`: the dot sits just over the x-height.
            let dot = (
                centre + piece_size as i32 / 12,
                y - (piece_size / 10) as i32,
            );
            area.draw(&Rectangle::new(
                [(dot.0 - 1, dot.1 - 1), (dot.0 + 1, dot.1 + 1)],
                BLACK.filled(),
            ))
            .map_err(failed)?;
        }
        x += width(&bare, &style)?;
    }
    Ok(())
}

/// Draws the legend in the corner of the plot `(xs, ys)` (pixels of `area`) that covers the
/// fewest of the points `data`: legends stay clear of what they explain.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(Swatch, &str)],
    (xs, ys): (std::ops::Range<i32>, std::ops::Range<i32>),
    data: &[(i32, i32)],
    size: u32,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let failed = |error: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{error}");
    let entries: Vec<&(Swatch, &str)> = entries.iter().filter(|(_, l)| !l.is_empty()).collect();
    if entries.is_empty() {
        return Ok(());
    }
    let line = size as i32 + 6;
    let mut text_width = 0;
    for (_, label) in &entries {
        text_width = text_width.max(rich_width(area, label, size)?);
    }
    let (w, h) = (text_width + 44, line * entries.len() as i32 + 8);
    let pad = 8;
    let corners = [
        (xs.start + pad, ys.start + pad),
        (xs.end - pad - w, ys.start + pad),
        (xs.end - pad - w, ys.end - pad - h),
        (xs.start + pad, ys.end - pad - h),
    ];
    let covered = |&(x, y): &(i32, i32)| {
        data.iter()
            .filter(|p| (x - 6..x + w + 6).contains(&p.0) && (y - 6..y + h + 6).contains(&p.1))
            .count()
    };
    let (x, y) = *corners
        .iter()
        .min_by_key(|c| covered(c))
        .expect("four corners");
    area.draw(&Rectangle::new(
        [(x, y), (x + w, y + h)],
        WHITE.mix(0.9).filled(),
    ))
    .map_err(failed)?;
    area.draw(&Rectangle::new([(x, y), (x + w, y + h)], BLACK.mix(0.5)))
        .map_err(failed)?;
    for (k, (swatch, label)) in entries.iter().enumerate() {
        let (sx, sy) = (x + 8, y + 4 + line * k as i32 + line / 2);
        match *swatch {
            Swatch::Note => {}
            Swatch::Band => area
                .draw(&Rectangle::new(
                    [(sx, sy - 5), (sx + 24, sy + 5)],
                    BLUE.mix(0.2).filled(),
                ))
                .map_err(failed)?,
            Swatch::Line { colour, dashed } => {
                let style = colour.stroke_width(2);
                let pieces: &[(i32, i32)] = if dashed {
                    &[(0, 9), (15, 24)]
                } else {
                    &[(0, 24)]
                };
                for &(a, b) in pieces {
                    area.draw(&PathElement::new([(sx + a, sy), (sx + b, sy)], style))
                        .map_err(failed)?;
                }
            }
            Swatch::Marker {
                colour,
                hollow,
                marker,
            } => {
                let style = if hollow {
                    colour.stroke_width(2)
                } else {
                    colour.filled()
                };
                match marker.outline(4) {
                    None => area.draw(&Circle::new((sx + 12, sy), 4, style)),
                    Some(outline) => {
                        area.draw(&(EmptyElement::at((sx + 12, sy)) + Polygon::new(outline, style)))
                    }
                }
                .map_err(failed)?;
            }
        }
        draw_rich(area, label, (sx + 32, sy - size as i32 / 2 - 1), size)?;
    }
    Ok(())
}

impl Draw for Figure {
    fn size(&self) -> (u32, u32) {
        (1000, 700)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        self.draw_on(&root, 20)?;
        root.present().map_err(|e| anyhow!("{e}"))
    }
}

impl Draw for Panels {
    fn size(&self) -> (u32, u32) {
        let rows = self.figures.len().div_ceil(self.columns) as u32;
        (560 * self.columns as u32, 20 + 440 * rows)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let failed = |error: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{error}");
        root.fill(&WHITE).map_err(failed)?;
        let rows = self.figures.len().div_ceil(self.columns);
        for (k, (figure, area)) in self
            .figures
            .iter()
            .zip(root.split_evenly((rows, self.columns)))
            .enumerate()
        {
            // A panel is named by its letter and what it shows, as a journal's are.
            let letter = char::from(b'a' + (k % 26) as u8);
            let heading = format!("({letter}) {}", figure.title);
            let width = rich_width(&area, &heading, 15)?;
            let (panel_width, _) = area.dim_in_pixel();
            draw_rich(&area, &heading, ((panel_width as i32 - width) / 2, 4), 15)?;
            figure.draw_on(&area, 16)?;
        }
        root.present().map_err(failed)
    }
}

/// Draws `figure` to `stem.png` and/or `stem.svg` and writes `stem.csv`, the points it
/// plots (for `panels`, each panel's under its title). Returns the files written.
pub fn write(
    stem: &Path,
    figures: &[&Figure],
    drawing: &dyn Fn(&Path) -> Result<()>,
    formats: &[&str],
) -> Result<Vec<std::path::PathBuf>> {
    let mut written = Vec::new();
    for format in formats {
        let path = stem.with_extension(format);
        drawing(&path)?;
        written.push(path);
    }
    let mut csv = String::from("figure,series,x,y,x_err,y_err,colour_value\n");
    for figure in figures {
        for row in figure.data_rows() {
            csv.push_str(&format!("{},{row}\n", figure.title.replace(',', ";")));
        }
    }
    let path = stem.with_extension("csv");
    segforce_samplers::write_atomically(&path, csv.as_bytes())?;
    written.push(path);
    Ok(written)
}

/// [`write`] of one figure.
pub fn write_figure(
    stem: &Path,
    figure: &Figure,
    formats: &[&str],
) -> Result<Vec<std::path::PathBuf>> {
    write(stem, &[figure], &|path| save(path, figure), formats)
}

/// [`write`] of panels.
pub fn write_panels(
    stem: &Path,
    panels: &Panels,
    formats: &[&str],
) -> Result<Vec<std::path::PathBuf>> {
    let figures: Vec<&Figure> = panels.figures.iter().collect();
    write(stem, &figures, &|path| save(path, panels), formats)
}
