//! Building a bed: rough walls of frozen particles and a random polydisperse packing
//! between them.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use segforce_engine::{EngineError, Particles, RigidBody, Vec3};

/// Body index of the bottom wall (never moves).
pub const BOTTOM_WALL: u32 = 0;
/// Body index of the top wall, when there is one.
pub const TOP_WALL: u32 = 1;
/// Rough-wall spheres sit up to this many bed diameters above or below the wall's plane.
const WALL_JITTER: f64 = 0.25;

/// Time constant τ of the drag that slows the pour while a bed settles [s]: falls stay
/// below g τ (0.59 m/s at 9.81 m/s²), an impact speed the time step is checked for.
pub const SETTLING_DRAG_TIME: f64 = 0.06;
/// A lid falls at most this fast under P₀ while the bed settles [m/s] (sets its damping).
pub const LID_SPEED_LIMIT: f64 = 0.6;
/// Least gravity of the pour along −z [m/s²]: where the flow has less (a vertical silo, a
/// weak or no gravity), the loose packing still falls into place at g τ instead of waiting
/// for the lid to push it all; the shear then starts under the flow's own gravity.
pub const POUR_GRAVITY: f64 = 9.81;

/// Packing fraction φ of a dense sheared bed: sets how many spheres fill the depth h.
pub const SETTLED_PACKING: f64 = 0.58;
/// Packing fraction of the random insertion. Random sequential addition of spheres jams
/// near 0.38 but slows down well before: at 0.33 the study's full-size bed ran out of
/// places (20,000 failed tries in a row) at 96 % of its spheres.
pub const INSERTION_PACKING: f64 = 0.30;

/// A bed between rough walls, periodic in x and y, with lengths in metres.
#[derive(Clone, Debug)]
pub struct BedBuilder {
    /// L_x [m].
    pub length: f64,
    /// L_y [m].
    pub width: f64,
    /// Depth h the bed has once settled at φ ≈ [`SETTLED_PACKING`]: wall plane to wall
    /// plane, or base plane to surface [m]. The loose random packing starts about
    /// φ_settled / φ_insertion times as deep.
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
        // Below the rounding of 1 ± p the range is empty: such a bed is monodisperse.
        if 1.0 - p < 1.0 + p {
            self.diameter * rng.random_range(1.0 - p..1.0 + p)
        } else {
            self.diameter
        }
    }

    /// The smallest diameter d_min = (1 − p) d, also the smallest r_i + r_j of two spheres.
    fn smallest_diameter(&self) -> f64 {
        self.diameter * (1.0 - self.polydispersity)
    }

    /// Largest distance [m] from a point of a rough wall's plane to the nearest wall centre,
    /// sqrt((0.95 d_min)² − (WALL_JITTER d)²): a sphere crossing the plane then comes within
    /// 0.95 d_min of a wall centre, whatever the centre's height.
    fn wall_hole(&self) -> f64 {
        ((0.95 * self.smallest_diameter()).powi(2) - (WALL_JITTER * self.diameter).powi(2)).sqrt()
    }

    /// Squared distance [m²] between two points of the periodic x-y plane.
    fn in_plane_distance2(&self, a: (f64, f64), b: (f64, f64)) -> f64 {
        let (lx, ly) = (self.length, self.width);
        let dx = (a.0 - b.0) - lx * ((a.0 - b.0) / lx).round();
        let dy = (a.1 - b.1) - ly * ((a.1 - b.1) / ly).round();
        dx * dx + dy * dy
    }

    /// A rough wall: frozen bed-sized particles placed at random in the plane by random
    /// sequential addition until no more fit (centres at least the smallest diameter
    /// apart), heights jittered by ±[`WALL_JITTER`] d about the plane; then a sphere at
    /// every point of the plane farther than [`BedBuilder::wall_hole`] from all centres. The
    /// addition stops short of jamming and leaves a few holes a small bed sphere could pass
    /// (one did, in a chute).
    fn rough_wall(&self, particles: &mut Particles, z: f64, body: u32, rng: &mut ChaCha8Rng) {
        let (lx, ly, d) = (self.length, self.width, self.diameter);
        // No bed sphere passes between two wall spheres closer than the smallest diameter.
        let min_gap = self.smallest_diameter();
        // Cells wider than the gap (with a margin against rounding): every centre closer than
        // the gap to a point is in its 3 × 3 cells.
        let step = 0.1 * d;
        let mut grid = WallGrid::new(lx, ly, min_gap + 2.0 * step);
        let mut placed: Vec<(f64, f64)> = Vec::new();
        let mut failures = 0;
        // Jamming of random sequential addition is approached slowly; this many failed
        // tries in a row leaves a coverage within a few per cent of it.
        let patience = 200 * ((lx * ly / (d * d)) as usize).max(10);
        while failures < patience {
            let at = (rng.random_range(0.0..lx), rng.random_range(0.0..ly));
            let clear = grid
                .near(at, &placed)
                .all(|c| self.in_plane_distance2(at, c) >= min_gap * min_gap);
            if clear {
                grid.insert(at, placed.len());
                placed.push(at);
                failures = 0;
            } else {
                failures += 1;
            }
        }
        // Probe points a tenth of a diameter apart: every point of the plane is within half
        // a probe diagonal of one, so probes farther than the hole less that from every
        // centre find every point farther than the hole.
        let probe_reach = self.wall_hole() - step / std::f64::consts::SQRT_2;
        let (nx, ny) = ((lx / step).ceil() as usize, (ly / step).ceil() as usize);
        for k in 0..nx * ny {
            let probe = ((k % nx) as f64 * step, (k / nx) as f64 * step);
            let far = grid
                .near(probe, &placed)
                .all(|c| self.in_plane_distance2(probe, c) > probe_reach * probe_reach);
            if far {
                grid.insert(probe, placed.len());
                placed.push(probe);
            }
        }
        for (x, y) in placed {
            let at = Vec3::new(x, y, z + rng.random_range(-WALL_JITTER..WALL_JITTER) * d);
            let diameter = self.diameter_sample(rng);
            particles.add_frozen(at, 0.5 * diameter, self.density, 0, body);
        }
    }

    /// About how many particles [`BedBuilder::build`] makes: the bed's spheres and the
    /// rough walls' (random sequential addition of discs a smallest diameter apart covers
    /// 0.547 of the plane at jamming). Computed in floating point, so that a box too large
    /// to build still gives its number.
    pub fn particle_estimate(&self) -> f64 {
        let walls = if self.top_wall { 2.0 } else { 1.0 };
        let disc = std::f64::consts::FRAC_PI_4 * self.smallest_diameter().powi(2);
        self.sphere_volume_count() + walls * 0.547 * self.length * self.width / disc
    }

    /// How many spheres fill `depth` of the box at φ = [`SETTLED_PACKING`]; the rough walls
    /// take about half a diameter each from the depth.
    fn sphere_count(&self) -> usize {
        self.sphere_volume_count().round() as usize
    }

    fn sphere_volume_count(&self) -> f64 {
        let d = self.diameter;
        let walls = if self.top_wall { d } else { 0.5 * d };
        let volume = self.length * self.width * (self.depth - walls).max(0.0);
        SETTLED_PACKING * volume / self.mean_volume()
    }

    /// Mean volume of a bed sphere, (π/6) d³ (1 + p²) [m³].
    fn mean_volume(&self) -> f64 {
        std::f64::consts::PI / 6.0 * self.diameter.powi(3) * (1.0 + self.polydispersity.powi(2))
    }

    /// Builds the walls and fills the gap by random sequential addition: each sphere, its
    /// diameter drawn first, goes to the first random place where it overlaps nothing,
    /// in a column as deep as [`INSERTION_PACKING`] needs (deepened by a tenth whenever
    /// places run out). The loose packing reaches its flowing density under the
    /// overburden or gravity. Returns the particles and the wall bodies, or an error where
    /// the spheres find no room.
    pub fn build(&self) -> Result<Built, EngineError> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut particles = Particles::default();
        let z_bottom = 0.75 * self.diameter;
        self.rough_wall(&mut particles, z_bottom, BOTTOM_WALL, &mut rng);
        let mut bodies = vec![RigidBody::default()];

        // Clear the walls' roughness (±d/4) by a diameter and a quarter.
        let clearance = 1.25 * self.diameter * (1.0 + self.polydispersity);
        let count = self.sphere_count();
        let column =
            count as f64 * self.mean_volume() / (INSERTION_PACKING * self.length * self.width);
        let mut fill = RandomFill::new(
            self.length,
            self.width,
            z_bottom + clearance,
            column,
            self.diameter * (1.0 + self.polydispersity),
        );
        for _ in 0..count {
            let diameter = self.diameter_sample(&mut rng);
            let at = fill.place(0.5 * diameter, &mut rng)?;
            particles.add_sphere(at, 0.5 * diameter, self.density, 0);
        }
        let z_top = if self.top_wall {
            let z = fill.z_hi + clearance;
            self.rough_wall(&mut particles, z, TOP_WALL, &mut rng);
            bodies.push(RigidBody::default());
            z
        } else {
            fill.highest
        };
        Ok(Built {
            particles,
            bodies,
            z_bottom,
            z_top,
        })
    }
}

/// The cells next to cell `c` of a row of `n` periodic cells, `c` included, each once:
/// the first of the returned count, all of them when the row is fewer than three cells long.
fn around(c: usize, n: usize) -> ([usize; 3], usize) {
    if n < 3 {
        ([0, 1, 2], n)
    } else {
        ([(c + n - 1) % n, c, (c + 1) % n], 3)
    }
}

/// The wall centres placed so far, by cell of a periodic grid in the x-y plane, to find
/// those near a point without visiting all.
struct WallGrid {
    cell: [f64; 2],
    cells: [usize; 2],
    /// Indices into the placed centres, by cell (x fastest).
    members: Vec<Vec<usize>>,
}

impl WallGrid {
    /// Cells at least `reach` wide over a `length` × `width` plane.
    fn new(length: f64, width: f64, reach: f64) -> Self {
        let nx = ((length / reach).floor() as usize).max(1);
        let ny = ((width / reach).floor() as usize).max(1);
        WallGrid {
            cell: [length / nx as f64, width / ny as f64],
            cells: [nx, ny],
            members: vec![Vec::new(); nx * ny],
        }
    }

    fn cell_of(&self, at: (f64, f64)) -> [usize; 2] {
        let [nx, ny] = self.cells;
        [
            ((at.0 / self.cell[0]) as usize).min(nx - 1),
            ((at.1 / self.cell[1]) as usize).min(ny - 1),
        ]
    }

    fn insert(&mut self, at: (f64, f64), index: usize) {
        let [i, j] = self.cell_of(at);
        self.members[j * self.cells[0] + i].push(index);
    }

    /// The placed centres in the cells around `at` (each cell once, all of them where the
    /// plane is fewer than three cells wide).
    fn near<'a>(
        &'a self,
        at: (f64, f64),
        placed: &'a [(f64, f64)],
    ) -> impl Iterator<Item = (f64, f64)> + 'a {
        let [nx, ny] = self.cells;
        let [ci, cj] = self.cell_of(at);
        let ((is, ni), (js, nj)) = (around(ci, nx), around(cj, ny));
        (0..nj)
            .flat_map(move |b| (0..ni).map(move |a| js[b] * nx + is[a]))
            .flat_map(move |cell| self.members[cell].iter().map(move |&k| placed[k]))
    }
}

/// Random sequential addition in a box periodic in x and y, its centres in
/// [`z_lo`, `z_hi`], with a cell grid (cells at least a largest diameter wide) to find
/// the spheres a new one could touch.
struct RandomFill {
    length: f64,
    width: f64,
    z_lo: f64,
    z_hi: f64,
    cell: [f64; 3],
    cells: [usize; 2],
    /// Centre and radius of the spheres of each cell, layer after layer in z.
    grid: Vec<Vec<(Vec3, f64)>>,
    /// Largest centre height placed so far [m].
    highest: f64,
}

impl RandomFill {
    fn new(length: f64, width: f64, z_lo: f64, height: f64, largest_diameter: f64) -> Self {
        let nx = ((length / largest_diameter).floor() as usize).max(1);
        let ny = ((width / largest_diameter).floor() as usize).max(1);
        RandomFill {
            length,
            width,
            z_lo,
            z_hi: z_lo + height.max(largest_diameter),
            cell: [length / nx as f64, width / ny as f64, largest_diameter],
            cells: [nx, ny],
            grid: Vec::new(),
            highest: z_lo,
        }
    }

    fn cell_of(&self, at: Vec3) -> [usize; 3] {
        let [nx, ny] = self.cells;
        [
            ((at.x / self.cell[0]) as usize).min(nx - 1),
            ((at.y / self.cell[1]) as usize).min(ny - 1),
            ((at.z - self.z_lo) / self.cell[2]) as usize,
        ]
    }

    /// Whether a sphere of radius `radius` at `at` overlaps none placed.
    fn clear(&self, at: Vec3, radius: f64) -> bool {
        let [nx, ny] = self.cells;
        let [ci, cj, ck] = self.cell_of(at);
        let ((js, nj), (is, ni)) = (around(cj, ny), around(ci, nx));
        let layers = ck.saturating_sub(1)..=ck + 1;
        for k in layers {
            for &j in &js[..nj] {
                for &i in &is[..ni] {
                    let Some(cell) = self.grid.get((k * ny + j) * nx + i) else {
                        continue;
                    };
                    for &(other, r) in cell {
                        let mut d = at - other;
                        d.x -= self.length * (d.x / self.length).round();
                        d.y -= self.width * (d.y / self.width).round();
                        if d.length_squared() < (radius + r) * (radius + r) {
                            return false;
                        }
                    }
                }
            }
        }
        true
    }

    /// Places a sphere of radius `radius` at the first random free place; when this many
    /// tries in a row fail, the column is deepened by a tenth, at most [`DEEPENINGS`] times.
    fn place(&mut self, radius: f64, rng: &mut ChaCha8Rng) -> Result<Vec3, EngineError> {
        const PATIENCE: usize = 20_000;
        /// 1.1⁴⁰ ≈ 45 times the column's depth: no packing needs more.
        const DEEPENINGS: usize = 40;
        for round in 0..=DEEPENINGS {
            for _ in 0..PATIENCE {
                let at = Vec3::new(
                    rng.random_range(0.0..self.length),
                    rng.random_range(0.0..self.width),
                    rng.random_range(self.z_lo..self.z_hi),
                );
                if self.clear(at, radius) {
                    let [i, j, k] = self.cell_of(at);
                    let [nx, ny] = self.cells;
                    let index = (k * ny + j) * nx + i;
                    if self.grid.len() <= index {
                        self.grid.resize((k + 1) * nx * ny, Vec::new());
                    }
                    self.grid[index].push((at, radius));
                    self.highest = self.highest.max(at.z);
                    return Ok(at);
                }
            }
            if round < DEEPENINGS {
                self.z_hi += 0.1 * (self.z_hi - self.z_lo);
            }
        }
        Err(EngineError::Invalid(format!(
            "no room for a sphere of radius {radius:.3e} m in the bed's column after \
             {DEEPENINGS} deepenings by a tenth (now {:.3e} m deep)",
            self.z_hi - self.z_lo
        )))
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A polydispersity below the rounding of 1 ± p (1e-300) gives the mean diameter, as
    /// p = 0 does, instead of sampling an empty range.
    #[test]
    fn a_polydispersity_below_rounding_samples_the_mean_diameter() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for polydispersity in [0.0, 1e-300] {
            let builder = BedBuilder {
                length: 1.0,
                width: 1.0,
                depth: 1.0,
                diameter: 0.005,
                polydispersity,
                density: 2500.0,
                top_wall: false,
                seed: 1,
            };
            assert_eq!(builder.diameter_sample(&mut rng), 0.005);
        }
    }

    /// No point of a rough wall's plane is farther from every wall centre than the hole the
    /// filling allows, checked on a probe grid finer than the filling's and offset from it.
    #[test]
    fn rough_walls_leave_no_hole_a_bed_sphere_passes() {
        let d = 0.005;
        let builder = BedBuilder {
            length: 30.0 * d,
            width: 20.0 * d,
            depth: 10.0 * d,
            diameter: d,
            polydispersity: 0.1,
            density: 2500.0,
            top_wall: false,
            seed: 3,
        };
        for seed in 0..4 {
            let mut particles = Particles::default();
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            builder.rough_wall(&mut particles, 0.0, BOTTOM_WALL, &mut rng);
            // The smallest r_i + r_j, from the diameters' range [(1 − p) d, (1 + p) d].
            let min_gap = d * (1.0 - builder.polydispersity);
            let hole = builder.wall_hole();
            let step = 0.037 * d;
            let mut widest: f64 = 0.0;
            for ix in 0..(builder.length / step) as usize {
                for iy in 0..(builder.width / step) as usize {
                    let probe = ((ix as f64 + 0.5) * step, (iy as f64 + 0.5) * step);
                    let nearest = particles
                        .position
                        .iter()
                        .map(|c| builder.in_plane_distance2(probe, (c.x, c.y)).sqrt())
                        .fold(f64::INFINITY, f64::min);
                    widest = widest.max(nearest);
                }
            }
            assert!(
                widest <= hole,
                "seed {seed}: a point {:.3} d from every wall centre (hole {:.3} d)",
                widest / d,
                hole / d
            );
            // Through the widest hole, with the wall's jitter in height, no bed pair passes.
            assert!((widest.powi(2) + (WALL_JITTER * d).powi(2)).sqrt() < min_gap);
        }
    }
}
