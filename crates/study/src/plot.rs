//! Plots drawn with `plotters`, to PNG or SVG by the file's extension.
//!
//! Text needs a TrueType font: DejaVu Sans ships inside segforce (`fonts/`, with its
//! licence), drawn by plotters' pure-Rust `ab_glyph` renderer, so that neither the build nor
//! a plot needs a system font or C library; `SEGFORCE_FONT` names another `.ttf`.

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, bail, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use segforce_model::Prediction;

/// DejaVu Sans (Bitstream Vera licence, `fonts/DejaVuSans.LICENSE`).
const FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

const SIZE: (u32, u32) = (900, 600);

/// Draws `F_seg/(m_i g_z)` against `R` with the line `F_seg = m_i g_z` that separates rise
/// from sink, as in the paper's fig. 10, and marks the size ratios `transitions` where the
/// curve crosses it.
pub fn ratio_against_size_ratio(
    path: &Path,
    predictions: &[Prediction],
    transitions: &[f64],
    title: &str,
) -> Result<()> {
    let points = predictions
        .iter()
        .map(|p| p.ratio.map(|ratio| (p.size_ratio, ratio)))
        .collect::<Option<Vec<_>>>()
        .context("--plot needs gravity_z > 0: F_seg/(m_i g_z) is undefined without gravity")?;
    // plotters cannot lay out an axis over an infinite (or overflowing) range.
    if let Some((r, ratio)) = points
        .iter()
        .find(|(r, ratio)| !(r.is_finite() && ratio.is_finite()))
    {
        bail!("--plot: F_seg/(m_i g_z) at R = {r} is {ratio}: a curve with it cannot be drawn");
    }
    let (lo, hi) = bounds(points.iter().map(|p| p.1));
    if !(hi - lo).is_finite() {
        bail!("--plot: F_seg/(m_i g_z) spans {lo:e} to {hi:e}, too wide a range to draw");
    }
    save(
        path,
        &RatioPlot {
            points,
            transitions,
            title,
        },
    )
}

/// Something drawn on a drawing area of any backend.
pub trait Draw {
    /// Its size in pixels.
    fn size(&self) -> (u32, u32);

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

/// Draws `drawing` into `path`, PNG or SVG by its extension.
pub fn save(path: &Path, drawing: &impl Draw) -> Result<()> {
    register_font()?;
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    // Drawn beside the target under a name with the same extension (the PNG encoder goes
    // by it), then renamed: a failed or interrupted plot leaves any earlier file whole.
    let partial = path.with_file_name(format!(
        ".{}.partial.{}",
        path.file_name()
            .map_or("plot".into(), |n| n.to_string_lossy()),
        extension.as_deref().unwrap_or("")
    ));
    let size = drawing.size();
    let drawn = match extension.as_deref() {
        Some("png") => drawing.draw(BitMapBackend::new(&partial, size).into_drawing_area()),
        Some("svg") => drawing.draw(SVGBackend::new(&partial, size).into_drawing_area()),
        _ => bail!("{}: the file name must end in .png or .svg", path.display()),
    }
    .and_then(|()| std::fs::rename(&partial, path).map_err(anyhow::Error::from));
    if drawn.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    drawn.with_context(|| format!("cannot draw {}", path.display()))
}

/// Fig. 10's curve.
struct RatioPlot<'a> {
    points: Vec<(f64, f64)>,
    transitions: &'a [f64],
    title: &'a str,
}

impl Draw for RatioPlot<'_> {
    fn size(&self) -> (u32, u32) {
        SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        draw(root, &self.points, self.transitions, self.title)
    }
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    points: &[(f64, f64)],
    transitions: &[f64],
    title: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    // plotters' errors borrow nothing but are not always Send + Sync; keep their message.
    let failed = |error: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{error}");
    root.fill(&WHITE).map_err(failed)?;
    let (r_min, r_max) = bounds(points.iter().map(|p| p.0));
    let (y_min, y_max) = bounds(points.iter().map(|p| p.1).chain([1.0]));
    let pad = 0.05 * (y_max - y_min).max(1e-3);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(r_min..r_max.max(r_min + 1e-9), (y_min - pad)..(y_max + pad))
        .map_err(failed)?;
    chart
        .configure_mesh()
        .x_desc("size ratio R = d_i / d")
        .y_desc("F_seg / (m_i g_z)")
        .axis_desc_style(("sans-serif", 20))
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(failed)?;
    chart
        .draw_series(DashedLineSeries::new(
            [(r_min, 1.0), (r_max, 1.0)],
            8,
            6,
            BLACK.stroke_width(1),
        ))
        .map_err(failed)?
        .label("F_seg = m_i g_z, dashed: rise above, sink below")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
    chart
        .draw_series(LineSeries::new(
            points.iter().copied(),
            BLUE.stroke_width(2),
        ))
        .map_err(failed)?
        .label("scaling law, Jing et al. (2021)")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    if !transitions.is_empty() {
        let at: Vec<String> = transitions.iter().map(|r| format!("{r:.2}")).collect();
        chart
            .draw_series(
                transitions
                    .iter()
                    .map(|&r| Circle::new((r, 1.0), 6, RED.stroke_width(2))),
            )
            .map_err(failed)?
            .label(format!("rise/sink transition at R = {}", at.join(", ")))
            .legend(|(x, y)| Circle::new((x + 10, y), 6, RED.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .draw()
        .map_err(failed)?;
    root.present().map_err(failed)?;
    Ok(())
}

pub fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// Registers the font for "sans-serif" once per process: the shipped one, or the file
/// `SEGFORCE_FONT` names (its bytes leaked deliberately: plotters keeps fonts as `'static`).
fn register_font() -> Result<()> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            let (bytes, name): (&'static [u8], String) = match std::env::var("SEGFORCE_FONT") {
                Ok(path) => (
                    Box::leak(
                        std::fs::read(&path)
                            .map_err(|e| format!("SEGFORCE_FONT={path}: {e}"))?
                            .into_boxed_slice(),
                    ),
                    path,
                ),
                Err(_) => (FONT, "the shipped DejaVu Sans".into()),
            };
            plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                .map_err(|_| format!("{name} is not a TrueType font"))
        })
        .clone()
        .map_err(|message| anyhow!(message))
}
