//! The hot loops: velocity Verlet kicks and drift, and the contact forces. Work is split
//! into fixed chunks of particles, each written by one worker, so the result does not
//! depend on the number of threads.

use crate::contact::{hertz_history, ContactInput, ContactModel};
use crate::neighbor::{NeighborList, PairVector, SharedMut, CHUNK, INDEX_MASK, TOUCHING};
use crate::particles::{Particles, BODY_FREE};
use crate::system::{Domain, Forcing, ParticleState, RigidBody};
use crate::Vec3;
use rayon::prelude::*;

/// What the drift saw: the largest displacement since the neighbour build, measured
/// relative to the reference flow when there is one (see [`crate::neighbor`]), and the
/// first particle whose state is no longer finite.
pub(crate) struct Drift {
    pub max_fluctuation: f64,
    pub first_non_finite: Option<usize>,
}

/// First half kick and drift of free particles; walls move with their bodies.
pub(crate) fn first_half(
    p: &mut Particles,
    bodies: &[RigidBody],
    list: &NeighborList,
    gravity: Vec3,
    dt: f64,
) -> Drift {
    let half = 0.5 * dt;
    let age = list.age;
    let (force, torque, inv_mass, inv_inertia, body) =
        (&p.force, &p.torque, &p.inv_mass, &p.inv_inertia, &p.body);
    let (max2, first_non_finite) = p
        .position
        .par_chunks_mut(CHUNK)
        .zip(p.velocity.par_chunks_mut(CHUNK))
        .zip(p.angular_velocity.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(c, ((x, v), w))| {
            let base = c * CHUNK;
            let mut max2: f64 = 0.0;
            let mut bad = None;
            for k in 0..x.len() {
                let i = base + k;
                if body[i] == BODY_FREE {
                    v[k] += half * (force[i] * inv_mass[i] + gravity);
                    w[k] += half * inv_inertia[i] * torque[i];
                } else {
                    v[k] = bodies[body[i] as usize].velocity;
                }
                x[k] += dt * v[k];
                // Relative to the flow the list was built with (zero without one).
                let mut moved = x[k] - list.build_position[i];
                moved.x -= list.build_flow_velocity[i] * age;
                max2 = max2.max(moved.length_squared());
                if bad.is_none() && !(x[k].is_finite() && v[k].is_finite() && w[k].is_finite()) {
                    bad = Some(i);
                }
            }
            (max2, bad)
        })
        .reduce(|| (0.0, None), |a, b| (a.0.max(b.0), first_of(a.1, b.1)));
    Drift {
        max_fluctuation: max2.sqrt(),
        first_non_finite,
    }
}

fn first_of(a: Option<usize>, b: Option<usize>) -> Option<usize> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.min(b)),
        _ => a.or(b),
    }
}

/// Contact forces and torques on every particle, advancing the tangential history by
/// `history_dt` (zero at set-up). Each pair is evaluated once, from the half list: the
/// owner `i` adds it to its own force at once and leaves it in the list's pair buffers;
/// then every particle adds the pairs it is the `j` of, in a fixed order. Entries not in
/// contact keep zeros in the buffers, so that gathering needs no test. Also records each
/// particle's largest overlap fraction δ / min(r_i, r_j) over its own pairs, for the guards.
pub(crate) fn contact_forces(
    p: &mut Particles,
    list: &mut NeighborList,
    domain: &Domain,
    model: &ContactModel,
    history_dt: f64,
    overlap_fraction: &mut [f64],
) {
    let (x, v, w, radius, inv_mass, material) = (
        &p.position,
        &p.velocity,
        &p.angular_velocity,
        &p.radius,
        &p.inv_mass,
        &p.material,
    );
    let offsets = &list.offsets;
    let entries_all = SharedMut::new(&mut list.entries);
    let history_all = SharedMut::new(&mut list.history);
    let force_all = SharedMut::new(&mut list.pair_force);
    let torque_j_all = SharedMut::new(&mut list.pair_torque_j);
    let scheme = model.scheme;
    p.force
        .par_chunks_mut(CHUNK)
        .zip(p.torque.par_chunks_mut(CHUNK))
        .zip(overlap_fraction.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, ((force, torque), overlap_out))| {
            let base = c * CHUNK;
            let end = base + force.len();
            let entry_base = offsets[base] as usize;
            let range = entry_base..offsets[end] as usize;
            // SAFETY: each chunk owns the entries of its own particles, a disjoint range.
            let (entries, history, pair_force, pair_torque_j) = unsafe {
                (
                    entries_all.slice(range.clone()),
                    history_all.slice(range.clone()),
                    force_all.slice(range.clone()),
                    torque_j_all.slice(range),
                )
            };
            for k in 0..force.len() {
                let i = base + k;
                let (xi, ri) = (x[i], radius[i]);
                let mut f = Vec3::ZERO;
                let mut own_torque = Vec3::ZERO;
                let mut worst: f64 = 0.0;
                for e in offsets[i] as usize - entry_base..offsets[i + 1] as usize - entry_base {
                    let entry = entries[e];
                    let j = (entry & INDEX_MASK) as usize;
                    let r = domain.minimum_image(xi - x[j]);
                    let rj = radius[j];
                    let contact = ri + rj;
                    let d2 = r.length_squared();
                    if d2 >= contact * contact {
                        if entry & TOUCHING != 0 {
                            entries[e] = entry & INDEX_MASK;
                            history[e] = Vec3::ZERO;
                            pair_force[e] = PairVector::ZERO;
                            pair_torque_j[e] = PairVector::ZERO;
                        }
                        continue;
                    }
                    if entry & TOUCHING == 0 {
                        entries[e] = entry | TOUCHING;
                    }
                    let dist = d2.sqrt();
                    let input = ContactInput {
                        r,
                        dist,
                        radius_i: ri,
                        radius_j: rj,
                        inv_mass_sum: inv_mass[i] + inv_mass[j],
                        v_rel: v[i] - v[j],
                        omega_i: w[i],
                        omega_j: w[j],
                    };
                    let out = hertz_history(
                        &input,
                        model.pair(material[i], material[j]),
                        scheme,
                        model.limit_normal_force,
                        history_dt,
                        &mut history[e],
                    );
                    let force = PairVector::round(out.force);
                    pair_force[e] = force;
                    pair_torque_j[e] = PairVector::round(out.torque_j);
                    f += force.get();
                    own_torque += out.torque_i;
                    worst = worst.max((contact - dist) / ri.min(rj));
                }
                force[k] = f;
                torque[k] = own_torque;
                overlap_out[k] = worst;
            }
        });
}

/// Completes every particle's force with the pairs it is the `j` of and with the forcing's
/// particle force, then gives free particles the second half kick of `half_kick` [s].
pub(crate) fn gather_and_kick<F: Forcing>(
    p: &mut Particles,
    list: &NeighborList,
    forcing: &F,
    gravity: Vec3,
    half_kick: f64,
) {
    let (pair_force, pair_torque_j) = (&list.pair_force, &list.pair_torque_j);
    let (reverse_offsets, reverse_entries) = (&list.reverse_offsets, &list.reverse_entries);
    let (id, x, radius, mass, inv_mass, inv_inertia, body) = (
        &p.id,
        &p.position,
        &p.radius,
        &p.mass,
        &p.inv_mass,
        &p.inv_inertia,
        &p.body,
    );
    p.force
        .par_chunks_mut(CHUNK)
        .zip(p.torque.par_chunks_mut(CHUNK))
        .zip(p.velocity.par_chunks_mut(CHUNK))
        .zip(p.angular_velocity.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, (((force, torque), v), w))| {
            let base = c * CHUNK;
            for k in 0..force.len() {
                let i = base + k;
                let mut f = Vec3::ZERO;
                let mut t = Vec3::ZERO;
                for &e in
                    &reverse_entries[reverse_offsets[i] as usize..reverse_offsets[i + 1] as usize]
                {
                    f += pair_force[e as usize].get();
                    t += pair_torque_j[e as usize].get();
                }
                force[k] -= f;
                torque[k] += t;
                if body[i] == BODY_FREE {
                    let state = ParticleState {
                        id: id[i],
                        position: x[i],
                        velocity: v[k],
                        angular_velocity: w[k],
                        radius: radius[i],
                        mass: mass[i],
                    };
                    force[k] += forcing.particle_force(state);
                    torque[k] += forcing.particle_torque(state);
                    v[k] += half_kick * (force[k] * inv_mass[i] + gravity);
                    w[k] += half_kick * inv_inertia[i] * torque[k];
                }
            }
        });
}
