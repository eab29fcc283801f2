//! The validation (`segforce validate`): the study's headline numbers measured again with segforce's own runs
//! (the campaigns of `campaigns/validation/`), each beside the paper's, in
//! `validation/results.json` and `VALIDATION.md`.
//!
//! The campaigns, one file each (their comments say what was reduced against the paper):
//! - `force-scales`: R = 2 in controlled-velocity flows; its g = 0 cases give f_k (fig. 4b)
//!   and, those with a linear profile (C₀ = 0), the bulk μ(I); its g > 0 cases give f_g
//!   (fig. 5b);
//! - `flows`: the four geometries of fig. 6a at R = 2, against the R = 2 law;
//! - `chute-sweep`: the chute at θ = 24° over R, F_seg/(m_i g_z) and its crossings of 1
//!   (fig. 10);
//! - `coverage`: one small case over seeds, whether the error bars cover.
//!
//! Each fitted slope's error is a jackknife over cases: the intruders that share a bed
//! share its fluctuations (docs/intruders.md §5), so rows of one case are not independent.

use crate::rise_sink::{
    crossing_spread, sinking_crossing, sweep_points, CrossingSpread, CROSSING_DRAWS,
};
use crate::size_ratio::{self, FormFit, Point};
use anyhow::{bail, Context, Result};
use segforce_analysis::table::Table;
use segforce_campaign::fits::{self, Row, Slope};
use segforce_campaign::{collect, core_hours, cpu_seconds, Campaign, Case, CaseState, COLLECTED};
use segforce_model::rheology::MuIRheology;
use segforce_model::{
    Coefficients, GravityFactor, KinematicFactor, LocalConditions, PaperFlow, SizeRatioFactor,
    R2_FIT,
};
use serde::Serialize;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The campaigns, in the order they run and report.
const FORCE_SCALES: &str = "force-scales";
const FLOWS: &str = "flows";
const CHUTE: &str = "chute-sweep";
const COVERAGE: &str = "coverage";
const SIZE_RATIO: &str = "size-ratio";
pub const CAMPAIGNS: [&str; 5] = [FORCE_SCALES, FLOWS, CHUTE, COVERAGE, SIZE_RATIO];

/// The force-scales parts of one intruder a bed and of three at the same P₀, γ̇₀ and C₀ (and
/// the same 8 s window): whether three intruders 5 d apart bias F_seg.
const ONE_INTRUDER: &str = "no-gravity-lone";
const THREE_INTRUDERS: &str = "no-gravity-long";

/// The paper's R = 2 fits of §3 (figs. 4b, 5b).
const PAPER_F_G_R2: f64 = R2_FIT.0;
const PAPER_F_K_R2: f64 = R2_FIT.1;
/// Bins closer than this to the bottom wall or the lid [d] are not bulk (μ(I)).
const BULK_MARGIN: f64 = 5.0;
/// The chute's large-R rise-sink crossing as the paper reports it (§4, fig. 10: "for
/// R > 4 the intruder tends to sink"), R ≈ 4.
const PAPER_CHUTE_CROSSING: f64 = 4.0;

/// One entry of `results.json`.
#[derive(Serialize)]
struct Entry {
    value: f64,
    stderr: f64,
    /// The value the paper reports, where it reports one (its figures' fits, its
    /// crossings); null where it reports none.
    paper: Option<f64>,
    /// The scaling law's value (eqs. 3.4–3.5 with the paper's coefficients, at the
    /// conditions `about` names), where the entry measures something the law predicts.
    law: Option<f64>,
    /// A crossing's spread over the points' errors (`chute_crossover_R`).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    crossing: Option<CrossingSpread>,
    runs: usize,
    core_hours: f64,
    /// What it is and how it was measured.
    about: String,
    /// The campaign directory it comes from.
    source: String,
}

/// A campaign as the report sees it: its directory, its table, what it cost.
struct Done {
    dir: PathBuf,
    /// The cases as the table numbers them (`cases.json`), each with its part.
    cases: Vec<Case>,
    rows: Vec<Row>,
    table: Table,
    runs: usize,
    core_hours: f64,
    /// By case number: what each case cost [core-hours].
    case_core_hours: Vec<f64>,
}

impl Done {
    /// How many of the cases numbered `cases` an entry rests on, and their core-hours.
    fn usage(&self, cases: impl Iterator<Item = i64>) -> (usize, f64) {
        let mut cases: Vec<i64> = cases.collect();
        cases.sort_unstable();
        cases.dedup();
        let hours = cases
            .iter()
            .filter_map(|&c| usize::try_from(c).ok())
            .filter_map(|c| self.case_core_hours.get(c))
            .sum();
        (cases.len(), hours)
    }
}

/// Where a validation reads its campaign files and writes its campaigns and report.
pub struct Paths {
    /// The repository's root: the report names directories relative to it.
    pub root: PathBuf,
    /// The campaign files, `NAME.toml` for each of [`CAMPAIGNS`].
    pub campaigns: PathBuf,
    /// The campaigns' directories and `results.json`.
    pub out: PathBuf,
    /// `VALIDATION.md`.
    pub report: PathBuf,
}

impl Paths {
    /// The validation of the repository at `root`: its campaign files in
    /// `campaigns/validation` (`quick`: `campaigns/validation/quick`), written into `output`
    /// (the report as `output/VALIDATION.md`), by default the repository's `validation/`
    /// and `VALIDATION.md` (`quick`: `target/validation-quick`).
    pub fn of_repository(root: &Path, quick: bool, output: Option<&Path>) -> Self {
        let campaigns = root.join(if quick {
            "campaigns/validation/quick"
        } else {
            "campaigns/validation"
        });
        let (out, report) = match (output, quick) {
            (Some(dir), _) => (dir.to_path_buf(), dir.join("VALIDATION.md")),
            (None, true) => {
                let dir = root.join("target/validation-quick");
                (dir.clone(), dir.join("VALIDATION.md"))
            }
            (None, false) => (root.join("validation"), root.join("VALIDATION.md")),
        };
        Paths {
            root: root.to_path_buf(),
            campaigns,
            out,
            report,
        }
    }
}

/// The validation's figures: PNG to look at, SVG for a paper.
const FIGURE_FORMATS: &[&str] = &["png", "svg"];

/// Loads each campaign of [`CAMPAIGNS`], hands it to `run_campaign` (which runs, submits or
/// leaves its unfinished cases), then collects the finished cases, draws their figures,
/// fits the entries and writes `results.json` and the report; `quick` marks the smoke
/// version (and leaves out the LIGGGHTS side by side).
pub fn validate(
    paths: &Paths,
    quick: bool,
    mut run_campaign: impl FnMut(&str, &Campaign, &Path) -> Result<()>,
) -> Result<()> {
    let (root, out, report_path) = (&paths.root, &paths.out, &paths.report);
    let mut done = BTreeMap::new();
    for name in CAMPAIGNS {
        let file = paths.campaigns.join(format!("{name}.toml"));
        let campaign = Campaign::load(&file)?;
        let dir = out.join(name);
        run_campaign(name, &campaign, &dir)?;
        let finished = campaign
            .cases
            .iter()
            .filter(|c| c.state(&dir) == CaseState::Done)
            .count();
        if finished == 0 {
            eprintln!("validate: {name}: no case finished yet");
            continue;
        }
        collect(&dir)?;
        let table_path = dir.join(format!("{COLLECTED}.csv"));
        let figures = dir.join("figures");
        std::fs::create_dir_all(&figures)?;
        crate::paper_figures::table_figures(&table_path, &figures, FIGURE_FORMATS)?;
        let rows = fits::read_rows(&table_path)?;
        if name == COVERAGE {
            if let Some(figure) = coverage_figure(&rows) {
                crate::figures::write_figure(
                    &figures.join("coverage-replicas"),
                    &figure,
                    FIGURE_FORMATS,
                )?;
            }
        }
        done.insert(
            name,
            Done {
                cases: cases_with_parts(&campaign, &dir)?,
                rows,
                table: Table::read_csv(&table_path)?,
                runs: finished,
                core_hours: core_hours(&campaign, &dir)?,
                case_core_hours: campaign
                    .cases
                    .iter()
                    .map(|case| Ok(cpu_seconds(&case.file(&dir, "cost"))? / 3600.0))
                    .collect::<Result<_>>()?,
                dir,
            },
        );
    }
    let mut entries: BTreeMap<String, Entry> = BTreeMap::new();
    let mut notes: Vec<String> = Vec::new();
    let relative = |dir: &Path| dir.strip_prefix(root).unwrap_or(dir).display().to_string();
    if let Some(c) = done.get(FORCE_SCALES) {
        let source = relative(&c.dir);
        let mut add = |name: &str,
                       value: f64,
                       stderr: f64,
                       [paper, law]: [Option<f64>; 2],
                       about: &str,
                       cases: &[i64]| {
            let (runs, core_hours) = c.usage(cases.iter().copied());
            entries.insert(
                name.to_string(),
                Entry {
                    value,
                    stderr,
                    paper,
                    law,
                    crossing: None,
                    runs,
                    core_hours,
                    about: about.to_string(),
                    source: source.clone(),
                },
            );
        };
        match friction_deviation(c) {
            Ok(mu) => {
                add(
                    "mu_i_max_rel_dev",
                    mu.max_deviation,
                    mu.max_deviation_stderr,
                    [None, None],
                    &format!(
                        "largest |μ/μ_ref(I) − 1| of {} g = 0, C₀ = 0 runs (bulk bins, ≥ {BULK_MARGIN} d from the walls), I from {:.3} to {:.3}; mean deviation {:+.4} ± {:.4}",
                        mu.points.len(), mu.inertial_range.0, mu.inertial_range.1, mu.mean_deviation, mu.mean_deviation_stderr
                    ),
                    &mu.cases,
                );
            }
            Err(e) => notes.push(format!("μ(I): {e}")),
        }
        let two: Vec<&Row> = c
            .rows
            .iter()
            .filter(|r| (r.size_ratio - 2.0).abs() < 1e-9)
            .collect();
        let no_gravity: Vec<&Row> = two.iter().copied().filter(|r| r.gravity_z == 0.0).collect();
        let kinematic = jackknifed(&no_gravity, kinematic_slope);
        let no_gravity_cases: Vec<i64> = no_gravity.iter().map(|r| r.case).collect();
        match &kinematic {
            Some((slope, stderr, fit)) => {
                add("f_k_R2", *slope, *stderr, [Some(PAPER_F_K_R2), None], &format!(
                    "slope of F_seg against (p/γ̇)(∂γ̇/∂z)V_i through the origin, {} g = 0 rows (fig. 4b); error a jackknife over cases (points' own {:.3}, from the scatter {:.3}, χ²/dof {:.2})",
                    fit.points, fit.stderr, fit.stderr_from_scatter, fit.reduced_chi_squared), &no_gravity_cases);
                if let Some((intercept, error)) = fit.intercept.zip(fit.intercept_stderr) {
                    add(
                        "f_k_R2_intercept",
                        intercept,
                        error,
                        [None, Some(0.0)],
                        "intercept [N] of the same rows fitted with one (the law has none)",
                        &no_gravity_cases,
                    );
                }
                if let Some(collapse) = curvature_only_collapse(&no_gravity) {
                    add("f_k_R2_curvature_only_chi2", collapse.0, 0.0, [None, None], &format!(
                        "χ²/dof of F_seg against (∂γ̇/∂z)V_i alone (no p/γ̇), against {:.2} with the kinematic scale: the failure to collapse of fig. 4a", collapse.1), &no_gravity_cases);
                }
            }
            None => notes.push("f_k(2): too few g = 0 rows of R = 2 to fit".into()),
        }
        // f_k(2) by window (the 2 s cases against the 8 s ones) and by weighting (each row by
        // its errors, as f_k_R2, against every row alike: the slope Σxy/Σx²), each with the
        // jackknife over cases; the windows' beds are distinct, so their errors are
        // independent.
        let in_parts = |parts: &[&str]| -> Vec<&Row> {
            no_gravity
                .iter()
                .copied()
                .filter(|r| {
                    usize::try_from(r.case)
                        .ok()
                        .and_then(|k| c.cases.get(k))
                        .and_then(|case| case.part.as_deref())
                        .is_some_and(|part| parts.contains(&part))
                })
                .collect()
        };
        let windows = [
            (
                "f_k_R2_window_2s",
                in_parts(&["no-gravity"]),
                "the 2 s windows (no-gravity)",
            ),
            (
                "f_k_R2_window_8s",
                in_parts(&[THREE_INTRUDERS, ONE_INTRUDER]),
                "the 8 s windows (no-gravity-long and no-gravity-lone)",
            ),
        ];
        let mut by_window = Vec::new();
        for (name, rows, which) in &windows {
            if let Some((slope, stderr, fit)) = jackknifed(rows, kinematic_slope) {
                by_window.push((slope, stderr));
                let cases: Vec<i64> = rows.iter().map(|r| r.case).collect();
                add(name, slope, stderr, [Some(PAPER_F_K_R2), None], &format!(
                    "f_k(2) fitted as f_k_R2 is, on {which} alone: {} rows; error a jackknife over cases (χ²/dof {:.2})",
                    fit.points, fit.reduced_chi_squared), &cases);
            }
        }
        if let [(short, short_error), (long, long_error)] = by_window[..] {
            let error = short_error.hypot(long_error);
            add("f_k_R2_window_difference", short - long, error, [None, None], &format!(
                "f_k_R2_window_2s − f_k_R2_window_8s, {:+.1} σ (distinct beds: the errors add in quadrature)",
                (short - long) / error), &no_gravity_cases);
        }
        let alike: Vec<Row> = no_gravity
            .iter()
            .map(|&r| Row {
                segregation_force_stderr: 1.0,
                kinematic_force_scale_stderr: 0.0,
                ..r.clone()
            })
            .collect();
        if let Some((slope, stderr, fit)) =
            jackknifed(&alike.iter().collect::<Vec<_>>(), kinematic_slope)
        {
            add("f_k_R2_unweighted", slope, stderr, [Some(PAPER_F_K_R2), None], &format!(
                "f_k(2) from the same {} g = 0 rows as f_k_R2, every row weighted alike (Σxy/Σx² through the origin) instead of by its errors; error a jackknife over cases",
                fit.points), &no_gravity_cases);
        }
        match matched_fits(&c.cases, &no_gravity, ONE_INTRUDER, THREE_INTRUDERS) {
            Some((lone, three)) => add("f_k_R2_lone", lone.slope, lone.stderr, [Some(PAPER_F_K_R2), None], &format!(
                "f_k(2) fitted as f_k_R2 is, on the {} beds of one intruder ({ONE_INTRUDER}) alone; the {} beds of three intruders at the same P₀, γ̇₀, C₀ and window ({THREE_INTRUDERS}) give {:.3} ± {:.3}, {:+.1} σ from it (runs and core-hours count both)",
                lone.cases.len(), three.cases.len(), three.slope, three.stderr,
                (three.slope - lone.slope) / lone.stderr.hypot(three.stderr)),
                &[lone.cases, three.cases].concat()),
            None => notes.push(format!("f_k(2) of one intruder a bed: fewer than three finished {ONE_INTRUDER} cases with a finished {THREE_INTRUDERS} case of the same parameters")),
        }
        if let Some((f_k, f_k_error, _)) = kinematic {
            let gravity: Vec<&Row> = two.iter().copied().filter(|r| r.gravity_z > 0.0).collect();
            match jackknifed(&gravity, |rows| gravity_slope(rows, f_k, f_k_error)) {
                Some((slope, stderr, fit)) => add("f_g_R2", slope, stderr, [Some(PAPER_F_G_R2), None], &format!(
                    "slope of F_seg − f_k F_k against −(∂p/∂z)V_i through the origin, {} g > 0 rows (fig. 5b), f_k the g = 0 rows'; error a jackknife over cases (points' own {:.3}, from the scatter {:.3}, χ²/dof {:.2})",
                    fit.points, fit.stderr, fit.stderr_from_scatter, fit.reduced_chi_squared),
                    &two.iter().map(|r| r.case).collect::<Vec<_>>()),
                None => notes.push("f_g(2): too few g > 0 rows of R = 2 to fit".into()),
            }
        }
    }
    let fits = size_ratio_entries(&done, &mut entries, &mut notes, &relative);
    if let Some(c) = done.get(FLOWS) {
        let rows: Vec<&Row> = c
            .rows
            .iter()
            .filter(|r| r.predicted_force_r2_fit.is_finite() && r.segregation_force_stderr > 0.0)
            .collect();
        if !rows.is_empty() {
            let agree = rows
                .iter()
                .filter(|r| r.segregation_force.signum() == r.predicted_force_r2_fit.signum())
                .count();
            let share = agree as f64 / rows.len() as f64;
            let chi2 = rows
                .iter()
                .map(|r| {
                    (r.segregation_force - r.predicted_force_r2_fit).powi(2)
                        / (r.segregation_force_stderr.powi(2)
                            + r.predicted_force_r2_fit_stderr.powi(2))
                })
                .sum::<f64>()
                / rows.len() as f64;
            // The parts (silo, wall, inclined, chute): the table's `flow` is the scenario's
            // type, which three of them share.
            let flows: std::collections::BTreeSet<&str> = rows
                .iter()
                .filter_map(|r| c.cases.get(usize::try_from(r.case).ok()?))
                .map(|case| case.part.as_deref().unwrap_or(&case.name))
                .collect();
            entries.insert("fig6_sign_agreement".into(), Entry {
                value: share,
                stderr: (share * (1.0 - share) / rows.len() as f64).sqrt(),
                // The paper reports no share; the law is what the signs are compared with.
                paper: None,
                law: None,
                crossing: None,
                runs: c.runs,
                core_hours: c.core_hours,
                about: format!("share of {} intruders ({}) whose measured F_seg has the sign of the R = 2 law's (f_g, f_k) = (2.28, 0.57) (fig. 6a); χ² per point against it {chi2:.2}", rows.len(), flows.into_iter().collect::<Vec<_>>().join(", ")),
                source: relative(&c.dir),
            });
        }
    }
    let mut rise_sink: BTreeMap<&str, RiseSink> = BTreeMap::new();
    if let Some(c) = done.get(CHUTE) {
        rise_sink.insert(
            "rise_sink_chute",
            rise_sink_points(c, &fits, "the chute at θ = 24°", &relative),
        );
        match chute_crossings(&c.rows) {
            Ok((measured, model)) => {
                let points = sweep_points(&c.rows);
                let sinking = sinking_crossing(points.iter().map(|&(r, y, _)| (r, y)));
                // The law (the paper's coefficients) at each run's own local values, between
                // the measured R as the points are.
                let mut own: Vec<(f64, f64)> = c
                    .rows
                    .iter()
                    .filter(|r| r.weight > 0.0 && r.segregation_force_stderr > 0.0)
                    .map(|r| (r.size_ratio, r.predicted_force / r.weight))
                    .collect();
                own.sort_by(|a, b| a.0.total_cmp(&b.0));
                let law = sinking_crossing(own.into_iter());
                let spread = crossing_spread(&points);
                let about = format!(
                    "R where the measured F_seg/(m_i g_z) passes from above 1 to below it (large intruders turn from rising to sinking) in the chute at θ = 24°, interpolated between neighbouring R (one intruder a bed), its error half the 68 % interval of {CROSSING_DRAWS} draws of the points over their errors, in which {} have no such crossing up to R = {}; every crossing of 1 measured: {}; the law's: {} at the runs' own local values (`law`), {} at the paper's fig. 10 conditions; paper: R ≈ 4 (§4)",
                    spread.as_ref().map_or("all".into(), |s| format!("{:.1} %", 100.0 * s.no_crossing_probability)),
                    points.last().map_or(f64::NAN, |p| p.0),
                    list(&measured.iter().map(|m| m.0).collect::<Vec<_>>()),
                    law.map_or("none".into(), |r| format!("{r:.2}")),
                    list(&model));
                match (sinking, spread) {
                    (Some(value), Some(spread)) => {
                        entries.insert(
                            "chute_crossover_R".into(),
                            Entry {
                                value,
                                stderr: 0.5 * (spread.interval_68[1] - spread.interval_68[0]),
                                paper: Some(PAPER_CHUTE_CROSSING),
                                law,
                                crossing: Some(spread),
                                runs: c.runs,
                                core_hours: c.core_hours,
                                about,
                                source: relative(&c.dir),
                            },
                        );
                    }
                    _ => notes.push(format!("chute: no sinking crossing measured: {about}")),
                }
            }
            Err(e) => notes.push(format!("chute: {e}")),
        }
    }
    if let Some(c) = done.get(COVERAGE) {
        match coverage(&c.rows) {
            Some((share, n)) => {
                entries.insert("coverage_1sigma".into(), Entry {
                    value: share,
                    stderr: (0.6827 * (1.0 - 0.6827) / n as f64).sqrt(),
                    paper: None,
                    law: None,
                    crossing: None,
                    runs: c.runs,
                    core_hours: c.core_hours,
                    about: format!("share of {n} replicas (seeds) whose F_seg is within its own 1σ of the pooled mean of the others; honest errors cover 68.3 % of a true value, and {:.1} % of the others' mean for {n} replicas of equal errors (the others' mean has its own error); the error given is the binomial spread at 68.3 %", 100.0 * expected_coverage(n)),
                    source: relative(&c.dir),
                });
            }
            None => notes.push("coverage: fewer than 3 replicas finished".into()),
        }
    }
    // Item 7 runs outside the campaigns (validation/liggghts/side-by-side.sh needs LIGGGHTS);
    // its comparison is reported as it was last written, without its profiles' columns.
    let liggghts = if quick { None } else { side_by_side(root)? };
    let total_core_hours: f64 = done.values().map(|c| c.core_hours).sum();
    let total_runs: usize = done.values().map(|c| c.runs).sum();
    let mut all_entries = serde_json::to_value(&entries)?;
    for (name, fit) in &fits {
        all_entries[*name] = serde_json::to_value(fit)?;
    }
    for (name, sweep) in &rise_sink {
        all_entries[*name] = serde_json::to_value(sweep)?;
    }
    let results = json!({
        "schema": "segforce-validation",
        "schema_version": 1,
        "segforce_version": env!("CARGO_PKG_VERSION"),
        "quick": quick,
        "runs": total_runs,
        "core_hours": total_core_hours,
        "entries": all_entries,
        "liggghts": liggghts.clone().unwrap_or(Value::Null),
        "notes": notes,
    });
    std::fs::create_dir_all(out)?;
    // segforce's own coefficient set, once both factors are fitted across R.
    if let (Some(f_g), Some(f_k)) = (fits.get("f_g_fit"), fits.get("f_k_fit")) {
        let source = format!(
            "{} cases of validation/size-ratio and validation/force-scales",
            f_g.fit.cases.max(f_k.fit.cases)
        );
        let text = size_ratio::coefficient_set_toml(&f_g.fit, &f_k.fit, &source);
        segforce_samplers::write_atomically(
            &out.join(format!("{}.toml", size_ratio::REFIT_SET)),
            text.as_bytes(),
        )?;
    }
    segforce_samplers::write_atomically(
        &out.join("results.json"),
        format!("{}\n", serde_json::to_string_pretty(&results)?).as_bytes(),
    )?;
    let report = report(
        &entries,
        &fits,
        &done,
        &notes,
        liggghts.as_ref(),
        root,
        out,
        quick,
    )?;
    segforce_samplers::write_atomically(report_path, report.as_bytes())?;
    Ok(())
}

/// One size ratio of a rise-sink sweep: F_seg/(m_i g_z) measured, and the law's at the
/// run's own local values with the paper's coefficients (`law`), with f_k refitted to the
/// P₀ ≥ 1000 Pa cases (`law_P0ge1000`) and with segforce's own refit of both factors
/// (`law_refit`), each null until its fit exists (five size ratios measured).
#[derive(Serialize)]
struct RiseSinkPoint {
    #[serde(rename = "R")]
    size_ratio: f64,
    value: f64,
    stderr: f64,
    law: f64,
    /// The law's error from the run's local values' (the paper's coefficients have none).
    law_stderr: f64,
    #[serde(rename = "law_P0ge1000")]
    law_p0_ge_1000: Option<f64>,
    law_refit: Option<f64>,
}

/// A rise-sink sweep over R (fig. 10), as `results.json` holds it.
#[derive(Serialize)]
struct RiseSink {
    points: Vec<RiseSinkPoint>,
    about: String,
    source: String,
    runs: usize,
    core_hours: f64,
}

/// The sweep `c`'s points against the law's three versions at each run's own local
/// values: F = f_g(R) (−∂p/∂z)V_i + f_k(R) (p/γ̇)(∂γ̇/∂z)V_i over m_i g_z, the scales the
/// run measured at z_eq.
fn rise_sink_points(
    c: &Done,
    fits: &BTreeMap<&'static str, FitEntry>,
    flow: &str,
    relative: &dyn Fn(&Path) -> String,
) -> RiseSink {
    let factor = |name: &str| -> Option<[f64; 4]> {
        let fit = &fits.get(name)?.fit;
        Some(std::array::from_fn(|i| fit.parameters[&fit.names[i]].value))
    };
    let (f_g, f_k, f_k_1000) = (
        factor("f_g_fit"),
        factor("f_k_fit"),
        factor("f_k_fit_P0ge1000"),
    );
    let paper = Coefficients::jing2021();
    let mut rows: Vec<&Row> = c
        .rows
        .iter()
        .filter(|r| r.weight > 0.0 && r.segregation_force_stderr > 0.0)
        .collect();
    rows.sort_by(|a, b| a.size_ratio.total_cmp(&b.size_ratio));
    let ratio = |r: &Row, f_g: f64, f_k: f64| {
        (f_g * r.gravity_force_scale + f_k * r.kinematic_force_scale) / r.weight
    };
    let points = rows
        .iter()
        .map(|r| {
            let big_r = r.size_ratio;
            RiseSinkPoint {
                size_ratio: big_r,
                value: r.segregation_force / r.weight,
                stderr: r.segregation_force_stderr / r.weight,
                law: r.predicted_force / r.weight,
                law_stderr: r.predicted_force_stderr / r.weight,
                law_p0_ge_1000: f_k_1000.map(|k| {
                    ratio(
                        r,
                        paper.f_g.value(big_r),
                        KinematicFactor::evaluate(&k, big_r),
                    )
                }),
                law_refit: f_g.zip(f_k).map(|(g, k)| {
                    ratio(
                        r,
                        GravityFactor::evaluate(&g, big_r),
                        KinematicFactor::evaluate(&k, big_r),
                    )
                }),
            }
        })
        .collect::<Vec<RiseSinkPoint>>();
    let within = |p: &&RiseSinkPoint| (p.value - p.law).abs() <= 2.0 * p.stderr.hypot(p.law_stderr);
    let agree: Vec<String> = points
        .iter()
        .filter(within)
        .map(|p| p.size_ratio.to_string())
        .collect();
    let apart: Vec<String> = points
        .iter()
        .filter(|p| !within(p))
        .map(|p| {
            format!(
                "R = {} ({:+.1} σ)",
                p.size_ratio,
                (p.value - p.law) / p.stderr.hypot(p.law_stderr)
            )
        })
        .collect();
    RiseSink {
        about: format!(
            "F_seg/(m_i g_z) in {flow} at each R (one bed each), against the law at that run's own local values at z_eq; with the paper's coefficients (law) it agrees within 2σ (both errors) at R = {}, not at {}; the law with f_k refitted to the P₀ ≥ 1000 Pa cases (law_P0ge1000: the paper's own such refit is not printed, so segforce's, null until five size ratios are measured), and with segforce's refit of both factors (law_refit, likewise)",
            if agree.is_empty() { "none".into() } else { agree.join(", ") },
            if apart.is_empty() { "none".into() } else { apart.join(", ") },
        ),
        points,
        source: relative(&c.dir),
        runs: c.runs,
        core_hours: c.core_hours,
    }
}

/// A form of eq. (3.4) or (3.5) fitted across R, as `results.json` holds it.
#[derive(Serialize)]
struct FitEntry {
    #[serde(flatten)]
    fit: FormFit,
    /// The paper's parameters, by the same names.
    paper: BTreeMap<String, f64>,
    runs: usize,
    core_hours: f64,
    about: String,
}

/// The size-ratio campaign's entries: `f_k_R<R>` and `f_g_R<R>` for each of its R (R = 2
/// is force-scales' `f_k_R2`, `f_g_R2`), and eqs. (3.4)–(3.5) fitted to those with R = 2
/// (`f_g_fit`, `f_k_fit`, and `f_k_fit_P0ge1000` on the cases at P₀ ≥ 1000 Pa alone).
fn size_ratio_entries(
    done: &BTreeMap<&str, Done>,
    entries: &mut BTreeMap<String, Entry>,
    notes: &mut Vec<String>,
    relative: &dyn Fn(&Path) -> String,
) -> BTreeMap<&'static str, FitEntry> {
    let mut fits = BTreeMap::new();
    let Some(c) = done.get(SIZE_RATIO) else {
        return fits;
    };
    let paper = Coefficients::jing2021();
    let two = done.get(FORCE_SCALES);
    let r2 = |r: &&Row| (r.size_ratio - 2.0).abs() < 1e-9;
    // P₀ of a row's case, from the scenario its campaign file makes.
    let pressure_at_least = |c: &Done, r: &Row, least: f64| {
        least == f64::NEG_INFINITY
            || usize::try_from(r.case)
                .ok()
                .and_then(|k| c.cases.get(k))
                .and_then(|case| segforce_scenario::parse_generated(&case.scenario).ok())
                .and_then(|s| s.flow.overburden_pressure())
                .is_some_and(|p| p >= least)
    };
    // The points of both campaigns, each with the campaign it costs.
    let points = |least: f64| {
        let ours: Vec<&Row> = c
            .rows
            .iter()
            .filter(|r| pressure_at_least(c, r, least))
            .collect();
        let theirs: Vec<&Row> = two.map_or_else(Vec::new, |t| {
            t.rows
                .iter()
                .filter(r2)
                .filter(|r| pressure_at_least(t, r, least))
                .collect()
        });
        let kinematic = size_ratio::kinematic_points(ours.iter().copied());
        let gravity = size_ratio::gravity_points(ours.iter().copied(), &kinematic);
        let kinematic_two = size_ratio::kinematic_points(theirs.iter().copied());
        let gravity_two = size_ratio::gravity_points(theirs.iter().copied(), &kinematic_two);
        (kinematic, gravity, kinematic_two, gravity_two)
    };
    let (kinematic, gravity, kinematic_two, gravity_two) = points(f64::NEG_INFINITY);
    let usage = |ours: &[Point], theirs: &[Point]| {
        let (runs, hours) = c.usage(ours.iter().flat_map(|p| p.slope.cases.iter().copied()));
        let (runs_two, hours_two) = two.map_or((0, 0.0), |t| {
            t.usage(theirs.iter().flat_map(|p| p.slope.cases.iter().copied()))
        });
        (runs + runs_two, hours + hours_two)
    };
    for (points, which, symbol, law) in [
        (&kinematic, "f_k", "(p/γ̇)(∂γ̇/∂z)V_i", "3.5"),
        (&gravity, "f_g", "−(∂p/∂z)V_i", "3.4"),
    ] {
        for p in points.iter() {
            let name = format!("{which}_R{}", size_ratio::size_ratio_name(p.size_ratio));
            let (runs, core_hours) = c.usage(p.slope.cases.iter().copied());
            let fit = &p.slope.fit;
            let curve = if which == "f_k" {
                paper.f_k.value(p.size_ratio)
            } else {
                paper.f_g.value(p.size_ratio)
            };
            entries.insert(
                name,
                Entry {
                    value: p.value(),
                    stderr: p.stderr(),
                    // The paper reports its fitted curves, so their value at R is both.
                    paper: Some(curve),
                    law: Some(curve),
                    crossing: None,
                    runs,
                    core_hours,
                    about: format!(
                        "R = {}: slope of F_seg{} against {symbol} through the origin, {} rows of {} cases (fig. 8); error a jackknife over cases (points' own {:.3}, χ²/dof {:.2}, intercept {}); paper: eq. {law}",
                        p.size_ratio,
                        if which == "f_g" { " − f_k F_k" } else { "" },
                        fit.points,
                        p.slope.cases.len(),
                        fit.stderr,
                        fit.reduced_chi_squared,
                        fit.intercept.zip(fit.intercept_stderr).map_or("—".into(), |(i, e)| format!("{i:.2e} ± {e:.2e} N")),
                    ),
                    source: relative(&c.dir),
                },
            );
        }
    }
    let with_two = |ours: &[Point], theirs: &[Point]| {
        let mut all: Vec<Point> = ours.iter().chain(theirs).cloned().collect();
        all.sort_by(|a, b| a.size_ratio.total_cmp(&b.size_ratio));
        all
    };
    let (k_ours_1000, _, k_two_1000, _) = points(1000.0);
    let paper_parameters = |names: [&str; 4], values: [f64; 4]| {
        names
            .iter()
            .zip(values)
            .map(|(n, v)| (n.to_string(), v))
            .collect::<BTreeMap<_, _>>()
    };
    let forms: [(&'static str, &[Point], &[Point], &str); 3] = [
        (
            "f_g_fit",
            &gravity,
            &gravity_two,
            "eq. (3.4), f_g(R) = [1 − c1 exp(−R/R1)] [1 + c2 exp(−R/R2)]",
        ),
        (
            "f_k_fit",
            &kinematic,
            &kinematic_two,
            "eq. (3.5), f_k(R) = f_inf tanh((R − 1)/R1) [1 + c2 exp(−R/R2)]",
        ),
        (
            "f_k_fit_P0ge1000",
            &k_ours_1000,
            &k_two_1000,
            "eq. (3.5) on the cases at P₀ ≥ 1000 Pa alone (the paper's second fit of f_k)",
        ),
    ];
    for (name, ours, theirs, form) in forms {
        let all = with_two(ours, theirs);
        let fitted = if name == "f_g_fit" {
            size_ratio::fit_form(&all, &paper.f_g).map(|f| {
                (
                    f,
                    paper_parameters(GravityFactor::PARAMETER_NAMES, paper.f_g.parameters()),
                )
            })
        } else {
            size_ratio::fit_form(&all, &paper.f_k).map(|f| {
                (
                    f,
                    paper_parameters(KinematicFactor::PARAMETER_NAMES, paper.f_k.parameters()),
                )
            })
        };
        match fitted {
            Ok((fit, paper)) => {
                let (runs, core_hours) = usage(ours, theirs);
                let about = format!(
                    "{form} fitted to the measured factor at R = {} (R = 2 from force-scales), each weighted by its jackknifed error; parameters' errors and correlation a jackknife over all {} cases ({} refits converged)",
                    list(&fit.size_ratios), fit.cases, fit.jackknife_fits
                );
                fits.insert(
                    name,
                    FitEntry {
                        fit,
                        paper,
                        runs,
                        core_hours,
                        about,
                    },
                );
            }
            Err(e) => notes.push(format!("{name} ({form}): {e}")),
        }
    }
    fits
}

fn list(values: &[f64]) -> String {
    if values.is_empty() {
        return "none".into();
    }
    values
        .iter()
        .map(|v| format!("{v:.2}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The cases of the campaign in `dir` as its `cases.json` lists them (the table's case
/// numbers), each with its part from the campaign file where `cases.json` has none (written
/// by a segforce before parts were recorded).
fn cases_with_parts(campaign: &Campaign, dir: &Path) -> Result<Vec<Case>> {
    let mut cases = segforce_campaign::read_cases(dir)?;
    for case in cases.iter_mut() {
        let planned = campaign.cases.iter().find(|c| c.name == case.name);
        if case.part.is_none() {
            case.part = planned.and_then(|c| c.part.clone());
        }
        // cases.json keeps the parameters, the campaign file the scenario they make.
        if let Some(planned) = planned {
            case.scenario.clone_from(&planned.scenario);
        }
    }
    Ok(cases)
}

/// f_k(2) from some rows: the slope, its jackknife error, and the cases it rests on.
struct KinematicFit {
    slope: f64,
    stderr: f64,
    cases: Vec<i64>,
}

/// f_k(2) from the rows of `part`'s beds and from those of `against`'s, each kept only where
/// the other part has a bed of the same varied parameters (the two parts vary the same keys,
/// so their values' text matches).
fn matched_fits(
    cases: &[Case],
    rows: &[&Row],
    part: &str,
    against: &str,
) -> Option<(KinematicFit, KinematicFit)> {
    let case = |r: &Row| cases.get(usize::try_from(r.case).ok()?);
    let of_part = |part: &str| -> Vec<&Row> {
        rows.iter()
            .copied()
            .filter(|r| case(r).is_some_and(|c| c.part.as_deref() == Some(part)))
            .collect()
    };
    let parameters = |r: &Row| case(r).map(|c| &c.parameters);
    let (ours, theirs) = (of_part(part), of_part(against));
    let (ours, theirs): (Vec<&Row>, Vec<&Row>) = (
        ours.iter()
            .copied()
            .filter(|r| theirs.iter().any(|o| parameters(o) == parameters(r)))
            .collect(),
        theirs
            .iter()
            .copied()
            .filter(|r| ours.iter().any(|o| parameters(o) == parameters(r)))
            .collect(),
    );
    let fit = |rows: &[&Row]| {
        let (slope, stderr, _) = jackknifed(rows, kinematic_slope)?;
        let mut cases: Vec<i64> = rows.iter().map(|r| r.case).collect();
        cases.sort_unstable();
        cases.dedup();
        Some(KinematicFit {
            slope,
            stderr,
            cases,
        })
    };
    Some((fit(&ours)?, fit(&theirs)?))
}

/// A slope fitted on all rows, its error a jackknife over the cases (leave one case out),
/// and the full fit; `None` when fewer than three cases fit.
fn jackknifed(rows: &[&Row], fit: impl Fn(&[&Row]) -> Option<Slope>) -> Option<(f64, f64, Slope)> {
    jackknife(rows, fit).map(|j| (j.fit.slope, j.stderr, j.fit))
}

/// A slope of rows with its jackknife over cases: what a fit across R needs to carry the
/// same jackknife on.
#[derive(Clone, Debug)]
pub struct Jackknifed {
    /// The fit on all rows.
    pub fit: Slope,
    /// The jackknife's standard error.
    pub stderr: f64,
    /// The cases, and the slope with each left out, in the same order.
    pub cases: Vec<i64>,
    pub leave_out: Vec<f64>,
}

/// [`jackknifed`], keeping each case's leave-one-out slope.
pub(crate) fn jackknife(
    rows: &[&Row],
    fit: impl Fn(&[&Row]) -> Option<Slope>,
) -> Option<Jackknifed> {
    let all = fit(rows)?;
    let mut cases: Vec<i64> = rows.iter().map(|r| r.case).collect();
    cases.sort_unstable();
    cases.dedup();
    if cases.len() < 3 {
        return None;
    }
    let (cases, leave_out): (Vec<i64>, Vec<f64>) = cases
        .iter()
        .filter_map(|&c| {
            let kept: Vec<&Row> = rows.iter().copied().filter(|r| r.case != c).collect();
            fit(&kept).map(|s| (c, s.slope))
        })
        .unzip();
    let n = leave_out.len() as f64;
    let mean = leave_out.iter().sum::<f64>() / n;
    let variance = (n - 1.0) / n * leave_out.iter().map(|s| (s - mean).powi(2)).sum::<f64>();
    Some(Jackknifed {
        fit: all,
        stderr: variance.sqrt(),
        cases,
        leave_out,
    })
}

pub(crate) fn kinematic_slope(rows: &[&Row]) -> Option<Slope> {
    fits::slope_through_origin(rows.iter().map(|r| {
        (
            r.kinematic_force_scale,
            r.kinematic_force_scale_stderr,
            r.segregation_force,
            r.segregation_force_stderr,
        )
    }))
    .ok()
}

pub(crate) fn gravity_slope(rows: &[&Row], f_k: f64, f_k_error: f64) -> Option<Slope> {
    fits::slope_through_origin(rows.iter().map(|r| {
        let (ordinate, error) = r.gravity_ordinate(f_k, f_k_error);
        (
            r.gravity_force_scale,
            r.gravity_force_scale_stderr,
            ordinate,
            error,
        )
    }))
    .ok()
}

/// χ²/dof of F_seg against `(∂γ̇/∂z) V_i` alone and against the kinematic scale, on the same
/// rows: the first has no p/γ̇ and fails to collapse runs of different P₀ and γ̇₀.
fn curvature_only_collapse(rows: &[&Row]) -> Option<(f64, f64)> {
    let with = kinematic_slope(rows)?;
    let without = fits::slope_through_origin(rows.iter().map(|r| {
        let scale = r.shear_rate_gradient * r.intruder_volume;
        (
            scale,
            r.shear_rate_gradient_stderr * r.intruder_volume,
            r.segregation_force,
            r.segregation_force_stderr,
        )
    }))
    .ok()?;
    Some((without.reduced_chi_squared, with.reduced_chi_squared))
}

/// μ against the reference curve in the bulk of the g = 0, C₀ = 0 runs.
struct FrictionDeviation {
    /// Per run: (I, μ, deviation μ/μ_ref(I) − 1, its error).
    points: Vec<(f64, f64, f64, f64)>,
    /// The runs' case numbers.
    cases: Vec<i64>,
    max_deviation: f64,
    max_deviation_stderr: f64,
    mean_deviation: f64,
    mean_deviation_stderr: f64,
    inertial_range: (f64, f64),
}

fn friction_deviation(c: &Done) -> Result<FrictionDeviation> {
    let law = MuIRheology::default();
    let cases = fits::case_numbers(&c.table, &c.dir)?;
    let gravity = c.table.require("gravity_z", &c.dir)?;
    let curvature = c.table.floats("flow.normalized_curvature");
    let mut runs: Vec<i64> = cases
        .iter()
        .zip(&gravity)
        .enumerate()
        .filter(|&(k, (_, &g))| g == 0.0 && curvature.as_ref().is_none_or(|c| c[k] == 0.0))
        .map(|(_, (&case, _))| case as i64)
        .collect();
    runs.dedup();
    let (mut points, mut used) = (Vec::new(), Vec::new());
    for case in runs {
        let run = c
            .cases
            .get(usize::try_from(case).unwrap_or(usize::MAX))
            .with_context(|| format!("{}: no case {case}", c.dir.display()))?
            .dir(&c.dir);
        let run_dir = segforce_analysis::RunDir::new(&run);
        let profiles_path = run_dir.csv_path(segforce_analysis::run_dir::PROFILES);
        let profiles = Table::read_csv(&profiles_path)?;
        let summary = segforce_analysis::read_summary(&run_dir)?.summary;
        let info = run_dir.read_run_info()?;
        let (d, floor, lid) = (info.bed_diameter, info.bins.z_lo, summary.global.lid_height);
        if !lid.is_finite() {
            bail!("{}: summary.json: no global.lid_height", run.display());
        }
        let radius = 0.5 * d * info.size_ratio;
        let z_eq: Vec<f64> = summary
            .intruders
            .iter()
            .map(|i| i.z_eq)
            .filter(|z| z.is_finite())
            .collect();
        let column = |name: &str| profiles.require(name, &profiles_path);
        let (z, mu, mu_err, i, i_err) = (
            column("z")?,
            column("friction")?,
            column("friction_stderr")?,
            column("inertial_number")?,
            column("inertial_number_stderr")?,
        );
        let bulk: Vec<usize> = (0..z.len())
            .filter(|&k| {
                let height = z[k] - floor;
                height >= BULK_MARGIN * d
                    && height <= lid - BULK_MARGIN * d
                    && z_eq.iter().all(|&e| (z[k] - e).abs() > radius + d)
                    && mu[k].is_finite()
                    && i[k].is_finite()
                    && mu_err[k] > 0.0
            })
            .collect();
        if bulk.is_empty() {
            continue;
        }
        // The bins of a uniform shear share its fluctuations: their mean's error is the
        // bins' own, not that over √n.
        let n = bulk.len() as f64;
        let mean = |v: &[f64]| bulk.iter().map(|&k| v[k]).sum::<f64>() / n;
        let (mu_mean, i_mean, mu_error, i_error) =
            (mean(&mu), mean(&i), mean(&mu_err), mean(&i_err));
        let reference = law.friction(i_mean);
        let slope =
            (law.friction(i_mean * 1.001) - law.friction(i_mean * 0.999)) / (0.002 * i_mean);
        let deviation = mu_mean / reference - 1.0;
        let error = mu_error.hypot(slope * i_error) / reference;
        points.push((i_mean, mu_mean, deviation, error));
        used.push(case);
    }
    if points.is_empty() {
        bail!("no bulk bins in the g = 0, C₀ = 0 runs");
    }
    let worst = points
        .iter()
        .max_by(|a, b| a.2.abs().total_cmp(&b.2.abs()))
        .expect("points");
    let weights: f64 = points.iter().map(|p| p.3.powi(-2)).sum();
    let mean_deviation = points.iter().map(|p| p.2 * p.3.powi(-2)).sum::<f64>() / weights;
    let (lo, hi) = points.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), p| {
        (lo.min(p.0), hi.max(p.0))
    });
    Ok(FrictionDeviation {
        max_deviation: worst.2.abs(),
        max_deviation_stderr: worst.3,
        mean_deviation,
        mean_deviation_stderr: weights.powf(-0.5),
        inertial_range: (lo, hi),
        points,
        cases: used,
    })
}

/// The measured crossings of F_seg/(m_i g_z) = 1 over R, each with its error from the
/// errors of its two neighbours, and the law's crossings at the paper's chute conditions.
/// A measured R with its error.
type Measured = (f64, f64);

/// Every R where the measured F_seg/(m_i g_z) crosses 1 between neighbouring R, linearly
/// interpolated, each with the error its two ends give it; and the law's crossings at the
/// paper's fig. 10 conditions.
fn chute_crossings(rows: &[Row]) -> Result<(Vec<Measured>, Vec<f64>)> {
    let points = sweep_points(rows);
    if points.len() < 2 {
        bail!("fewer than two size ratios measured");
    }
    let mut crossings = Vec::new();
    for pair in points.windows(2) {
        let ((r0, y0, e0), (r1, y1, e1)) = (pair[0], pair[1]);
        if (y0 - 1.0) * (y1 - 1.0) < 0.0 {
            let t = (1.0 - y0) / (y1 - y0);
            let r = r0 + t * (r1 - r0);
            // dR/dy at each end of the linear interpolation.
            let slope = (r1 - r0) / (y1 - y0);
            let error = slope.abs() * ((1.0 - t) * e0).hypot(t * e1);
            crossings.push((r, error));
        }
    }
    let conditions: LocalConditions = PaperFlow::InclinedChute24Deg.conditions();
    let grid: Vec<f64> = (0..=780).map(|k| 0.2 + 0.01 * k as f64).collect();
    let model =
        segforce_model::rise_sink_transitions(&Coefficients::jing2021(), &conditions, 1.0, &grid)?;
    Ok((crossings, model))
}

/// The share of `n` replicas of equal, honest errors σ within σ of the mean of the others:
/// their difference has the standard deviation σ √(1 + 1/(n − 1)).
fn expected_coverage(n: usize) -> f64 {
    let reach = 1.0 / (1.0 + 1.0 / (n as f64 - 1.0)).sqrt();
    libm::erf(reach / std::f64::consts::SQRT_2)
}

/// The share of replicas whose F_seg lies within its own 1σ of the weighted mean of the
/// other replicas; and how many replicas.
/// Each replica's F_seg and its own error, those with an error.
fn replicas(rows: &[Row]) -> Vec<(f64, f64)> {
    rows.iter()
        .filter(|r| r.segregation_force_stderr > 0.0)
        .map(|r| (r.segregation_force, r.segregation_force_stderr))
        .collect()
}

/// The inverse-variance mean of `(value, error)` pairs and its error.
fn pooled<'a>(values: impl Iterator<Item = &'a (f64, f64)>) -> (f64, f64) {
    let (sum, weights) = values.fold((0.0, 0.0), |(s, w), &(f, e)| {
        (s + f / (e * e), w + 1.0 / (e * e))
    });
    (sum / weights, weights.powf(-0.5))
}

fn coverage(rows: &[Row]) -> Option<(f64, usize)> {
    let replicas = replicas(rows);
    if replicas.len() < 3 {
        return None;
    }
    let covered = (0..replicas.len())
        .filter(|&k| {
            let (others, _) = pooled(
                replicas
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != k)
                    .map(|(_, r)| r),
            );
            (replicas[k].0 - others).abs() <= replicas[k].1
        })
        .count();
    Some((covered as f64 / replicas.len() as f64, replicas.len()))
}

/// Each replica's F_seg with its own 1σ beside the pooled (inverse-variance) mean of all
/// and its error: the spread that `coverage_1sigma` counts (which compares each replica
/// with the others' mean); `None` without a replica that has an error.
fn coverage_figure(rows: &[Row]) -> Option<crate::figures::Figure> {
    use crate::figures::{Band, Curve, Figure, Point, Series};
    let replicas = replicas(rows);
    if replicas.is_empty() {
        return None;
    }
    let (pooled, pooled_error) = pooled(replicas.iter());
    let ends = [0.5, replicas.len() as f64 + 0.5];
    Some(Figure {
        title: "Replicas over seeds: F_seg and its own 1σ".into(),
        x_label: "replica".into(),
        y_label: "F_seg [N]".into(),
        series: vec![Series::filled(
            "replica mean ± its 1σ",
            replicas
                .iter()
                .enumerate()
                .map(|(k, &(force, error))| Point::new(k as f64 + 1.0, force).errors(0.0, error))
                .collect(),
        )],
        curves: vec![Curve {
            label: "pooled mean".into(),
            xy: ends.iter().map(|&x| (x, pooled)).collect(),
            colour: plotters::style::BLACK,
            dashed: true,
        }],
        bands: vec![Band {
            label: "pooled mean ± its error".into(),
            xs: ends
                .iter()
                .map(|&x| (x, pooled - pooled_error, pooled + pooled_error))
                .collect(),
        }],
        colour_label: None,
        y_range: None,
        log_x: false,
    })
}

/// validation/liggghts/comparison.json, less its profiles, or `None` where it was not made.
fn side_by_side(root: &Path) -> Result<Option<Value>> {
    let path = root.join(LIGGGHTS_COMPARISON);
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let mut value: Value = serde_json::from_str(&text)
        .with_context(|| format!("{} is not the JSON compare.py writes", path.display()))?;
    if let Some(map) = value.as_object_mut() {
        map.remove("profiles");
        map.insert("source".into(), json!(LIGGGHTS_COMPARISON));
    }
    Ok(Some(value))
}

/// Where validation/liggghts/side-by-side.sh leaves its comparison and figure.
const LIGGGHTS_COMPARISON: &str = "validation/liggghts/comparison.json";
const LIGGGHTS_FIGURE: &str = "validation/liggghts/side-by-side.png";

/// The side-by-side's section of VALIDATION.md.
fn liggghts_section(md: &mut String, c: &Value) -> Result<()> {
    let scaled = |v: &Value, scale: f64| {
        format!(
            "{:.4} ± {:.4}",
            scale * v[0].as_f64().unwrap_or(f64::NAN),
            scale * v[1].as_f64().unwrap_or(f64::NAN)
        )
    };
    let pair = |v: &Value| scaled(v, 1.0);
    let number = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    writeln!(md, "\n## LIGGGHTS 3.8 side by side\n")?;
    writeln!(md, "{}; window {:.3}–{:.3} s; {} segforce and {} LIGGGHTS frames. The runs: `validation/liggghts/segforce-run` (summary, profiles) and `validation/liggghts/liggghts-run` (log, series); redo: `validation/liggghts/side-by-side.sh` (then `segforce validate --report-only`).\n",
        c["case"].as_str().unwrap_or(""), number(&c["window"][0]), number(&c["window"][1]),
        c["frames"]["segforce"], c["frames"]["liggghts"])?;
    writeln!(md, "| quantity | segforce | LIGGGHTS |\n|---|---|---|")?;
    writeln!(
        md,
        "| lid's mean particle height above the bottom wall [mm] | {} | {} |",
        scaled(&c["lid_height"]["segforce"], 1e3),
        scaled(&c["lid_height"]["liggghts"], 1e3)
    )?;
    writeln!(
        md,
        "| contacts per particle | {} | {} |",
        pair(&c["contacts_per_particle"]["segforce"]),
        pair(&c["contacts_per_particle"]["liggghts"])
    )?;
    writeln!(
        md,
        "| F_seg, mean of the intruders [N] | {} | {} |",
        pair(&c["segregation_force_mean"]["segforce"]),
        pair(&c["segregation_force_mean"]["liggghts"])
    )?;
    if let Some(forces) = c["segregation_force"].as_array() {
        for f in forces {
            writeln!(
                md,
                "| F_seg, intruder {} [N] | {} | {} |",
                f["intruder"],
                pair(&f["segforce"]),
                pair(&f["liggghts"])
            )?;
        }
    }
    writeln!(md, "\n| profile (bulk bins) | largest relative difference | mean relative difference | χ² per bin |\n|---|---|---|---|")?;
    for (name, key) in [
        ("packing fraction φ(z)", "packing_fraction"),
        ("velocity u(z)", "velocity_x"),
        ("contact pressure p(z)", "pressure"),
        (
            "contact σ_zz(z) (χ² with p's errors: segforce gives none of σ_zz)",
            "stress_zz",
        ),
    ] {
        let q = &c[key];
        writeln!(
            md,
            "| {name} | {:.4} | {:.4} | {:.2} |",
            number(&q["max_rel_dev"]),
            number(&q["mean_rel_dev"]),
            number(&q["chi2_per_bin"])
        )?;
    }
    writeln!(md, "\n![{LIGGGHTS_FIGURE}]({LIGGGHTS_FIGURE})\n")?;
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn report(
    entries: &BTreeMap<String, Entry>,
    fits: &BTreeMap<&str, FitEntry>,
    done: &BTreeMap<&str, Done>,
    notes: &[String],
    liggghts: Option<&Value>,
    root: &Path,
    out: &Path,
    quick: bool,
) -> Result<String> {
    let mut md = String::new();
    writeln!(
        md,
        "# Validation: the study's headline numbers from segforce's own runs\n"
    )?;
    writeln!(md, "Generated by `segforce validate{}` (segforce {}); do not edit: the prose that is not generated comes from `validation/notes.md`. Every number below comes from the run directories under `{}`, one per case, whose summaries and profiles are committed.\n",
        if quick { " --quick" } else { "" }, env!("CARGO_PKG_VERSION"), out.strip_prefix(root).unwrap_or(out).display())?;
    if quick {
        writeln!(md, "**This is the smoke version**: tiny beds and phases of a few hundredths of a second. Its numbers check the path, not the physics.\n")?;
    }
    writeln!(
        md,
        "| quantity | paper | law | segforce ± 1σ | runs | core-hours | from |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|")?;
    for (name, e) in entries {
        let shown = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.3}"));
        writeln!(
            md,
            "| `{name}` | {} | {} | {:.4} ± {:.4} | {} | {:.2} | `{}` |",
            shown(e.paper),
            shown(e.law),
            e.value,
            e.stderr,
            e.runs,
            e.core_hours,
            e.source
        )?;
    }
    writeln!(md)?;
    for (name, e) in entries {
        writeln!(md, "- `{name}`: {}.", e.about)?;
    }
    for (name, f) in fits {
        writeln!(
            md,
            "- `{name}`: {}; χ²/dof {:.2}, the paper's curve against the same points {:.2}:\n",
            f.about, f.fit.chi2_per_dof, f.fit.paper_curve_chi2_per_dof
        )?;
        writeln!(
            md,
            "  | parameter | paper | segforce ± 1σ |\n  |---|---|---|"
        )?;
        for (parameter, p) in &f.fit.parameters {
            let paper = f
                .paper
                .get(parameter)
                .map_or("—".to_string(), |v| format!("{v:.3}"));
            writeln!(
                md,
                "  | `{parameter}` | {paper} | {:.3} ± {:.3} |",
                p.value, p.stderr
            )?;
        }
    }
    if !notes.is_empty() {
        writeln!(md, "\nNot measured (yet):\n")?;
        for note in notes {
            writeln!(md, "- {note}")?;
        }
    }
    writeln!(md, "\n## Figures\n")?;
    for (name, c) in done {
        let figures = c.dir.join("figures");
        let mut pngs: Vec<PathBuf> = std::fs::read_dir(&figures)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "png"))
            .collect();
        pngs.sort();
        writeln!(
            md,
            "### {name} ({} runs, {:.2} core-hours)\n",
            c.runs, c.core_hours
        )?;
        for png in pngs {
            let at = png.strip_prefix(root).unwrap_or(&png).display().to_string();
            writeln!(md, "![{at}]({at})")?;
        }
        writeln!(
            md,
            "\nRedo: `segforce validate --only {name}{}`; the table: `{}/results.csv`.\n",
            if quick { " --quick" } else { "" },
            c.dir.strip_prefix(root).unwrap_or(&c.dir).display()
        )?;
    }
    if let Some(c) = liggghts {
        liggghts_section(&mut md, c)?;
    }
    let notes_file = root.join("validation/notes.md");
    if !quick && notes_file.exists() {
        md.push_str(&std::fs::read_to_string(&notes_file)?);
    }
    Ok(md)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A chute row: F_seg ± its error against a gravity scale of 1 N.
    pub(crate) fn row(
        case: i64,
        size_ratio: f64,
        force: f64,
        force_error: f64,
        weight: f64,
    ) -> Row {
        Row {
            case,
            flow: "chute".into(),
            part: String::new(),
            size_ratio,
            gravity_z: 9.81,
            segregation_force: force,
            segregation_force_stderr: force_error,
            gravity_force_scale: 1.0,
            gravity_force_scale_stderr: 0.0,
            kinematic_force_scale: 0.0,
            kinematic_force_scale_stderr: 0.0,
            predicted_force: f64::NAN,
            predicted_force_stderr: f64::NAN,
            predicted_force_r2_fit: f64::NAN,
            predicted_force_r2_fit_stderr: f64::NAN,
            inertial_number: 0.1,
            friction: 0.4,
            weight,
            intruder_volume: 1.0,
            shear_rate_gradient: 0.0,
            shear_rate_gradient_stderr: 0.0,
            inertial_number_stderr: f64::NAN,
            friction_stderr: f64::NAN,
            pressure: f64::NAN,
            pressure_gradient: f64::NAN,
            shear_rate: f64::NAN,
        }
    }

    /// F_seg/(m g) = 2 − R/2 on a grid: the crossing at R = 2 comes back exactly, its error
    /// from the neighbours' errors, and the law's crossings are the model's.
    #[test]
    fn a_linear_ratio_crosses_one_where_it_should() {
        let rows: Vec<Row> = [1.0, 1.5, 2.5, 3.0]
            .iter()
            .enumerate()
            .map(|(k, &r)| row(k as i64, r, 2.0 - r / 2.0, 0.1, 1.0))
            .collect();
        let (measured, model) = chute_crossings(&rows).unwrap();
        assert_eq!(measured.len(), 1);
        assert!((measured[0].0 - 2.0).abs() < 1e-12);
        // Halfway between 1.5 and 2.5, dR/dy = −2: 2 × 0.1 × √(0.5² + 0.5²).
        assert!((measured[0].1 - 2.0 * 0.1 * 0.5_f64.sqrt()).abs() < 1e-12);
        assert_eq!(model.len(), 2, "{model:?}");
    }

    /// Replicas of one Gaussian with honest errors: about 68 % lie within 1σ of the others;
    /// with errors half the true spread, far fewer.
    #[test]
    fn coverage_is_near_68_percent_for_honest_errors_only() {
        let draws: Vec<f64> = (0..400)
            .map(|k| {
                // A deterministic normal sample: the inverse error function of a regular grid.
                let p = (k as f64 + 0.5) / 400.0;
                std::f64::consts::SQRT_2 * inverse_erf(2.0 * p - 1.0)
            })
            .collect();
        let honest: Vec<Row> = draws
            .iter()
            .enumerate()
            .map(|(k, &x)| row(k as i64, 2.0, x, 1.0, 1.0))
            .collect();
        let (share, n) = coverage(&honest).unwrap();
        assert_eq!(n, 400);
        assert!((share - 0.6827).abs() < 0.02, "{share}");
        let optimistic: Vec<Row> = draws
            .iter()
            .enumerate()
            .map(|(k, &x)| row(k as i64, 2.0, x, 0.5, 1.0))
            .collect();
        assert!(coverage(&optimistic).unwrap().0 < 0.45);
    }

    fn inverse_erf(y: f64) -> f64 {
        // Bisection on libm's erf: exact enough for a test's sample.
        let (mut lo, mut hi) = (-6.0, 6.0);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if libm::erf(mid) < y {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// A part's beds are compared with the other part's beds of the same parameters only: an
    /// unmatched bed of either part, and a third part's, are left out.
    #[test]
    fn a_part_is_compared_with_the_other_parts_beds_of_the_same_parameters() {
        let (ours, theirs) = (ONE_INTRUDER, THREE_INTRUDERS);
        let case = |part: &str, curvature: &str, rate: &str| Case {
            name: format!("{part}_{curvature}_{rate}"),
            part: Some(part.into()),
            parameters: vec![
                ("flow.normalized_curvature".into(), curvature.into()),
                ("flow.shear_rate".into(), rate.into()),
            ],
            scenario: String::new(),
        };
        let mut cases = Vec::new();
        let mut rows = Vec::new();
        let mut add = |case: Case, slope: f64, intruders: usize| {
            let number = cases.len() as i64;
            for k in 0..intruders {
                let x = 1.0 + number as f64 + 0.1 * k as f64;
                // A slope with a little scatter, so the jackknife has something to measure.
                let wobble = 1.0 + 0.01 * ((number * 7 + k as i64) % 5 - 2) as f64;
                let mut r = row(number, 2.0, slope * x * wobble, 0.01, 1.0);
                r.kinematic_force_scale = x;
                rows.push(r);
            }
            cases.push(case);
        };
        for (curvature, rate) in [("-2.0", "10.0"), ("2.0", "10.0"), ("2.0", "40.0")] {
            add(case(ours, curvature, rate), 0.5, 1);
            add(case(theirs, curvature, rate), 0.8, 3);
        }
        add(case(theirs, "-2.0", "40.0"), 5.0, 3);
        add(case("no-gravity", "2.0", "40.0"), 5.0, 3);
        add(case(ours, "1.0", "40.0"), 5.0, 1);
        let refs: Vec<&Row> = rows.iter().collect();
        let (lone, three) = matched_fits(&cases, &refs, ours, theirs).unwrap();
        assert_eq!(lone.cases, [0, 2, 4]);
        assert_eq!(three.cases, [1, 3, 5]);
        assert!((lone.slope - 0.5).abs() < 0.01, "{}", lone.slope);
        assert!((three.slope - 0.8).abs() < 0.02, "{}", three.slope);
        assert!(lone.stderr > 0.0 && three.stderr > 0.0);
    }

    /// The lone and three-intruder parts are force-scales parts, and each lone bed has a
    /// three-intruder bed with the same parameters: none is left out of its fit.
    #[test]
    fn every_lone_bed_has_a_three_intruder_match_in_force_scales() {
        let file = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../campaigns/validation")
            .join(format!("{FORCE_SCALES}.toml"));
        let campaign = Campaign::load(&file).unwrap();
        let of = |part: &str| -> Vec<&Case> {
            campaign
                .cases
                .iter()
                .filter(|c| c.part.as_deref() == Some(part))
                .collect()
        };
        let (lone, three) = (of(ONE_INTRUDER), of(THREE_INTRUDERS));
        assert!(lone.len() >= 3, "{ONE_INTRUDER}: {} beds", lone.len());
        for c in lone {
            assert!(
                three.iter().any(|o| o.parameters == c.parameters),
                "{} has no match in {THREE_INTRUDERS}",
                c.name
            );
        }
    }

    /// The jackknife over cases of a slope through independent points equals the fit's own
    /// error within its sampling spread; rows that share a case count once.
    #[test]
    fn the_jackknife_error_matches_independent_points() {
        let rows: Vec<Row> = (0..200)
            .map(|k| {
                let x = 1.0 + (k % 10) as f64;
                let p = (k as f64 + 0.5) / 200.0;
                let noise = std::f64::consts::SQRT_2 * inverse_erf(2.0 * ((p * 7.3) % 1.0) - 1.0);
                let mut r = row(k, 2.0, 0.5 * x + 0.1 * noise, 0.1, 1.0);
                r.kinematic_force_scale = x;
                r
            })
            .collect();
        let refs: Vec<&Row> = rows.iter().collect();
        let (slope, jackknife, fit) = jackknifed(&refs, kinematic_slope).unwrap();
        assert!((slope - 0.5).abs() < 4.0 * fit.stderr);
        assert!(
            (jackknife / fit.stderr - 1.0).abs() < 0.25,
            "{jackknife} vs {}",
            fit.stderr
        );
    }
}
