//! The hot loops: velocity Verlet kicks and drift, and the contact forces. Work is split
//! into fixed chunks of particles, each written by one worker, so the result does not
//! depend on the number of threads.

use crate::body::RigidBody;
use crate::contact::{
    contact_force, ContactHistory, ContactInput, ContactModel, LaneVec, Lanes, NormalForce,
    PairParameters, TangentialForce, WithLaws, HISTORY_VALUES,
};
use crate::domain::Domain;
use crate::forcing::{Forcing, ParticleState};
use crate::neighbor::{NeighborList, PairLoad, INDEX_MASK, TOUCHING};
use crate::particles::{Particles, BODY_FREE};
use crate::workers::{chunk_range, for_each_chunk, over_chunks, SharedMut, CHUNK};
use crate::Vec3;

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
    let n = p.len();
    let (force, torque, inv_mass, inv_inertia, body) =
        (&p.force, &p.torque, &p.inv_mass, &p.inv_inertia, &p.body);
    let (position, velocity, angular_velocity) = (
        SharedMut::new(&mut p.position),
        SharedMut::new(&mut p.velocity),
        SharedMut::new(&mut p.angular_velocity),
    );
    let (max2, first_non_finite) = over_chunks(
        n.div_ceil(CHUNK),
        || (0.0, None),
        |(max2, first_bad): &mut (f64, Option<usize>), c| {
            let range = chunk_range(c, n);
            let base = range.start;
            let len = range.len();
            // SAFETY: each chunk is worked on once per pass, and chunks are disjoint.
            let (x, v, w) = unsafe {
                (
                    position.slice(range.clone()),
                    velocity.slice(range.clone()),
                    angular_velocity.slice(range.clone()),
                )
            };
            let (force, torque, inv_mass, inv_inertia, body) = (
                &force[range.clone()],
                &torque[range.clone()],
                &inv_mass[range.clone()],
                &inv_inertia[range.clone()],
                &body[range.clone()],
            );
            let (build_position, build_flow_velocity) = (
                &list.build_position[range.clone()],
                &list.build_flow_velocity[range],
            );
            let mut chunk_max2: f64 = 0.0;
            // Non-finite as soon as any component of the state is (looked into only then).
            let mut probe = 0.0;
            for k in 0..len {
                if body[k] == BODY_FREE {
                    v[k] += half * (force[k] * inv_mass[k] + gravity);
                    w[k] += half * inv_inertia[k] * torque[k];
                } else {
                    v[k] = bodies[body[k] as usize].velocity;
                }
                x[k] += dt * v[k];
                // Relative to the flow the list was built with (zero without one).
                let mut moved = x[k] - build_position[k];
                moved.x -= build_flow_velocity[k] * age;
                let moved2 = moved.length_squared();
                chunk_max2 = if moved2 > chunk_max2 {
                    moved2
                } else {
                    chunk_max2
                };
                probe += (x[k] + v[k] + w[k]).element_sum();
            }
            *max2 = max2.max(chunk_max2);
            if !probe.is_finite() {
                let bad = (0..len)
                    .find(|&k| !(x[k].is_finite() && v[k].is_finite() && w[k].is_finite()))
                    .map(|k| base + k);
                *first_bad = first_of(*first_bad, bad);
            }
        },
        |a, b| (a.0.max(b.0), first_of(a.1, b.1)),
    );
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

/// Touching contacts collected before they are evaluated, in groups of as many lanes as
/// the kernel has (4 or 8).
const BATCH: usize = 32;

/// The inputs of up to [`BATCH`] touching contacts, field by field, and where each result
/// goes: the list entry and the owner's index within the chunk.
struct ContactBatch {
    len: usize,
    entry: [u32; BATCH],
    owner: [u32; BATCH],
    /// Index of the pair's [`PairParameters`] in [`ContactModel::pairs`].
    pair: [u32; BATCH],
    /// r, v_rel, ω_i, ω_j: x, y, z each. Contact `l` is at `[l]` (lane l % L of group
    /// l / L), one store with a constant offset per value.
    vectors: [[[f64; BATCH]; 3]; 4],
    /// The contact history, value by value.
    history: [[f64; BATCH]; HISTORY_VALUES],
    /// |r|², r_i, r_j, 1/m_i + 1/m_j (the root is taken a group at a time).
    scalars: [[f64; BATCH]; 4],
}

impl ContactBatch {
    fn new() -> Self {
        ContactBatch {
            len: 0,
            entry: [0; BATCH],
            owner: [0; BATCH],
            pair: [0; BATCH],
            vectors: [[[0.0; BATCH]; 3]; 4],
            history: [[0.0; BATCH]; HISTORY_VALUES],
            // Unused lanes of a last, partial group compute harmless finite values.
            scalars: [[1.0; BATCH]; 4],
        }
    }

    #[inline(always)]
    fn push(
        &mut self,
        entry: usize,
        owner: usize,
        pair: usize,
        vectors: [Vec3; 4],
        history: ContactHistory,
        scalars: [f64; 4],
    ) {
        let l = self.len;
        self.entry[l] = entry as u32;
        self.owner[l] = owner as u32;
        self.pair[l] = pair as u32;
        for (field, v) in self.vectors.iter_mut().zip(vectors) {
            field[0][l] = v.x;
            field[1][l] = v.y;
            field[2][l] = v.z;
        }
        for (field, h) in self.history.iter_mut().zip(history) {
            field[l] = h;
        }
        for (field, s) in self.scalars.iter_mut().zip(scalars) {
            field[l] = s;
        }
        self.len += 1;
    }

    #[inline(always)]
    fn lane<const L: usize>(&self, field: usize, g: usize) -> Lanes<L> {
        Lanes::from_array(group(&self.scalars[field], g))
    }

    #[inline(always)]
    fn lane_vec<const L: usize>(&self, field: usize, g: usize) -> LaneVec<L> {
        let v = &self.vectors[field];
        LaneVec {
            x: Lanes::from_array(group(&v[0], g)),
            y: Lanes::from_array(group(&v[1], g)),
            z: Lanes::from_array(group(&v[2], g)),
        }
    }
}

/// The `L` values of group `g`.
#[inline(always)]
fn group<const L: usize>(values: &[f64; BATCH], g: usize) -> [f64; L] {
    const { assert!(BATCH.is_multiple_of(L), "a batch is whole groups") };
    values[g * L..(g + 1) * L]
        .try_into()
        .expect("a group is L values")
}

/// Where the results of a chunk's contacts go: its list entries and its particles.
struct ChunkOutput<'a> {
    history: &'a mut [ContactHistory],
    pair_load: &'a mut [PairLoad],
    force: &'a mut [Vec3],
    torque: &'a mut [Vec3],
}

/// The three components of a lane vector as plain arrays.
#[inline(always)]
fn components<const L: usize>(v: LaneVec<L>) -> [[f64; L]; 3] {
    [v.x.to_array(), v.y.to_array(), v.z.to_array()]
}

/// Evaluates the batch's contacts with normal law `N` and tangential scheme `T`, `L` at a
/// time, and writes their results, in the order they were pushed.
#[inline(always)]
fn evaluate<N: NormalForce, T: TangentialForce, const L: usize>(
    batch: &mut ContactBatch,
    model: &ContactModel,
    normal: &N,
    uniform: Option<&PairParameters>,
    history_dt: f64,
    out: &mut ChunkOutput,
) {
    for g in 0..batch.len.div_ceil(L) {
        // One material pair (the common case) needs no lookup per lane.
        let pair_lane = |field: fn(&PairParameters) -> f64| match uniform {
            Some(p) => Lanes::splat(field(p)),
            None => Lanes::from_array(std::array::from_fn(|l| {
                let b = (g * L + l).min(batch.len - 1);
                field(&model.pairs[batch.pair[b] as usize])
            })),
        };
        let input = ContactInput::<L> {
            r: batch.lane_vec(0, g),
            v_rel: batch.lane_vec(1, g),
            omega_i: batch.lane_vec(2, g),
            omega_j: batch.lane_vec(3, g),
            dist: batch.lane::<L>(0, g).sqrt(),
            radius_i: batch.lane(1, g),
            radius_j: batch.lane(2, g),
            inv_mass_sum: batch.lane(3, g),
            friction: pair_lane(|p| p.friction),
        };
        let mut history: [Lanes<L>; HISTORY_VALUES] =
            std::array::from_fn(|k| Lanes::from_array(group(&batch.history[k], g)));
        let result = contact_force::<N, T, L>(
            &input,
            normal,
            &N::pair_lanes(pair_lane),
            model.limit_normal_force,
            history_dt,
            &mut history,
        );
        // Rounded to single precision a group at a time (one conversion per component, not
        // one per contact), and i takes the rounded force back, as j will.
        let narrow = |v: LaneVec<L>| components(v).map(|c| c.map(|x| x as f32));
        let (f, t_j) = (narrow(result.force), narrow(result.torque_j));
        let f_rounded = f.map(|c| c.map(f64::from));
        let (t_i, history) = (components(result.torque_i), history.map(Lanes::to_array));
        for l in 0..L.min(batch.len - g * L) {
            let b = g * L + l;
            let (e, k) = (batch.entry[b] as usize, batch.owner[b] as usize);
            out.history[e] = std::array::from_fn(|k| history[k][l]);
            out.pair_load[e] = PairLoad {
                force: [f[0][l], f[1][l], f[2][l]],
                torque_j: [t_j[0][l], t_j[1][l], t_j[2][l]],
            };
            out.force[k] += Vec3::new(f_rounded[0][l], f_rounded[1][l], f_rounded[2][l]);
            out.torque[k] += Vec3::new(t_i[0][l], t_i[1][l], t_i[2][l]);
        }
    }
    batch.len = 0;
}

/// Contact forces and torques on every particle, advancing the tangential history by
/// `history_dt` (zero at set-up). Each pair is evaluated once, from the half list: the
/// owner `i` adds it to its own force at once and leaves it in the list's pair buffers;
/// then every particle adds the pairs it is the `j` of, in a fixed order. Entries not in
/// contact keep zeros in the buffers, so that gathering needs no test. Touching pairs are
/// collected in batches and evaluated a group of lanes at a time; each particle sums its
/// pairs in the list's [`NeighborList::visit_order`], which this pass renews (touching
/// pairs first) through `next_order`, working memory of any content. The model's laws are
/// chosen here, once per pass, and the kernel's instruction set ([`crate::Kernel`]): the
/// loop is compiled for each.
pub(crate) fn contact_forces(
    p: &mut Particles,
    list: &mut NeighborList,
    next_order: &mut Vec<u32>,
    domain: &Domain,
    model: &ContactModel,
    history_dt: f64,
) {
    struct ForcePass<'a>(ForceArgs<'a>);
    impl WithLaws for ForcePass<'_> {
        type Output = ();
        fn run<N: NormalForce, T: TangentialForce>(self, normal: N) {
            contact_forces_with::<N, T>(normal, self.0);
        }
    }
    model.with_laws(ForcePass((p, list, next_order, domain, model, history_dt)));
}

type ForceArgs<'a> = (
    &'a mut Particles,
    &'a mut NeighborList,
    &'a mut Vec<u32>,
    &'a Domain,
    &'a ContactModel,
    f64,
);

/// What every chunk of the force pass reads, and the buffers each writes its own part of.
struct ForcePassState<'a, N> {
    normal: N,
    model: &'a ContactModel,
    uniform: Option<&'a PairParameters>,
    history_dt: f64,
    n: usize,
    x: &'a [Vec3],
    v: &'a [Vec3],
    w: &'a [Vec3],
    radius: &'a [f64],
    inv_mass: &'a [f64],
    material: &'a [u8],
    shifts: [Vec3; 27],
    offsets: &'a [u32],
    image: &'a [u8],
    entry_owner: &'a [u8],
    visit_order: &'a [u32],
    build_gap: &'a [f32],
    reach: f64,
    next: SharedMut<u32>,
    entries: SharedMut<u32>,
    history: SharedMut<ContactHistory>,
    pair_load: SharedMut<PairLoad>,
    force: SharedMut<Vec3>,
    torque: SharedMut<Vec3>,
}

/// [`contact_forces`] with normal law `N` and tangential scheme `T`.
fn contact_forces_with<N: NormalForce, T: TangentialForce>(
    normal: N,
    (p, list, next_order, domain, model, history_dt): ForceArgs,
) {
    let n = p.len();
    next_order.resize(list.visit_order.len(), 0);
    let state = ForcePassState {
        normal,
        model,
        uniform: model.uniform_pair(),
        history_dt,
        n,
        x: &p.position,
        v: &p.velocity,
        w: &p.angular_velocity,
        radius: &p.radius,
        inv_mass: &p.inv_mass,
        material: &p.material,
        shifts: domain.image_shifts(),
        offsets: &list.offsets,
        image: &list.image,
        entry_owner: &list.entry_owner,
        visit_order: &list.visit_order,
        build_gap: &list.build_gap,
        // A margin for the rounding of the bound itself (1e-12 of the largest contact distance).
        reach: list.reach + 1e-12 * list.bulk_contact_distance,
        next: SharedMut::new(next_order),
        entries: SharedMut::new(&mut list.entries),
        history: SharedMut::new(&mut list.history),
        pair_load: SharedMut::new(&mut list.pair_load),
        force: SharedMut::new(&mut p.force),
        torque: SharedMut::new(&mut p.torque),
    };
    let chunk = kernel_for_contact_chunk::<N, T>(crate::kernel::selected());
    over_chunks(
        n.div_ceil(CHUNK),
        ContactBatch::new,
        // SAFETY: the kernel was chosen among those this CPU runs.
        |batch, c| unsafe { chunk(&state, batch, c) },
        |batch, _| batch,
    );
    std::mem::swap(&mut list.visit_order, next_order);
}

/// The force pass's work on one chunk, compiled for one instruction set.
type ContactChunk<N> = unsafe fn(&ForcePassState<N>, &mut ContactBatch, usize);

/// [`contact_chunk`] compiled for `kernel`.
fn kernel_for_contact_chunk<N: NormalForce, T: TangentialForce>(
    kernel: crate::Kernel,
) -> ContactChunk<N> {
    use crate::Kernel;
    match kernel {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => contact_chunk_avx512::<N, T>,
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => contact_chunk_avx2::<N, T>,
        _ => contact_chunk_baseline::<N, T>,
    }
}

/// # Safety
/// The CPU runs AVX-512 (F, DQ, VL, BW) as well as AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw,avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
unsafe fn contact_chunk_avx512<N: NormalForce, T: TangentialForce>(
    state: &ForcePassState<N>,
    batch: &mut ContactBatch,
    c: usize,
) {
    contact_chunk::<N, T, 8>(state, batch, c);
}

/// # Safety
/// The CPU runs AVX2 and FMA (x86-64-v3).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
unsafe fn contact_chunk_avx2<N: NormalForce, T: TangentialForce>(
    state: &ForcePassState<N>,
    batch: &mut ContactBatch,
    c: usize,
) {
    contact_chunk::<N, T, 4>(state, batch, c);
}

/// # Safety
/// None: the target's baseline (an `unsafe fn` to share the others' type).
unsafe fn contact_chunk_baseline<N: NormalForce, T: TangentialForce>(
    state: &ForcePassState<N>,
    batch: &mut ContactBatch,
    c: usize,
) {
    contact_chunk::<N, T, 4>(state, batch, c);
}

/// Chunk `c` of the force pass, its touching contacts evaluated `L` at a time.
#[inline(always)]
fn contact_chunk<N: NormalForce, T: TangentialForce, const L: usize>(
    s: &ForcePassState<N>,
    batch: &mut ContactBatch,
    c: usize,
) {
    let n = s.n;
    // Cut to one `n` here so that one bounds check on j covers every array in the loop
    // below.
    let (x, v, w, radius, inv_mass, material) = (
        &s.x[..n],
        &s.v[..n],
        &s.w[..n],
        &s.radius[..n],
        &s.inv_mass[..n],
        &s.material[..n],
    );
    let (uniform, reach, shifts) = (s.uniform, s.reach, &s.shifts);
    let particles = chunk_range(c, n);
    let (base, end) = (particles.start, particles.end);
    let entry_base = s.offsets[base] as usize;
    let range = entry_base..s.offsets[end] as usize;
    // SAFETY: each chunk is worked on once per pass; it owns its particles and the
    // entries of its particles, disjoint ranges.
    let (force, torque, entries, history, pair_load, next) = unsafe {
        (
            s.force.slice(particles.clone()),
            s.torque.slice(particles),
            s.entries.slice(range.clone()),
            s.history.slice(range.clone()),
            s.pair_load.slice(range.clone()),
            s.next.slice(range.clone()),
        )
    };
    let mut out = ChunkOutput {
        history,
        pair_load,
        force,
        torque,
    };
    // One loop over the chunk's entries, not one per particle: a loop exit per
    // particle (a variable trip count) is a branch mispredicted about as often.
    out.force.fill(Vec3::ZERO);
    out.torque.fill(Vec3::ZERO);
    let owners = &s.entry_owner[range.clone()];
    let images = &s.image[range.clone()];
    let gaps = &s.build_gap[range.clone()];
    // The next order: touching pairs from the front, the others from the back.
    let (mut front, mut back) = (0, next.len());
    for &e in &s.visit_order[range] {
        let e = e as usize;
        // Too far apart at the build to touch now, and not touching before (the
        // reach only grows): nothing to load or to reset.
        if f64::from(gaps[e]) > reach {
            back -= 1;
            next[back] = e as u32;
            continue;
        }
        let entry = entries[e];
        let (i, j) = (base + owners[e] as usize, (entry & INDEX_MASK) as usize);
        let r = (x[i] - x[j]) + shifts[images[e] as usize];
        let (ri, rj) = (radius[i], radius[j]);
        let contact = ri + rj;
        let d2 = r.length_squared();
        if d2 >= contact * contact {
            if entry & TOUCHING != 0 {
                entries[e] = entry & INDEX_MASK;
                out.history[e] = [0.0; HISTORY_VALUES];
                out.pair_load[e] = PairLoad::ZERO;
            }
            back -= 1;
            next[back] = e as u32;
            continue;
        }
        if entry & TOUCHING == 0 {
            entries[e] = entry | TOUCHING;
        }
        next[front] = e as u32;
        front += 1;
        batch.push(
            e,
            i - base,
            // Not looked up when every pair is alike (evaluate splats it).
            match uniform {
                Some(_) => 0,
                None => s.model.pair_index(material[i], material[j]),
            },
            [r, v[i] - v[j], w[i], w[j]],
            out.history[e],
            [d2, ri, rj, inv_mass[i] + inv_mass[j]],
        );
        if batch.len == BATCH {
            evaluate::<N, T, L>(batch, s.model, &s.normal, uniform, s.history_dt, &mut out);
        }
    }
    evaluate::<N, T, L>(batch, s.model, &s.normal, uniform, s.history_dt, &mut out);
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
    let pair_load = &list.pair_load;
    let (reverse_offsets, reverse_entries, reverse_owner) = (
        &list.reverse_offsets,
        &list.reverse_entries,
        &list.reverse_owner,
    );
    let (id, x, radius, mass, inv_mass, inv_inertia, body) = (
        &p.id,
        &p.position,
        &p.radius,
        &p.mass,
        &p.inv_mass,
        &p.inv_inertia,
        &p.body,
    );
    let n = p.len();
    let (force_all, torque_all, velocity_all, angular_velocity_all) = (
        SharedMut::new(&mut p.force),
        SharedMut::new(&mut p.torque),
        SharedMut::new(&mut p.velocity),
        SharedMut::new(&mut p.angular_velocity),
    );
    for_each_chunk(n.div_ceil(CHUNK), |c| {
        let range = chunk_range(c, n);
        let (base, len) = (range.start, range.len());
        // SAFETY: each chunk is worked on once per pass, and chunks are disjoint.
        let (force, torque, v, w) = unsafe {
            (
                force_all.slice(range.clone()),
                torque_all.slice(range.clone()),
                velocity_all.slice(range.clone()),
                angular_velocity_all.slice(range.clone()),
            )
        };
        let (id, x, radius, mass, inv_mass, inv_inertia, body) = (
            &id[range.clone()],
            &x[range.clone()],
            &radius[range.clone()],
            &mass[range.clone()],
            &inv_mass[range.clone()],
            &inv_inertia[range.clone()],
            &body[range.clone()],
        );
        // One loop over the chunk's reverse entries, not one per particle (whose exit,
        // after a varying number of pairs, was a mispredicted branch per particle).
        let reverse = reverse_offsets[base] as usize..reverse_offsets[base + len] as usize;
        for (&e, &k) in reverse_entries[reverse.clone()]
            .iter()
            .zip(&reverse_owner[reverse])
        {
            let load = &pair_load[e as usize];
            force[k as usize] -= load.force();
            torque[k as usize] += load.torque_j();
        }
        for k in 0..len {
            if body[k] == BODY_FREE {
                let state = ParticleState {
                    id: id[k],
                    position: x[k],
                    velocity: v[k],
                    angular_velocity: w[k],
                    radius: radius[k],
                    mass: mass[k],
                };
                force[k] += forcing.particle_force(state);
                torque[k] += forcing.particle_torque(state);
                v[k] += half_kick * (force[k] * inv_mass[k] + gravity);
                w[k] += half_kick * inv_inertia[k] * torque[k];
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{Material, NormalModel, TangentialScheme};
    use crate::neighbor::{rebuild, NeighborSettings, RebuildScratch};
    use rand::{RngExt, SeedableRng};

    /// A jittered packing of 256 spheres of three materials with random velocities and
    /// spins, its listed pairs given random tangential displacements.
    fn jittered_bed(
        rng: &mut rand_chacha::ChaCha8Rng,
    ) -> (Particles, NeighborList, Domain, ContactModel) {
        let r = 0.0025;
        let mut p = Particles::default();
        for ix in 0..8 {
            for iy in 0..8 {
                for iz in 0..4 {
                    let jitter = Vec3::new(rng.random(), rng.random(), rng.random()) - 0.5;
                    let x = Vec3::new(ix as f64, iy as f64, iz as f64 + 0.5) * 1.9 * r
                        + 0.2 * r * jitter;
                    let material = rng.random_range(0..3u8);
                    p.add_sphere(x, r * rng.random_range(0.9..1.1), 2500.0, material);
                }
            }
        }
        for i in 0..p.len() {
            p.velocity[i] = Vec3::new(rng.random(), rng.random(), rng.random()) - 0.5;
            p.angular_velocity[i] = 100.0 * (Vec3::new(rng.random(), rng.random(), 0.3) - 0.5);
        }
        let domain = Domain {
            lo: Vec3::ZERO,
            hi: Vec3::new(8.0, 8.0, 5.0) * 1.9 * r,
            periodic: [true, true, false],
        };
        let materials = (0..3)
            .map(|k| Material {
                youngs_modulus: 5e7 * (1.0 + k as f64),
                friction: 0.2 + 0.2 * k as f64,
                ..crate::contact::study_material()
            })
            .collect();
        let model = ContactModel::new(materials, TangentialScheme::Plain);
        let mut list = NeighborList::default();
        rebuild(
            &mut p,
            &mut list,
            &domain,
            &NeighborSettings::default(),
            &model.history_layout(),
            &mut RebuildScratch::default(),
        );
        for xi in &mut list.history {
            *xi = (1e-6 * (Vec3::new(rng.random(), rng.random(), rng.random()) - 0.5)).into();
        }
        (p, list, domain, model)
    }

    /// Batched evaluation gives every contact exactly what it gets evaluated alone with its
    /// own pair's parameters, also when one group of lanes mixes pairs of materials, in
    /// every kernel this CPU runs (whose groups are four or eight lanes wide).
    #[test]
    fn batched_contacts_equal_contacts_evaluated_alone() {
        for kernel in crate::Kernel::ALL.into_iter().filter(|k| k.is_available()) {
            crate::select_kernel(kernel).unwrap();
            for normal in [
                NormalModel::Hertz,
                NormalModel::Hooke {
                    characteristic_velocity: 0.5,
                },
            ] {
                for scheme in [TangentialScheme::Plain, TangentialScheme::Synchronized] {
                    batched_contacts_equal_contacts_evaluated_alone_with(normal, scheme);
                }
            }
        }
        crate::select_kernel(crate::Kernel::best()).unwrap();
    }

    fn batched_contacts_equal_contacts_evaluated_alone_with(
        normal: NormalModel,
        scheme: TangentialScheme,
    ) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut p, mut list, domain, model) = jittered_bed(&mut rng);
        let model = ContactModel { scheme, ..model }.with_normal(normal);
        assert!(model.uniform_pair().is_none());
        let history_before = list.history.clone();
        let dt = 1e-5;
        contact_forces(&mut p, &mut list, &mut Vec::new(), &domain, &model, dt);

        let splat = LaneVec::<4>::splat;
        let mut contacts = 0;
        for i in 0..p.len() {
            for (e, &xi_before) in history_before
                .iter()
                .enumerate()
                .take(list.offsets[i + 1] as usize)
                .skip(list.offsets[i] as usize)
            {
                let (j, touching) = list.entry(e);
                if !touching {
                    assert_eq!(list.pair_load[e], PairLoad::ZERO);
                    continue;
                }
                contacts += 1;
                let pair = model.pair(p.material[i], p.material[j]);
                let rij = domain.minimum_image(p.position[i] - p.position[j]);
                let input = ContactInput {
                    r: splat(rij),
                    dist: Lanes::splat(rij.length()),
                    radius_i: Lanes::splat(p.radius[i]),
                    radius_j: Lanes::splat(p.radius[j]),
                    inv_mass_sum: Lanes::splat(p.inv_mass[i] + p.inv_mass[j]),
                    v_rel: splat(p.velocity[i] - p.velocity[j]),
                    omega_i: splat(p.angular_velocity[i]),
                    omega_j: splat(p.angular_velocity[j]),
                    friction: Lanes::splat(pair.friction),
                };
                let mut xi = splat(Vec3::from(xi_before));
                let alone = crate::contact::contact_force_of(&model, pair, &input, dt, &mut xi);
                let force = alone.force.get(0);
                let f32s = |v: Vec3| [v.x as f32, v.y as f32, v.z as f32];
                assert_eq!(list.pair_load[e].force, f32s(force), "entry {e}");
                assert_eq!(list.pair_load[e].torque_j, f32s(alone.torque_j.get(0)));
                assert_eq!(list.history[e], <[f64; 3]>::from(xi.get(0)));
            }
        }
        assert!(contacts > 100, "only {contacts} contacts");

        // The next visit order: per chunk, each entry once, the touching ones first.
        for chunk in 0..p.len().div_ceil(CHUNK) {
            let particles = chunk_range(chunk, p.len());
            let first = list.offsets[particles.start] as usize;
            let end = list.offsets[particles.end] as usize;
            let order = &list.visit_order[first..end];
            let mut seen: Vec<u32> = order.to_vec();
            seen.sort_unstable();
            assert!(
                seen.iter().copied().eq(0..(end - first) as u32),
                "chunk {chunk}"
            );
            let touching: Vec<bool> = order
                .iter()
                .map(|&e| list.entry(first + e as usize).1)
                .collect();
            let first_apart = touching.iter().position(|&t| !t).unwrap_or(touching.len());
            assert!(
                touching[first_apart..].iter().all(|&t| !t),
                "chunk {chunk}: {touching:?}"
            );
            assert!(first_apart > 0, "chunk {chunk} has no touching pair");
        }
    }

    /// Passing by the pairs whose build gap exceeds the reach changes nothing: over steps
    /// of random moves the force loop gives bitwise what it gives looking at every pair.
    #[test]
    fn pairs_beyond_the_reach_are_passed_by_without_effect() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut p, mut list, domain, model) = jittered_bed(&mut rng);
        let settings = NeighborSettings::default();
        let (mut every_pair, mut scratch, mut scratch_all) = (list.clone(), Vec::new(), Vec::new());
        let mut passed_by = 0;
        for _ in 0..20 {
            // A random move of each particle, up to a tenth of the skin in all.
            for x in &mut p.position {
                *x += 0.01
                    * settings.skin
                    * (Vec3::new(rng.random(), rng.random(), rng.random()) - 0.5);
            }
            let moved = p
                .position
                .iter()
                .zip(&list.build_position)
                .map(|(x, b)| (*x - *b).length())
                .fold(0.0, f64::max);
            assert!(!list.observe_drift(moved, &settings));
            every_pair.reach = f64::INFINITY;
            passed_by += list
                .build_gap
                .iter()
                .filter(|&&g| f64::from(g) > list.reach)
                .count();
            let mut q = p.clone();
            contact_forces(&mut p, &mut list, &mut scratch, &domain, &model, 1e-5);
            contact_forces(
                &mut q,
                &mut every_pair,
                &mut scratch_all,
                &domain,
                &model,
                1e-5,
            );
            assert_eq!((&p.force, &p.torque), (&q.force, &q.torque));
            assert_eq!(list.entries, every_pair.entries);
            assert_eq!(list.history, every_pair.history);
            assert_eq!(list.pair_load, every_pair.pair_load);
        }
        assert!(passed_by > 1000, "only {passed_by} pairs passed by");
    }
}
