//! The hot loops: velocity Verlet kicks and drift, and the contact forces. Work is split
//! into fixed chunks of particles, each written by one worker, so the result does not
//! depend on the number of threads.

use crate::contact::{hertz_history, ContactInput, ContactModel};
use crate::neighbor::{NeighborList, SharedMut, CHUNK, INDEX_MASK, TOUCHING};
use crate::particles::{Particles, BODY_FREE};
use crate::system::{Domain, RigidBody};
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
    relative_to_flow: bool,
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
                let mut moved = x[k] - list.build_position[i];
                if relative_to_flow {
                    moved.x -= list.build_flow_velocity[i] * age;
                }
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

/// Second half kick of free particles.
pub(crate) fn second_half(p: &mut Particles, gravity: Vec3, dt: f64) {
    let half = 0.5 * dt;
    let (force, torque, inv_mass, inv_inertia, body) =
        (&p.force, &p.torque, &p.inv_mass, &p.inv_inertia, &p.body);
    p.velocity
        .par_chunks_mut(CHUNK)
        .zip(p.angular_velocity.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, (v, w))| {
            let base = c * CHUNK;
            for k in 0..v.len() {
                let i = base + k;
                if body[i] == BODY_FREE {
                    v[k] += half * (force[i] * inv_mass[i] + gravity);
                    w[k] += half * inv_inertia[i] * torque[i];
                }
            }
        });
}

/// Contact forces and torques on every particle from its full neighbour list, advancing the
/// tangential history by `history_dt` (zero at set-up). Also records each particle's
/// largest overlap fraction δ / min(r_i, r_j) for the guards, and, with `record`, the force
/// of each touching list entry (for stress sampling).
pub(crate) fn contact_forces(
    p: &mut Particles,
    list: &mut NeighborList,
    domain: &Domain,
    model: &ContactModel,
    history_dt: f64,
    overlap_fraction: &mut [f64],
    record: Option<&mut Vec<Vec3>>,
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
    let record_all = record.map(|r| {
        r.resize(list.entries.len(), Vec3::ZERO);
        SharedMut::new(r)
    });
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
            let entries = unsafe { entries_all.slice(range.clone()) };
            let history = unsafe { history_all.slice(range.clone()) };
            let mut recorded = record_all.as_ref().map(|r| unsafe { r.slice(range) });
            for k in 0..force.len() {
                let i = base + k;
                let (xi, ri) = (x[i], radius[i]);
                let mut f = Vec3::ZERO;
                let mut t = Vec3::ZERO;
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
                        }
                        continue;
                    }
                    entries[e] = entry | TOUCHING;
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
                    if let Some(rec) = recorded.as_deref_mut() {
                        rec[e] = out.force;
                    }
                    f += out.force;
                    t += out.torque;
                    worst = worst.max((contact - dist) / ri.min(rj));
                }
                force[k] = f;
                torque[k] = t;
                overlap_out[k] = worst;
            }
        });
}
