//! Figures of points with error bars, curves and bands, optionally coloured by a value (the
//! inertial number, as the paper colours its points), drawn to PNG or SVG; and beside each
//! figure the CSV of what it plots, so that a reader (or a test) can check the picture's
//! data against the table it came from.

use anyhow::{anyhow, Result};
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
    /// Dots instead of circles (a time series of many samples).
    pub dots: bool,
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
        (
            pad(bounds(xs.filter(|v| v.is_finite()))),
            pad(bounds(ys.filter(|v| v.is_finite()))),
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
        let ((x0, x1), (y0, y1)) = self.ranges();
        let mut chart = ChartBuilder::on(&chart_area)
            .caption(&self.title, ("sans-serif", text + 4))
            .margin(15)
            .x_label_area_size(text * 3)
            .y_label_area_size(text * 5)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(failed)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .axis_desc_style(("sans-serif", text))
            .label_style(("sans-serif", text - 3))
            .x_label_formatter(&|v| short(*v))
            .y_label_formatter(&|v| short(*v))
            .draw()
            .map_err(failed)?;
        for band in &self.bands {
            let mut outline: Vec<(f64, f64)> = band.xs.iter().map(|p| (p.0, p.2)).collect();
            outline.extend(band.xs.iter().rev().map(|p| (p.0, p.1)));
            chart
                .draw_series([Polygon::new(outline, BLUE.mix(0.2).filled())])
                .map_err(failed)?
                .label(&band.label)
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], BLUE.mix(0.2).filled())
                });
        }
        for curve in &self.curves {
            let style = curve.colour.stroke_width(2);
            let drawn = if curve.dashed {
                chart
                    .draw_series(DashedLineSeries::new(curve.xy.iter().copied(), 8, 6, style))
                    .map_err(failed)?
            } else {
                chart
                    .draw_series(LineSeries::new(curve.xy.iter().copied(), style))
                    .map_err(failed)?
            };
            // A curve without a label (a second mark of the same kind) stays out of the legend.
            if !curve.label.is_empty() {
                drawn
                    .label(&curve.label)
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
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
        for series in &self.series {
            let bars = series.points.iter().flat_map(|p| {
                let style = colour_of(series, p).mix(0.6).stroke_width(1);
                [
                    PathElement::new([(p.x - p.x_err, p.y), (p.x + p.x_err, p.y)], style),
                    PathElement::new([(p.x, p.y - p.y_err), (p.x, p.y + p.y_err)], style),
                ]
            });
            chart.draw_series(bars).map_err(failed)?;
            let (hollow, dots) = (series.hollow, series.dots);
            let drawn = chart
                .draw_series(series.points.iter().map(|p| {
                    let colour = colour_of(series, p);
                    let style = if hollow {
                        colour.stroke_width(2)
                    } else {
                        colour.filled()
                    };
                    Circle::new((p.x, p.y), if dots { 1 } else { 4 }, style)
                }))
                .map_err(failed)?;
            let colour = series.colour;
            drawn.label(&series.label).legend(move |(x, y)| {
                Circle::new(
                    (x + 10, y),
                    4,
                    if hollow {
                        colour.stroke_width(2)
                    } else {
                        colour.filled()
                    },
                )
            });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", text - 3))
            .draw()
            .map_err(failed)?;
        if let (Some(bar), Some((lo, hi))) = (bar_area, colours) {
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
                .y_label_formatter(&|v| short(*v))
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

/// Compact tick labels: `0.012`, `1.5e4`.
fn short(v: f64) -> String {
    // Sums that should cancel leave 1e-17 where the axis crosses zero.
    if v.abs() < 1e-14 {
        "0".into()
    } else if (1e-2..1e4).contains(&v.abs()) {
        let text = format!("{v:.4}");
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.2e}")
    }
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
        (560 * self.columns as u32, 60 + 440 * rows)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let failed = |error: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{error}");
        root.fill(&WHITE).map_err(failed)?;
        let root = root
            .titled(&self.title, ("sans-serif", 24))
            .map_err(failed)?;
        let rows = self.figures.len().div_ceil(self.columns);
        for (figure, area) in self
            .figures
            .iter()
            .zip(root.split_evenly((rows, self.columns)))
        {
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
