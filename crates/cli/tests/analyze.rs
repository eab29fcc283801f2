//! `segforce analyze` on a small synthetic run directory.

use std::process::Command;

use segforce_analysis::{IntruderInfo, Recorder, RunDir, RunInfo};
use segforce_samplers::{
    BinGrid, GlobalSample, IntruderSample, PointFields, Profile, Tether, Vec3,
};

const D: f64 = 0.005;

/// A run with a linear pressure, a parabolic velocity and an intruder oscillating about
/// `z_0 + 1e-4`.
fn synthetic_run(root: &std::path::Path) -> RunDir {
    let run = RunDir::create(root).unwrap();
    let tether = Tether {
        stiffness: 100.0,
        anchor: 0.05,
    };
    let mass = 2500.0 * std::f64::consts::PI * (2.0 * D).powi(3) / 6.0;
    run.write_run_info(&RunInfo {
        bed_diameter: D,
        bed_density: 2500.0,
        size_ratio: 2.0,
        density_ratio: 1.0,
        intruders: vec![IntruderInfo {
            id: 0,
            mass,
            tether_height: 0.5,
            tether: Some(tether),
        }],
        gravity_z: 9.81,
        bins: BinGrid::spanning(0.0, 20.0 * D, D).unwrap(),
        intruder_interval: 1e-3,
        profile_interval: 1e-2,
        steady_start: 0.1,
        coefficients: "jing2021".into(),
        steady_state_warning: None,
        recorded: None,
        flow_depth: None,
        target: None,
    })
    .unwrap();
    let intruder = (0..1000)
        .map(|t| {
            let z = tether.anchor + 1e-4 + 1e-5 * (0.37 * t as f64).sin();
            IntruderSample {
                intruder: 0,
                time: t as f64 * 1e-3,
                step: t * 100,
                z,
                spring_force: tether.force(z),
                contact_force: Vec3::new(0.0, 0.0, mass * 9.81 - tether.force(z)),
                segregation_force: mass * 9.81 - tether.force(z),
            }
        })
        .collect();
    let profiles = (0..100)
        .map(|s| {
            let z: Vec<f64> = (0..20).map(|k| (k as f64 + 0.5) * D).collect();
            let points = z
                .iter()
                .map(|&z| {
                    let mut point = PointFields {
                        packing_fraction: 0.6,
                        mass_density: 1500.0,
                        velocity: Vec3::new(20.0 * z + 500.0 * z * z, 0.0, 0.0),
                        ..Default::default()
                    };
                    point.stress_contact.0[2] = 1500.0 - 1.4e4 * z;
                    point.stress_contact.0[4] = -0.4 * (1500.0 - 1.4e4 * z);
                    point
                })
                .collect();
            Profile {
                time: s as f64 * 1e-2,
                step: s * 1000,
                z,
                points,
            }
        })
        .collect();
    let global = vec![GlobalSample {
        time: 0.5,
        step: 50_000,
        kinetic_energy: 0.0,
        contacts: 10,
        bottom_wall_pressure: 2000.0,
        top_wall_height: f64::NAN,
        top_wall_pressure: f64::NAN,
    }];
    Recorder {
        intruder,
        profiles,
        global,
        ..Default::default()
    }
    .write_raw(&run)
    .unwrap();
    run
}

fn segforce(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_segforce"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn analyze_prints_the_force_and_writes_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let run = synthetic_run(&dir.path().join("run"));
    let root = run.root().to_str().unwrap();
    let out = segforce(&["analyze", root, "--window", "0.2:", "--smoothing", "3"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!text.contains("NaN") && !text.contains("warning"), "{text}");
    for needle in [
        "F_seg",
        "spring",
        "contact",
        "local at z_eq",
        "prediction",
        "verdict",
        "summary.json",
    ] {
        assert!(text.contains(needle), "no '{needle}' in:\n{text}");
    }
    assert!(run.summary_path().exists() && run.csv_path("profiles").exists());
    let out = segforce(&["analyze", root, "--kernel", "gauss:0.0075", "--bin", "0.01"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Errors of ours: one line, exit 2 (clap's usage errors exit 2 too, over several lines).
    let usage = segforce(&["analyze", root, "--kernel", "box:1"]);
    assert_eq!(usage.status.code(), Some(2));
    for bad in [
        vec!["--bin", "0.0075"],
        vec!["--smoothing", "4"],
        vec!["--window", "1:0.5"],
    ] {
        let mut args = vec!["analyze", root];
        args.extend(bad.iter().copied());
        let out = segforce(&args);
        let error = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad:?}: {error}");
        assert_eq!(error.trim_end().lines().count(), 1, "{bad:?}: {error}");
    }
    let missing = segforce(&["analyze", "/nonexistent/run"]);
    assert_eq!(missing.status.code(), Some(2));
}
