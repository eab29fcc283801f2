//! One run of a scenario (`segforce run`): build the bed, settle it, start the shear, let the
//! transient pass, sample over the averaging window, checkpoint along the way, and analyze.
//!
//! Phases, by step: `[0, shear_start)` settling (the lid compresses, a settling drag slows
//! the fall for its first 70 %, gravity along −z only); `[shear_start, averaging_start)`
//! shear ramps up and the transient passes (sampled, but outside the default window);
//! `[averaging_start, end)` the averaging window. All the runner's own state is
//! [`RunState`], a plain value stored in each checkpoint beside the engine's, so a resumed
//! run continues bitwise.

use crate::bed::{
    BedBuilder, BOTTOM_WALL, LID_SPEED_LIMIT, POUR_GRAVITY, SETTLING_DRAG_TIME, TOP_WALL,
};
use crate::forcing::{FlowForcing, LidDrive, StabilizingForce, Tether};
use crate::profile::VelocityProfile;
use segforce_analysis::{analyze, AnalysisOptions, Recorder, RunDir, RunInfo, Summary};
use segforce_engine::{
    read_checkpoint, write_checkpoint, ContactModel, Domain, EngineError, Material,
    NeighborSettings, ReferenceFlow, RigidBody, System, TimeStepReport, Vec3, ZControl,
};
use segforce_model::rheology::MuIRheology;
use segforce_samplers::{
    depth_profile, sample_global, sample_intruder, write_vtu, BinGrid, ContactForce,
    Tether as SampledTether, VtuEncoding, Walls,
};
use segforce_scenario::{Flow, ProfileShape, Scenario, TangentialScheme};
use serde::{Deserialize, Serialize};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use thiserror::Error;

/// File names in the run directory besides the analysis' own.
pub const SCENARIO_FILE: &str = "scenario.resolved.toml";
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
pub const LOG_FILE: &str = "log.txt";

/// Fraction of the settling time with the settling drag on.
const DRAG_FRACTION: f64 = 0.7;
/// The pour, at its terminal speed, must take at most this fraction of the drag phase: the
/// rest is for the packing to compact. (The quick default bed inserted at φ = 0.35, 17.4 d
/// deeper than h, reached the same depth with settling times from 0.2 s to 0.4 s, and not
/// with 0.15 s; this asks for 0.26 s there. At φ = 0.30 it starts 19.5 d deeper: 0.30 s.)
const POUR_FRACTION: f64 = 0.8;
/// The depth profile's bins reach this many h above the bottom wall: a sheared bed dilates
/// by a few per cent.
const PROFILE_SPAN: f64 = 1.2;

#[derive(Debug, Error)]
pub enum RunError {
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error(transparent)]
    Analysis(#[from] segforce_analysis::AnalysisError),
    #[error(transparent)]
    Sampler(#[from] segforce_samplers::SamplerError),
    #[error(transparent)]
    Scenario(#[from] segforce_scenario::ScenarioError),
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{0}")]
    Invalid(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// The runner's state beside the engine's: everything needed to continue a run.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RunState {
    pub intruder_id: u32,
    /// Height of the bottom wall plane [m].
    pub z_bottom: f64,
    /// Height of the top wall plane (or the top of the fill) when the bed was built [m].
    pub z_top_built: f64,
    /// Depth h measured when the shear started [m]; NaN before.
    pub depth: f64,
    /// Tether anchor z₀ [m]; NaN before shear starts (the intruder settles with the bed).
    pub anchor: f64,
    pub shear_start_step: u64,
    pub averaging_start_step: u64,
    pub end_step: u64,
    /// Steps between samples.
    pub intruder_every: u64,
    pub profile_every: u64,
    pub snapshot_every: u64,
    pub snapshots_written: u64,
    pub bins: BinGrid,
    /// Sums of the walls' normal forces (bottom, top) [N] and their count since the last
    /// global sample: wall pressures are reported as means over the sampling interval.
    pub wall_force_sums: [f64; 2],
    pub wall_force_count: u64,
    /// The steady-state check made when averaging started.
    pub steady_state: Option<SteadyState>,
    pub recorder: Recorder,
}

/// Drifts over the second half of the transient, each against its limit.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SteadyState {
    /// Change of the lid height [m] (zero without a lid).
    pub lid_drift: f64,
    /// Change of the intruder height [m].
    pub intruder_drift: f64,
    /// Relative change of the kinetic energy [-].
    pub kinetic_energy_drift: f64,
    /// Limits used: 0.2 d for heights, 10 % for the kinetic energy.
    pub steady: bool,
}

/// What the caller sees while a run goes on.
pub struct Progress<'a> {
    pub step: u64,
    pub end_step: u64,
    pub time: f64,
    pub phase: &'a str,
}

/// How a call to [`run`] ended.
pub enum Outcome {
    Finished(Box<Summary>),
    /// Stopped on request (interrupt or `stop_at_step`), checkpoint written.
    Stopped {
        step: u64,
    },
}

/// Options of one call.
pub struct RunControl<'a> {
    /// Set from a signal handler: checkpoint and stop at the next step.
    pub interrupt: &'a AtomicBool,
    /// Stop (with a checkpoint) once this step is reached.
    pub stop_at_step: Option<u64>,
    /// Called every few hundred steps.
    pub progress: &'a mut dyn FnMut(Progress),
}

fn steps(seconds: f64, dt: f64) -> u64 {
    (seconds / dt).round() as u64
}

/// The profile imposed by a controlled-velocity flow of depth `depth` [m].
fn imposed_profile(scenario: &Scenario, depth: f64) -> Option<(VelocityProfile, f64)> {
    let Flow::ControlledVelocity {
        shear_rate,
        normalized_curvature,
        profile,
        stabilizing_coefficient,
        ..
    } = scenario.flow
    else {
        return None;
    };
    let d = scenario.bed.diameter;
    let shape = match profile {
        ProfileShape::Quadratic => VelocityProfile::Quadratic {
            shear_rate,
            curvature: normalized_curvature * shear_rate / depth,
            depth,
        },
        ProfileShape::Linear => VelocityProfile::Linear { shear_rate, depth },
        ProfileShape::PowerLaw { exponent } => VelocityProfile::PowerLaw {
            shear_rate,
            depth,
            exponent,
        },
        ProfileShape::Exponential { length } => VelocityProfile::Exponential {
            shear_rate,
            depth,
            length: length * d,
        },
    };
    Some((shape, stabilizing_coefficient))
}

/// The forcing of the run at its current phase: a function of scenario and state only.
pub fn forcing(scenario: &Scenario, state: &RunState, system: &System) -> FlowForcing {
    let shear_start = state.shear_start_step as f64 * scenario.time.time_step;
    let (sheared, drag) = phase(state, system.step);
    let tethers = if state.anchor.is_nan() || scenario.intruder.spring_stiffness == 0.0 {
        Vec::new()
    } else {
        vec![Tether::new(
            state.intruder_id,
            scenario.intruder.spring_stiffness,
            state.anchor,
        )]
    };
    let stabilizing = if sheared {
        imposed_profile(scenario, state.depth).map(|(profile, coefficient)| StabilizingForce {
            profile,
            coefficient,
            z_bottom: state.z_bottom,
        })
    } else {
        None
    };
    let lid = match scenario.flow {
        Flow::ControlledVelocity { .. } => stabilizing.as_ref().map(|s| s.profile.top_velocity()),
        Flow::WallDriven { shear_rate, .. } => Some(shear_rate * state.depth),
        Flow::Chute { .. } => None,
    }
    .filter(|_| sheared)
    .map(|speed| LidDrive {
        body: TOP_WALL,
        speed,
    });
    FlowForcing {
        stabilizing,
        lid,
        tethers,
        shear_start,
        ramp_time: scenario.time.shear_ramp,
        settling_drag: drag.then_some(SETTLING_DRAG_TIME),
        fraction: 0.0,
    }
}

/// What the forcing depends on at `step`: whether the shear has started, whether the
/// settling drag is still on. The forcing changes only when this does.
fn phase(state: &RunState, step: u64) -> (bool, bool) {
    let drag_until = (DRAG_FRACTION * state.shear_start_step as f64) as u64;
    (step >= state.shear_start_step, step < drag_until)
}

/// Gravity for the phase: the full tilted vector once sheared; while settling along −z only,
/// the flow's g_z or [`POUR_GRAVITY`], whichever is stronger.
fn gravity(scenario: &Scenario, sheared: bool) -> Vec3 {
    let [gx, gy, gz] = scenario.flow.gravity();
    if sheared {
        Vec3::new(gx, gy, gz)
    } else {
        Vec3::new(0.0, 0.0, gz.min(-POUR_GRAVITY))
    }
}

/// Builds the bed, the walls and the intruder of `scenario`.
pub fn build(scenario: &Scenario) -> Result<(System, RunState, TimeStepReport), RunError> {
    let d = scenario.bed.diameter;
    let [lx, ly, h] = scenario.domain.map(|v| v * d);
    let builder = BedBuilder {
        length: lx,
        width: ly,
        depth: h,
        diameter: d,
        polydispersity: scenario.bed.polydispersity,
        density: scenario.bed.density,
        top_wall: scenario.flow.has_top_wall(),
        seed: scenario.seed,
    };
    let mut built = builder.build();
    check_settling(scenario, built.z_top - built.z_bottom - h)?;
    let r = scenario.intruder.size_ratio;
    let z_intruder =
        built.z_bottom + scenario.intruder.tether_height * (built.z_top - built.z_bottom);
    let intruder_id = built.insert_intruder(
        Vec3::new(0.5 * lx, 0.5 * ly, z_intruder),
        r * d,
        scenario.intruder.density_ratio * scenario.bed.density,
        0,
        Vec3::new(lx, ly, 0.0),
    );
    let mut bodies = built.bodies;
    if let (Some(p0), Some(lid)) = (scenario.flow.overburden_pressure(), scenario.lid) {
        let area = lx * ly;
        // While settling, damped so that it never falls faster than LID_SPEED_LIMIT under
        // P₀; the scenario's damping takes over when shear starts.
        bodies[TOP_WALL as usize] = RigidBody {
            z_control: Some(ZControl {
                mass: lid.mass * area,
                damping: p0 * area / LID_SPEED_LIMIT,
                applied_force: -p0 * area,
            }),
            ..Default::default()
        };
    }
    let domain = Domain {
        lo: Vec3::ZERO,
        hi: Vec3::new(lx, ly, built.z_top + (10.0 + r) * d),
        periodic: [true, true, false],
    };
    let b = scenario.bed;
    let material = Material {
        youngs_modulus: b.youngs_modulus,
        poisson_ratio: b.poisson_ratio,
        restitution: b.restitution,
        friction: b.friction,
    };
    let scheme = match scenario.engine.tangential_scheme {
        TangentialScheme::Plain => segforce_engine::TangentialScheme::Plain,
        TangentialScheme::Synchronized => segforce_engine::TangentialScheme::Synchronized,
    };
    let settings = NeighborSettings {
        skin: scenario.engine.skin * d,
        reference_flow: None,
    };
    let mut system = System::new(
        built.particles,
        bodies,
        domain,
        ContactModel::new(vec![material], scheme),
        gravity(scenario, false),
        scenario.time.time_step,
        settings,
    )?;
    system.guards.max_overlap_fraction = scenario.engine.max_overlap_fraction;
    system.guards.max_rayleigh_fraction = scenario.engine.max_rayleigh_fraction;
    // Impacts happen at the shear velocity scale, or at the speed of a fall of one diameter.
    let gmag = Vec3::from(scenario.flow.gravity()).length();
    let shear_speed = match scenario.flow {
        Flow::ControlledVelocity {
            shear_rate,
            normalized_curvature,
            ..
        } => shear_rate * (1.0 + 0.5 * normalized_curvature.abs()),
        Flow::WallDriven { shear_rate, .. } => shear_rate,
        Flow::Chute { .. } => (gmag / d).sqrt(),
    } * d;
    let report = system.check_time_step(
        shear_speed
            .max((2.0 * gmag * d).sqrt())
            .max(pour_speed(scenario))
            .max(LID_SPEED_LIMIT),
    )?;

    let dt = scenario.time.time_step;
    let shear_start_step = steps(scenario.time.settling, dt);
    let averaging_start_step = shear_start_step + steps(scenario.time.transient, dt);
    let bins = BinGrid::spanning(
        built.z_bottom,
        built.z_bottom + PROFILE_SPAN * h,
        scenario.sampling.bin_width * d,
    )?;
    let state = RunState {
        intruder_id,
        z_bottom: built.z_bottom,
        z_top_built: built.z_top,
        depth: f64::NAN,
        anchor: f64::NAN,
        shear_start_step,
        averaging_start_step,
        end_step: averaging_start_step + steps(scenario.time.averaging, dt),
        intruder_every: steps(scenario.sampling.intruder_interval, dt).max(1),
        profile_every: steps(scenario.sampling.profile_interval, dt).max(1),
        snapshot_every: steps(scenario.sampling.snapshot_interval, dt),
        snapshots_written: 0,
        bins,
        wall_force_sums: [0.0; 2],
        wall_force_count: 0,
        steady_state: None,
        recorder: Recorder::default(),
    };
    Ok((system, state, report))
}

/// Terminal speed g τ of the pour under the settling drag [m/s].
fn pour_speed(scenario: &Scenario) -> f64 {
    -gravity(scenario, false).z * SETTLING_DRAG_TIME
}

/// Refuses a settling time too short for the loose random packing, `fall` deeper than the
/// bed it settles to [m], to fall into place at the pour's terminal speed g τ (or the lid's
/// speed limit, where that is slower) within [`POUR_FRACTION`] of the drag phase.
fn check_settling(scenario: &Scenario, fall: f64) -> Result<(), RunError> {
    let speed = if scenario.flow.has_top_wall() {
        pour_speed(scenario).min(LID_SPEED_LIMIT)
    } else {
        pour_speed(scenario)
    };
    let needed = fall.max(0.0) / speed / (POUR_FRACTION * DRAG_FRACTION);
    if scenario.time.settling < needed {
        return Err(RunError::Invalid(format!(
            "time.settling = {} s is too short: the randomly inserted bed starts {:.1} d deeper \
             than h and falls at {speed:.2} m/s at most, which needs at least {needed:.2} s",
            scenario.time.settling,
            fall / scenario.bed.diameter
        )));
    }
    Ok(())
}

/// Kinetic energy of the free particles per particle, in units of the energy m g d of a
/// mean particle falling one diameter under the pour's gravity [-].
fn settled_kinetic_energy(scenario: &Scenario, system: &System) -> f64 {
    let b = scenario.bed;
    let p = &system.particles;
    let free = (0..p.len()).filter(|&i| p.is_free(i)).count().max(1);
    let mass = b.density * std::f64::consts::PI / 6.0 * b.diameter.powi(3);
    system.kinetic_energy() / free as f64 / (mass * -gravity(scenario, false).z * b.diameter)
}

/// Height of the top of a free-surface bed: the mean height of the highest 5 % of the
/// free particles' tops [m].
fn surface_height(system: &System) -> f64 {
    let p = &system.particles;
    let mut tops: Vec<f64> = (0..p.len())
        .filter(|&i| p.is_free(i))
        .map(|i| p.position[i].z + p.radius[i])
        .collect();
    tops.sort_by(|a, b| b.total_cmp(a));
    let n = (tops.len() / 20).max(1);
    tops[..n].iter().sum::<f64>() / n as f64
}

/// Starts the shear: measures h, anchors the tether, sets the imposed profile as the
/// reference flow of the neighbour list, and tilts gravity.
fn start_shear(scenario: &Scenario, state: &mut RunState, system: &mut System) {
    state.depth = if scenario.flow.has_top_wall() {
        state.z_top_built + system.bodies[TOP_WALL as usize].displacement.z - state.z_bottom
    } else {
        surface_height(system) - state.z_bottom
    };
    state.anchor = state.z_bottom + scenario.intruder.tether_height * state.depth;
    system.gravity = gravity(scenario, true);
    let l = system.domain.hi - system.domain.lo;
    if let (Some(zc), Some(lid)) = (
        system
            .bodies
            .get_mut(TOP_WALL as usize)
            .and_then(|b| b.z_control.as_mut()),
        scenario.lid,
    ) {
        // The strong settling damping would hold P₀ + c ż while the bed dilates under shear.
        zc.damping = lid.damping * l.x * l.y;
    }
    if let Some((profile, _)) = imposed_profile(scenario, state.depth) {
        system.set_reference_flow(Some(profile.reference_flow(state.z_bottom)));
    }
    if let Flow::Chute { gravity, angle } = scenario.flow {
        launch_chute(system, state, scenario.bed.diameter, gravity, angle);
    }
}

/// Sets a chute bed moving with the steady Bagnold profile of the reference μ(I) rheology
/// at its angle, `u(z) = (2/3)(I_θ/d) sqrt(φ g cos θ) [h^{3/2} − (h − z)^{3/2}]` with
/// μ(I_θ) = tan θ: a bed settled at rest is denser than a flowing one and, below its
/// starting angle, would not start to flow by itself. Beyond the rheology's range it is
/// left at rest.
fn launch_chute(system: &mut System, state: &RunState, d: f64, gravity: f64, angle: f64) {
    let theta = angle.to_radians();
    let Ok(inertial_number) = MuIRheology::default().inertial_number_at(theta.tan()) else {
        return;
    };
    // φ of a flowing bed; the profile only needs to be close, the flow then finds its own.
    let scale = 2.0 / 3.0 * inertial_number / d * (0.6 * gravity * theta.cos()).sqrt();
    let h = state.depth;
    let p = &mut system.particles;
    for i in 0..p.len() {
        if p.is_free(i) {
            let below_surface = (h - (p.position[i].z - state.z_bottom)).clamp(0.0, h);
            p.velocity[i].x = scale * (h.powf(1.5) - below_surface.powf(1.5));
        }
    }
}

/// The measured mean streamwise velocity as the neighbour list's reference flow (for flows
/// whose profile is not imposed): any reference keeps the list exact, a close one keeps
/// rebuilds rare.
fn follow_measured_flow(profile: &segforce_samplers::Profile, system: &mut System) {
    let (z, u): (Vec<f64>, Vec<f64>) = profile
        .z
        .iter()
        .zip(&profile.points)
        .filter(|(_, p)| p.mass_density > 0.0)
        .map(|(&z, p)| (z, p.velocity.x))
        .unzip();
    if z.len() >= 2 {
        system.set_reference_flow(Some(ReferenceFlow { z, u }));
    }
}

fn sampled_tether(scenario: &Scenario, state: &RunState) -> Option<SampledTether> {
    (!state.anchor.is_nan() && scenario.intruder.spring_stiffness > 0.0).then_some(SampledTether {
        stiffness: scenario.intruder.spring_stiffness,
        anchor: state.anchor,
    })
}

/// Samples due after the step just done.
fn sample(
    scenario: &Scenario,
    state: &mut RunState,
    system: &mut System,
    run: &RunDir,
) -> Result<(), RunError> {
    let step = system.step;
    if step < state.shear_start_step {
        return Ok(());
    }
    let since = step - state.shear_start_step;
    let walls = Walls {
        bottom: BOTTOM_WALL as usize,
        top: scenario.flow.has_top_wall().then_some(TOP_WALL as usize),
    };
    state.wall_force_sums[0] += system.bodies[BOTTOM_WALL as usize].force.z;
    if let Some(top) = system.bodies.get(TOP_WALL as usize) {
        state.wall_force_sums[1] += top.force.z;
    }
    state.wall_force_count += 1;
    if since.is_multiple_of(state.intruder_every) {
        let tether = sampled_tether(scenario, state);
        let s = sample_intruder(
            system,
            state.intruder_id,
            tether.as_ref(),
            ContactForce::Recorded,
        )?;
        state.recorder.intruder.push(s);
    }
    if since.is_multiple_of(state.profile_every) {
        let mut global = sample_global(system, &walls)?;
        // The instantaneous wall forces fluctuate by tens of per cent from step to step:
        // report their mean over the interval instead.
        let l = system.domain.hi - system.domain.lo;
        let (area, n) = (l.x * l.y, state.wall_force_count as f64);
        global.bottom_wall_pressure = -state.wall_force_sums[0] / n / area;
        if scenario.flow.has_top_wall() {
            global.top_wall_pressure = state.wall_force_sums[1] / n / area;
        }
        state.wall_force_sums = [0.0; 2];
        state.wall_force_count = 0;
        state.recorder.global.push(global);
        let profile = depth_profile(system, &state.bins)?;
        if imposed_profile(scenario, state.depth).is_none() {
            follow_measured_flow(&profile, system);
        }
        state.recorder.profiles.push(profile);
    }
    if state.snapshot_every > 0 && since.is_multiple_of(state.snapshot_every) {
        write_vtu(
            &run.snapshot_path(state.snapshots_written),
            system,
            Some(state.intruder_id),
            VtuEncoding::Base64,
        )?;
        state.snapshots_written += 1;
    }
    Ok(())
}

/// The steady-state check over the second half of the transient.
fn steady_state(scenario: &Scenario, state: &RunState) -> SteadyState {
    let dt = scenario.time.time_step;
    let from = (state.shear_start_step + (state.averaging_start_step - state.shear_start_step) / 2)
        as f64
        * dt;
    let change = |values: Vec<(f64, f64)>| -> f64 {
        // Least-squares slope times the span: the drift, insensitive to the fluctuations.
        let n = values.len() as f64;
        if n < 3.0 {
            return f64::NAN;
        }
        let (mt, mv) = values
            .iter()
            .fold((0.0, 0.0), |(a, b), (t, v)| (a + t / n, b + v / n));
        let (stv, stt) = values.iter().fold((0.0, 0.0), |(a, b), (t, v)| {
            (a + (t - mt) * (v - mv), b + (t - mt) * (t - mt))
        });
        let span = values.last().unwrap().0 - values[0].0;
        stv / stt * span
    };
    let global: Vec<_> = state
        .recorder
        .global
        .iter()
        .filter(|g| g.time >= from)
        .collect();
    let lid_drift = if scenario.flow.has_top_wall() {
        change(global.iter().map(|g| (g.time, g.top_wall_height)).collect())
    } else {
        0.0
    };
    let ke: Vec<(f64, f64)> = global.iter().map(|g| (g.time, g.kinetic_energy)).collect();
    let mean_ke = ke.iter().map(|v| v.1).sum::<f64>() / ke.len().max(1) as f64;
    let kinetic_energy_drift = change(ke) / mean_ke;
    let intruder_drift = change(
        state
            .recorder
            .intruder
            .iter()
            .filter(|s| s.time >= from)
            .map(|s| (s.time, s.z))
            .collect(),
    );
    let d = scenario.bed.diameter;
    let steady = lid_drift.abs() < 0.2 * d
        && intruder_drift.abs() < 0.2 * d
        && kinetic_energy_drift.abs() < 0.1;
    SteadyState {
        lid_drift,
        intruder_drift,
        kinetic_energy_drift,
        steady,
    }
}

/// Appends a line to the run's log.
pub fn log(run: &RunDir, line: &str) -> Result<(), RunError> {
    let path = run.root().join(LOG_FILE);
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(io(&path))?;
    writeln!(file, "{line}").map_err(io(&path))
}

fn checkpoint(run: &RunDir, system: &System, state: &RunState) -> Result<(), RunError> {
    let payload =
        bincode::serialize(state).map_err(|e| RunError::Invalid(format!("checkpoint: {e}")))?;
    write_checkpoint(&run.root().join(CHECKPOINT_FILE), system, &payload)?;
    state.recorder.write_raw(run)?;
    Ok(())
}

/// Creates the run directory for `scenario` (refusing one that already holds a run) and
/// returns it with the built system.
pub fn start(scenario: &Scenario, dir: &Path) -> Result<(RunDir, System, RunState), RunError> {
    if dir.join(CHECKPOINT_FILE).exists() {
        return Err(RunError::Invalid(format!(
            "{} already holds a run: resume it with --resume, or choose another directory",
            dir.display()
        )));
    }
    // Build first: a scenario that cannot run leaves no directory behind.
    let (system, state, report) = build(scenario)?;
    let run = RunDir::create(dir)?;
    let path = run.root().join(SCENARIO_FILE);
    segforce_samplers::write_atomically(&path, scenario.to_toml().as_bytes())?;
    log(
        &run,
        &format!(
            "segforce {} — {} flow, R = {}",
            env!("CARGO_PKG_VERSION"),
            scenario.flow.name(),
            scenario.intruder.size_ratio
        ),
    )?;
    log(
        &run,
        &format!(
            "{} particles ({} free); {report}",
            system.particles.len(),
            (0..system.particles.len())
                .filter(|&i| system.particles.is_free(i))
                .count()
        ),
    )?;
    log(
        &run,
        &format!("tangential scheme: {:?}", scenario.engine.tangential_scheme),
    )?;
    checkpoint(&run, &system, &state)?;
    Ok((run, system, state))
}

/// Reads a run directory written by [`start`] back: scenario, system and state.
pub fn resume(dir: &Path) -> Result<(Scenario, RunDir, System, RunState), RunError> {
    let run = RunDir::new(dir);
    let path = dir.join(SCENARIO_FILE);
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    let scenario = segforce_scenario::parse(&text)?;
    let (system, payload) = read_checkpoint(&dir.join(CHECKPOINT_FILE))?;
    let state: RunState = bincode::deserialize(&payload).map_err(|e| {
        RunError::Invalid(format!(
            "{}: not a run checkpoint ({e})",
            dir.join(CHECKPOINT_FILE).display()
        ))
    })?;
    Ok((scenario, run, system, state))
}

/// Runs from the current state to the end (or until stopped), then analyzes.
pub fn run(
    scenario: &Scenario,
    run: &RunDir,
    system: &mut System,
    state: &mut RunState,
    control: RunControl,
) -> Result<Outcome, RunError> {
    let mut last_checkpoint = Instant::now();
    let started_at = system.step;
    // Built again only when the phase changes, not every step.
    let mut flow = forcing(scenario, state, system);
    let mut flow_phase = phase(state, system.step);
    let _spinning = segforce_engine::SpinningWorkers::start();
    while system.step < state.end_step {
        if system.step == state.shear_start_step && state.depth.is_nan() {
            let settled = settled_kinetic_energy(scenario, system);
            start_shear(scenario, state, system);
            log(
                run,
                &format!(
                    "t = {:.4} s: shear starts, h = {:.2} d, z₀ = {:.2} d above the bottom wall; \
                     the settled bed's kinetic energy is {settled:.1e} m g d per particle",
                    system.time(),
                    state.depth / scenario.bed.diameter,
                    (state.anchor - state.z_bottom) / scenario.bed.diameter
                ),
            )?;
            let span = PROFILE_SPAN * scenario.domain[2];
            if state.depth > span * scenario.bed.diameter {
                log(
                    run,
                    &format!(
                        "WARNING: the bed is deeper than the profile's bins ({span:.1} d): \
                         it has not settled; lengthen time.settling"
                    ),
                )?;
            }
        }
        if system.step == state.averaging_start_step && state.steady_state.is_none() {
            let s = steady_state(scenario, state);
            log(run, &format!(
                "t = {:.4} s: averaging starts; over the transient's second half the lid moved {:.3} d, the intruder {:.3} d, the kinetic energy {:+.1} %: {}",
                system.time(), s.lid_drift / scenario.bed.diameter, s.intruder_drift / scenario.bed.diameter, 100.0 * s.kinetic_energy_drift,
                if s.steady { "steady" } else { "NOT STEADY: the averaging window starts before steady state" }
            ))?;
            state.steady_state = Some(s);
        }
        if phase(state, system.step) != flow_phase {
            flow = forcing(scenario, state, system);
            flow_phase = phase(state, system.step);
        }
        if let Err(e) = system.step(&mut flow) {
            log(run, &format!("stopped: {e}; the last checkpoint is kept"))?;
            state.recorder.write_raw(run)?;
            return Err(e.into());
        }
        sample(scenario, state, system, run)?;
        let interrupted = control.interrupt.load(Ordering::Relaxed);
        let stop = control.stop_at_step.is_some_and(|s| system.step >= s);
        if interrupted
            || stop
            || last_checkpoint.elapsed().as_secs_f64() >= scenario.sampling.checkpoint_interval
        {
            checkpoint(run, system, state)?;
            last_checkpoint = Instant::now();
            if interrupted || stop {
                log(
                    run,
                    &format!(
                        "t = {:.4} s: stopped at step {} on request, checkpoint written",
                        system.time(),
                        system.step
                    ),
                )?;
                return Ok(Outcome::Stopped { step: system.step });
            }
        }
        if system.step.is_multiple_of(200) || system.step == state.end_step {
            let phase = if system.step < state.shear_start_step {
                "settling"
            } else if system.step < state.averaging_start_step {
                "transient"
            } else {
                "averaging"
            };
            (control.progress)(Progress {
                step: system.step,
                end_step: state.end_step,
                time: system.time(),
                phase,
            });
        }
    }
    if system.step > started_at || !run.summary_path().exists() {
        checkpoint(run, system, state)?;
    }
    let steady = state.steady_state.clone();
    run.write_run_info(&RunInfo {
        bed_diameter: scenario.bed.diameter,
        bed_density: scenario.bed.density,
        size_ratio: scenario.intruder.size_ratio,
        density_ratio: scenario.intruder.density_ratio,
        intruder_id: state.intruder_id,
        intruder_mass: system.particles.mass[system.particles.index_of(state.intruder_id).expect("intruder")],
        tether: sampled_tether(scenario, state),
        gravity_z: -scenario.flow.gravity()[2],
        bins: state.bins,
        intruder_interval: state.intruder_every as f64 * scenario.time.time_step,
        profile_interval: state.profile_every as f64 * scenario.time.time_step,
        steady_start: state.averaging_start_step as f64 * scenario.time.time_step,
        coefficients: "jing2021".into(),
        steady_state_warning: steady.filter(|s| !s.steady).map(|s| {
            format!(
                "NOT STEADY: the averaging window starts before steady state (lid drift {:.3e} m, intruder drift {:.3e} m, kinetic energy drift {:+.1} % over the transient's second half)",
                s.lid_drift, s.intruder_drift, 100.0 * s.kinetic_energy_drift
            )
        }),
    })?;
    let summary = analyze(run, &AnalysisOptions::default())?;
    log(
        run,
        &format!(
            "done at t = {:.4} s; summary in {}",
            system.time(),
            run.summary_path().display()
        ),
    )?;
    Ok(Outcome::Finished(Box::new(summary)))
}

/// Where a run directory's checkpoint lives.
pub fn checkpoint_path(dir: &Path) -> PathBuf {
    dir.join(CHECKPOINT_FILE)
}
