//! The paper's figure types, from a run directory (its depth profiles, fig. 3a–e, and its
//! F_seg(t)) or from a campaign's table (figs. 4b, 5b, 6a, 8, 10 and the local μ(I) against
//! the reference curve): what `segforce plot` and `segforce validate` draw.

use anyhow::Result;
use plotters::style::{RGBColor, BLACK, CYAN, GREEN, MAGENTA, RED};
use segforce_analysis::table::Table;
use segforce_campaign::fits::{self, Fits, Row, SizeRatioFits, Slope};
use segforce_model::rheology::MuIRheology;
use segforce_model::{
    predict, Bed, Coefficients, Intruder, LocalConditions, LocalFlow, SizeRatioFactor, R2_FIT,
};
use std::path::{Path, PathBuf};

use crate::figures::{
    write_figure, write_panels, Band, Curve, Figure, Marker, Panels, Point, Series,
};
use crate::rise_sink;

const ORANGE: RGBColor = RGBColor(230, 120, 20);
const GREY: RGBColor = RGBColor(110, 110, 110);
const INERTIAL_NUMBER: &str = "inertial number I";

/// The paper's figures of a campaign table (figs. 4a, 4b, 5b, 6a, 8, 10 and μ(I)) in `out`, in
/// each of `formats` (`png`, `svg`); returns the files written.
pub fn table_figures(table: &Path, out: &Path, formats: &[&str]) -> Result<Vec<PathBuf>> {
    let rows = fits::read_rows(table)?;
    let fits = fits::fit(&table.display().to_string(), &rows);
    let mut written = Vec::new();
    let mut figure = |name: &str, figure: Option<Figure>| -> Result<()> {
        if let Some(figure) = figure {
            written.extend(write_figure(&out.join(name), &figure, formats)?);
        }
        Ok(())
    };
    figure("fig4a-curvature-only", curvature_figure(&rows))?;
    figure("fig4b-kinematic", kinematic_figure(&rows, &fits))?;
    figure("fig5b-gravity", gravity_figure(&rows, &fits))?;
    figure("fig6a-predicted", Some(prediction_figure(&rows)))?;
    figure("mu-of-i", Some(friction_figure(&rows)))?;
    figure("fig10-rise-sink", rise_sink_figure(&rows))?;
    if let Some(panels) = breakdown_panels(&rows) {
        written.extend(write_panels(&out.join("fig7-breakdown"), &panels, formats)?);
    }
    if let Some(panels) = size_ratio_panels(&fits) {
        written.extend(write_panels(
            &out.join("fig8-size-ratio"),
            &panels,
            formats,
        )?);
    }
    Ok(written)
}

/// The rows whose F_seg is measured (finite, with a positive error).
pub fn measured(rows: &[Row]) -> impl Iterator<Item = &Row> {
    rows.iter()
        .filter(|r| r.segregation_force.is_finite() && r.segregation_force_stderr > 0.0)
}

/// The measured F_seg of `points`, each against its `abscissa` (value, error) and coloured
/// by I.
fn measured_force(points: &[&Row], abscissa: impl Fn(&Row) -> (f64, f64)) -> Series {
    Series::filled(
        "measured",
        points
            .iter()
            .map(|r| {
                let (x, x_error) = abscissa(r);
                Point::new(x, r.segregation_force)
                    .errors(x_error, r.segregation_force_stderr)
                    .coloured(r.inertial_number)
            })
            .collect(),
    )
}

/// A line `y = slope x` over the x range of `xs`.
fn line_through_origin(xs: impl Iterator<Item = f64>, slope: f64) -> Vec<(f64, f64)> {
    let (lo, hi) = crate::plot::bounds(xs.chain([0.0]));
    vec![(lo, slope * lo), (hi, slope * hi)]
}

fn same_ratio(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs()
}

/// The fitted line of each size ratio that has one (`pick`), over the x values `xs` of
/// that size ratio's points.
fn slope_lines(
    fits: &Fits,
    pick: impl Fn(&SizeRatioFits) -> Option<&Slope>,
    symbol: &str,
    xs: impl Fn(f64) -> Vec<f64>,
) -> Vec<Curve> {
    fits.size_ratios
        .iter()
        .filter_map(|s| {
            pick(s).map(|fit| Curve {
                label: format!(
                    "R = {}: {symbol} = {:.3} ± {:.3}",
                    s.size_ratio, fit.slope, fit.stderr
                ),
                xy: line_through_origin(xs(s.size_ratio).into_iter(), fit.slope),
                colour: BLACK,
                dashed: false,
            })
        })
        .collect()
}

/// Fig. 4b: F_seg against the kinematic force scale at g_z = 0, the fitted f_k of each R.
fn kinematic_figure(rows: &[Row], fits: &Fits) -> Option<Figure> {
    let points: Vec<&Row> = measured(rows).filter(|r| r.gravity_z == 0.0).collect();
    if points.is_empty() {
        return None;
    }
    let curves = slope_lines(
        fits,
        |s| s.kinematic.as_ref(),
        "f_k",
        |r| {
            points
                .iter()
                .filter(|p| same_ratio(p.size_ratio, r))
                .map(|p| p.kinematic_force_scale)
                .collect()
        },
    );
    Some(Figure {
        title: "F_seg against the kinematic force scale, g_z = 0 (fig. 4b)".into(),
        x_label: "(p/γ̇)(∂γ̇/∂z) V_i [N]".into(),
        y_label: "F_seg [N]".into(),
        series: vec![measured_force(&points, |r| {
            (r.kinematic_force_scale, r.kinematic_force_scale_stderr)
        })],
        curves,
        bands: Vec::new(),
        colour_label: Some(INERTIAL_NUMBER.into()),
        y_range: None,
        log_x: false,
    })
}

/// Fig. 4a: F_seg against (∂γ̇/∂z) V_i alone at g_z = 0: without the factor p/γ̇ the runs
/// of different P₀ and γ̇₀ (hence I, the colour) do not fall on one line.
fn curvature_figure(rows: &[Row]) -> Option<Figure> {
    let points: Vec<&Row> = measured(rows)
        .filter(|r| r.gravity_z == 0.0 && r.shear_rate_gradient.is_finite())
        .collect();
    if points.is_empty() {
        return None;
    }
    Some(Figure {
        title: "F_seg against (∂γ̇/∂z) V_i alone, g_z = 0 (fig. 4a)".into(),
        x_label: "(∂γ̇/∂z) V_i [m²/s]".into(),
        y_label: "F_seg [N]".into(),
        series: vec![measured_force(&points, |r| {
            (
                r.shear_rate_gradient * r.intruder_volume,
                r.shear_rate_gradient_stderr * r.intruder_volume,
            )
        })],
        curves: Vec::new(),
        bands: Vec::new(),
        colour_label: Some(INERTIAL_NUMBER.into()),
        y_range: None,
        log_x: false,
    })
}

/// Fig. 5b: F_seg − f_k F_k against the gravity force scale at g_z > 0, the fitted f_g.
fn gravity_figure(rows: &[Row], fits: &Fits) -> Option<Figure> {
    let f_k = |r: &Row| {
        fits.size_ratios
            .iter()
            .find(|s| same_ratio(s.size_ratio, r.size_ratio))
            .and_then(|s| s.kinematic.as_ref())
            .map(|k| (k.slope, k.stderr))
    };
    let points: Vec<Point> = measured(rows)
        .filter(|r| r.gravity_z > 0.0)
        .filter_map(|r| {
            let (slope, slope_error) = f_k(r)?;
            let (ordinate, error) = r.gravity_ordinate(slope, slope_error);
            Some(
                Point::new(r.gravity_force_scale, ordinate)
                    .errors(r.gravity_force_scale_stderr, error)
                    .coloured(r.inertial_number),
            )
        })
        .collect();
    if points.is_empty() {
        return None;
    }
    let curves = slope_lines(
        fits,
        |s| s.gravity.as_ref(),
        "f_g",
        |_| points.iter().map(|p| p.x).collect(),
    );
    Some(Figure {
        title: "F_seg − f_k F_k against the gravity force scale (fig. 5b)".into(),
        x_label: "−(∂p/∂z) V_i [N]".into(),
        y_label: "F_seg − f_k (p/γ̇)(∂γ̇/∂z) V_i [N]".into(),
        series: vec![Series::filled("measured", points)],
        curves,
        bands: Vec::new(),
        colour_label: Some(INERTIAL_NUMBER.into()),
        y_range: None,
        log_x: false,
    })
}

/// Fig. 6a: measured against predicted, the line of perfect agreement.
fn prediction_figure(rows: &[Row]) -> Figure {
    let rows: Vec<&Row> = measured(rows)
        .filter(|r| r.predicted_force.is_finite())
        .collect();
    by_geometry(
        [
            "Measured against predicted F_seg (fig. 6a)",
            "predicted F_seg [N]",
            "measured F_seg [N]",
        ],
        &by_flow(&rows),
        |r| {
            Point::new(r.predicted_force, r.segregation_force)
                .errors(r.predicted_force_stderr, r.segregation_force_stderr)
                .coloured(r.inertial_number)
        },
        Curve {
            label: "measured = predicted".into(),
            xy: line_through_origin(
                rows.iter()
                    .flat_map(|r| [r.predicted_force, r.segregation_force]),
                1.0,
            ),
            colour: BLACK,
            dashed: false,
        },
    )
}

/// Points of each geometry (`point` of each row), a marker a geometry and coloured by I,
/// against one line; `[title, x label, y label]`.
fn by_geometry(
    [title, x_label, y_label]: [&str; 3],
    geometries: &[(String, Vec<&Row>)],
    point: impl Fn(&Row) -> Point,
    line: Curve,
) -> Figure {
    Figure {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        series: geometries
            .iter()
            .zip(Marker::ALL.iter().cycle())
            .map(|((geometry, rows), &marker)| Series {
                marker,
                ..Series::filled(geometry.clone(), rows.iter().map(|r| point(r)).collect())
            })
            .collect(),
        curves: vec![line],
        bands: Vec::new(),
        colour_label: Some(INERTIAL_NUMBER.into()),
        y_range: None,
        log_x: false,
    }
}

/// Fig. 7's breakdown (`fig:wall_chute` g, h) of a table of several flows at R = 2:
/// each term of the law measured with the other subtracted at the paper's R = 2 fits,
/// F^g = F_seg − 0.57 F_k against the gravity scale and F^k = F_seg − 2.28 F_g against the
/// kinematic scale, a marker per geometry, with the lines of slope 2.28 and 0.57.
fn breakdown_panels(rows: &[Row]) -> Option<Panels> {
    let rows: Vec<&Row> = measured(rows)
        .filter(|r| same_ratio(r.size_ratio, 2.0) && r.gravity_force_scale.is_finite())
        .collect();
    // Geometries of more than one flow type: a table of one flow's parts (force-scales'
    // g = 0 and g > 0 cases) has no breakdown to show.
    let mut flow_types: Vec<&str> = rows.iter().map(|r| r.flow.as_str()).collect();
    flow_types.sort_unstable();
    flow_types.dedup();
    if flow_types.len() < 2 {
        return None;
    }
    let geometries = by_flow(&rows);
    let (f_g, f_k) = R2_FIT;
    let gravity: WithError = (|r| r.gravity_force_scale, |r| r.gravity_force_scale_stderr);
    let kinematic: WithError = (
        |r| r.kinematic_force_scale,
        |r| r.kinematic_force_scale_stderr,
    );
    // Each panel: its term, the term's scale and factor, the other term's, the labels.
    let terms = [
        (
            "gravity term",
            (gravity, f_g),
            (kinematic, f_k),
            [
                "−(∂p/∂z) V_i [N]",
                "F_seg − 0.57 (p/γ̇)(∂γ̇/∂z) V_i [N]",
                "slope f_g = 2.28 (paper, R = 2)",
            ],
        ),
        (
            "kinematic term",
            (kinematic, f_k),
            (gravity, f_g),
            [
                "(p/γ̇)(∂γ̇/∂z) V_i [N]",
                "F_seg + 2.28 (∂p/∂z) V_i [N]",
                "slope f_k = 0.57 (paper, R = 2)",
            ],
        ),
    ];
    let panel = |(
        term,
        ((scale, scale_error), factor),
        ((other, other_error), other_factor),
        [x_label, y_label, line],
    ): (&str, (WithError, f64), (WithError, f64), [&str; 3])| {
        by_geometry(
            [term, x_label, y_label],
            &geometries,
            |r| {
                let y = r.segregation_force - other_factor * other(r);
                let y_error = r
                    .segregation_force_stderr
                    .hypot(other_factor * other_error(r));
                Point::new(scale(r), y)
                    .errors(scale_error(r), y_error)
                    .coloured(r.inertial_number)
            },
            Curve {
                label: line.into(),
                xy: line_through_origin(rows.iter().map(|r| scale(r)), factor),
                colour: BLACK,
                dashed: false,
            },
        )
    };
    Some(Panels {
        title: "Each term of the law measured, the other subtracted (fig. 7 g, h)".into(),
        figures: terms.into_iter().map(panel).collect(),
        columns: 2,
    })
}

/// A quantity of a row and its error.
type WithError = (fn(&Row) -> f64, fn(&Row) -> f64);

/// The rows of each geometry (the flow, and the campaign's part where it names one), in the
/// order they first appear; a row without a flow name is under "runs".
fn by_flow<'a>(rows: &[&'a Row]) -> Vec<(String, Vec<&'a Row>)> {
    let mut groups: Vec<(String, Vec<&Row>)> = Vec::new();
    for &row in rows {
        let name = match (row.flow.as_str(), row.part.as_str()) {
            ("", _) => "runs".to_string(),
            (flow, part) if part.is_empty() || part == flow => flow.to_string(),
            (flow, part) => format!("{flow}: {part}"),
        };
        match groups.iter_mut().find(|(geometry, _)| *geometry == name) {
            Some((_, members)) => members.push(row),
            None => groups.push((name, vec![row])),
        }
    }
    groups
}

/// The local μ(I) at z_eq against the simple-shear reference curve.
fn friction_figure(rows: &[Row]) -> Figure {
    let reference = MuIRheology::default();
    let points: Vec<Point> = rows
        .iter()
        .filter(|r| r.inertial_number.is_finite() && r.friction.is_finite())
        .map(|r| {
            Point::new(r.inertial_number, r.friction)
                .errors(r.inertial_number_stderr, r.friction_stderr)
        })
        .collect();
    let (_, hi) = crate::plot::bounds(points.iter().map(|p| p.x).chain([0.5]));
    let curve = (1..=200)
        .map(|k| {
            let i = hi * 1.05 * k as f64 / 200.0;
            (i, reference.friction(i))
        })
        .collect();
    Figure {
        title: "Local friction against inertial number at z_eq".into(),
        x_label: "I".into(),
        y_label: "μ = τ/p".into(),
        series: vec![Series::filled("runs", points)],
        curves: vec![Curve {
            label: "reference μ(I), simple shear".into(),
            xy: curve,
            colour: BLACK,
            dashed: false,
        }],
        bands: Vec::new(),
        colour_label: None,
        y_range: None,
        log_x: false,
    }
}

/// Fig. 10: F_seg/(m_i g_z) against R, measured and predicted, with the line of rise and
/// sink.
fn rise_sink_figure(rows: &[Row]) -> Option<Figure> {
    let rows: Vec<&Row> = measured(rows)
        .filter(|r| r.gravity_z > 0.0 && r.weight > 0.0)
        .collect();
    if rows.is_empty() {
        return None;
    }
    let (lo, hi) = crate::plot::bounds(rows.iter().map(|r| r.size_ratio));
    // Over the measured size ratios and a little beyond, evenly on the figure's log R axis.
    let (r_lo, r_hi) = (lo / 1.15, hi * 1.15);
    let rs = geometric(r_lo, r_hi, 100);
    let mut curves: Vec<Curve> = by_flow(&rows)
        .into_iter()
        .zip([RED, MAGENTA, CYAN, GREEN])
        .filter_map(|((flow, rows), colour)| {
            Some(Curve {
                label: format!("law (Jing et al. 2021), median local flow of {flow}"),
                xy: law_ratio_curve(&rows, &rs)?,
                colour,
                dashed: false,
            })
        })
        .collect();
    curves.push(Curve {
        label: "F_seg = m_i g_z: rise above, sink below".into(),
        xy: vec![(r_lo, 1.0), (r_hi, 1.0)],
        colour: BLACK,
        dashed: true,
    });
    // The axis holds the law, the predictions and the points known to better than ±1 in
    // F_seg/(m_i g_z); points with larger errors (small R) are cut off rather than
    // squeezing the crossing into a line.
    let shown = rows
        .iter()
        .filter(|r| r.segregation_force_stderr / r.weight <= 1.0)
        .flat_map(|r| {
            [
                (r.segregation_force - r.segregation_force_stderr) / r.weight,
                (r.segregation_force + r.segregation_force_stderr) / r.weight,
            ]
        })
        .chain(rows.iter().map(|r| r.predicted_force / r.weight))
        .chain(curves.iter().flat_map(|c| c.xy.iter().map(|p| p.1)))
        .chain([1.0])
        .filter(|v| v.is_finite());
    let (y_lo, y_hi) = crate::plot::bounds(shown);
    let pad = 0.1 * (y_hi - y_lo).max(0.5);
    let (y_lo, y_hi) = (y_lo - pad, y_hi + pad);
    // A sweep, one bed at each R: its sinking crossing, shaded over its 68 % interval.
    let points = rise_sink::sweep_points(rows.iter().copied());
    let sweep = points.windows(2).all(|w| w[0].0 < w[1].0);
    let crossing = sweep
        .then(|| {
            let at = rise_sink::sinking_crossing(points.iter().map(|&(r, y, _)| (r, y)))?;
            Some((at, rise_sink::crossing_spread(&points)?))
        })
        .flatten();
    let bands = crossing.map_or_else(Vec::new, |(at, spread)| {
        let [lo, hi] = spread.interval_68;
        vec![Band {
            label: format!(
                "measured sinking crossing R = {at:.2}, 68 % interval {lo:.2} to {hi:.2}"
            ),
            xs: vec![(lo, y_lo, y_hi), (hi, y_lo, y_hi)],
        }]
    });
    Some(Figure {
        title: "Segregation force over the intruder's weight (fig. 10)".into(),
        x_label: "size ratio R = d_i/d".into(),
        y_label: "F_seg / (m_i g_z)".into(),
        series: vec![
            Series::filled(
                "measured",
                rows.iter()
                    .map(|r| {
                        Point::new(r.size_ratio, r.segregation_force / r.weight)
                            .errors(0.0, r.segregation_force_stderr / r.weight)
                    })
                    .collect(),
            ),
            Series {
                label: "predicted (scaling law, local flow of each run)".into(),
                points: rows
                    .iter()
                    .filter(|r| r.predicted_force.is_finite())
                    .map(|r| {
                        Point::new(r.size_ratio, r.predicted_force / r.weight)
                            .errors(0.0, r.predicted_force_stderr / r.weight)
                    })
                    .collect(),
                colour: ORANGE,
                hollow: true,
                dots: false,
                marker: Marker::Circle,
            },
        ],
        curves,
        bands,
        colour_label: None,
        y_range: Some((y_lo, y_hi)),
        log_x: true,
    })
}

/// `n + 1` values from `lo` to `hi` evenly spaced in log: a curve's points on a log axis.
fn geometric(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..=n)
        .map(|k| lo * (hi / lo).powf(k as f64 / n as f64))
        .collect()
}

/// The law's F_seg/(m_i g_z) with the paper's coefficients at each size ratio of `rs`, at
/// the median local flow (p, ∂p/∂z, γ̇, ∂γ̇/∂z, g_z) of `rows`, for an intruder of the bed's
/// density; none where the rows lack the local values.
fn law_ratio_curve(rows: &[&Row], rs: &[f64]) -> Option<Vec<(f64, f64)>> {
    let median = |value: &dyn Fn(&Row) -> f64| -> Option<f64> {
        let mut values: Vec<f64> = rows
            .iter()
            .map(|r| value(r))
            .filter(|v| v.is_finite())
            .collect();
        values.sort_by(f64::total_cmp);
        values.get(values.len() / 2).copied()
    };
    let flow = LocalFlow::new(
        median(&|r| r.pressure)?,
        median(&|r| r.pressure_gradient)?,
        median(&|r| r.shear_rate)?,
        median(&|r| r.shear_rate_gradient)?,
    )
    .ok()?;
    // The bed's d from V_i = π (R d)³/6, its density from m_i g_z = ρ V_i g_z.
    let diameter =
        median(&|r| (6.0 * r.intruder_volume / std::f64::consts::PI).cbrt() / r.size_ratio)?;
    let density = median(&|r| r.weight / (r.intruder_volume * r.gravity_z))?;
    let conditions = LocalConditions::new(
        flow,
        Bed::new(diameter, density).ok()?,
        median(&|r| r.gravity_z)?,
    )
    .ok()?;
    let paper = Coefficients::jing2021();
    rs.iter()
        .map(|&r| {
            let intruder = Intruder::new(r, 1.0).ok()?;
            predict(&paper, &conditions, &intruder)
                .ratio
                .map(|ratio| (r, ratio))
        })
        .collect()
}

/// Fig. 8: f_g and f_k of each size ratio with the fitted forms and the paper's.
/// Size ratios a table needs before its fig. 8 is drawn: fewer show no dependence on R.
pub const FIG8_SIZE_RATIOS: usize = 5;

fn size_ratio_panels(fits: &Fits) -> Option<Panels> {
    let combined: Vec<_> = fits
        .size_ratios
        .iter()
        .filter_map(|s| s.combined.as_ref().map(|c| (s.size_ratio, c)))
        .collect();
    if combined.len() < FIG8_SIZE_RATIOS {
        return None;
    }
    let paper = Coefficients::jing2021();
    let (lo, hi) = crate::plot::bounds(combined.iter().map(|c| c.0).chain([0.5, 4.0]));
    let rs = geometric(lo, hi, 200);
    let curve_of = |label: &str, f: &dyn Fn(f64) -> f64, colour, dashed| Curve {
        label: label.into(),
        xy: rs.iter().map(|&r| (r, f(r))).collect(),
        colour,
        dashed,
    };
    let panel = |name: &str,
                 value: fn(&segforce_campaign::fits::Combined) -> (f64, f64),
                 paper_form: &dyn Fn(f64) -> f64,
                 fitted: Option<Curve>| {
        let mut curves = vec![curve_of("Jing et al. (2021)", paper_form, GREY, true)];
        curves.extend(fitted);
        Figure {
            title: format!("{name}(R)"),
            x_label: "R = d_i/d".into(),
            y_label: name.into(),
            series: vec![Series::filled(
                "fitted per size ratio",
                combined
                    .iter()
                    .map(|(r, c)| {
                        let (v, e) = value(c);
                        Point::new(*r, v).errors(0.0, e)
                    })
                    .collect(),
            )],
            curves,
            bands: Vec::new(),
            colour_label: None,
            y_range: None,
            log_x: true,
        }
    };
    let fitted = |form: &Option<fits::Form>, evaluate: fn(&[f64; 4], f64) -> f64| {
        form.as_ref().map(|form| {
            let parameters: [f64; 4] = std::array::from_fn(|k| form.parameters[k].1);
            curve_of("fitted form", &|r| evaluate(&parameters, r), RED, false)
        })
    };
    Some(Panels {
        title: "The size-ratio factors (fig. 8)".into(),
        figures: vec![
            panel(
                "f_g",
                |c| (c.f_g, c.f_g_stderr),
                &|r| paper.f_g.value(r),
                fitted(&fits.f_g_form, segforce_model::GravityFactor::evaluate),
            ),
            panel(
                "f_k",
                |c| (c.f_k, c.f_k_stderr),
                &|r| paper.f_k.value(r),
                fitted(&fits.f_k_form, segforce_model::KinematicFactor::evaluate),
            ),
        ],
        columns: 2,
    })
}

/// A run's figures: its depth profiles (fig. 3a–e) and each tethered intruder's F_seg(t), in
/// `out`, in each of `formats`; returns the files written.
pub fn run_figures(dir: &Path, out: &Path, formats: &[&str]) -> Result<Vec<PathBuf>> {
    let run = segforce_analysis::RunDir::new(dir);
    let profiles_path = run.csv_path("profiles");
    let profiles = Table::read_csv(&profiles_path)?;
    let column = |name: &str| profiles.require(name, &profiles_path);
    let z = column("z")?;
    let in_bed = column("in_bed")?;
    let summary = segforce_analysis::read_summary(&run)?.summary;
    // Heights in bed diameters, as the paper draws them.
    let d = run.read_run_info()?.bed_diameter;
    // The bins next to a wall or the surface, where smoothing and differencing are not exact
    // (`edge_bins` at each end of the bed), are left out.
    let bed: Vec<usize> = (0..z.len()).filter(|&i| in_bed[i] > 0.0).collect();
    let edge = summary.averaging.edge_bins;
    let shown: Vec<usize> = bed
        .iter()
        .copied()
        .skip(edge)
        .take(bed.len().saturating_sub(2 * edge))
        .collect();
    // Heights marked on every panel: each intruder's z_eq, and the lid (or the free
    // surface's flow depth).
    let mut marks: Vec<(String, f64, RGBColor)> = summary
        .intruders
        .iter()
        .filter(|i| i.z_eq.is_finite())
        .map(|i| ("intruder z_eq".to_string(), i.z_eq / d, RED))
        .collect();
    if summary.global.lid_height.is_finite() {
        marks.push(("lid".into(), summary.global.lid_height / d, GREY));
    } else if summary.flow_depth.is_finite() {
        marks.push(("flow depth".into(), summary.flow_depth / d, GREY));
    }
    let panel = |title: &str, name: &str, unit: &str| -> Result<Figure> {
        let values = column(name)?;
        let errors = profiles.floats(&format!("{name}_stderr"));
        let points: Vec<Point> = shown
            .iter()
            .copied()
            .filter(|&i| values[i].is_finite())
            .map(|i| {
                Point::new(values[i], z[i] / d).errors(errors.as_ref().map_or(0.0, |e| e[i]), 0.0)
            })
            .collect();
        let (lo, hi) = crate::plot::bounds(points.iter().map(|p| p.x));
        let curves = marks
            .iter()
            .enumerate()
            .filter(|_| lo <= hi)
            .map(|(k, (label, height, colour))| Curve {
                // One legend entry per kind of mark.
                label: if marks[..k].iter().any(|m| &m.0 == label) {
                    String::new()
                } else {
                    label.clone()
                },
                xy: vec![(lo, *height), (hi, *height)],
                colour: *colour,
                dashed: true,
            })
            .collect();
        Ok(Figure {
            title: title.into(),
            x_label: if unit.is_empty() {
                title.into()
            } else {
                format!("{title} [{unit}]")
            },
            y_label: "z/d".into(),
            // The panel's heading names the quantity: its points need no legend entry.
            series: vec![Series::filled("", points)],
            curves,
            ..Figure::default()
        })
    };
    let panels = Panels {
        title: format!("Depth profiles of {} (fig. 3a–e)", dir.display()),
        figures: vec![
            panel("u", "velocity_x", "m/s")?,
            panel("γ̇", "shear_rate", "1/s")?,
            panel("∂γ̇/∂z", "shear_rate_gradient", "1/(m s)")?,
            panel("p", "pressure", "Pa")?,
            panel("τ", "shear_stress", "Pa")?,
            panel("φ", "packing_fraction", "")?,
            panel("μ = τ/p", "friction", "")?,
            panel("I", "inertial_number", "")?,
        ],
        columns: 4,
    };
    let mut written = write_panels(&out.join("profiles"), &panels, formats)?;
    let start = summary.window.start;
    for entry in &summary.intruders {
        let k = u64::from(entry.intruder);
        let inefficiency = entry
            .estimators
            .spring
            .as_ref()
            .map_or(1.0, |s| s.statistical_inefficiency);
        let inefficiency = if inefficiency.is_finite() {
            inefficiency
        } else {
            1.0
        };
        if let Some(figure) = force_series(&run.csv_path("intruder"), k, start, inefficiency)? {
            written.extend(write_figure(
                &out.join(format!("force-series-{k}")),
                &figure,
                formats,
            )?);
        }
    }
    Ok(written)
}

/// F_seg(t) of intruder `k` over the averaging window, its running mean and the band of
/// one standard error of that mean, `s sqrt(g/n)` with `g` the statistical inefficiency
/// the analysis found.
fn force_series(path: &Path, k: u64, start: f64, inefficiency: f64) -> Result<Option<Figure>> {
    let mut samples = Vec::new();
    Table::for_each_row(path, &["intruder", "time", "segregation_force"], |row| {
        if row[0] as u64 == k && row[1] >= start && row[2].is_finite() {
            samples.push((row[1], row[2]));
        }
        Ok(())
    })?;
    if samples.len() < 2 {
        return Ok(None);
    }
    let n = samples.len() as f64;
    let mean = samples.iter().map(|s| s.1).sum::<f64>() / n;
    let sd = (samples.iter().map(|s| (s.1 - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let every = samples.len().div_ceil(2000);
    let (mut running, mut band, mut sum) = (Vec::new(), Vec::new(), 0.0);
    for (i, &(t, f)) in samples.iter().enumerate() {
        sum += f;
        if i % every == 0 || i + 1 == samples.len() {
            let m = sum / (i + 1) as f64;
            let error = sd * (inefficiency.max(1.0) / (i + 1) as f64).sqrt();
            running.push((t, m));
            band.push((t, m - error, m + error));
        }
    }
    // The axis spans the samples: the band of the first few samples' mean is far wider.
    let (lo, hi) = crate::plot::bounds(samples.iter().map(|s| s.1));
    let pad = 0.05 * (hi - lo).max(f64::MIN_POSITIVE);
    Ok(Some(Figure {
        title: format!("F_seg(t) of intruder {k} over the averaging window"),
        x_label: "t [s]".into(),
        y_label: "F_seg [N]".into(),
        series: vec![Series {
            label: format!("samples (every {every})"),
            points: samples
                .iter()
                .step_by(every)
                .map(|&(t, f)| Point::new(t, f))
                .collect(),
            colour: RGBColor(120, 120, 190),
            hollow: false,
            dots: true,
            marker: Marker::Circle,
        }],
        curves: vec![Curve {
            label: format!("running mean: {mean:.4e} N at the end"),
            xy: running,
            colour: RED,
            dashed: false,
        }],
        bands: vec![Band {
            label: "± one standard error of the running mean".into(),
            xs: band,
        }],
        colour_label: None,
        y_range: Some((lo - pad, hi + pad)),
        log_x: false,
    }))
}
