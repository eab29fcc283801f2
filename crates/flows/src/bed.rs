//! Building a bed: rough walls of frozen particles and a polydisperse packing between them.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use segforce_engine::{Particles, RigidBody, Vec3};

/// Body index of the bottom wall (never moves).
pub const BOTTOM_WALL: u32 = 0;
/// Body index of the top wall, when there is one.
pub const TOP_WALL: u32 = 1;

/// A bed between rough walls, periodic in x and y, with lengths in metres.
#[derive(Clone, Debug)]
pub struct BedBuilder {
    /// L_x [m].
    pub length: f64,
    /// L_y [m].
    pub width: f64,
    /// Distance between the wall planes h (or the bed height without a top wall) [m].
    pub depth: f64,
    /// Mean bed diameter d [m].
    pub diameter: f64,
    /// Diameters uniform in [(1 − p) d, (1 + p) d].
    pub polydispersity: f64,
    /// ρ [kg/m³].
    pub density: f64,
    pub top_wall: bool,
    pub seed: u64,
}

/// The particles of a built bed, with the wall planes' heights.
pub struct Built {
    pub particles: Particles,
    pub bodies: Vec<RigidBody>,
    /// Height of the bottom wall plane (centres of its particles) [m].
    pub z_bottom: f64,
    /// Height of the top wall plane [m] (the top of the packing without a top wall).
    pub z_top: f64,
}

impl BedBuilder {
    fn diameter_sample(&self, rng: &mut ChaCha8Rng) -> f64 {
        let p = self.polydispersity;
        if p > 0.0 {
            self.diameter * rng.random_range(1.0 - p..1.0 + p)
        } else {
            self.diameter
        }
    }

    /// A rough wall: frozen bed-sized particles placed at random in the plane by random
    /// sequential addition until no more fit (centres at least the smallest diameter apart), which leaves no
    /// hole a bed particle could pass; heights jittered by ±d/4 about the plane.
    fn rough_wall(&self, particles: &mut Particles, z: f64, body: u32, rng: &mut ChaCha8Rng) {
        let (lx, ly, d) = (self.length, self.width, self.diameter);
        // No bed sphere passes between two wall spheres closer than the smallest diameter.
        let min_gap = d * (1.0 - self.polydispersity);
        let mut placed: Vec<(f64, f64)> = Vec::new();
        let mut failures = 0;
        // Jamming of random sequential addition is approached slowly; this many failed
        // tries in a row leaves a coverage within a few per cent of it.
        let patience = 200 * ((lx * ly / (d * d)) as usize).max(10);
        while failures < patience {
            let (x, y) = (rng.random_range(0.0..lx), rng.random_range(0.0..ly));
            let clear = placed.iter().all(|&(px, py)| {
                let dx = (x - px) - lx * ((x - px) / lx).round();
                let dy = (y - py) - ly * ((y - py) / ly).round();
                dx * dx + dy * dy >= min_gap * min_gap
            });
            if clear {
                placed.push((x, y));
                failures = 0;
            } else {
                failures += 1;
            }
        }
        for (x, y) in placed {
            let at = Vec3::new(x, y, z + rng.random_range(-0.25..0.25) * d);
            let diameter = self.diameter_sample(rng);
            particles.add_frozen(at, 0.5 * diameter, self.density, 0, body);
        }
    }

    /// Builds the walls and fills the gap with spheres on an FCC lattice whose nearest
    /// neighbours are `1 + p` diameters apart (so no two spheres overlap), in random order
    /// of diameters; the packing starts at φ ≈ 0.74/(1+p)³ and reaches its flowing density
    /// under the overburden or gravity. Returns the particles and the wall bodies.
    pub fn build(&self) -> Built {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut particles = Particles::default();
        let z_bottom = 0.75 * self.diameter;
        self.rough_wall(&mut particles, z_bottom, BOTTOM_WALL, &mut rng);
        let mut bodies = vec![RigidBody::default()];

        // Clear the walls' roughness (±d/4) by a diameter and a quarter.
        let clearance = 1.25 * self.diameter * (1.0 + self.polydispersity);
        let nearest = self.diameter * (1.0 + self.polydispersity);
        // FCC cells stretched in x and y to fit the periodic box, and as short in z as the
        // nearest-neighbour distance allows.
        let cubic = nearest * std::f64::consts::SQRT_2;
        let (nx, ny) = (
            (self.length / cubic).floor().max(1.0) as usize,
            (self.width / cubic).floor().max(1.0) as usize,
        );
        let (ax, ay) = (self.length / nx as f64, self.width / ny as f64);
        let az = (4.0 * nearest * nearest - ax.min(ay).powi(2))
            .max(0.0)
            .sqrt()
            .max(nearest);
        let z_first = z_bottom + clearance;
        let z_last = z_bottom + self.depth - if self.top_wall { clearance } else { 0.0 };
        let nz = ((z_last - z_first) / az).floor().max(0.0) as usize;
        let basis = [
            (0.0, 0.0, 0.0),
            (0.5, 0.5, 0.0),
            (0.5, 0.0, 0.5),
            (0.0, 0.5, 0.5),
        ];
        let mut top: f64 = z_first;
        for k in 0..=nz {
            for j in 0..ny {
                for i in 0..nx {
                    for &(bx, by, bz) in &basis {
                        let z = z_first + (k as f64 + bz) * az;
                        if z > z_last {
                            continue;
                        }
                        let x =
                            Vec3::new((i as f64 + bx + 0.25) * ax, (j as f64 + by + 0.25) * ay, z);
                        let d = self.diameter_sample(&mut rng);
                        particles.add_sphere(x, 0.5 * d, self.density, 0);
                        top = top.max(z);
                    }
                }
            }
        }
        let z_top = if self.top_wall {
            let z = z_bottom + self.depth;
            self.rough_wall(&mut particles, z, TOP_WALL, &mut rng);
            bodies.push(RigidBody::default());
            z
        } else {
            top
        };
        Built {
            particles,
            bodies,
            z_bottom,
            z_top,
        }
    }
}

impl Built {
    /// Replaces the bed particles overlapping a sphere of diameter `diameter` at `at` by it
    /// (density `density`, material `material`), periodic in x and y with `period`; returns
    /// its id.
    pub fn insert_intruder(
        &mut self,
        at: Vec3,
        diameter: f64,
        density: f64,
        material: u8,
        period: Vec3,
    ) -> u32 {
        let r = 0.5 * diameter;
        let (position, radius) = (
            self.particles.position.clone(),
            self.particles.radius.clone(),
        );
        self.particles.retain(|i| {
            let mut d = position[i] - at;
            d.x -= period.x * (d.x / period.x).round();
            d.y -= period.y * (d.y / period.y).round();
            d.length() >= r + radius[i]
        });
        self.particles.add_sphere(at, r, density, material)
    }
}
