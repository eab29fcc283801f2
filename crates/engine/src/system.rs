use crate::body::RigidBody;
use crate::contact::ContactModel;
use crate::domain::Domain;
use crate::error::EngineError;
use crate::forcing::{EndOfStep, Forcing, PreForce, StepClock};
use crate::integrate;
use crate::neighbor::{self, NeighborList, NeighborSettings, PairLoad, RebuildScratch};
use crate::particles::{Particles, BODY_FREE};
use crate::Vec3;
use serde::{Deserialize, Serialize};

/// Stop conditions checked during the run.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Guards {
    /// Largest allowed overlap δ / min(r_i, r_j).
    pub max_overlap_fraction: f64,
    /// Largest allowed dt / (Rayleigh time of the smallest free particle).
    pub max_rayleigh_fraction: f64,
    /// Largest allowed dt / (Hertz collision time at the characteristic speed).
    pub max_collision_fraction: f64,
    /// Check for NaN, overlaps and escapes every this many steps.
    pub check_interval: u64,
}

impl Default for Guards {
    fn default() -> Self {
        Guards {
            max_overlap_fraction: 0.25,
            max_rayleigh_fraction: 0.2,
            max_collision_fraction: 0.1,
            check_interval: 100,
        }
    }
}

/// The whole state of a simulation: a plain value ([`crate::write_checkpoint`] saves its
/// physical part, from which it is rebuilt bitwise).
#[derive(Clone, Debug, PartialEq)]
pub struct System {
    pub particles: Particles,
    pub bodies: Vec<RigidBody>,
    pub domain: Domain,
    pub contact: ContactModel,
    /// Gravitational acceleration g [m/s²], applied to free particles.
    pub gravity: Vec3,
    /// Time step Δt [s].
    pub dt: f64,
    /// Steps done.
    pub step: u64,
    pub neighbor_settings: NeighborSettings,
    pub neighbors: NeighborList,
    pub guards: Guards,
    scratch: Scratch,
}

/// One contact of the last force evaluation, seen from particle `i`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactRecord {
    /// Current indices of the two particles.
    pub i: usize,
    pub j: usize,
    /// Branch vector r_ij = x_i − x_j (minimum image) [m].
    pub branch: Vec3,
    /// Force on i from j [N].
    pub force: Vec3,
}

/// Working memory of the rebuild and of the force loop.
#[derive(Default)]
struct Scratch {
    rebuild: RebuildScratch,
    /// The force loop's next [`NeighborList::visit_order`].
    next_visit_order: Vec<u32>,
}

impl Clone for Scratch {
    fn clone(&self) -> Self {
        Scratch::default()
    }
}

impl std::fmt::Debug for Scratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Scratch")
    }
}

impl PartialEq for Scratch {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl System {
    pub fn new(
        particles: Particles,
        bodies: Vec<RigidBody>,
        domain: Domain,
        contact: ContactModel,
        gravity: Vec3,
        dt: f64,
        neighbor_settings: NeighborSettings,
    ) -> Result<Self, EngineError> {
        let system = System {
            particles,
            bodies,
            domain,
            contact,
            gravity,
            dt,
            step: 0,
            neighbor_settings,
            neighbors: NeighborList::default(),
            guards: Guards::default(),
            scratch: Scratch::default(),
        };
        system.validate()?;
        Ok(system)
    }

    fn validate(&self) -> Result<(), EngineError> {
        let p = &self.particles;
        let n = p.len();
        if n >= super::neighbor::INDEX_MASK as usize {
            return Err(EngineError::Invalid(format!(
                "{n} particles exceed the engine's limit"
            )));
        }
        if !(self.dt > 0.0 && self.dt.is_finite()) {
            return Err(EngineError::Invalid(format!(
                "time step {} s must be positive",
                self.dt
            )));
        }
        if self.neighbor_settings.skin <= 0.0 {
            return Err(EngineError::Invalid(
                "neighbour skin must be positive".into(),
            ));
        }
        for i in 0..n {
            if p.radius[i].is_nan() || p.radius[i] <= 0.0 {
                return Err(EngineError::Invalid(format!(
                    "particle id {} has radius {}",
                    p.id[i], p.radius[i]
                )));
            }
            if p.material[i] as usize >= self.contact.materials.len() {
                return Err(EngineError::Invalid(format!(
                    "particle id {} has unknown material {}",
                    p.id[i], p.material[i]
                )));
            }
            if p.body[i] != BODY_FREE && p.body[i] as usize >= self.bodies.len() {
                return Err(EngineError::Invalid(format!(
                    "particle id {} belongs to unknown wall {}",
                    p.id[i], p.body[i]
                )));
            }
        }
        let l = self.domain.hi - self.domain.lo;
        // The largest cut-off any pair can have: the two largest radii and their skin (one
        // large intruder does not meet its own image).
        let cut_off =
            super::neighbor::largest_cut_off(p, &self.domain, self.neighbor_settings.skin);
        for d in 0..3 {
            if self.domain.periodic[d] && l[d] <= 2.0 * cut_off {
                return Err(EngineError::Invalid(format!(
                    "periodic box length {:.4e} m along axis {d} must exceed twice the largest neighbour cut-off {cut_off:.4e} m",
                    l[d],
                )));
            }
        }
        Ok(())
    }

    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }

    /// Steps done, time and time step.
    pub fn clock(&self) -> StepClock {
        StepClock {
            step: self.step,
            time: self.time(),
            dt: self.dt,
        }
    }

    fn pre_force_view(&mut self) -> PreForce<'_> {
        PreForce {
            clock: self.clock(),
            bodies: &mut self.bodies,
        }
    }

    /// Builds the neighbour list and evaluates the forces of the initial state without
    /// advancing contact history. Done by the first [`System::step`] when needed.
    pub fn setup<F: Forcing>(&mut self, forcing: &mut F) {
        self.rebuild_neighbors();
        forcing.pre_force(self.pre_force_view());
        self.compute_forces(0.0, forcing, 0.0);
    }

    pub(crate) fn rebuild_neighbors(&mut self) {
        neighbor::rebuild(
            &mut self.particles,
            &mut self.neighbors,
            &self.domain,
            &self.neighbor_settings,
            &self.contact.history_layout(),
            &mut self.scratch.rebuild,
        );
    }

    /// Contact forces (history advanced by `history_dt`), the forcing's particle forces,
    /// and the second half kick of `half_kick` [s], then the walls' force sums.
    fn compute_forces<F: Forcing>(&mut self, history_dt: f64, forcing: &F, half_kick: f64) {
        integrate::contact_forces(
            &mut self.particles,
            &mut self.neighbors,
            &mut self.scratch.next_visit_order,
            &self.domain,
            &self.contact,
            history_dt,
        );
        integrate::gather_and_kick(
            &mut self.particles,
            &self.neighbors,
            forcing,
            self.gravity,
            half_kick,
        );
        for body in &mut self.bodies {
            body.force = Vec3::ZERO;
        }
        let p = &self.particles;
        for &i in &self.neighbors.wall_particles {
            let i = i as usize;
            self.bodies[p.body[i] as usize].force += p.force[i];
        }
    }

    /// Advances one time step (see the crate docs for the order of stages).
    pub fn step<F: Forcing>(&mut self, forcing: &mut F) -> Result<(), EngineError> {
        if self.neighbors.offsets.len() != self.particles.len() + 1 {
            self.setup(forcing);
        }
        let dt = self.dt;
        for body in &mut self.bodies {
            if body.z_control.is_some() {
                body.velocity.z += 0.5 * dt * body.acceleration_z;
            }
            body.displacement += dt * body.velocity;
        }
        self.neighbors.age += dt;
        let drift = integrate::first_half(
            &mut self.particles,
            &self.bodies,
            &self.neighbors,
            self.gravity,
            dt,
        );
        if let Some(i) = drift.first_non_finite {
            return Err(EngineError::BlowUp {
                step: self.step,
                id: self.particles.id[i],
                reason: format!(
                    "has a non-finite state (position {}, velocity {})",
                    self.particles.position[i], self.particles.velocity[i]
                ),
            });
        }
        if self
            .neighbors
            .observe_drift(drift.max_fluctuation, &self.neighbor_settings)
        {
            self.rebuild_neighbors();
        }
        forcing.pre_force(self.pre_force_view());
        self.compute_forces(dt, forcing, 0.5 * dt);
        for body in &mut self.bodies {
            if let Some(zc) = body.z_control {
                body.acceleration_z =
                    (body.force.z + zc.applied_force - zc.damping * body.velocity.z) / zc.mass;
                body.velocity.z += 0.5 * dt * body.acceleration_z;
            }
        }
        self.step += 1;
        if self.guards.check_interval > 0 && self.step.is_multiple_of(self.guards.check_interval) {
            self.check()?;
        }
        forcing.end_of_step(EndOfStep {
            clock: self.clock(),
            particles: &self.particles,
            bodies: &self.bodies,
            domain: &self.domain,
        });
        Ok(())
    }

    /// Replaces the reference flow of the neighbour-list rule from the next build on: the
    /// current list keeps the flow it was built with (its velocities and Lipschitz constant),
    /// for which its rule holds, so no rebuild is forced.
    pub fn set_reference_flow(&mut self, flow: Option<crate::ReferenceFlow>) {
        self.neighbor_settings.reference_flow = flow;
    }

    /// Contacts of the last force evaluation, each pair once, with the force on i from j.
    /// Always available: the force loop stores every pair's force anyway (half list).
    pub fn recorded_contacts(&self) -> impl Iterator<Item = ContactRecord> + '_ {
        let list = &self.neighbors;
        let n = if list.offsets.len() == self.particles.len() + 1 {
            self.particles.len()
        } else {
            0
        };
        let shifts = self.domain.image_shifts();
        (0..n).flat_map(move |i| {
            (list.offsets[i] as usize..list.offsets[i + 1] as usize).filter_map(move |k| {
                let (j, touching) = list.entry(k);
                touching.then(|| ContactRecord {
                    i,
                    j,
                    branch: self.entry_branch(&shifts, i, k),
                    force: list.pair_load[k].force(),
                })
            })
        })
    }

    /// Branch vector x_i − x_j of list entry `k` of particle `i`, with the periodic image the
    /// force loop uses (`shifts` from [`Domain::image_shifts`]).
    fn entry_branch(&self, shifts: &[Vec3; 27], i: usize, k: usize) -> Vec3 {
        let (j, _) = self.neighbors.entry(k);
        let x = &self.particles.position;
        (x[i] - x[j]) + shifts[self.neighbors.image[k] as usize]
    }

    /// Net contact force on the particle at index `i` at the last force evaluation [N]: the
    /// forces of its own list entries less those of the entries that name it (untouched
    /// entries hold zero): the pairs that the force loop and the gather add up for that
    /// particle, in list order (theirs may differ in the last bits). `None` before the first.
    pub fn contact_force_on(&self, i: usize) -> Option<Vec3> {
        let list = &self.neighbors;
        let n = self.particles.len();
        if list.offsets.len() != n + 1 || list.reverse_offsets.len() != n + 1 {
            return None;
        }
        let own: Vec3 = list.pair_load[list.offsets[i] as usize..list.offsets[i + 1] as usize]
            .iter()
            .map(PairLoad::force)
            .sum();
        let named: Vec3 = list.reverse_entries
            [list.reverse_offsets[i] as usize..list.reverse_offsets[i + 1] as usize]
            .iter()
            .map(|&e| list.pair_load[e as usize].force())
            .sum();
        Some(own - named)
    }

    /// Runs `steps` steps.
    pub fn run<F: Forcing>(&mut self, steps: u64, forcing: &mut F) -> Result<(), EngineError> {
        let _spinning = crate::SpinningWorkers::start();
        for _ in 0..steps {
            self.step(forcing)?;
        }
        Ok(())
    }

    /// Stops on a NaN, an overlap beyond the guard, or a free particle outside a bounded
    /// direction of the box, naming the particle.
    pub fn check(&self) -> Result<(), EngineError> {
        let p = &self.particles;
        let blow_up = |i: usize, reason: String| EngineError::BlowUp {
            step: self.step,
            id: p.id[i],
            reason,
        };
        let shifts = self.domain.image_shifts();
        for i in 0..p.len() {
            let (x, v) = (p.position[i], p.velocity[i]);
            if !x.is_finite() || !v.is_finite() || !p.angular_velocity[i].is_finite() {
                return Err(blow_up(
                    i,
                    format!("has a non-finite state (position {x}, velocity {v})"),
                ));
            }
            if let Some(f) = self.largest_overlap_fraction(&shifts, i) {
                if f > self.guards.max_overlap_fraction {
                    return Err(blow_up(
                        i,
                        format!(
                            "overlaps a neighbour by {:.3} of the smaller radius (limit {}): the time step is too large or the material too soft for the load",
                            f, self.guards.max_overlap_fraction
                        ),
                    ));
                }
            }
            if p.is_free(i) && self.domain.outside(x) {
                return Err(blow_up(
                    i,
                    format!(
                        "left the box at {x} (box {} to {})",
                        self.domain.lo, self.domain.hi
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Largest overlap δ / min(r_i, r_j) of particle `i`'s own list entries at the current
    /// positions (those of the last force evaluation at the end of a step), computed as the
    /// force loop computes δ; `None` without a list. Only the guards need it, every
    /// `check_interval` steps, so the force loop does not keep it.
    fn largest_overlap_fraction(&self, shifts: &[Vec3; 27], i: usize) -> Option<f64> {
        let list = &self.neighbors;
        if list.offsets.len() != self.particles.len() + 1 {
            return None;
        }
        let radius = &self.particles.radius;
        let entries = list.offsets[i] as usize..list.offsets[i + 1] as usize;
        Some(entries.fold(0.0, |largest: f64, k| {
            let (j, overlap) = self.entry_overlap(shifts, i, k);
            largest.max(overlap / radius[i].min(radius[j]))
        }))
    }

    /// The j of list entry `k` of particle `i` and the pair's overlap δ = r_i + r_j − |r|
    /// [m] (negative apart), with the image the force loop uses.
    fn entry_overlap(&self, shifts: &[Vec3; 27], i: usize, k: usize) -> (usize, f64) {
        let (j, _) = self.neighbors.entry(k);
        let radius = &self.particles.radius;
        let distance = self.entry_branch(shifts, i, k).length();
        (j, (radius[i] + radius[j]) - distance)
    }

    /// Translational plus rotational kinetic energy of the free particles [J].
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .filter(|&i| p.is_free(i))
            .map(|i| {
                let inertia = 0.4 * p.mass[i] * p.radius[i] * p.radius[i];
                0.5 * p.mass[i] * p.velocity[i].length_squared()
                    + 0.5 * inertia * p.angular_velocity[i].length_squared()
            })
            .sum()
    }

    /// Elastic energy stored in the normal springs of the contacts, as the contact model's
    /// normal law gives it ([`crate::NormalModel::elastic_energy`]) [J].
    pub fn normal_elastic_energy(&self) -> f64 {
        let p = &self.particles;
        let shifts = self.domain.image_shifts();
        let mut energy = 0.0;
        for i in 0..p.len() {
            for k in self.neighbors.offsets[i] as usize..self.neighbors.offsets[i + 1] as usize {
                let (j, overlap) = self.entry_overlap(&shifts, i, k);
                if overlap > 0.0 {
                    let pair = self.contact.pair(p.material[i], p.material[j]);
                    let r_star = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
                    let m_star = 1.0 / (p.inv_mass[i] + p.inv_mass[j]);
                    energy += self
                        .contact
                        .normal
                        .elastic_energy(pair, r_star, m_star, overlap);
                }
            }
        }
        energy
    }

    /// Total linear momentum of the free particles [kg m/s].
    pub fn momentum(&self) -> Vec3 {
        let p = &self.particles;
        (0..p.len())
            .filter(|&i| p.is_free(i))
            .map(|i| p.mass[i] * p.velocity[i])
            .sum()
    }
}
