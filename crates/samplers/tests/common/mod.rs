//! Systems for the samplers' tests: regular lattices with prescribed velocity fields, and a
//! bed settled under gravity on a rough wall (the pattern of the engine's own tests).
#![allow(dead_code)]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use segforce_engine::*;

/// Bed diameter of the study [m].
pub const D: f64 = 0.005;
/// Bed density of the study [kg/m³].
pub const RHO: f64 = 2500.0;

/// An FCC lattice of `cells` × `cells` × `layers_of_cells` cubic cells of side `a`, spheres
/// of radius `radius`, in a box periodic in x and y and bounded in z; the (001) layers, `a/2`
/// apart, lie at heights `(k + ½) a/2`, so bins of width `a/2` from z = 0 hold one layer
/// each, at their centres.
pub fn fcc_lattice(cells: usize, layers_of_cells: usize, a: f64, radius: f64) -> System {
    let basis = [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(0.5, 0.5, 0.0),
        Vec3::new(0.5, 0.0, 0.5),
        Vec3::new(0.0, 0.5, 0.5),
    ];
    let mut p = Particles::default();
    for i in 0..cells {
        for j in 0..cells {
            for k in 0..layers_of_cells {
                for b in basis {
                    let x = (Vec3::new(i as f64, j as f64, k as f64) + b) * a
                        + Vec3::new(0.25 * a, 0.25 * a, 0.25 * a);
                    p.add_sphere(x, radius, RHO, 0);
                }
            }
        }
    }
    let side = cells as f64 * a;
    let domain = Domain {
        lo: Vec3::ZERO,
        hi: Vec3::new(side, side, layers_of_cells as f64 * a),
        periodic: [true, true, false],
    };
    let model = ContactModel::new(vec![study_material()], TangentialScheme::Plain);
    let settings = NeighborSettings {
        skin: 0.1 * radius,
        ..Default::default()
    };
    System::new(p, vec![], domain, model, Vec3::ZERO, 1e-5, settings).expect("valid lattice")
}

/// Sets every particle's velocity to `u(z)` along x.
pub fn impose_velocity(system: &mut System, u: impl Fn(f64) -> f64) {
    let p = &mut system.particles;
    for i in 0..p.len() {
        p.velocity[i] = Vec3::new(u(p.position[i].z), 0.0, 0.0);
    }
}

/// Drag on every free particle, force `−c m v` and torque `−c I ω`, to settle a bed
/// quickly (without the torque, spheres on the surface keep rolling).
pub struct Drag(pub f64);

impl Forcing for Drag {
    fn particle_force(&self, p: ParticleState) -> Vec3 {
        -self.0 * p.mass * p.velocity
    }
    fn particle_torque(&self, p: ParticleState) -> Vec3 {
        -self.0 * 0.4 * p.mass * p.radius * p.radius * p.angular_velocity
    }
}

/// A bed of `layers` layers of free spheres (diameters uniform in [0.9 d, 1.1 d]) on a
/// rough bottom wall of frozen spheres (body 0) in an `n` × `n` d box periodic in x and y,
/// under gravity `g` along −z, settled with a drag for 0.6 s and then left to itself for
/// 0.02 s (with the synchronized tangential scheme: with the plain one some spheres keep
/// jittering at a few cm/s).
pub fn settled_bed(n: usize, layers: usize, g: f64, seed: u64) -> System {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let side = n as f64 * D;
    let mut p = Particles::default();
    for i in 0..n {
        for j in 0..n {
            let x = Vec3::new(
                (i as f64 + rng.random_range(0.2..0.8)) * D,
                (j as f64 + rng.random_range(0.2..0.8)) * D,
                0.5 * D + rng.random_range(-0.1..0.1) * D,
            );
            p.add_frozen(x, 0.5 * D * rng.random_range(0.9..1.1), RHO, 0, 0);
        }
    }
    // Lattice spacing of at least 1.15 d so that no two fresh spheres overlap.
    let m = (side / (1.15 * D)) as usize;
    for k in 0..layers {
        for i in 0..m {
            for j in 0..m {
                let x = Vec3::new(
                    (i as f64 + 0.5 + rng.random_range(-0.05..0.05)) * side / m as f64,
                    (j as f64 + 0.5 + rng.random_range(-0.05..0.05)) * side / m as f64,
                    (1.8 + 1.15 * k as f64) * D,
                );
                p.add_sphere(x, 0.5 * D * rng.random_range(0.9..1.1), RHO, 0);
            }
        }
    }
    let domain = Domain {
        lo: Vec3::ZERO,
        hi: Vec3::new(side, side, (layers as f64 + 6.0) * 1.2 * D),
        periodic: [true, true, false],
    };
    let model = ContactModel::new(vec![study_material()], TangentialScheme::Synchronized);
    let settings = NeighborSettings {
        skin: 0.2 * D,
        ..Default::default()
    };
    let mut s = System::new(
        p,
        vec![RigidBody::default()],
        domain,
        model,
        Vec3::new(0.0, 0.0, -g),
        1e-5,
        settings,
    )
    .expect("valid bed");
    s.run(60_000, &mut Drag(40.0)).expect("settling");
    s.run(2_000, &mut NoForcing).expect("resting");
    s
}

/// The study's bed material (paper §2.3), from the scenario's defaults.
pub fn study_material() -> Material {
    use segforce_scenario::defaults::bed;
    Material {
        youngs_modulus: bed::YOUNGS_MODULUS,
        poisson_ratio: bed::POISSON_RATIO,
        restitution: bed::RESTITUTION,
        friction: bed::FRICTION,
    }
}
