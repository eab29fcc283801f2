//! A run directory end to end: raw tables written and read back, analysed, and opened by
//! pandas and pyarrow (`pip install vtk pandas pyarrow`; the test fails, naming that line,
//! without them).

mod common;

use std::path::Path;
use std::process::Command;

use common::synthetic_profile;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use segforce_analysis::{
    analyze, mean_estimate, read_summary, AnalysisOptions, IntruderInfo, Recorder, RunDir, RunInfo,
    STEADY_KINETIC_ENERGY_DRIFT,
};
use segforce_model::{predict, Bed, Coefficients, Intruder, LocalConditions, LocalFlow, R2_FIT};
use segforce_samplers::{BinGrid, GlobalSample, IntruderSample, Tether, Vec3};

const D: f64 = 0.005;
const BINS: usize = 40;
const CURVATURE: f64 = 1.5e3;
const PRESSURE_SLOPE: f64 = -1.2e4;

fn u(z: f64) -> f64 {
    10.0 * z + 0.5 * CURVATURE * z * z
}
fn p(z: f64) -> f64 {
    2500.0 + PRESSURE_SLOPE * z
}
fn tau(z: f64) -> f64 {
    800.0 - 2.0e3 * z
}

fn info() -> RunInfo {
    let bed = Bed::new(D, 2500.0).unwrap();
    let intruder = Intruder::new(2.0, 1.0).unwrap();
    RunInfo {
        bed_diameter: D,
        bed_density: 2500.0,
        size_ratio: 2.0,
        density_ratio: 1.0,
        intruders: vec![IntruderInfo {
            id: 7,
            mass: intruder.mass(&bed),
            tether_height: 0.5,
            tether: Some(Tether {
                stiffness: 100.0,
                anchor: 0.1,
            }),
        }],
        gravity_z: 9.81,
        bins: BinGrid::spanning(0.0, BINS as f64 * D, D).unwrap(),
        intruder_interval: 1e-3,
        profile_interval: 0.01,
        steady_start: 0.5,
        coefficients: "jing2021".into(),
        steady_state_warning: None,
        recorded: None,
        flow_depth: None,
        target: None,
    }
}

/// Two seconds of samples: the intruder an AR(1) walk about `z_0 + 1e-4`, profiles of the
/// closed-form fields above.
fn recorder(info: &RunInfo) -> Recorder {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let normal = Normal::new(0.0, 1.0).unwrap();
    let tether = info.intruders[0].tether.unwrap();
    let weight = info.intruders[0].mass * info.gravity_z;
    let mut dz = 0.0;
    let intruder = (0..2000)
        .map(|t| {
            dz = 0.9 * dz + 2e-5 * normal.sample(&mut rng);
            let z = tether.anchor + 1e-4 + dz;
            IntruderSample {
                intruder: 0,
                time: t as f64 * info.intruder_interval,
                step: (t as f64 * info.intruder_interval / 1e-5).round() as u64,
                z,
                spring_force: tether.force(z),
                contact_force: Vec3::new(
                    0.0,
                    0.0,
                    weight - tether.force(z) + 0.05 * normal.sample(&mut rng),
                ),
                segregation_force: weight - tether.force(z),
            }
        })
        .collect();
    let profiles = (0..200)
        .map(|s| synthetic_profile(s as f64 * info.profile_interval, 0.0, D, BINS, u, p, tau))
        .collect();
    let global = (0..20)
        .map(|s| GlobalSample {
            time: s as f64 * 0.1,
            step: s * 10_000,
            kinetic_energy: 1e-3,
            contacts: 3000 + s,
            bottom_wall_pressure: 3000.0,
            top_wall_height: f64::NAN,
            top_wall_pressure: f64::NAN,
        })
        .collect();
    Recorder {
        intruder,
        profiles,
        global,
        ..Default::default()
    }
}

fn python(script: &Path, args: &[&str]) -> serde_json::Value {
    let output = Command::new("python3")
        .arg(script)
        .args(args)
        .output()
        .expect("python3 must be on PATH (pip install vtk pandas pyarrow)");
    assert!(
        output.status.success(),
        "{} failed: {}",
        script.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("JSON from the script")
}

#[test]
fn a_run_directory_round_trips_and_analyses_to_the_closed_forms() {
    let dir = tempfile::tempdir().unwrap();
    let run = RunDir::create(dir.path().join("run")).unwrap();
    let info = info();
    let recorder = recorder(&info);
    run.write_run_info(&info).unwrap();
    recorder.write_raw(&run).unwrap();
    assert_eq!(run.read_run_info().unwrap(), info);
    // NaN != NaN: compare the tables' text instead for the global series' NaN columns.
    let back = Recorder::read_raw(&run).unwrap();
    assert_eq!(back.intruder, recorder.intruder);
    assert_eq!(back.profiles, recorder.profiles);
    assert_eq!(back.global.len(), recorder.global.len());
    assert!(back
        .global
        .iter()
        .all(|g| g.top_wall_pressure.is_nan() && g.contacts >= 3000));

    let summary = analyze(&run, &AnalysisOptions::default()).unwrap();
    // summary.json reads back to the summary written (NaN as null both ways), and one
    // lacking a field or of another version is refused naming it.
    let record = segforce_analysis::read_summary(&run).unwrap();
    assert_eq!(
        serde_json::to_value(&record.summary).unwrap(),
        serde_json::to_value(&summary).unwrap()
    );
    let written = std::fs::read_to_string(run.summary_path()).unwrap();
    let damaged = written.replacen("\"z_eq\":", "\"z_equilibrium\":", 1);
    std::fs::write(run.summary_path(), &damaged).unwrap();
    let error = segforce_analysis::read_summary(&run)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("summary.json") && error.contains("intruders[0]") && error.contains("z_eq"),
        "{error}"
    );
    std::fs::write(
        run.summary_path(),
        written.replacen("\"schema_version\": 3", "\"schema_version\": 1", 1),
    )
    .unwrap();
    let error = segforce_analysis::read_summary(&run)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("version 1, not segforce-summary version 2 or 3"),
        "{error}"
    );
    std::fs::write(run.summary_path(), &written).unwrap();
    // The spring estimator over the steady window, computed here from the samples.
    let window: Vec<_> = recorder
        .intruder
        .iter()
        .filter(|s| s.time >= info.steady_start)
        .collect();
    let series: Vec<f64> = window.iter().map(|s| s.segregation_force).collect();
    let expected = mean_estimate(&series, info.intruder_interval).unwrap();
    let force = &summary.intruders[0].segregation_force;
    assert_eq!(force.estimator, "spring");
    assert_eq!(
        (force.value, force.zhang_stderr, force.samples),
        (expected.mean, expected.stderr, window.len())
    );
    // The reported error is the conservative one.
    assert_eq!(force.stderr, expected.stderr.max(expected.block_stderr));
    assert!(summary.intruders[0].estimators.contact.is_some());
    let z_eq = window.iter().map(|s| s.z).sum::<f64>() / window.len() as f64;
    assert!((summary.intruders[0].z_eq - z_eq).abs() < 1e-15);
    // Local values: the closed forms at z_eq (the 5-bin average shifts u by a constant).
    let local = &summary.intruders[0].local;
    let close =
        |a: f64, b: f64, what: &str| assert!((a - b).abs() < 1e-9 * b.abs(), "{what}: {a} vs {b}");
    close(local.pressure, p(z_eq), "p");
    close(local.pressure_gradient, PRESSURE_SLOPE, "dp/dz");
    close(local.shear_rate, 10.0 + CURVATURE * z_eq, "shear rate");
    close(local.shear_rate_gradient, CURVATURE, "curvature");
    close(local.shear_stress, tau(z_eq), "tau");
    close(local.friction, tau(z_eq) / p(z_eq), "mu");
    let inertial = (10.0 + CURVATURE * z_eq) * D * (2500.0 / p(z_eq)).sqrt();
    close(local.inertial_number, inertial, "I");
    // The prediction is the model's for those values.
    let flow = LocalFlow::new(
        local.pressure,
        local.pressure_gradient,
        local.shear_rate,
        local.shear_rate_gradient,
    )
    .unwrap();
    let conditions = LocalConditions::new(flow, Bed::new(D, 2500.0).unwrap(), 9.81).unwrap();
    let model = predict(
        &Coefficients::jing2021(),
        &conditions,
        &Intruder::new(2.0, 1.0).unwrap(),
    );
    assert_eq!(summary.intruders[0].predicted_force.value, model.total);
    // Every snapshot is the same closed form: the blocks agree, and every error is zero.
    for e in [
        summary.intruders[0].local_stderr.pressure,
        summary.intruders[0].local_stderr.pressure_gradient,
        summary.intruders[0].local_stderr.shear_rate,
        summary.intruders[0].local_stderr.shear_rate_gradient,
        summary.intruders[0].gravity_force_scale.stderr,
        summary.intruders[0].kinematic_force_scale.stderr,
        summary.intruders[0].predicted_force.stderr,
    ] {
        assert!(e.abs() < 1e-9, "{e}");
    }
    // An R = 2 intruder is also predicted with the paper's R = 2 fits.
    let fits = summary.intruders[0]
        .predicted_force_r2_fit
        .as_ref()
        .unwrap();
    assert_eq!((fits.f_g, fits.f_k), R2_FIT);
    assert_eq!(
        fits.value,
        R2_FIT.0 * model.gravity_scale + R2_FIT.1 * model.kinematic_scale
    );
    assert_eq!(
        summary.intruders[0].gravity_force_scale.value,
        model.gravity_scale
    );
    close(
        summary.intruders[0].kinematic_force_scale.value,
        model.kinematic_scale,
        "kinematic scale",
    );
    assert_eq!(
        summary.window.snapshots,
        recorder.profiles.iter().filter(|p| p.time >= 0.5).count()
    );

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.summary_path()).unwrap()).unwrap();
    // Each intruder's entry has the fields of a single-intruder summary; one intruder has
    // nothing to pool.
    for key in [
        "intruders.0.segregation_force.value",
        "intruders.0.segregation_force.stderr",
        "intruders.0.segregation_force.effective_samples",
        "intruders.0.segregation_force.correlation_time",
        "intruders.0.segregation_force.block_stderr",
        "intruders.0.local.pressure",
        "intruders.0.local.pressure_gradient",
        "intruders.0.local.shear_rate",
        "intruders.0.local.shear_rate_gradient",
        "intruders.0.local.inertial_number",
        "intruders.0.local.friction",
        "intruders.0.gravity_force_scale.value",
        "intruders.0.kinematic_force_scale.stderr",
        "intruders.0.predicted_force.gravity",
        "intruders.0.predicted_force.kinematic",
        "intruders.0.predicted_force.value",
        "intruders.0.predicted_force.difference",
        "intruders.0.predicted_force_r2_fit.value",
        "intruders.0.z_eq",
        "window.start",
        "window.end",
        "warnings",
    ] {
        let value = key.split('.').fold(&json, |v, k| match k.parse::<usize>() {
            Ok(i) => &v[i],
            Err(_) => &v[k],
        });
        assert!(!value.is_null(), "summary.json lacks {key}");
    }
    assert_eq!(json["pooled"], serde_json::json!([]));
    assert!(json["global"]["top_wall_pressure"].is_null());

    // A summary of version 2, whose names were not yet the table's columns, reads as the
    // same summary: here this one with its keys as version 2 wrote them.
    let mut old = json.clone();
    old["schema_version"] = 2.into();
    old["units"] = serde_json::json!({ "intruders[].prediction.total": "N" });
    for entry in old["intruders"].as_array_mut().unwrap() {
        let e = entry.as_object_mut().unwrap();
        let force = e["segregation_force"].as_object_mut().unwrap();
        let value = force.remove("value").unwrap();
        force.insert("mean".into(), value);
        for (new, was) in [
            ("predicted_force", "prediction"),
            ("predicted_force_r2_fit", "prediction_r2_fit"),
        ] {
            let mut prediction = e.remove(new).unwrap();
            let value = prediction.as_object_mut().unwrap().remove("value").unwrap();
            prediction["total"] = value;
            e.insert(was.into(), prediction);
        }
        let (g, k) = (
            e.remove("gravity_force_scale").unwrap(),
            e.remove("kinematic_force_scale").unwrap(),
        );
        let pair = |what: &str| serde_json::json!({ "gravity": g[what], "kinematic": k[what] });
        e.insert("force_scales".into(), pair("value"));
        e.insert("force_scales_stderr".into(), pair("stderr"));
    }
    std::fs::write(run.summary_path(), old.to_string()).unwrap();
    let read = read_summary(&run).unwrap();
    assert_eq!(
        serde_json::to_value(&read.summary).unwrap(),
        serde_json::to_value(&summary).unwrap()
    );
    assert_eq!(read.units["intruders[].predicted_force_r2_fit.value"], "N");

    // Wider bins: only whole multiples of the raw width.
    let twice = AnalysisOptions {
        bin_width: Some(2.0 * D),
        ..Default::default()
    };
    let coarse = analyze(&run, &twice).unwrap();
    close(
        coarse.intruders[0].local.pressure_gradient,
        PRESSURE_SLOPE,
        "dp/dz on 2d bins",
    );
    assert_eq!(coarse.averaging.bin_width, 2.0 * D);
    let odd = AnalysisOptions {
        bin_width: Some(1.5 * D),
        ..Default::default()
    };
    assert!(analyze(&run, &odd)
        .unwrap_err()
        .to_string()
        .contains("multiple"));

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_tables.py");
    let root = run.root().to_str().unwrap();
    let stems = ["profiles_raw", "intruder", "global", "profiles"];
    let mut args = vec![root];
    args.extend(stems);
    let report = python(&script, &args);
    for stem in stems {
        let table = &report[stem];
        // One set of column names: pandas and polars, CSV and Parquet alike.
        assert_eq!(table["csv_columns"], table["parquet_columns"], "{stem}");
        assert_eq!(table["csv_columns"], table["polars_csv_columns"], "{stem}");
        assert_eq!(
            table["csv_columns"], table["polars_parquet_columns"],
            "{stem}"
        );
        assert_eq!(table["csv_units"], table["parquet_units"], "{stem}");
        assert_eq!(table["csv_units"], table["parquet_field_units"], "{stem}");
        assert_eq!(table["parquet_compression"], "ZSTD", "{stem}");
        let keys = table["parquet_metadata"].to_string();
        assert!(keys.contains("\"segforce_version\""), "{stem}: {keys}");
        assert_eq!(table["rows"][0], table["rows"][1], "{stem}");
        assert_eq!(
            table["equal"], true,
            "{stem}: CSV and Parquet values differ"
        );
    }
    let raw = &report["profiles_raw"];
    assert_eq!(raw["rows"][0], 200 * BINS);
    assert_eq!(raw["csv_units"]["z"], "m");
    assert_eq!(raw["csv_units"]["stress_contact_xz"], "Pa");
    assert_eq!(raw["csv_units"]["snapshot"], "");
    assert_eq!(
        report["profiles"]["csv_units"]["shear_rate_gradient"],
        "1/(m s)"
    );
    assert_eq!(report["intruder"]["csv_units"]["segregation_force"], "N");
}

/// A flow whose kinetic energy still rises by half through the window has no steady F_seg:
/// the verdict is withheld, with a warning; the same run with a flat energy is judged.
#[test]
fn a_flow_drifting_through_the_window_has_its_verdict_withheld() {
    let dir = tempfile::tempdir().unwrap();
    let run = RunDir::create(dir.path().join("run")).unwrap();
    let info = info();
    let mut recorder = recorder(&info);
    run.write_run_info(&info).unwrap();
    recorder.write_raw(&run).unwrap();
    let steady = analyze(&run, &AnalysisOptions::default()).unwrap();
    assert_ne!(steady.intruders[0].segregation_force.verdict, "withheld");
    for g in &mut recorder.global {
        g.kinetic_energy = 1e-3 * (1.0 + 0.5 * (g.time - info.steady_start).max(0.0) / 1.5);
    }
    recorder.write_raw(&run).unwrap();
    let drifting = analyze(&run, &AnalysisOptions::default()).unwrap();
    assert_eq!(drifting.intruders[0].segregation_force.verdict, "withheld");
    assert!(drifting.window.kinetic_energy_drift > STEADY_KINETIC_ENERGY_DRIFT);
    assert!(drifting
        .warnings
        .iter()
        .any(|w| w.contains("NOT STEADY through the averaging window")));
}

/// The block errors of the local values and of each bin cover what they claim. Forty runs of
/// the closed-form profiles above, each snapshot's pressure and velocity carrying independent
/// noise (40 Pa, 2 mm/s per bin): the closed form is the truth, and the fraction of estimates
/// within one reported standard error of it is that of a t-distribution with 9 degrees of
/// freedom, 0.657; 160 local values give it to ±0.04 (one binomial standard deviation), the
/// bins' many more, so ±0.11 is three of them.
#[test]
fn block_errors_cover_noise_of_known_size() {
    let info = info();
    let dir = tempfile::tempdir().unwrap();
    let normal = Normal::new(0.0, 1.0).unwrap();
    let (mut within, mut total) = (0usize, 0usize);
    let (mut bins_within, mut bins_total) = (0usize, 0usize);
    for seed in 0..40 {
        let run = RunDir::create(dir.path().join(format!("run{seed}"))).unwrap();
        let mut recorder = recorder(&info);
        let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
        for profile in &mut recorder.profiles {
            for point in &mut profile.points {
                point.stress_contact.0[2] += 40.0 * normal.sample(&mut rng);
                point.velocity.x += 0.002 * normal.sample(&mut rng);
            }
        }
        run.write_run_info(&info).unwrap();
        recorder.write_raw(&run).unwrap();
        let s = analyze(&run, &AnalysisOptions::default()).unwrap();
        let (local, stderr, z_eq) = (
            &s.intruders[0].local,
            &s.intruders[0].local_stderr,
            s.intruders[0].z_eq,
        );
        for (value, error, truth) in [
            (local.pressure, stderr.pressure, p(z_eq)),
            (
                local.pressure_gradient,
                stderr.pressure_gradient,
                PRESSURE_SLOPE,
            ),
            (local.shear_rate, stderr.shear_rate, 10.0 + CURVATURE * z_eq),
            (
                local.shear_rate_gradient,
                stderr.shear_rate_gradient,
                CURVATURE,
            ),
        ] {
            assert!(error > 0.0, "noise gives an error");
            total += 1;
            within += usize::from((value - truth).abs() <= error);
        }
        let table = segforce_analysis::table::Table::read_csv(&run.csv_path("profiles")).unwrap();
        let column = |name: &str| table.floats(name).unwrap();
        let (z, pressure, error) = (column("z"), column("pressure"), column("pressure_stderr"));
        // Away from the ends, where the smoothing is whole.
        for k in 3..BINS - 3 {
            bins_total += 1;
            bins_within += usize::from((pressure[k] - p(z[k])).abs() <= error[k]);
        }
    }
    for (what, within, total) in [
        ("local values", within, total),
        ("bins' pressure", bins_within, bins_total),
    ] {
        let coverage = within as f64 / total as f64;
        eprintln!("{what}: {within} of {total} within one standard error ({coverage:.3})");
        assert!(
            (coverage - 0.657).abs() < 0.11,
            "{what}: coverage {coverage:.3} of one standard error"
        );
    }
}

/// Two intruders at one height whose forces share half their noise: the pooled F_seg's
/// error holds that correlation. Over 100 runs the pooled mean lies within one reported
/// error of the true F_seg about as often as a Gaussian's (0.68; ±0.14 is three binomial
/// standard deviations), and the error is about √0.75 of one intruder's, not the 1/√2 that
/// independent intruders would give.
#[test]
fn pooled_force_of_correlated_intruders_covers_the_truth() {
    let mut info = info();
    let mut second = info.intruders[0].clone();
    second.id = 8;
    info.intruders.push(second);
    let tether = info.intruders[0].tether.unwrap();
    let weight = info.intruders[0].mass * info.gravity_z;
    let dir = tempfile::tempdir().unwrap();
    let normal = Normal::new(0.0, 1.0).unwrap();
    let (mut within, mut ratios) = (0usize, Vec::new());
    let truth = weight - tether.force(tether.anchor + 1e-4);
    for seed in 0..100 {
        let run = RunDir::create(dir.path().join(format!("run{seed}"))).unwrap();
        let mut recorder = recorder(&info);
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
        // AR(1) deviations of the height: one shared, one each.
        let (mut shared, mut own) = (0.0, [0.0, 0.0]);
        recorder.intruder = (0..2000)
            .flat_map(|t| {
                shared = 0.9 * shared + 1.4e-5 * normal.sample(&mut rng);
                for o in &mut own {
                    *o = 0.9 * *o + 1.4e-5 * normal.sample(&mut rng);
                }
                let time = t as f64 * info.intruder_interval;
                let (shared, own) = (shared, own);
                (0..2u32).map(move |k| {
                    let z = tether.anchor + 1e-4 + shared + own[k as usize];
                    IntruderSample {
                        intruder: k,
                        time,
                        step: (time / 1e-5).round() as u64,
                        z,
                        spring_force: tether.force(z),
                        contact_force: Vec3::new(0.0, 0.0, weight - tether.force(z)),
                        segregation_force: weight - tether.force(z),
                    }
                })
            })
            .collect();
        run.write_run_info(&info).unwrap();
        recorder.write_raw(&run).unwrap();
        let s = analyze(&run, &AnalysisOptions::default()).unwrap();
        assert_eq!(s.intruders.len(), 2);
        assert_eq!(s.pooled.len(), 1);
        let pooled = &s.pooled[0];
        assert_eq!(pooled.intruders, vec![0, 1]);
        let f = &pooled.segregation_force;
        within += usize::from((f.value - truth).abs() <= f.stderr);
        let single = 0.5
            * (s.intruders[0].segregation_force.stderr + s.intruders[1].segregation_force.stderr);
        ratios.push(f.stderr / single);
    }
    let coverage = within as f64 / 100.0;
    let ratio = ratios.iter().sum::<f64>() / ratios.len() as f64;
    eprintln!("pooled: {within} of 100 within one error; error / one intruder's {ratio:.3}");
    assert!((coverage - 0.68).abs() < 0.14, "coverage {coverage}");
    assert!((ratio - 0.75f64.sqrt()).abs() < 0.06, "ratio {ratio}");
}
