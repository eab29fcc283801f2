//! The contact law against LIGGGHTS 3.8 itself (Debian package `liggghts`, which
//! `scripts/test` installs): a steel sphere hits a steel plane at v_n = 5 m/s with the
//! tangential speed varied (Chung & Ooi test 5 with a deformable plane), elastic, μ = 0.3.
//! Both codes must give the same rebound velocity and spin (to 2e-4 of μ v_n and μ v_n / R;
//! they agree to about 1e-5), also where the contact sticks
//! for part of the impact and the published curves (incremental Mindlin models) differ.

mod common;
use common::*;
use segforce_engine::*;
use std::process::Command;

const RADIUS: f64 = 0.0025;
const DENSITY: f64 = 7850.0;
const MU: f64 = 0.3;
const V_N: f64 = 5.0;
const DT: f64 = 1e-8;
const STEPS: usize = 6000;

/// A contact law as LIGGGHTS names it, with its restitution.
struct Law {
    /// `hertz`, or `hooke` with its characteristic velocity [m/s].
    model: &'static str,
    characteristic_velocity: Option<f64>,
    restitution: f64,
}

const HERTZ: Law = Law {
    model: "hertz",
    characteristic_velocity: None,
    restitution: 1.0,
};

/// Final (v_x, ω_y) of the sphere in LIGGGHTS.
fn liggghts(law: &Law, v_t: f64, dir: &std::path::Path) -> (f64, f64) {
    let model = law.model;
    let e = law.restitution;
    let velocity = law.characteristic_velocity.map_or(String::new(), |v| {
        format!("fix m5 all property/global characteristicVelocity scalar {v}\n")
    });
    let script = format!(
        "atom_style granular\natom_modify map array\nboundary f f f\nnewton off\n\
         communicate single vel yes\nunits si\nhard_particles yes\n\
         region reg block -0.05 0.05 -0.05 0.05 -0.001 0.02 units box\ncreate_box 1 reg\n\
         neighbor 0.0005 bin\nneigh_modify delay 0\n\
         fix m1 all property/global youngsModulus peratomtype 208e9\n\
         fix m2 all property/global poissonsRatio peratomtype 0.3\n\
         fix m3 all property/global coefficientRestitution peratomtypepair 1 {e}\n\
         fix m4 all property/global coefficientFriction peratomtypepair 1 {MU}\n{velocity}\
         pair_style gran model {model} tangential history\npair_coeff * *\ntimestep {DT}\n\
         fix wall all wall/gran model {model} tangential history primitive type 1 zplane 0.0\n\
         create_atoms 1 single 0 0 {z} units box\n\
         set atom 1 diameter {d} density {DENSITY} vx {v_t} vz -{V_N}\n\
         fix integr all nve/sphere\n\
         variable vx equal vx[1]\nvariable wy equal omegay[1]\n\
         thermo_style custom step v_vx v_wy\nthermo_modify format float %.12e\nthermo {STEPS}\nrun {STEPS}\n",
        z = RADIUS + 1e-9,
        d = 2.0 * RADIUS,
    );
    let input = dir.join(format!("in.{model}.{v_t}"));
    std::fs::write(&input, script).unwrap();
    let log = dir.join(format!("log.{model}.{v_t}"));
    let out = Command::new("liggghts")
        .arg("-in")
        .arg(&input)
        .arg("-log")
        .arg(&log)
        .current_dir(dir)
        .output()
        .expect("LIGGGHTS 3.8 must be installed: apt-get install liggghts (scripts/test does it)");
    assert!(
        out.status.success(),
        "liggghts failed: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let text = std::fs::read_to_string(&log).unwrap();
    let last = text
        .lines()
        .rev()
        .find(|l| l.split_whitespace().next() == Some(&STEPS.to_string()))
        .expect("final thermo line");
    let v: Vec<f64> = last
        .split_whitespace()
        .skip(1)
        .map(|t| t.parse().unwrap())
        .collect();
    (v[0], v[1])
}

/// Both codes' rebound (v_x, ω_y) for tangential speeds x μ v_n, x ∈ {0.5, 2, 5, 10}, with
/// `normal` as segforce's normal law and `law` as LIGGGHTS's.
fn compare(law: &Law, normal: NormalModel) {
    let dir = std::env::temp_dir().join(format!(
        "segforce-liggghts-{}-{}",
        law.model,
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let steel = material(208e9, 0.3, law.restitution, MU);
    for x in [0.5, 2.0, 5.0, 10.0] {
        let v_t = x * MU * V_N;
        let (lx, lw) = liggghts(law, v_t, &dir);
        // The plane as a frozen sphere 10⁴ times larger, of the sphere's own material.
        let mut s = sphere_on_plane(
            steel,
            steel,
            RADIUS,
            DENSITY,
            Vec3::new(0.0, 0.0, RADIUS + 1e-9),
            DT,
            Vec3::ZERO,
        );
        s.contact = s.contact.clone().with_normal(normal);
        s.particles.velocity[0] = Vec3::new(v_t, 0.0, -V_N);
        s.run(STEPS as u64, &mut NoForcing).unwrap();
        let i = s.particles.index_of(0).unwrap();
        let (sx, sw) = (s.particles.velocity[i].x, s.particles.angular_velocity[i].y);
        let (v_scale, w_scale) = (MU * V_N, MU * V_N / RADIUS);
        eprintln!(
            "{} x = {x}: v_x' {sx:.6} (LIGGGHTS {lx:.6}), ω_y' {sw:.3} (LIGGGHTS {lw:.3})",
            law.model
        );
        assert!(
            (sx - lx).abs() < 2e-4 * v_scale,
            "{} x = {x}: v_x' {sx} vs LIGGGHTS {lx}",
            law.model
        );
        assert!(
            (sw - lw).abs() < 2e-4 * w_scale,
            "{} x = {x}: ω_y' {sw} vs LIGGGHTS {lw}",
            law.model
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn oblique_impacts_match_liggghts() {
    compare(&HERTZ, NormalModel::Hertz);
}

/// The linear law, damped (e = 0.5), against LIGGGHTS's `model hooke` with the same
/// characteristic velocity: the stiffness, the damping and the tangential spring of both.
#[test]
fn oblique_hooke_impacts_match_liggghts() {
    let velocity = 2.0;
    compare(
        &Law {
            model: "hooke",
            characteristic_velocity: Some(velocity),
            restitution: 0.5,
        },
        NormalModel::Hooke {
            characteristic_velocity: velocity,
        },
    );
}
