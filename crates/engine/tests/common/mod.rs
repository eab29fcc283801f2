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
    fn end_of_step(&mut self, s: &System) {
        let p = &s.particles;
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

/// Hertz closed forms of CHECKS.md for a normal impact at relative speed v.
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
        .join("../../../shared/data/chung-ooi")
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
