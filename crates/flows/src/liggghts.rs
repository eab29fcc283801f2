//! The same problem for LIGGGHTS 3.8: a data file of a state (positions, velocities, spins,
//! radii, masses) and an input script with the same contact law, walls, lid, gravity,
//! stabilizing force and tethers, so that both codes can step one state side by side
//! (`segforce bench --export-liggghts`, validation/liggghts/).
//!
//! How segforce's pieces read in LIGGGHTS:
//! - free particles are type 1, the particles of rigid body b type 2 + b;
//! - a wall that only moves (or rests) is one `fix freeze` group, so that the granular pair
//!   style treats its particles as of infinite mass, as segforce does, and `fix move linear`
//!   carries it;
//! - a lid held by a force law (`ZControl`: M z̈ = F_z + F_applied − c ż) is integrated by
//!   `fix nve` (no spin), each particle of mass M/N, with `fix viscous` c/N, `fix aveforce`
//!   (every particle the mean z force plus F_applied/N) and `fix setforce` holding its x and
//!   y speed. Its particles are not frozen (LIGGGHTS allows one freeze group), so the pair
//!   style uses their mass M/N in the contact damping where segforce uses infinity;
//! - the stabilizing force A (u(z) − u_p) as `fix addforce` of an atom-style variable;
//! - each tether −k (z − z₀) as `fix spring tether k NULL NULL z₀ 0`.
//!
//! Contact histories are not carried over: LIGGGHTS starts every contact's tangential spring
//! from zero.

use crate::forcing::FlowForcing;
use crate::profile::VelocityProfile;
use segforce_engine::{NormalModel, System, TangentialScheme, Vec3};
use std::fmt::Write as _;

/// What the script writes beside the LIGGGHTS log, for comparing with segforce's run.
/// LIGGGHTS writes at multiples of its step count (the run's own, after `reset_timestep`),
/// where segforce counts its sampling intervals from the start of shear: the two sample
/// the same window at the same rate, not necessarily at the same steps.
#[derive(Clone, Debug)]
pub struct Outputs {
    /// Steps between particle dumps (`dump/particles.STEP.txt`: id, type, radius, mass,
    /// position, velocity and the pair part of the per-particle stress, stress × volume);
    /// 0 writes none.
    pub dump_every: u64,
    /// Steps between rows of `series.txt` (each tether's spring force along z and each
    /// controlled lid's mean particle height); 0 writes none.
    pub series_every: u64,
}

/// The problem to write: a state, its forcing, and how long to run it.
pub struct Problem<'a> {
    pub system: &'a System,
    pub forcing: &'a FlowForcing,
    /// Steps to run.
    pub steps: u64,
    /// The data file's name, as the script reads it.
    pub data_file: &'a str,
    pub outputs: Option<Outputs>,
}

/// The LIGGGHTS type of the particles of rigid body `b`.
pub fn body_type(b: usize) -> usize {
    2 + b
}

/// The LIGGGHTS type of particle `i`: 1 free, [`body_type`] of its body otherwise.
fn particle_type(system: &System, i: usize) -> usize {
    if system.particles.is_free(i) {
        1
    } else {
        body_type(system.particles.body[i] as usize)
    }
}

/// LIGGGHTS's expression of u(z_flow) (z clamped to [0, h] as [`VelocityProfile::velocity`]).
fn velocity_expression(profile: &VelocityProfile) -> String {
    let h = profile.depth();
    // z clamped: max(z, 0) then min(·, h), in the operators LIGGGHTS's variables have.
    let z = format!("((v_z_flow>0)*v_z_flow-((v_z_flow>{h})*(v_z_flow-{h})))");
    match *profile {
        VelocityProfile::Quadratic {
            shear_rate,
            curvature,
            depth,
        } => format!(
            "({a})*{z}+({c})*{z}*{z}",
            a = shear_rate - 0.5 * curvature * depth,
            c = 0.5 * curvature
        ),
        VelocityProfile::Linear { shear_rate, .. } => format!("({shear_rate})*{z}"),
        VelocityProfile::PowerLaw {
            shear_rate,
            depth,
            exponent,
        } => format!("({})*({z}/{depth})^({exponent})", shear_rate * depth),
        VelocityProfile::Exponential {
            shear_rate,
            depth,
            length,
        } => format!(
            "({})*(exp({z}/({length}))-1.0)",
            shear_rate * depth / (depth / length).exp_m1()
        ),
    }
}

/// The data file and the input script of `problem`, or why LIGGGHTS cannot be given it.
pub fn input(problem: &Problem) -> Result<(String, String), String> {
    let s = problem.system;
    let f = problem.forcing;
    let p = &s.particles;
    if !matches!(s.contact.normal, NormalModel::Hertz)
        || s.contact.scheme != TangentialScheme::Plain
    {
        return Err(
            "only the study's contact law (Hertz, plain tangential history) is written for LIGGGHTS"
                .into(),
        );
    }
    if s.contact.limit_normal_force {
        return Err("the normal force is clamped at zero (limit_normal_force), which this export does not write for LIGGGHTS".into());
    }
    if f.settling_drag.is_some() {
        return Err("the state is still settling (its settling drag is on): write it once the shear has started".into());
    }
    if f.shear_fraction(s.time()) < 1.0 && (f.stabilizing.is_some() || f.lid.is_some()) {
        return Err(format!(
            "the shear is still ramping up at t = {:.4} s: write the state once it is fully sheared",
            s.time()
        ));
    }
    let types = 1 + s.bodies.len();
    // One material a type: the first particle's, and every other of that type the same.
    let mut material = vec![None; types + 1];
    for i in 0..p.len() {
        let t = particle_type(s, i);
        match material[t] {
            None => material[t] = Some(p.material[i]),
            Some(m) if m != p.material[i] => {
                return Err(format!(
                    "LIGGGHTS type {t} ({}) would hold particles of materials {m} and {}: the export gives one material a type",
                    if t == 1 { "the free particles" } else { "one wall" },
                    p.material[i]
                ))
            }
            Some(_) => {}
        }
    }
    let type_material = |t: usize| material[t].unwrap_or(0);
    let count = |t: usize| (0..p.len()).filter(|&i| particle_type(s, i) == t).count();

    // A controlled lid's particles each of mass M/N, so that LIGGGHTS's lid follows M z̈.
    let lid_masses: Vec<f64> = (0..=types)
        .map(|t| {
            (t >= body_type(0))
                .then(|| s.bodies[t - body_type(0)].z_control)
                .flatten()
                .map_or(0.0, |c| c.mass / count(t).max(1) as f64)
        })
        .collect();
    let mut data = String::new();
    let _ = writeln!(
        data,
        "segforce state at t = {:e} s\n\n{} atoms\n{} atom types\n",
        s.time(),
        p.len(),
        types
    );
    let (lo, hi) = (s.domain.lo, s.domain.hi);
    let _ = writeln!(
        data,
        "{:.17e} {:.17e} xlo xhi\n{:.17e} {:.17e} ylo yhi\n{:.17e} {:.17e} zlo zhi\n\nAtoms\n",
        lo.x, hi.x, lo.y, hi.y, lo.z, hi.z
    );
    let mut wrapped = p.position.clone();
    s.domain.wrap_all(&mut wrapped);
    for (i, x) in wrapped.iter().enumerate() {
        let t = particle_type(s, i);
        let m = if lid_masses[t] > 0.0 {
            lid_masses[t]
        } else {
            p.mass[i]
        };
        let density = m / (4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3));
        let _ = writeln!(
            data,
            "{} {t} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
            i + 1,
            2.0 * p.radius[i],
            density,
            x.x,
            x.y,
            x.z
        );
    }
    let _ = writeln!(data, "\nVelocities\n");
    for i in 0..p.len() {
        // A wall particle moves with its body.
        let (v, w) = if p.is_free(i) {
            (p.velocity[i], p.angular_velocity[i])
        } else {
            (s.bodies[p.body[i] as usize].velocity, Vec3::ZERO)
        };
        let _ = writeln!(
            data,
            "{} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
            i + 1,
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z
        );
    }

    let materials: Vec<_> = (1..=types)
        .map(|t| s.contact.materials[type_material(t) as usize])
        .collect();
    let per_type = |value: &dyn Fn(&segforce_engine::Material) -> f64| {
        materials
            .iter()
            .map(|m| format!("{}", value(m)))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let per_pair = |value: &dyn Fn(&segforce_engine::PairParameters) -> f64| {
        let mut out = Vec::new();
        for a in 1..=types {
            for b in 1..=types {
                out.push(format!(
                    "{}",
                    value(s.contact.pair(type_material(a), type_material(b)))
                ));
            }
        }
        out.join(" ")
    };
    let mut script = String::new();
    let _ = write!(
        script,
        "# segforce: the same state, contact law, walls and forcing as segforce's, for LIGGGHTS 3.8\n\
         atom_style granular\natom_modify map array\nboundary {bx} {by} {bz}\nnewton off\n\
         communicate single vel yes\nunits si\nprocessors * * 1\n\
         read_data {data_file}\n{reset}\
         neighbor {skin} bin\nneigh_modify delay 0",
        // Steps numbered as segforce's, so that the dumps' steps are the run's.
        reset = if s.step > 0 {
            format!("reset_timestep {}\n", s.step)
        } else {
            String::new()
        },
        bx = if s.domain.periodic[0] { "p" } else { "f" },
        by = if s.domain.periodic[1] { "p" } else { "f" },
        bz = if s.domain.periodic[2] { "p" } else { "f" },
        data_file = problem.data_file,
        skin = s.neighbor_settings.skin,
    );
    for a in 2..=types {
        for b in a..=types {
            let _ = write!(script, " exclude type {a} {b}");
        }
    }
    let _ = write!(
        script,
        "\nfix m1 all property/global youngsModulus peratomtype {y}\n\
         fix m2 all property/global poissonsRatio peratomtype {nu}\n\
         fix m3 all property/global coefficientRestitution peratomtypepair {types} {e}\n\
         fix m4 all property/global coefficientFriction peratomtypepair {types} {mu}\n\
         pair_style gran model hertz tangential history\npair_coeff * *\n\
         timestep {dt}\n\
         group free type 1\n",
        y = per_type(&|m| m.youngs_modulus),
        nu = per_type(&|m| m.poisson_ratio),
        e = per_pair(&|q| q.restitution),
        mu = per_pair(&|q| q.friction),
        dt = s.dt,
    );
    let mut frozen = Vec::new();
    for (b, body) in s.bodies.iter().enumerate() {
        let t = body_type(b);
        let n = count(t);
        if n == 0 {
            continue;
        }
        let _ = writeln!(script, "group body{b} type {t}");
        let v = body.velocity;
        match body.z_control {
            Some(control) => {
                let _ = writeln!(
                    script,
                    "fix body{b}_integrate body{b} nve\n\
                     fix body{b}_damping body{b} viscous {}\n\
                     fix body{b}_load body{b} aveforce NULL NULL {}\n\
                     fix body{b}_glide body{b} setforce 0.0 0.0 NULL",
                    control.damping / n as f64,
                    control.applied_force / n as f64
                );
            }
            None => {
                frozen.push(format!("body{b}"));
                if v != Vec3::ZERO {
                    let _ = writeln!(
                        script,
                        "fix body{b}_move body{b} move linear {} {} {}",
                        v.x, v.y, v.z
                    );
                }
            }
        }
    }
    if !frozen.is_empty() {
        let _ = writeln!(
            script,
            "group frozen union {}\nfix frozen frozen freeze",
            frozen.join(" ")
        );
    }
    let g = s.gravity;
    if g.length() > 0.0 {
        let u = g / g.length();
        let _ = writeln!(
            script,
            "fix gravity free gravity {} vector {} {} {}",
            g.length(),
            u.x,
            u.y,
            u.z
        );
    }
    let _ = writeln!(script, "fix integrate free nve/sphere");
    if let Some(st) = &f.stabilizing {
        let _ = writeln!(
            script,
            "variable z_flow atom z-{zb}\n\
             variable u_imposed atom {u}\n\
             variable f_stab atom {a}*(v_u_imposed-vx)\n\
             fix stabilize free addforce v_f_stab 0.0 0.0",
            zb = st.z_bottom,
            u = velocity_expression(&st.profile),
            a = st.coefficient,
        );
    }
    for (k, t) in f.tethers.iter().enumerate() {
        let Some(i) = p.index_of(t.id) else {
            return Err(format!(
                "the tethered intruder {} is not in the state",
                t.id
            ));
        };
        let _ = writeln!(
            script,
            "group intruder{k} id {}\nfix tether{k} intruder{k} spring tether {} NULL NULL {} 0.0",
            i + 1,
            t.tether.stiffness,
            t.tether.anchor
        );
    }
    let _ = writeln!(
        script,
        "compute free_ke free ke\nthermo_style custom step c_free_ke\nthermo_modify norm no\nthermo 1000"
    );
    if let Some(out) = &problem.outputs {
        let mut series = Vec::new();
        for k in 0..f.tethers.len() {
            series.push(format!("f_tether{k}[3]"));
        }
        for (b, body) in s.bodies.iter().enumerate() {
            if body.z_control.is_some() && count(body_type(b)) > 0 {
                let _ = writeln!(script, "compute body{b}_z body{b} reduce ave z");
                series.push(format!("c_body{b}_z"));
            }
        }
        if !series.is_empty() && out.series_every > 0 {
            let _ = writeln!(
                script,
                "fix series all ave/time {n} 1 {n} {} file series.txt",
                series.join(" "),
                n = out.series_every
            );
        }
        if out.dump_every > 0 {
            let _ = writeln!(
                script,
                "compute stress free stress/atom pair\n\
             shell mkdir dump\n\
             dump particles all custom {} dump/particles.*.txt id type radius mass x y z vx vy vz \
             c_stress[1] c_stress[2] c_stress[3] c_stress[4] c_stress[5] c_stress[6]\n\
             dump_modify particles sort id",
                out.dump_every
            );
        }
    }
    let _ = writeln!(script, "run {}", problem.steps);
    Ok((data, script))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bed::{BedBuilder, BOTTOM_WALL, TOP_WALL};
    use crate::bench::study_material;
    use crate::forcing::{LidDrive, StabilizingForce, TetheredIntruder};
    use segforce_engine::{ContactModel, Domain, NeighborSettings, ZControl};
    use segforce_samplers::Tether;

    const D: f64 = 0.005;
    const LID_MASS: f64 = 0.01;
    const LOAD: f64 = -0.45;
    const DAMPING: f64 = 0.7;

    /// A small sheared bed, lid held at a load, one free particle tethered, at t = 0 with
    /// the shear fully on.
    fn sheared_bed() -> (System, FlowForcing) {
        let builder = BedBuilder {
            length: 6.0 * D,
            width: 5.0 * D,
            depth: 6.0 * D,
            diameter: D,
            polydispersity: 0.1,
            density: 2500.0,
            top_wall: true,
            seed: 1,
        };
        let built = builder.build().unwrap();
        let profile = VelocityProfile::Linear {
            shear_rate: 10.0,
            depth: built.z_top - built.z_bottom,
        };
        let mut bodies = built.bodies;
        // The lid at u(h), as the forcing's first step of full shear sets it.
        bodies[TOP_WALL as usize].velocity.x = profile.top_velocity();
        bodies[TOP_WALL as usize].z_control = Some(ZControl {
            mass: LID_MASS,
            damping: DAMPING,
            applied_force: LOAD,
        });
        let domain = Domain {
            lo: Vec3::ZERO,
            hi: Vec3::new(builder.length, builder.width, built.z_top + 4.0 * D),
            periodic: [true, true, false],
        };
        let model = ContactModel::new(vec![study_material()], TangentialScheme::Plain);
        let system = System::new(
            built.particles,
            bodies,
            domain,
            model,
            Vec3::new(0.0, 0.0, -9.81),
            1e-5,
            NeighborSettings {
                skin: 0.3 * D,
                reference_flow: None,
            },
        )
        .unwrap();
        let intruder = (0..system.particles.len())
            .find(|&i| system.particles.is_free(i))
            .unwrap();
        let forcing = FlowForcing {
            stabilizing: Some(StabilizingForce {
                profile,
                coefficient: 0.2,
                z_bottom: built.z_bottom,
            }),
            lid: Some(LidDrive {
                body: TOP_WALL,
                speed: profile.top_velocity(),
            }),
            tethers: vec![TetheredIntruder {
                id: system.particles.id[intruder],
                tether: Tether {
                    stiffness: 3.0,
                    anchor: 0.012,
                },
            }],
            ..Default::default()
        };
        (system, forcing)
    }

    fn input_of(system: &System, forcing: &FlowForcing) -> Result<(String, String), String> {
        input(&Problem {
            system,
            forcing,
            steps: 100,
            data_file: "state.data",
            outputs: Some(Outputs {
                dump_every: 50,
                series_every: 0,
            }),
        })
    }

    /// Every particle once with its type and velocity (a wall's its body's), the lid's mass,
    /// load and damping shared among its particles, the bottom wall frozen, the stabilizing
    /// force, the tether, the dumps and the steps written.
    #[test]
    fn the_export_writes_each_particle_once_and_each_piece_of_forcing() {
        let (system, forcing) = sheared_bed();
        let p = &system.particles;
        let (data, script) = input_of(&system, &forcing).unwrap();
        let (atoms, velocities) = data
            .split("\nAtoms\n")
            .nth(1)
            .unwrap()
            .split_once("\nVelocities\n")
            .unwrap();
        let numbers = |section: &str| -> Vec<Vec<f64>> {
            section
                .lines()
                .filter(|l| !l.trim().is_empty())
                .map(|l| l.split(' ').map(|w| w.parse().unwrap()).collect())
                .collect()
        };
        let (atoms, velocities) = (numbers(atoms), numbers(velocities));
        assert_eq!(atoms.len(), p.len());
        assert_eq!(velocities.len(), p.len());
        let lid = body_type(TOP_WALL as usize);
        let lid_count = (0..p.len())
            .filter(|&i| particle_type(&system, i) == lid)
            .count();
        assert!(lid_count > 0);
        for (i, atom) in atoms.iter().enumerate() {
            let (id, kind, diameter, density) = (atom[0], atom[1] as usize, atom[2], atom[3]);
            assert_eq!(id as usize, i + 1);
            assert_eq!(kind, particle_type(&system, i));
            assert_eq!(diameter, 2.0 * p.radius[i]);
            let mass = density * std::f64::consts::PI / 6.0 * diameter.powi(3);
            let expected = if kind == lid {
                LID_MASS / lid_count as f64
            } else {
                p.mass[i]
            };
            assert!((mass / expected - 1.0).abs() < 1e-12, "particle {i}");
            let v = if p.is_free(i) {
                p.velocity[i]
            } else {
                system.bodies[p.body[i] as usize].velocity
            };
            assert_eq!(velocities[i][1..4], [v.x, v.y, v.z], "particle {i}");
        }
        let lid_speed = system.bodies[TOP_WALL as usize].velocity.x;
        assert!(lid_speed > 0.0);
        assert!(velocities
            .iter()
            .zip(&atoms)
            .all(|(v, a)| a[1] as usize != lid || v[1] == lid_speed));
        let bottom = BOTTOM_WALL;
        for line in [
            format!("group frozen union body{bottom}\nfix frozen frozen freeze"),
            format!(
                "fix body{TOP_WALL}_load body{TOP_WALL} aveforce NULL NULL {}",
                LOAD / lid_count as f64
            ),
            format!(
                "fix body{TOP_WALL}_damping body{TOP_WALL} viscous {}",
                DAMPING / lid_count as f64
            ),
            "variable u_imposed atom (10)*".to_string(),
            "fix stabilize free addforce v_f_stab 0.0 0.0".to_string(),
            "spring tether 3 NULL NULL 0.012 0.0".to_string(),
            "dump particles all custom 50 ".to_string(),
            "run 100".to_string(),
        ] {
            assert!(script.contains(&line), "no `{line}` in\n{script}");
        }
        assert!(!script.contains("ave/time"), "series_every 0 writes none");
    }

    /// A state the export cannot write faithfully is refused with why.
    #[test]
    fn the_export_refuses_what_liggghts_would_run_otherwise() {
        let (system, forcing) = sheared_bed();
        let refused = |system: &System, forcing: &FlowForcing, words: &str| {
            let error = input_of(system, forcing).unwrap_err();
            assert!(error.contains(words), "{error}");
        };
        let mut other_law = system.clone();
        other_law.contact.scheme = TangentialScheme::Synchronized;
        refused(&other_law, &forcing, "only the study's contact law");
        let mut clamped = system.clone();
        clamped.contact.limit_normal_force = true;
        refused(&clamped, &forcing, "limit_normal_force");
        let settling = FlowForcing {
            settling_drag: Some(0.01),
            ..forcing.clone()
        };
        refused(&system, &settling, "still settling");
        let ramping = FlowForcing {
            shear_start: 0.0,
            ramp_time: 1.0,
            ..forcing.clone()
        };
        refused(&system, &ramping, "still ramping");
        let mut lost = forcing.clone();
        lost.tethers[0].id = u32::MAX;
        refused(&system, &lost, "not in the state");
        let mut mixed = system.clone();
        mixed.contact = ContactModel::new(
            vec![study_material(), study_material()],
            TangentialScheme::Plain,
        );
        let free = (0..mixed.particles.len())
            .rev()
            .find(|&i| mixed.particles.is_free(i))
            .unwrap();
        mixed.particles.material[free] = 1;
        refused(&mixed, &forcing, "materials 0 and 1");
    }
}
