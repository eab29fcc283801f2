//! A run's particle snapshots as ParaView and OVITO open them: the `.pvd` series read with
//! OVITO's own Python module (`ovito` on PyPI) and with VTK's XML readers, each frame with the
//! run's particles, their radii and ids, and the periodic box as the cell.
//!
//! Needs `python3` with `pip install vtk ovito` (scripts/test installs them).

use std::path::Path;
use std::process::Command;

/// A short controlled-velocity run with a snapshot every 0.05 s of its last 0.1 s.
const SCENARIO: &str = "version = 1\nseed = 7\n[domain]\nlength = 10\nwidth = 8\ndepth = 16\n\
    [flow]\nnormalized_curvature = 2\ngravity = 9.81\n\
    [time]\nsettling = 0.25\nshear_ramp = 0.01\ntransient = 0.03\naveraging = 0.07\n\
    [sampling]\nprofile_interval = 0.005\nsnapshot_interval = 0.05\n";

#[test]
fn ovito_and_vtk_read_the_snapshot_series_with_particles_radii_and_cell() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let run = dir.path().join("run");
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
}
