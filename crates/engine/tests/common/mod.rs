//! Set-ups shared by the engine's tests.
#![allow(dead_code)]

use segforce_engine::*;

/// A box of side `side` around the origin, bounded in every direction.
pub fn open_box(side: f64) -> Domain {
    Domain {
        lo: Vec3::splat(-side),
        hi: Vec3::splat(side),
        periodic: [false; 3],
    }
}

/// A material.
pub fn material(
    youngs_modulus: f64,
    poisson_ratio: f64,
    restitution: f64,
    friction: f64,
) -> Material {
    Material {
        youngs_modulus,
        poisson_ratio,
        restitution,
        friction,
    }
}

/// The study's bed material (paper §2.3), from the scenario's defaults.
pub fn study_material() -> Material {
    use segforce_scenario::defaults::bed;
    material(
        bed::YOUNGS_MODULUS,
        bed::POISSON_RATIO,
        bed::RESTITUTION,
        bed::FRICTION,
    )
}

/// A rigid, effectively flat plane: a frozen sphere `PLANE_RADIUS_FACTOR` times the
/// sphere's radius with infinite Young's modulus, its top at z = 0.
pub const PLANE_RADIUS_FACTOR: f64 = 1e4;

pub fn rigid(friction: f64, restitution: f64) -> Material {
    material(f64::INFINITY, 0.3, restitution, friction)
}

/// A sphere of `radius`, `density`, material 0, centred at `centre`, above a rigid plane
/// (material 1) whose top is at z = 0. Returns the system; the sphere has id 0.
pub fn sphere_on_plane(
    sphere: Material,
    plane: Material,
    radius: f64,
    density: f64,
    centre: Vec3,
    dt: f64,
    gravity: Vec3,
) -> System {
    let mut p = Particles::default();
    p.add_sphere(centre, radius, density, 0);
    let big = PLANE_RADIUS_FACTOR * radius;
    p.add_frozen(Vec3::new(0.0, 0.0, -big), big, density, 1, 0);
    let mut model = ContactModel::new(vec![sphere, plane], TangentialScheme::Plain);
    model.set_pair(0, 1, sphere.restitution, sphere.friction);
    let settings = NeighborSettings {
        skin: 0.2 * radius,
        ..Default::default()
    };
    System::new(
        p,
        vec![RigidBody::default()],
        open_box(20.0 * radius),
        model,
        gravity,
        dt,
        settings,
    )
    .expect("valid set-up")
}

/// Records, for particle id 0, the largest |force| and the steps with any contact.
#[derive(Default)]
pub struct ImpactProbe {
    pub max_force: f64,
    pub max_overlap: f64,
    pub contact_steps: u64,
}

impl Forcing for ImpactProbe {
    fn end_of_step(&mut self, s: EndOfStep) {
        let p = s.particles;
        let i = p.index_of(0).unwrap();
        self.max_force = self.max_force.max(p.force[i].length());
        let mut overlap: f64 = 0.0;
        for j in 0..p.len() {
            if j != i {
                let d = s
                    .domain
                    .minimum_image(p.position[i] - p.position[j])
                    .length();
                overlap = overlap.max(p.radius[i] + p.radius[j] - d);
            }
        }
        self.max_overlap = self.max_overlap.max(overlap);
        if overlap > 0.0 {
            self.contact_steps += 1;
        }
    }
}

/// Steps until no particle touches another and the bodies move apart, at most `max_steps`.
pub fn run_until_separated<F: Forcing>(s: &mut System, probe: &mut F, max_steps: u64) {
    let mut touched = false;
    for _ in 0..max_steps {
        s.step(probe).expect("step");
        let touching = s.neighbors.contact_count() > 0;
        touched |= touching;
        if touched && !touching {
            return;
        }
    }
    panic!("bodies still in contact after {max_steps} steps");
}

/// Hertz closed forms (docs/contact-law.md §2; Chung & Ooi 2011) for a normal impact at
/// relative speed v.
pub struct Hertz {
    pub max_overlap: f64,
    pub max_force: f64,
    pub duration: f64,
}

pub fn hertz(m_star: f64, r_star: f64, y_star: f64, v: f64) -> Hertz {
    let max_overlap = (15.0 * m_star * v * v / (16.0 * y_star * r_star.sqrt())).powf(0.4);
    Hertz {
        max_overlap,
        max_force: 4.0 / 3.0 * y_star * r_star.sqrt() * max_overlap.powf(1.5),
        duration: hertz_collision_time(m_star, r_star, y_star, v),
    }
}

pub fn relative_error(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Curves of a Chung & Ooi data file, by block name.
pub fn chung_ooi_curves(file: &str) -> Vec<(String, Vec<(f64, f64)>)> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/chung-ooi")
        .join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut curves: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for line in text.lines().skip(1) {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(name) = line.strip_prefix('#') {
            curves.push((name.trim().to_string(), Vec::new()));
            continue;
        }
        if curves.is_empty() {
            curves.push((String::new(), Vec::new()));
        }
        let numbers: Vec<f64> = line
            .split(',')
            .map(|t| t.trim().parse().expect("number"))
            .collect();
        // Files with a single value per line (tests 1, 2) have no x.
        let point = match numbers[..] {
            [y] => (f64::NAN, y),
            [x, y] => (x, y),
            _ => panic!("{}: bad line {line}", path.display()),
        };
        curves.last_mut().unwrap().1.push(point);
    }
    curves
}

/// Linear interpolation of a digitised curve (sorted by x on the fly).
pub fn interpolate(curve: &[(f64, f64)], x: f64) -> f64 {
    let mut c = curve.to_vec();
    c.sort_by(|a, b| a.0.total_cmp(&b.0));
    let k = c.partition_point(|p| p.0 <= x).clamp(1, c.len() - 1);
    let (a, b) = (c[k - 1], c[k]);
    a.1 + (x - a.0) * (b.1 - a.1) / (b.0 - a.0)
}

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Bed diameter of the study [m].
pub const D: f64 = 0.005;

/// A dense disordered packing in a box periodic in x, y and z: an FCC lattice of
/// `cells`³ unit cells with neighbours `(1 - squeeze) d` apart, diameters uniform in
/// [(1 - squeeze) d, (1 + squeeze) d], random velocity components up to `speed`.
pub fn dense_periodic_packing(
    cells: usize,
    material: Material,
    squeeze: f64,
    speed: f64,
    seed: u64,
) -> System {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let a = (1.0 - squeeze) * D * 2f64.sqrt();
    let side = cells as f64 * a;
    let basis = [
        Vec3::ZERO,
        Vec3::new(0.5, 0.5, 0.0),
        Vec3::new(0.5, 0.0, 0.5),
        Vec3::new(0.0, 0.5, 0.5),
    ];
    let mut p = Particles::default();
    for i in 0..cells {
        for j in 0..cells {
            for k in 0..cells {
                for b in basis {
                    let x = (Vec3::new(i as f64, j as f64, k as f64) + b + Vec3::splat(0.25)) * a;
                    let id = p.add_sphere(
                        x,
                        0.5 * D * rng.random_range(1.0 - squeeze..1.0 + squeeze),
                        2500.0,
                        0,
                    );
                    let v = Vec3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                    );
                    p.velocity[id as usize] = speed * v;
                }
            }
        }
    }
    let domain = Domain {
        lo: Vec3::ZERO,
        hi: Vec3::splat(side),
        periodic: [true; 3],
    };
    let model = ContactModel::new(vec![material], TangentialScheme::Plain);
    let settings = NeighborSettings {
        skin: 0.2 * D,
        ..Default::default()
    };
    System::new(p, vec![], domain, model, Vec3::ZERO, 1e-5, settings).unwrap()
}

/// A bed between rough walls of frozen particles, periodic in x and y: `nx` × `ny` bed
/// diameters wide, `layers` layers of free particles on a jittered lattice, diameters
/// uniform in [0.9 d, 1.1 d]. Body 0 is the bottom wall (fixed); with `top` a top wall
/// (body 1) holds `pressure` [Pa] and moves at `wall_speed` [m/s] in x.
pub struct BedSpec {
    pub nx: usize,
    pub ny: usize,
    pub layers: usize,
    pub top: bool,
    pub pressure: f64,
    pub wall_speed: f64,
    pub gravity: f64,
    pub seed: u64,
}

pub fn bed(spec: &BedSpec) -> System {
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let (lx, ly) = (spec.nx as f64 * D, spec.ny as f64 * D);
    let height = (spec.layers as f64 + 4.0) * D * 1.1;
    let mut p = Particles::default();
    let wall = |p: &mut Particles, z: f64, body: u32, rng: &mut ChaCha8Rng| {
        // A randomly placed monolayer: one particle per d² with jitter.
        for i in 0..spec.nx {
            for j in 0..spec.ny {
                let x = Vec3::new(
                    (i as f64 + rng.random_range(0.2..0.8)) * D,
                    (j as f64 + rng.random_range(0.2..0.8)) * D,
                    z + rng.random_range(-0.1..0.1) * D,
                );
                p.add_frozen(x, 0.5 * D * rng.random_range(0.9..1.1), 2500.0, 0, body);
            }
        }
    };
    wall(&mut p, 0.5 * D, 0, &mut rng);
    // Lattice spacing of at least 1.15 d so that no two fresh spheres overlap.
    let (mx, my) = ((lx / (1.15 * D)) as usize, (ly / (1.15 * D)) as usize);
    for k in 0..spec.layers {
        for i in 0..mx {
            for j in 0..my {
                let x = Vec3::new(
                    (i as f64 + 0.5 + rng.random_range(-0.02..0.02)) * lx / mx as f64,
                    (j as f64 + 0.5 + rng.random_range(-0.02..0.02)) * ly / my as f64,
                    (2.0 + 1.15 * k as f64) * D,
                );
                p.add_sphere(x, 0.5 * D * rng.random_range(0.9..1.1), 2500.0, 0);
            }
        }
    }
    let mut bodies = vec![RigidBody::default()];
    if spec.top {
        wall(
            &mut p,
            (2.0 + 1.15 * spec.layers as f64 + 0.3) * D,
            1,
            &mut rng,
        );
        bodies.push(RigidBody {
            velocity: Vec3::new(spec.wall_speed, 0.0, 0.0),
            z_control: Some(ZControl {
                mass: 0.05,
                damping: 2.0,
                applied_force: -spec.pressure * lx * ly,
            }),
            ..Default::default()
        });
    }
    let domain = Domain {
        lo: Vec3::ZERO,
        hi: Vec3::new(lx, ly, 2.0 * height),
        periodic: [true, true, false],
    };
    let model = ContactModel::new(vec![study_material()], TangentialScheme::Plain);
    let settings = NeighborSettings {
        skin: 0.2 * D,
        ..Default::default()
    };
    System::new(
        p,
        bodies,
        domain,
        model,
        Vec3::new(0.0, 0.0, -spec.gravity),
        1e-5,
        settings,
    )
    .unwrap()
}
