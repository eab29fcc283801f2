//! A `.vtp` snapshot read back with VTK's own reader (Python package `vtk`).
//!
//! Needs `python3` with `pip install vtk pandas pyarrow`; fails, naming that line, without.

mod common;

use std::path::Path;
use std::process::Command;

use common::{fcc_lattice, impose_velocity, D};
use segforce_engine::Vec3;
use segforce_samplers::{write_vtp, ParticleType, VtkEncoding};

/// Runs the reader script on `file` and parses its JSON report.
fn read_with_vtk(file: &Path) -> serde_json::Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/read_vtp.py");
    let output = Command::new("python3")
        .arg(&script)
        .arg(file)
        .output()
        .expect("python3 must be on PATH (pip install vtk pandas pyarrow)");
    assert!(
        output.status.success(),
        "VTK could not read {}: {}",
        file.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("JSON from read_vtp.py")
}

#[test]
fn vtk_reads_the_snapshot_in_both_encodings() {
    let mut system = fcc_lattice(3, 2, std::f64::consts::SQRT_2 * D, 0.49 * D);
    impose_velocity(&mut system, |z| 25.0 * z);
    // A wall particle and an intruder, to see all three types.
    let wall_body = 0;
    system.bodies.push(Default::default());
    system.particles.body[1] = wall_body;
    system.particles.position[2] += Vec3::new(0.0, 0.0, 1e-4);
    let intruder = system.particles.id[2];
    let dir = tempfile::tempdir().unwrap();
    for encoding in [VtkEncoding::Ascii, VtkEncoding::Base64] {
        let path = dir.path().join(format!("particles_{encoding:?}.vtp"));
        write_vtp(&path, &system, &[intruder], encoding).unwrap();
        let read = read_with_vtk(&path);
        let p = &system.particles;
        let n = p.len();
        assert_eq!(read["points"], n, "{encoding:?}");
        assert_eq!(read["verts"], n, "one vertex per particle");
        for (name, components) in [
            ("radius", 1),
            ("diameter", 1),
            ("mass", 1),
            ("velocity", 3),
            ("angular_velocity", 3),
            ("force", 3),
            ("type", 1),
            ("id", 1),
        ] {
            let shape = &read["arrays"][name];
            let expected = if components == 1 {
                serde_json::json!([n])
            } else {
                serde_json::json!([n, components])
            };
            assert_eq!(*shape, expected, "{name}");
        }
        // serde_json (without its float_roundtrip feature) parses to within an ulp.
        let tolerance = 4.0 * f64::EPSILON;
        let close = |read: &serde_json::Value, x: f64| {
            let r = read.as_f64().unwrap();
            assert!(
                (r - x).abs() <= tolerance * x.abs(),
                "{encoding:?}: {r} for {x}"
            );
        };
        for i in 0..n {
            close(&read["radius"][i], p.radius[i]);
            close(&read["mass"][i], p.mass[i]);
            close(&read["velocity_x"][i], p.velocity[i].x);
            close(&read["z"][i], p.position[i].z);
            assert_eq!(read["id"][i], p.id[i]);
            let kind = match i {
                1 => ParticleType::Wall,
                2 => ParticleType::Intruder,
                _ => ParticleType::Free,
            };
            assert_eq!(read["type"][i], kind as i32);
        }
    }
}
