//! The benchmark bed (BENCHMARKS.md): the study's controlled-velocity bed between rough particle
//! walls, sheared with the stabilizing force, in a tile of 15 d × 10 d × 40 d that is
//! prepared once (lid held at P₀ until the packing has compacted) and then repeated
//! periodically in x and y to reach the requested size. During the timed part the lid keeps
//! its height and moves at u(h), so LIGGGHTS can run the very same problem.

use crate::bed::{BedBuilder, LID_SPEED_LIMIT, SETTLING_DRAG_TIME, TOP_WALL};
use crate::forcing::{FlowForcing, LidDrive, StabilizingForce};
use crate::profile::VelocityProfile;
use segforce_engine::{read_checkpoint, write_checkpoint};
use segforce_engine::{
    ContactModel, Domain, EngineError, Material, NeighborSettings, Particles, RigidBody, System,
    TangentialScheme, Vec3, ZControl,
};
use segforce_scenario::{defaults, flow::controlled_velocity};
use serde::Serialize;
use std::path::Path;

/// Bed diameter d [m], density ρ [kg/m³] and the flow of the benchmark: the study's
/// controlled-velocity flow with its defaults (`segforce_scenario::defaults` and
/// `segforce_scenario::flow`), with gravity.
pub const DIAMETER: f64 = defaults::bed::DIAMETER;
pub const DENSITY: f64 = defaults::bed::DENSITY;
pub const SHEAR_RATE: f64 = controlled_velocity::SHEAR_RATE;
pub const OVERBURDEN_PRESSURE: f64 = controlled_velocity::OVERBURDEN_PRESSURE;
pub const GRAVITY: f64 = 9.81;
pub const STABILIZING_COEFFICIENT: f64 = controlled_velocity::STABILIZING_COEFFICIENT;
/// Tile size in bed diameters.
pub const TILE: [f64; 3] = [15.0, 10.0, 40.0];
/// Time over which the shear is ramped up during preparation [s].
pub const RAMP_TIME: f64 = 0.03;
/// Version of the tile's preparation, kept in its cache: a tile prepared another way (2: the
/// random insertion) is prepared again, not reused.
const TILE_RECIPE: f64 = 2.0;
/// Verlet skin [m] (the scenario's default in bed diameters), the same in both codes.
pub const SKIN: f64 = defaults::engine::SKIN * DIAMETER;

/// The study's bed material (paper §2.3), from the scenario's defaults.
pub fn study_material() -> Material {
    Material {
        youngs_modulus: defaults::bed::YOUNGS_MODULUS,
        poisson_ratio: defaults::bed::POISSON_RATIO,
        restitution: defaults::bed::RESTITUTION,
        friction: defaults::bed::FRICTION,
    }
}

/// A benchmark problem: state plus forcing.
pub struct BenchBed {
    pub system: System,
    pub forcing: FlowForcing,
    /// The imposed profile (quadratic, C₀ h/γ̇₀ = 2: the steepest of the study).
    pub profile: VelocityProfile,
    pub z_bottom: f64,
}

fn profile(depth: f64) -> VelocityProfile {
    VelocityProfile::Quadratic {
        shear_rate: SHEAR_RATE,
        curvature: 2.0 * SHEAR_RATE / depth,
        depth,
    }
}

/// Builds and prepares one tile: `prepare_steps` steps with the lid held at P₀.
pub fn prepared_tile(prepare_steps: u64, seed: u64) -> Result<BenchBed, EngineError> {
    let builder = BedBuilder {
        length: TILE[0] * DIAMETER,
        width: TILE[1] * DIAMETER,
        depth: TILE[2] * DIAMETER,
        diameter: DIAMETER,
        polydispersity: defaults::bed::POLYDISPERSITY,
        density: DENSITY,
        top_wall: true,
        seed,
    };
    let built = builder.build()?;
    let mut bodies = built.bodies;
    let area = builder.length * builder.width;
    bodies[TOP_WALL as usize] = RigidBody {
        // A lid of about two bed layers' mass, damped as a run's while the bed settles.
        z_control: Some(ZControl {
            mass: 0.05,
            damping: OVERBURDEN_PRESSURE * area / LID_SPEED_LIMIT,
            applied_force: -OVERBURDEN_PRESSURE * area,
        }),
        ..Default::default()
    };
    let domain = Domain {
        lo: Vec3::ZERO,
        hi: Vec3::new(builder.length, builder.width, built.z_top + 10.0 * DIAMETER),
        periodic: [true, true, false],
    };
    let settings = NeighborSettings {
        skin: SKIN,
        reference_flow: None,
    };
    let model = ContactModel::new(vec![study_material()], TangentialScheme::Plain);
    let mut system = System::new(
        built.particles,
        bodies,
        domain,
        model,
        Vec3::new(0.0, 0.0, -GRAVITY),
        1e-5,
        settings,
    )?;
    // Compress without shear, the fall slowed by a settling drag: half of the preparation,
    // the last fifth of it without drag.
    let mut settling = FlowForcing {
        settling_drag: Some(SETTLING_DRAG_TIME),
        ..Default::default()
    };
    system.run(2 * prepare_steps / 5, &mut settling)?;
    system.run(
        prepare_steps / 2 - 2 * prepare_steps / 5,
        &mut FlowForcing::default(),
    )?;
    // Shear between the wall planes where they now are, so that u(h) is the lid's speed.
    let depth = built.z_top + system.bodies[TOP_WALL as usize].displacement.z - built.z_bottom;
    let profile = profile(depth);
    system.neighbor_settings.reference_flow = Some(profile.reference_flow(built.z_bottom));
    let forcing = shear_forcing(profile, built.z_bottom, system.time(), RAMP_TIME);
    let mut bed = BenchBed {
        system,
        forcing,
        profile,
        z_bottom: built.z_bottom,
    };
    bed.system
        .run(prepare_steps - prepare_steps / 2, &mut bed.forcing)?;
    Ok(bed)
}

/// The benchmark's forcing: stabilizing force to `profile` and the lid at u(h).
fn shear_forcing(
    profile: VelocityProfile,
    z_bottom: f64,
    shear_start: f64,
    ramp_time: f64,
) -> FlowForcing {
    FlowForcing {
        stabilizing: Some(StabilizingForce {
            profile,
            coefficient: STABILIZING_COEFFICIENT,
            z_bottom,
        }),
        lid: Some(LidDrive {
            body: TOP_WALL,
            speed: profile.top_velocity(),
        }),
        tethers: Vec::new(),
        shear_start,
        ramp_time,
        settling_drag: None,
        fraction: 0.0,
    }
}

/// What a timed stretch of the bench bed measured.
#[derive(Clone, Debug, Serialize)]
pub struct BenchTiming {
    /// Particles, walls included.
    pub particles: usize,
    pub steps: u64,
    /// Wall-clock time of the timed steps [s].
    pub seconds: f64,
    pub particle_steps_per_second: f64,
    pub neighbor_rebuilds: u64,
    /// Contacts per particle at the end (each pair counted for both).
    pub contacts_per_particle: f64,
    /// Box edges in bed diameters.
    pub box_in_bed_diameters: [f64; 3],
    /// The bed's translational kinetic energy before and after the timed steps [J].
    pub bed_translational_kinetic_energy: [f64; 2],
    /// Peak resident set of the process so far (Linux `VmHWM`), where the system says.
    pub peak_memory_bytes: Option<u64>,
}

fn peak_memory_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Translational kinetic energy of the free particles [J].
fn bed_kinetic_energy(s: &System) -> f64 {
    let p = &s.particles;
    (0..p.len())
        .filter(|&i| p.is_free(i))
        .map(|i| 0.5 * p.mass[i] * p.velocity[i].length_squared())
        .sum()
}

impl BenchBed {
    /// The number of tiles in x and y that come nearest to `particles` for a tile of
    /// `per_tile`, the bed as square as the 3:2 tile allows.
    pub fn tiles_for(particles: usize, per_tile: usize) -> (usize, usize) {
        let tiles = ((particles as f64 / per_tile as f64).round() as usize).max(1);
        let tiles_y = (1..=tiles)
            .rev()
            .find(|&ty| tiles.is_multiple_of(ty) && ty * ty <= tiles)
            .unwrap_or(1);
        (tiles / tiles_y, tiles_y)
    }

    /// Runs `warmup` untimed steps, then times `steps`.
    pub fn time(&mut self, warmup: u64, steps: u64) -> Result<BenchTiming, EngineError> {
        self.system.run(warmup, &mut self.forcing)?;
        let ke_start = bed_kinetic_energy(&self.system);
        let builds_before = self.system.neighbors.builds;
        let start = std::time::Instant::now();
        self.system.run(steps, &mut self.forcing)?;
        let seconds = start.elapsed().as_secs_f64();
        let s = &self.system;
        let n = s.particles.len();
        let l = (s.domain.hi - s.domain.lo) / DIAMETER;
        Ok(BenchTiming {
            particles: n,
            steps,
            seconds,
            particle_steps_per_second: (n as u64 * steps) as f64 / seconds,
            neighbor_rebuilds: s.neighbors.builds - builds_before,
            contacts_per_particle: 2.0 * s.neighbors.contact_count() as f64 / n as f64,
            box_in_bed_diameters: l.to_array(),
            bed_translational_kinetic_energy: [ke_start, bed_kinetic_energy(s)],
            peak_memory_bytes: peak_memory_bytes(),
        })
    }

    /// Repeats the bed `tiles_x` × `tiles_y` times in x and y and fixes the lid's height.
    pub fn tiled(&self, tiles_x: usize, tiles_y: usize) -> Result<BenchBed, EngineError> {
        let s = &self.system;
        let l = s.domain.hi - s.domain.lo;
        let mut particles = Particles::default();
        for ty in 0..tiles_y {
            for tx in 0..tiles_x {
                let shift = Vec3::new(tx as f64 * l.x, ty as f64 * l.y, 0.0);
                for i in 0..s.particles.len() {
                    let p = &s.particles;
                    let mut x = p.position[i];
                    s.domain.wrap_all(std::slice::from_mut(&mut x));
                    let density =
                        p.mass[i] / (4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3));
                    let id = if p.is_free(i) {
                        particles.add_sphere(x + shift, p.radius[i], density, p.material[i])
                    } else {
                        particles.add_frozen(
                            x + shift,
                            p.radius[i],
                            density,
                            p.material[i],
                            p.body[i],
                        )
                    } as usize;
                    particles.velocity[id] = p.velocity[i];
                    particles.angular_velocity[id] = p.angular_velocity[i];
                }
            }
        }
        let mut bodies = s.bodies.clone();
        bodies[TOP_WALL as usize].z_control = None;
        bodies[TOP_WALL as usize].velocity = Vec3::new(self.profile.top_velocity(), 0.0, 0.0);
        // The prepared bed is at full shear from its first step.
        let forcing = shear_forcing(self.profile, self.z_bottom, 0.0, 0.0);
        for b in &mut bodies {
            b.acceleration_z = 0.0;
        }
        let domain = Domain {
            lo: s.domain.lo,
            hi: Vec3::new(
                s.domain.lo.x + tiles_x as f64 * l.x,
                s.domain.lo.y + tiles_y as f64 * l.y,
                s.domain.hi.z,
            ),
            periodic: s.domain.periodic,
        };
        let system = System::new(
            particles,
            bodies,
            domain,
            s.contact.clone(),
            s.gravity,
            s.dt,
            s.neighbor_settings.clone(),
        )?;
        Ok(BenchBed {
            system,
            forcing,
            profile: self.profile,
            z_bottom: self.z_bottom,
        })
    }

    /// Saves the prepared bed (state, flow depth and bottom plane) as a checkpoint.
    pub fn write_cache(&self, path: &Path) -> Result<(), EngineError> {
        let payload = [
            self.profile.depth().to_le_bytes(),
            self.z_bottom.to_le_bytes(),
            TILE_RECIPE.to_le_bytes(),
        ]
        .concat();
        write_checkpoint(path, &self.system, &payload)
    }

    /// Reads a bed saved by [`BenchBed::write_cache`], at full shear.
    pub fn read_cache(path: &Path) -> Result<BenchBed, EngineError> {
        let (system, payload) = read_checkpoint(path)?;
        let value = |k: usize| {
            payload
                .get(8 * k..8 * k + 8)
                .and_then(|b| b.try_into().ok())
                .map(f64::from_le_bytes)
        };
        let (Some(depth), Some(z_bottom), Some(recipe)) = (value(0), value(1), value(2)) else {
            return Err(EngineError::Checkpoint {
                path: path.display().to_string(),
                reason: "not a benchmark bed".into(),
            });
        };
        if recipe != TILE_RECIPE {
            return Err(EngineError::Checkpoint {
                path: path.display().to_string(),
                reason: format!("a tile of preparation {recipe}, not {TILE_RECIPE}"),
            });
        }
        let profile = profile(depth);
        Ok(BenchBed {
            forcing: shear_forcing(profile, z_bottom, 0.0, 0.0),
            system,
            profile,
            z_bottom,
        })
    }

    /// The same state and problem as a LIGGGHTS 3.8 data file and input script running
    /// `steps` steps; types 1 = bed, 2 = bottom wall, 3 = top wall.
    pub fn liggghts_input(&self, steps: u64, data_file: &str) -> Result<(String, String), String> {
        crate::liggghts::input(&crate::liggghts::Problem {
            system: &self.system,
            forcing: &self.forcing,
            steps,
            data_file,
            outputs: None,
        })
    }
}
