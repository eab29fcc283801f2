//! From a scenario to the engine's state: the bed, its walls and lid, the intruder, the
//! contact model, the time-step check and the run's schedule.

use crate::phase::{gravity, DRAG_FRACTION};
use crate::state::RunState;
use crate::RunError;
use segforce_analysis::Recorder;
use segforce_engine::{
    ContactModel, Domain, Guards, Material, NeighborSettings, RigidBody, System, TimeStepReport,
    Vec3, ZControl,
};
use segforce_flows::bed::{BedBuilder, LID_SPEED_LIMIT, SETTLING_DRAG_TIME, TOP_WALL};
use segforce_flows::physics;
use segforce_samplers::BinGrid;
use segforce_scenario::{defaults, NormalModel, Scenario, TangentialScheme};

/// The pour, at its terminal speed, must take at most this fraction of the drag phase: the
/// rest is for the packing to compact. (The quick default bed inserted at φ = 0.35, 17.4 d
/// deeper than h, reached the same depth with settling times from 0.2 s to 0.4 s, and not
/// with 0.15 s; this asks for 0.26 s there. At φ = 0.30 it starts 19.5 d deeper: 0.30 s.)
const POUR_FRACTION: f64 = 0.8;

/// Whole steps in `seconds` of time step `dt`.
pub(crate) fn steps(seconds: f64, dt: f64) -> u64 {
    (seconds / dt).round() as u64
}

/// The builder of `scenario`'s bed and walls, lengths in metres.
pub fn bed_builder(scenario: &Scenario) -> BedBuilder {
    let d = scenario.bed.diameter;
    let [length, width, depth] = scenario.domain.map(|v| v * d);
    BedBuilder {
        length,
        width,
        depth,
        diameter: d,
        polydispersity: scenario.bed.polydispersity,
        density: scenario.bed.density,
        top_wall: scenario.flow.has_top_wall(),
        seed: scenario.seed,
    }
}

/// Builds the bed, the walls and the intruder of `scenario`.
pub fn build(scenario: &Scenario) -> Result<(System, RunState, TimeStepReport), RunError> {
    check_time_step(scenario)?;
    let d = scenario.bed.diameter;
    let [lx, ly, h] = scenario.domain.map(|v| v * d);
    let mut built = bed_builder(scenario).build()?;
    check_settling(scenario, built.z_top - built.z_bottom - h)?;
    let r = scenario.intruder.size_ratio;
    let intruder_ids = scenario
        .intruder
        .placements(scenario.domain[0], scenario.domain[1])
        .into_iter()
        .map(|place| {
            let z = built.z_bottom + place.tether_height * (built.z_top - built.z_bottom);
            built.insert_intruder(
                Vec3::new(place.x * d, place.y * d, z),
                r * d,
                scenario.intruder.density_ratio * scenario.bed.density,
                0,
                Vec3::new(lx, ly, 0.0),
            )
        })
        .collect::<Vec<u32>>();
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
    let settings = NeighborSettings {
        skin: scenario.engine.skin * d,
        reference_flow: None,
    };
    let mut system = System::new(
        built.particles,
        bodies,
        domain,
        contact_model(scenario),
        gravity(scenario, false),
        scenario.time.time_step,
        settings,
    )?;
    system.guards = guards(scenario);
    let report = system.check_time_step(characteristic_speed(scenario))?;

    let dt = scenario.time.time_step;
    let shear_start_step = steps(scenario.time.settling, dt);
    let averaging_start_step = shear_start_step + steps(scenario.time.transient, dt);
    let bins = BinGrid::spanning(
        built.z_bottom,
        built.z_bottom + defaults::sampling::PROFILE_SPAN * h,
        scenario.sampling.bin_width * d,
    )?;
    let state = RunState {
        scenario_fingerprint: crate::state::fingerprint(scenario),
        anchors: vec![f64::NAN; intruder_ids.len()],
        window_forces: vec![Vec::new(); intruder_ids.len()],
        intruder_ids,
        z_bottom: built.z_bottom,
        z_top_built: built.z_top,
        depth: f64::NAN,
        shear_start_step,
        averaging_start_step,
        end_step: averaging_start_step + steps(scenario.time.averaging, dt),
        max_end_step: averaging_start_step + steps(scenario.time.max_averaging, dt),
        target: None,
        intruder_every: steps(scenario.sampling.intruder_interval, dt).max(1),
        profile_every: steps(scenario.sampling.profile_interval, dt).max(1),
        snapshot_every: steps(scenario.sampling.snapshot_interval, dt),
        snapshot_times: Vec::new(),
        bins,
        wall_force_sums: [0.0; 2],
        wall_force_count: 0,
        steady_state: None,
        recorder: Recorder::default(),
    };
    Ok((system, state, report))
}

/// The contact model of `scenario`'s bed material (one material: bed, walls and intruders).
fn contact_model(scenario: &Scenario) -> ContactModel {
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
    let mut model = ContactModel::new(vec![material], scheme);
    model.normal = match scenario.engine.normal_model {
        NormalModel::Hertz => segforce_engine::NormalModel::Hertz,
        NormalModel::Hooke {
            characteristic_velocity,
        } => segforce_engine::NormalModel::Hooke {
            characteristic_velocity,
        },
    };
    model
}

/// The engine's guards with `scenario`'s fractions.
fn guards(scenario: &Scenario) -> Guards {
    Guards {
        max_overlap_fraction: scenario.engine.max_overlap_fraction,
        max_rayleigh_fraction: scenario.engine.max_rayleigh_fraction,
        ..Guards::default()
    }
}

/// The speed impacts happen at [m/s]: the shear velocity scale, the speed of a fall of one
/// diameter, the pour's or the lid's, whichever is fastest.
fn characteristic_speed(scenario: &Scenario) -> f64 {
    let d = scenario.bed.diameter;
    let gmag = Vec3::from(scenario.flow.gravity()).length();
    physics(&scenario.flow)
        .shear_speed(d)
        .max((2.0 * gmag * d).sqrt())
        .max(pour_speed(scenario))
        .max(LID_SPEED_LIMIT)
}

/// Refuses `scenario`'s time step, before anything is built, where it exceeds the guards'
/// limits for a sphere the scenario can hold: a bed sphere of the least diameter (1 − p) d,
/// or an intruder of R d, whichever limits it more. [`build`] checks the particles it made
/// again; this lets a campaign refuse such a case when it is planned.
pub fn check_time_step(scenario: &Scenario) -> Result<TimeStepReport, RunError> {
    let b = scenario.bed;
    let contact = contact_model(scenario);
    let guards = guards(scenario);
    let speed = characteristic_speed(scenario);
    let report = |diameter: f64, density: f64| {
        let mass = density * std::f64::consts::PI / 6.0 * diameter.powi(3);
        TimeStepReport::for_spheres(
            &contact,
            0,
            0.5 * diameter,
            mass,
            scenario.time.time_step,
            speed,
        )
    };
    let bed = report(b.diameter * (1.0 - b.polydispersity), b.density);
    let intruder = (scenario.intruder.count() > 0).then(|| {
        report(
            scenario.intruder.size_ratio * b.diameter,
            scenario.intruder.density_ratio * b.density,
        )
    });
    let binding = match intruder {
        Some(intruder) if intruder.limit(&guards) < bed.limit(&guards) => intruder,
        _ => bed,
    };
    let report = binding.checked(&guards)?;
    // After the spheres' own limits: a tiny intruder is refused for its size, not its tether.
    check_loads(scenario)?;
    Ok(report)
}

/// Time steps a tether's period 2π sqrt(m_i / k) must hold at least (velocity Verlet is
/// unstable beyond dt = T/π; twenty keeps the spring's force smooth at the step).
pub const TETHER_STEPS: f64 = 20.0;

/// The most a tether may stretch under the intruder's own weight, as a fraction of the bed's
/// depth (beyond it the intruder would not sit near its tether height).
pub const TETHER_STRETCH: f64 = 0.25;

/// The most the stabilizing force A (u(z) − u_p) may change a sphere's speed difference
/// in one step, A dt / m (an explicit relaxation overshoots past 1; the paper's fig. 8 at R = 0.2
/// needs 0.27).
pub const STABILIZING_CHANGE: f64 = 0.5;

/// Refuses, before anything is built, what the scenario adds to the contacts that the step
/// could not hold (each in one line naming its key): a tether whose period is under
/// [`TETHER_STEPS`] steps; a lid so light that its contacts with the bed last less than the
/// step allows, or so damped against its mass that its drive is faster than the step; and a
/// load (P₀ and the bed's weight) that would press Hertz spheres into each other past half
/// the overlap guard.
pub fn check_loads(scenario: &Scenario) -> Result<(), RunError> {
    let (b, dt) = (scenario.bed, scenario.time.time_step);
    let guards = guards(scenario);
    let refuse = |key: &str, value: String, reason: String| {
        Err(RunError::Invalid(format!("{key} = {value}: {reason}")))
    };
    let volume = |diameter: f64| std::f64::consts::PI / 6.0 * diameter.powi(3);
    let intruder = &scenario.intruder;
    let k = intruder.spring_stiffness;
    if intruder.count() > 0 && k > 0.0 {
        let mass = intruder.density_ratio * b.density * volume(intruder.size_ratio * b.diameter);
        let period = 2.0 * std::f64::consts::PI * (mass / k).sqrt();
        if period.is_nan() || period < TETHER_STEPS * dt {
            return refuse(
                "intruder.spring_stiffness",
                format!("{k:e} N/m"),
                format!(
                    "the tether's period 2π sqrt(m_i/k) = {period:.3e} s holds fewer than \
                     {TETHER_STEPS} time steps of {dt:e} s: the spring would oscillate faster \
                     than the step resolves (at most {:.3e} N/m at this step)",
                    mass * (2.0 * std::f64::consts::PI / (TETHER_STEPS * dt)).powi(2)
                ),
            );
        }
    }
    let contact = contact_model(scenario);
    let pair = contact.pair(0, 0);
    // Hertz under a pressure p: F ≈ p d² on a pair of R* = d/4, so δ/d = (1.5 p / Y*)^(2/3).
    let weight =
        b.density * 0.6 * gravity(scenario, false).z.abs() * scenario.domain[2] * b.diameter;
    let p0 = scenario.flow.overburden_pressure().unwrap_or(0.0);
    let load = p0 + weight;
    let overlap = 2.0 * (1.5 * load / pair.y_star).powf(2.0 / 3.0);
    let allowed = 0.5 * guards.max_overlap_fraction;
    if overlap.is_nan() || overlap > allowed {
        let (key, value) = if p0 >= weight {
            ("flow.overburden_pressure", format!("{p0:e} Pa"))
        } else {
            ("bed.density", format!("{:e} kg/m³", b.density))
        };
        return refuse(
            key,
            value,
            format!(
                "the load at the bottom ({load:.3e} Pa, P₀ and the bed's weight) would press the \
                 spheres {overlap:.3} of a radius into each other against Y* = {:.3e} Pa (the run \
                 stops at {}): at most {:.3e} Pa",
                pair.y_star,
                guards.max_overlap_fraction,
                pair.y_star / 1.5 * (0.5 * allowed).powf(1.5)
            ),
        );
    }
    if let (Some(p0), Some(lid)) = (scenario.flow.overburden_pressure(), scenario.lid) {
        // Each bed sphere under the lid meets about one d² of it.
        let (sphere, lid_share) = (
            b.density * volume(b.diameter),
            lid.mass * b.diameter.powi(2),
        );
        let m_star = 1.0 / (1.0 / sphere + 1.0 / lid_share);
        let t_c = contact.normal.collision_time(
            pair,
            0.25 * b.diameter,
            m_star,
            characteristic_speed(scenario),
        );
        let damping = (p0 / LID_SPEED_LIMIT).max(lid.damping);
        // Only where the lid, not the bed's own pairs, binds the step (those are checked
        // with the time step itself).
        let t_c_bed = contact.normal.collision_time(
            pair,
            0.25 * b.diameter,
            0.5 * sphere,
            characteristic_speed(scenario),
        );
        if t_c.is_nan() || (t_c < t_c_bed && dt > guards.max_collision_fraction * t_c) {
            return refuse(
                "lid.mass",
                format!("{:e} kg/m²", lid.mass),
                format!(
                    "so light a lid touches the bed for {t_c:.3e} s a contact, and the step \
                     {dt:e} s may be at most {} of that",
                    guards.max_collision_fraction
                ),
            );
        }
        let response = lid.mass / damping;
        if response > scenario.time.transient {
            return refuse(
                "lid.mass",
                format!("{:e} kg/m²", lid.mass),
                format!(
                    "so heavy a lid answers the bed's dilation in m/c = {response:.3e} s (c = \
                     {damping:.3e} Pa s/m), longer than time.transient ({} s): the bed would \
                     not reach P₀ before the averaging starts",
                    scenario.time.transient
                ),
            );
        }
        if damping * dt > lid.mass {
            return refuse(
                "lid.mass",
                format!("{:e} kg/m²", lid.mass),
                format!(
                    "its damping ({damping:.3e} Pa s/m) would change its speed by more than \
                     itself in one step of {dt:e} s: at least {:.3e} kg/m²",
                    damping * dt
                ),
            );
        }
    }
    if intruder.count() > 0 && k > 0.0 {
        let mass = intruder.density_ratio * b.density * volume(intruder.size_ratio * b.diameter);
        let weight = mass * gravity(scenario, true).length();
        let (stretch, depth) = (weight / k, scenario.domain[2] * b.diameter);
        // A heavy intruder is named for its density, a light one's tether for its spring.
        let (key, value) = if intruder.density_ratio > 1.0 {
            ("intruder.density_ratio", intruder.density_ratio.to_string())
        } else {
            ("intruder.spring_stiffness", format!("{k:e} N/m"))
        };
        if stretch > TETHER_STRETCH * depth {
            return refuse(
                key,
                value,
                format!(
                    "the intruder's weight ({weight:.3e} N) would stretch its tether of \
                     {k:e} N/m by {stretch:.3e} m, more than {TETHER_STRETCH} of the bed's \
                     depth ({depth:.3e} m)"
                ),
            );
        }
        let period = 2.0 * std::f64::consts::PI * (mass / k).sqrt();
        // The tether acts from the shear's start: the transient and the window together.
        let sheared = scenario.time.transient + scenario.time.averaging;
        if period > sheared {
            return refuse(
                key,
                value,
                format!(
                    "the tether's period 2π sqrt(m_i/k) = {period:.3e} s (k = {k:e} N/m) is \
                     longer than the transient and the averaging window together ({sheared} \
                     s): the intruder would not settle on its mean force (a spring of at least \
                     {:.3e} N/m)",
                    mass * (2.0 * std::f64::consts::PI / sheared).powi(2)
                ),
            );
        }
    }
    if scenario.time.shear_ramp > scenario.time.transient {
        return refuse(
            "time.shear_ramp",
            format!("{} s", scenario.time.shear_ramp),
            format!(
                "longer than time.transient ({} s), within which the shear ramps up: the \
                 averaging would start before the shear reached its full rate",
                scenario.time.transient
            ),
        );
    }
    if let Some((_, coefficient)) =
        physics(&scenario.flow).imposed_profile(scenario.domain[2] * b.diameter, b.diameter)
    {
        // F = A (u(z) − u_p) relaxes a sphere's speed at the rate A/m: an explicit step of
        // more than a small part of 1/that rate overshoots.
        let lightest = (b.density * volume(b.diameter * (1.0 - b.polydispersity))).min(
            if intruder.count() > 0 {
                intruder.density_ratio * b.density * volume(intruder.size_ratio * b.diameter)
            } else {
                f64::INFINITY
            },
        );
        let change = coefficient * dt / lightest;
        if change.is_nan() || change > STABILIZING_CHANGE {
            return refuse(
                "flow.stabilizing_coefficient",
                format!("{coefficient:e} N s/m"),
                format!(
                    "the stabilizing force would change the lightest sphere's speed ({lightest:.3e} \
                     kg) by {change:.3e} of its difference from u(z) in one step of {dt:e} s: at \
                     most {STABILIZING_CHANGE} (at most {:.3e} N s/m)",
                    STABILIZING_CHANGE * lightest / dt
                ),
            );
        }
    }
    Ok(())
}

/// Terminal speed g τ of the pour under the settling drag [m/s].
pub(crate) fn pour_speed(scenario: &Scenario) -> f64 {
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
