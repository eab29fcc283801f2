//! A run's outputs as researchers open them: the particle snapshots' `.pvd` series read with
//! OVITO's own Python module (`ovito` on PyPI) and with VTK's XML readers, each frame with the
//! run's particles, their radii and ids, and the periodic box as the cell; the same snapshots
//! as a LAMMPS-style dump series that OVITO opens with named particle types, its own property
//! names and a periodic cell; and a `summary.json` that says what it is, which segforce wrote
//! it, the unit of each number and the scenario.
//!
//! Needs `python3` with `pip install vtk ovito` (scripts/test installs them).

use std::path::Path;
use std::process::Command;

/// A short controlled-velocity run with a snapshot every 0.05 s of its last 0.1 s.
const SCENARIO: &str = "version = 1\nseed = 7\n[domain]\nlength = 10\nwidth = 8\ndepth = 16\n\
    [flow]\nnormalized_curvature = 2\ngravity = 9.81\n\
    [time]\nsettling = 0.25\nshear_ramp = 0.01\ntransient = 0.03\naveraging = 0.07\n\
    [sampling]\nprofile_interval = 0.005\nsnapshot_interval = 0.05\n";

/// Runs [`SCENARIO`] in `dir/run`.
fn run(dir: &Path) -> std::path::PathBuf {
    let scenario = dir.join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let run = dir.join("run");
    let out = Command::new(env!("CARGO_BIN_EXE_segforce"))
        .args([
            "run",
            scenario.to_str().unwrap(),
            "-o",
            run.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    run
}

#[test]
fn ovito_and_vtk_read_the_snapshot_series_with_particles_radii_and_cell() {
    let dir = tempfile::tempdir().unwrap();
    let run = run(dir.path());
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/read_series.py");
    let output = Command::new("python3")
        .arg(&script)
        .arg(run.join("snapshots/particles.pvd"))
        .output()
        .expect("python3 must be on PATH (pip install vtk ovito)");
    assert!(
        output.status.success(),
        "the series could not be read: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let read: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let (ovito, vtk) = (
        read["ovito"].as_array().unwrap(),
        read["vtk"].as_array().unwrap(),
    );
    assert!(vtk.len() >= 2, "{} frames", vtk.len());
    assert_eq!(ovito.len(), vtk.len(), "OVITO sees every frame");
    // The bed's diameter is 5 mm by default, so the box is 50 × 40 mm in x and y.
    let d = 0.005;
    for (o, v) in ovito.iter().zip(vtk) {
        let n = v["count"].as_u64().unwrap();
        assert!(n > 500, "{n} particles");
        assert_eq!(o["count"].as_u64().unwrap(), n);
        assert_eq!(v["verts"].as_u64().unwrap(), n, "one vertex per particle");
        for (name, shape) in [
            ("id", vec![n]),
            ("type", vec![n]),
            ("radius", vec![n]),
            ("diameter", vec![n]),
            ("mass", vec![n]),
            ("velocity", vec![n, 3]),
            ("angular_velocity", vec![n, 3]),
            ("force", vec![n, 3]),
        ] {
            assert_eq!(v["arrays"][name], serde_json::json!(shape), "{name}");
        }
        // OVITO keeps radii as 32-bit floats.
        for (a, b) in o["radius"]
            .as_array()
            .unwrap()
            .iter()
            .zip(v["radius"].as_array().unwrap())
        {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            assert!((a - b).abs() <= 1e-6 * b, "radius {a} against {b}");
        }
        let properties = o["properties"].to_string();
        for property in [
            "Position",
            "Radius",
            "Particle Identifier",
            "Mass",
            "velocity",
        ] {
            assert!(
                properties.contains(property),
                "{property} not in {properties}"
            );
        }
        let bounds: Vec<f64> = v["box_bounds"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!(
            (bounds[1] - bounds[0] - 10.0 * d).abs() < 1e-9,
            "{bounds:?}"
        );
        assert!((bounds[3] - bounds[2] - 8.0 * d).abs() < 1e-9, "{bounds:?}");
        assert_eq!(v["periodic"], serde_json::json!([1, 1, 0]));
        let cell = o["cell"].as_array().expect("OVITO reads the cell");
        assert!(
            (cell[0][0].as_f64().unwrap() - 10.0 * d).abs() < 1e-9,
            "{cell:?}"
        );
        assert!(
            (cell[1][1].as_f64().unwrap() - 8.0 * d).abs() < 1e-9,
            "{cell:?}"
        );
        assert!((cell[2][2].as_f64().unwrap() - (bounds[5] - bounds[4])).abs() < 1e-9);
        assert_eq!(o["time"], v["time"], "OVITO reads the frame's time");
    }
    // The LAMMPS-style dump series, as OVITO opens it with no remapping: named particle types,
    // OVITO's own property names, a cell periodic in x and y, the time of each frame.
    let dump = read["dump"].as_array().unwrap();
    assert_eq!(dump.len(), vtk.len(), "a dump frame for each snapshot");
    for (o, v) in dump.iter().zip(vtk) {
        assert_eq!(o["count"], v["count"]);
        assert_eq!(o["time"], v["time"], "the dump's time is the .pvd's");
        let types = o["type_counts"].as_object().unwrap();
        assert_eq!(
            types.keys().collect::<Vec<_>>(),
            ["bed", "intruder", "wall"],
            "{types:?}"
        );
        assert_eq!(types["intruder"], 1);
        assert!(types["wall"].as_u64().unwrap() > 50, "{types:?}");
        let properties = o["properties"].to_string();
        for property in [
            "Position",
            "Velocity",
            "Force",
            "Angular Velocity",
            "Radius",
            "Mass",
            "Particle Identifier",
            "Particle Type",
        ] {
            assert!(
                properties.contains(&format!("\"{property}\"")),
                "{property} not in {properties}"
            );
        }
        assert_eq!(o["pbc"], serde_json::json!([true, true, false]));
        let cell = o["cell"].as_array().unwrap();
        assert!((cell[0][0].as_f64().unwrap() - 10.0 * d).abs() < 1e-9);
        assert!((cell[1][1].as_f64().unwrap() - 8.0 * d).abs() < 1e-9);
        let speeds = o["speed"].as_array().unwrap();
        assert!(speeds.iter().any(|s| s.as_f64().unwrap() > 0.01));
    }
    assert!(dump[1]["timestep"].as_u64() > dump[0]["timestep"].as_u64());
}

/// Every number of `summary.json` has its unit in the file's `units` under its own path (`[]`
/// for list elements, nothing to resolve), except counts; and the file carries its schema,
/// segforce's version and the scenario.
#[test]
fn the_summary_says_what_it_is_and_the_unit_of_every_number() {
    let dir = tempfile::tempdir().unwrap();
    let run = run(dir.path());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["schema"], "segforce-summary");
    assert_eq!(summary["schema_version"], 3);
    assert_eq!(summary["segforce_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(summary["scenario"]["seed"], 7);
    assert_eq!(summary["scenario"]["flow"]["normalized_curvature"], 2.0);
    // The tables' Parquet files carry the run's scenario and seed: a file moved out of its
    // folder still says what it is.
    let metadata = Command::new("python3")
        .args([
            "-c",
            "import sys, json, pyarrow.parquet as pq; m = pq.read_schema(sys.argv[1]).metadata; \
             print(json.dumps({k.decode(): v.decode() for k, v in m.items()}))",
        ])
        .arg(run.join("intruder.parquet"))
        .output()
        .unwrap();
    assert!(
        metadata.status.success(),
        "{}",
        String::from_utf8_lossy(&metadata.stderr)
    );
    let metadata: serde_json::Value = serde_json::from_slice(&metadata.stdout).unwrap();
    assert_eq!(metadata["seed"], "7");
    assert!(metadata["scenario"]
        .as_str()
        .unwrap()
        .contains("normalized_curvature = 2.0"));
    assert_eq!(metadata["segforce_version"], env!("CARGO_PKG_VERSION"));
    let units = summary["units"].as_object().unwrap();
    let counts = [
        "intruder",
        "samples",
        "lags",
        "block_size",
        "snapshots",
        "intruder_samples",
        "intruders",
        "edge_bins",
    ];
    let mut unitless = Vec::new();
    fn leaves(value: &serde_json::Value, path: String, out: &mut Vec<String>) {
        match value {
            serde_json::Value::Object(map) => {
                for (key, v) in map {
                    let at = if path.is_empty() {
                        key.clone()
                    } else {
                        format!("{path}.{key}")
                    };
                    leaves(v, at, out);
                }
            }
            serde_json::Value::Array(list) => {
                for v in list {
                    leaves(v, format!("{path}[]"), out);
                }
            }
            serde_json::Value::Number(_) => out.push(path),
            _ => {}
        }
    }
    let mut numbers = Vec::new();
    for (key, value) in summary.as_object().unwrap() {
        if !["units", "scenario", "schema_version"].contains(&key.as_str()) {
            leaves(value, key.clone(), &mut numbers);
        }
    }
    assert!(numbers.len() > 50, "{} numbers", numbers.len());
    for path in numbers {
        let last = path.rsplit('.').next().unwrap().trim_end_matches("[]");
        if counts.contains(&last) {
            continue;
        }
        // Each number's own path is a key: no wildcards to resolve.
        let found = units.contains_key(&path);
        if !found {
            unitless.push(path);
        }
    }
    assert!(unitless.is_empty(), "numbers without a unit: {unitless:?}");
}

/// Every raw table has an integer `step` beside its time, the key to join them on exactly:
/// the step times the time step is the time, and a global sample and a profile snapshot
/// taken at one step carry the same number.
#[test]
fn every_raw_table_has_an_integer_step_to_join_on() {
    use segforce_analysis::table::{Table, Values};
    let dir = tempfile::tempdir().unwrap();
    let run = run(dir.path());
    let resolved = std::fs::read_to_string(run.join("scenario.resolved.toml")).unwrap();
    let time_step = segforce_scenario::parse(&resolved).unwrap().time.time_step;
    let mut steps_of = Vec::new();
    for table in ["intruder", "global", "profiles_raw"] {
        let t = Table::read_csv(&run.join(format!("{table}.csv"))).unwrap();
        let column = t.columns.iter().find(|c| c.name == "step").expect(table);
        let Values::Integer(steps) = &column.values else {
            panic!("{table}: step is not an integer column");
        };
        let times = t.floats("time").unwrap();
        for (step, time) in steps.iter().zip(&times) {
            assert!(
                (*step as f64 * time_step - time).abs() < 1e-9,
                "{table}: step {step} at t = {time}"
            );
        }
        let mut steps = steps.clone();
        steps.dedup();
        steps_of.push(steps);
    }
    let (global, profiles) = (&steps_of[1], &steps_of[2]);
    assert!(
        profiles.iter().all(|s| global.contains(s)),
        "each snapshot's step is a global sample's"
    );
}
