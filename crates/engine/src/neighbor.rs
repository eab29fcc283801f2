//! Neighbour search: cell binning plus a Verlet list with a skin. The list is a half list
//! (pair (i, j) stored once, under i < j) with the tangential history ξ of each entry, and a
//! reverse index so that each particle can gather the forces of the pairs it is the `j` of.
//!
//! Rebuild criterion. The textbook rule (rebuild once any particle has moved half the skin)
//! rebuilds every few steps in a sheared bed whose top moves at metres per second. With a
//! reference flow `s(z)` (the imposed or expected mean velocity, Lipschitz constant
//! `L = max |ds/dz|`), a pair that was farther apart than `c + skin` at the build cannot have
//! come within contact distance `c` while
//! `2 max_i |Δx_i − s(z_i⁰) t| + L t (c_max + skin) < skin`,
//! where `Δx_i` is the displacement since the build and `c_max` the largest contact distance
//! of two binned spheres (a pair with a larger sphere is listed out to a proportionally
//! wider skin, for which the same rule holds: docs/integration.md §4).
//! With no reference flow (`s = 0`, `L = 0`) this is the textbook rule.

use crate::contact::{ContactHistory, HistoryLayout, HISTORY_VALUES};
use crate::domain::Domain;
use crate::particles::{Particles, PermuteBuffers};
use crate::workers::{chunk_range, for_each_chunk, over_chunks, SharedMut, CHUNK};
use crate::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// High bit of a list entry: the pair was in contact at the previous step.
pub(crate) const TOUCHING: u32 = 1 << 31;
pub(crate) const INDEX_MASK: u32 = !TOUCHING;

/// Particles whose radius exceeds this multiple of the bulk's smallest radius are not binned
/// (an intruder of R = 8 would make every cell huge); they are searched for directly. The
/// bulk leaves out spheres smaller than the mean radius over this factor: one small
/// intruder would otherwise put every bed sphere among the large ones, each searched against
/// all the others.
const LARGE_RADIUS_FACTOR: f64 = 1.5;

/// Expected streamwise mean flow `u_x(z)` as a piecewise-linear table, used only to decide
/// when the list must be rebuilt (never for forces).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ReferenceFlow {
    /// Heights z_k [m], increasing.
    pub z: Vec<f64>,
    /// Velocities u_x(z_k) [m/s].
    pub u: Vec<f64>,
}

impl ReferenceFlow {
    /// Samples `u(z)` on `n` points over `[z_lo, z_hi]`.
    pub fn sample(z_lo: f64, z_hi: f64, n: usize, u: impl Fn(f64) -> f64) -> Self {
        let z: Vec<f64> = (0..n)
            .map(|k| z_lo + (z_hi - z_lo) * k as f64 / (n - 1) as f64)
            .collect();
        let u = z.iter().map(|&z| u(z)).collect();
        ReferenceFlow { z, u }
    }

    /// u_x at height z, constant beyond the ends.
    pub fn velocity(&self, z: f64) -> f64 {
        let n = self.z.len();
        if z <= self.z[0] {
            return self.u[0];
        }
        if z >= self.z[n - 1] {
            return self.u[n - 1];
        }
        let k = self.z.partition_point(|&zk| zk <= z) - 1;
        let w = (z - self.z[k]) / (self.z[k + 1] - self.z[k]);
        self.u[k] + w * (self.u[k + 1] - self.u[k])
    }

    /// L = max |du/dz| [1/s].
    pub fn lipschitz(&self) -> f64 {
        self.z
            .windows(2)
            .zip(self.u.windows(2))
            .map(|(z, u)| ((u[1] - u[0]) / (z[1] - z[0])).abs())
            .fold(0.0, f64::max)
    }
}

/// User-facing neighbour settings.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct NeighborSettings {
    /// Verlet skin [m].
    pub skin: f64,
    /// Mean flow for the rebuild criterion; `None` gives the textbook half-skin rule.
    pub reference_flow: Option<ReferenceFlow>,
}

impl Default for NeighborSettings {
    fn default() -> Self {
        NeighborSettings {
            skin: 1e-3,
            reference_flow: None,
        }
    }
}

/// What one pair leaves for the gather: the force on i from j [N] and the torque on j
/// [N m], in single precision. i takes the same rounded force, so momentum is still
/// conserved to rounding, and the gather that gives them to j reads half the bytes, from one
/// place.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct PairLoad {
    pub force: [f32; 3],
    pub torque_j: [f32; 3],
}

impl PairLoad {
    pub const ZERO: PairLoad = PairLoad {
        force: [0.0; 3],
        torque_j: [0.0; 3],
    };

    #[inline(always)]
    pub fn force(&self) -> Vec3 {
        widen(self.force)
    }

    #[inline(always)]
    pub fn torque_j(&self) -> Vec3 {
        widen(self.torque_j)
    }
}

#[inline(always)]
fn widen(v: [f32; 3]) -> Vec3 {
    Vec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]))
}

/// Half neighbour list in CSR form, with one tangential displacement per entry. Its layout
/// is the engine's own: checkpoints save the pairs it holds, not it (crate::checkpoint).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NeighborList {
    /// Entries of particle i are `entries[offsets[i]..offsets[i+1]]`.
    pub offsets: Vec<u32>,
    /// Neighbour index j > i, with [`TOUCHING`] set while in contact.
    pub entries: Vec<u32>,
    /// Periodic image of each entry's j, fixed at the build ([`Domain::image_code`]).
    pub image: Vec<u8>,
    /// Owner i of each entry as its place in its chunk, i mod [`CHUNK`], so that the force
    /// loop can run over a chunk's entries in one loop (no loop exit to mispredict for
    /// every particle).
    pub entry_owner: Vec<u8>,
    /// The order in which the force loop visits each chunk's entries, as places in the
    /// chunk's range of entries: the pairs touching at the last evaluation first, then the
    /// others (by build gap after a build). Whether an entry touches is then the same
    /// answer for long runs, a branch the CPU predicts, where in list order it is a coin
    /// toss (a third of the pairs touch). Part of the state: the order in which a particle
    /// sums its pairs follows it.
    pub visit_order: Vec<u32>,
    /// Gap |r_ij| − (r_i + r_j) [m] of each entry at the build, rounded down: a pair whose gap
    /// exceeds [`NeighborList::reach`] cannot touch, and the force loop passes it by (in
    /// the visit order such pairs follow each other, so the test is predicted too).
    pub build_gap: Vec<f32>,
    /// How far any pair may have closed in on each other since the build [m], the largest
    /// bound so far (kept non-decreasing, so a pair that touched is never passed by):
    /// 2 max|Δx − u t| + L t (d_max + skin), the quantity the rebuild rule compares with the
    /// skin.
    pub reach: f64,
    /// Contact history of each entry, seen from i (the tangential displacement ξ [m], after
    /// whatever the normal law keeps: [`crate::contact::HistoryLayout`]); zero while not
    /// touching.
    pub history: Vec<ContactHistory>,
    /// Entries whose `j` is particle i: `reverse_entries[reverse_offsets[i]..reverse_offsets[i+1]]`.
    pub reverse_offsets: Vec<u32>,
    pub reverse_entries: Vec<u32>,
    /// The `j` of each reverse entry as its place in its chunk, as `entry_owner` is for the
    /// force loop: the gather runs over a chunk's reverse entries in one loop.
    pub reverse_owner: Vec<u8>,
    /// Force and torque of each touching entry at the last evaluation; zero otherwise.
    pub pair_load: Vec<PairLoad>,
    /// Indices of the wall (frozen) particles, increasing, as sorted at the last build.
    pub wall_particles: Vec<u32>,
    /// Positions at the last build.
    pub build_position: Vec<Vec3>,
    /// Reference-flow velocity at each particle's build height [m/s].
    pub build_flow_velocity: Vec<f64>,
    /// Time since the last build [s].
    pub age: f64,
    /// Number of builds so far.
    pub builds: u64,
    /// Largest contact distance r_i + r_j of two binned spheres (the bulk) [m]: the
    /// rebuild rule's `c_max`. A pair whose contact distance c exceeds it (one of its
    /// spheres is large) is listed out to the skin times c over this, and keeps its build
    /// gap times this over c, so that the same rule and reach hold for it.
    pub bulk_contact_distance: f64,
    /// Lipschitz constant L of the reference flow the list was built with [1/s] (0 without):
    /// the rule holds for that flow, whatever reference is set for the next build.
    pub build_lipschitz: f64,
}

impl NeighborList {
    /// Neighbour index and whether the entry is touching.
    #[inline(always)]
    pub fn entry(&self, k: usize) -> (usize, bool) {
        let e = self.entries[k];
        ((e & INDEX_MASK) as usize, e & TOUCHING != 0)
    }

    /// Number of pairs currently in contact.
    pub fn contact_count(&self) -> usize {
        self.entries.iter().filter(|&&e| e & TOUCHING != 0).count()
    }

    /// Takes the drift's largest displacement since the build into
    /// [`NeighborList::reach`], and says whether any pair may have come within contact
    /// distance since the build (the list must then be rebuilt).
    pub(crate) fn observe_drift(
        &mut self,
        max_fluctuation: f64,
        settings: &NeighborSettings,
    ) -> bool {
        if self.offsets.is_empty() {
            return true;
        }
        let reach = 2.0 * max_fluctuation
            + self.build_lipschitz * self.age * (self.bulk_contact_distance + settings.skin);
        self.reach = self.reach.max(reach);
        reach >= settings.skin
    }
}

/// Reusable working memory of a rebuild.
#[derive(Default)]
pub(crate) struct RebuildScratch {
    order: Vec<u32>,
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    old_offsets: Vec<u32>,
    old_entries: Vec<u32>,
    old_history: Vec<ContactHistory>,
    permute: PermuteBuffers,
    /// Running fill positions of a counting sort.
    fill: Vec<u32>,
    chunk_entries: Vec<Vec<u32>>,
    chunk_images: Vec<Vec<u8>>,
    chunk_counts: Vec<Vec<u32>>,
}

/// `gap` [m] in single precision, rounded towards −∞ so that it never exceeds the gap.
fn gap_below(gap: f64) -> f32 {
    let g = gap as f32;
    if f64::from(g) > gap {
        g.next_down()
    } else {
        g
    }
}

/// For a CSR index (particle i owns `offsets[i]..offsets[i + 1]`), each item's owner as its
/// place in its chunk, i mod [`CHUNK`].
fn places_in_chunk(offsets: &[u32], places: &mut Vec<u8>) {
    places.clear();
    places.resize(*offsets.last().unwrap_or(&0) as usize, 0);
    for (i, range) in offsets.windows(2).enumerate() {
        places[range[0] as usize..range[1] as usize].fill((i % CHUNK) as u8);
    }
}

/// Particle i of the neighbour build, and what testing a candidate j against it needs.
#[derive(Clone, Copy)]
struct Candidate<'a> {
    i: usize,
    xi: Vec3,
    ri: f64,
    frozen_i: bool,
    p: &'a Particles,
    domain: &'a Domain,
    shifts: &'a [Vec3; 27],
    skin: f64,
    /// [`NeighborList::bulk_contact_distance`].
    bulk: f64,
}

struct Grid {
    lo: Vec3,
    n: [usize; 3],
    inv_size: Vec3,
    periodic: [bool; 3],
}

impl Grid {
    fn coordinate(&self, x: Vec3) -> [usize; 3] {
        let rel = (x - self.lo) * self.inv_size;
        let c = [rel.x, rel.y, rel.z];
        std::array::from_fn(|d| (c[d].floor().max(0.0) as usize).min(self.n[d] - 1))
    }

    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }

    /// Distinct cell coordinates within `reach` of `c` along dimension `d`.
    fn around(&self, d: usize, c: usize, reach: usize, out: &mut Vec<usize>) {
        out.clear();
        let n = self.n[d] as i64;
        let reach = reach as i64;
        if self.periodic[d] && 2 * reach + 1 >= n {
            out.extend(0..self.n[d]);
            return;
        }
        let c = c as i64;
        if self.periodic[d] {
            out.extend((c - reach..=c + reach).map(|k| k.rem_euclid(n) as usize));
        } else {
            out.extend(((c - reach).max(0)..=(c + reach).min(n - 1)).map(|k| k as usize));
        }
    }
}

/// Rebuilds the list, reordering the particles by cell (`order[k]`, the old index of new
/// particle k, is left in the scratch). The order is a function of the positions only: a
/// stable sort, so particles already in cell order stay put (what restoring a checkpoint
/// relies on).
pub(crate) fn rebuild(
    particles: &mut Particles,
    list: &mut NeighborList,
    domain: &Domain,
    settings: &NeighborSettings,
    history: &HistoryLayout,
    scratch: &mut RebuildScratch,
) {
    let n = particles.len();
    domain.wrap_all(&mut particles.position);
    let cells = Cells::of(particles, domain, settings.skin);
    // Stable, so the order is a function of the positions only.
    sort_by_cell(&particles.position, &cells, scratch);
    // Keep the old list to carry contact history over.
    std::mem::swap(&mut scratch.old_offsets, &mut list.offsets);
    std::mem::swap(&mut scratch.old_entries, &mut list.entries);
    std::mem::swap(&mut scratch.old_history, &mut list.history);
    let had_list = scratch.old_offsets.len() == n + 1;

    // Sorted by cell, so that neighbours sit close in memory: cell slot s holds particle s.
    particles.permute(&scratch.order, &mut scratch.permute);
    list.bulk_contact_distance = cells.bulk_contact_distance(particles);
    search_pairs(
        particles,
        &cells,
        domain,
        settings.skin,
        list.bulk_contact_distance,
        scratch,
    );
    assemble_entries(list, scratch);
    carry_history(particles, list, domain, history, scratch, had_list);
    list.reach = 0.0;
    reverse_index(list, n, &mut scratch.fill);
    record_build(particles, list, settings);
}

/// The cell grid of a build and which particles it bins: cells at least the cut-off of two
/// of the largest binned particles wide; particles larger than [`LARGE_RADIUS_FACTOR`]
/// times the bulk's smallest are searched for directly.
struct Cells {
    grid: Grid,
    /// Radius above which a particle is not binned [m].
    large_limit: f64,
    /// Largest binned radius [m].
    r_small_max: f64,
    /// Cell side, at least [m].
    cell_size: f64,
}

impl Cells {
    fn of(particles: &Particles, domain: &Domain, skin: f64) -> Cells {
        let radii = &particles.radius;
        let r_mean = radii.iter().sum::<f64>() / radii.len().max(1) as f64;
        // Not empty: the largest radius is at least the mean.
        let r_bulk_min = radii
            .iter()
            .copied()
            .filter(|&r| r >= r_mean / LARGE_RADIUS_FACTOR)
            .fold(f64::INFINITY, f64::min);
        let large_limit = LARGE_RADIUS_FACTOR * r_bulk_min;
        let r_small_max = particles
            .radius
            .iter()
            .copied()
            .filter(|&r| r <= large_limit)
            .fold(0.0, f64::max);
        let cell_size = 2.0 * r_small_max + skin;
        let extent = domain.hi - domain.lo;
        let ext = [extent.x, extent.y, extent.z];
        let ncell: [usize; 3] =
            std::array::from_fn(|d| ((ext[d] / cell_size).floor() as usize).max(1));
        let grid = Grid {
            lo: domain.lo,
            n: ncell,
            inv_size: Vec3::new(
                ncell[0] as f64 / ext[0],
                ncell[1] as f64 / ext[1],
                ncell[2] as f64 / ext[2],
            ),
            periodic: domain.periodic,
        };
        Cells {
            grid,
            large_limit,
            r_small_max,
            cell_size,
        }
    }

    fn count(&self) -> usize {
        self.grid.n.iter().product()
    }

    /// The largest contact distance of two binned spheres, [`NeighborList::
    /// bulk_contact_distance`].
    fn bulk_contact_distance(&self, particles: &Particles) -> f64 {
        let (a, b) = crate::particles::two_largest(
            particles
                .radius
                .iter()
                .copied()
                .filter(|&r| r <= self.large_limit),
        );
        a + b
    }
}

/// The skin of a pair of contact distance `contact` [m]: `skin`, and for a pair beyond the
/// bulk's contact distance `bulk` the skin times their ratio (see
/// [`NeighborList::bulk_contact_distance`]).
#[inline(always)]
pub(crate) fn pair_skin(skin: f64, contact: f64, bulk: f64) -> f64 {
    if contact > bulk {
        skin * (contact / bulk)
    } else {
        skin
    }
}

/// The largest neighbour cut-off of any pair of `particles`, contact distance plus its skin
/// ([`pair_skin`]) [m]: a periodic box must be more than twice it.
pub(crate) fn largest_cut_off(particles: &Particles, domain: &Domain, skin: f64) -> f64 {
    let (r_max, r_second) = particles.two_largest_radii();
    let contact = r_max + r_second;
    let bulk = Cells::of(particles, domain, skin).bulk_contact_distance(particles);
    contact + pair_skin(skin, contact, bulk)
}

/// The number of cells a build of `particles` in `domain` would bin them into, as a float
/// (so that an absurd box cannot overflow it): for callers that must refuse a build before
/// allocating it.
pub(crate) fn cell_count(particles: &Particles, domain: &Domain, skin: f64) -> f64 {
    let extent = domain.hi - domain.lo;
    let cells = Cells::of(particles, domain, skin);
    let size = cells.cell_size;
    [extent.x, extent.y, extent.z]
        .iter()
        .map(|e| (e / size).floor().max(1.0))
        .product()
}

/// Counting sort of the particles at `positions` by cell into `scratch.order` (old index
/// of each new place), with each cell's first place in `scratch.cell_start`.
fn sort_by_cell(positions: &[Vec3], cells: &Cells, scratch: &mut RebuildScratch) {
    // Counting sort by cell: stable, so the order is a function of the positions only.
    scratch.cell_of.clear();
    scratch.cell_of.extend(
        positions
            .iter()
            .map(|&x| cells.grid.index(cells.grid.coordinate(x)) as u32),
    );
    scratch.cell_start.clear();
    scratch.cell_start.resize(cells.count() + 1, 0);
    for &c in &scratch.cell_of {
        scratch.cell_start[c as usize + 1] += 1;
    }
    for c in 0..cells.count() {
        scratch.cell_start[c + 1] += scratch.cell_start[c];
    }
    scratch.order.clear();
    scratch.order.resize(positions.len(), 0);
    {
        let fill = &mut scratch.fill;
        fill.clone_from(&scratch.cell_start);
        for (i, &c) in scratch.cell_of.iter().enumerate() {
            scratch.order[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
    }
}

/// Every pair within its cut-off, r_i + r_j + skin, each under its smaller index, with the
/// periodic image the force loop will use: per chunk of particles in `scratch`'s
/// `chunk_entries`, `chunk_images` and `chunk_counts` (pairs per particle).
fn search_pairs(
    p: &Particles,
    cells: &Cells,
    domain: &Domain,
    skin: f64,
    bulk: f64,
    scratch: &mut RebuildScratch,
) {
    let n = p.len();
    let (grid, large_limit, r_small_max, cell_size) = (
        &cells.grid,
        cells.large_limit,
        cells.r_small_max,
        cells.cell_size,
    );
    let large: Vec<usize> = (0..n).filter(|&i| p.radius[i] > large_limit).collect();

    let n_chunks = n.div_ceil(CHUNK);
    scratch.chunk_entries.resize_with(n_chunks, Vec::new);
    scratch.chunk_images.resize_with(n_chunks, Vec::new);
    scratch.chunk_counts.resize_with(n_chunks, Vec::new);
    let cell_start = &scratch.cell_start;
    let is_large = |i: usize| p.radius[i] > large_limit;
    let shifts = domain.image_shifts();

    let (entries_all, images_all, counts_all) = (
        SharedMut::new(&mut scratch.chunk_entries),
        SharedMut::new(&mut scratch.chunk_images),
        SharedMut::new(&mut scratch.chunk_counts),
    );
    over_chunks(
        n_chunks,
        // Each thread's cell lists, reused over its chunks.
        <([Vec<usize>; 3], Vec<(usize, usize)>)>::default,
        |(around, x_runs), chunk| {
            // SAFETY: each chunk is worked on once per pass and owns its own lists.
            let (entries, images, counts) = unsafe {
                (
                    entries_all.element(chunk),
                    images_all.element(chunk),
                    counts_all.element(chunk),
                )
            };
            entries.clear();
            images.clear();
            counts.clear();
            for i in chunk_range(chunk, n) {
                let before = entries.len();
                let xi = p.position[i];
                let ri = p.radius[i];
                let frozen_i = !p.is_free(i);
                // Inlined into both loops below (a call per candidate cost a third of it).
                #[inline(always)]
                fn consider(
                    candidate: Candidate,
                    j: usize,
                    entries: &mut Vec<u32>,
                    images: &mut Vec<u8>,
                ) {
                    let Candidate {
                        i,
                        xi,
                        ri,
                        frozen_i,
                        p,
                        domain,
                        shifts,
                        skin,
                        bulk,
                    } = candidate;
                    if j <= i || (frozen_i && !p.is_free(j)) {
                        return;
                    }
                    let contact = ri + p.radius[j];
                    let cut = contact + pair_skin(skin, contact, bulk);
                    // The image and separation the force loop will use.
                    let raw = xi - p.position[j];
                    let image = domain.image_code(raw);
                    let r = raw + shifts[image as usize];
                    if r.length_squared() < cut * cut {
                        entries.push(j as u32);
                        images.push(image);
                    }
                }
                let candidate = Candidate {
                    i,
                    xi,
                    ri,
                    frozen_i,
                    p,
                    domain,
                    shifts: &shifts,
                    skin,
                    bulk,
                };
                let reach = if is_large(i) {
                    let contact = ri + r_small_max;
                    ((contact + pair_skin(skin, contact, bulk)) / cell_size).ceil() as usize
                } else {
                    1
                };
                let c = grid.coordinate(xi);
                for d in 0..3 {
                    grid.around(d, c[d], reach, &mut around[d]);
                }
                // Cells that follow each other along x are listed one after another: one
                // range of slots per run of them, not one short loop per cell.
                x_runs.clear();
                for &cx in &around[0] {
                    match x_runs.last_mut() {
                        Some((start, len)) if *start + *len == cx => *len += 1,
                        _ => x_runs.push((cx, 1)),
                    }
                }
                for &cz in &around[2] {
                    for &cy in &around[1] {
                        for &(cx, len) in x_runs.iter() {
                            let cell = grid.index([cx, cy, cz]);
                            // Slot s holds particle s: slots up to i hold no j > i.
                            let first = (cell_start[cell] as usize).max(i + 1);
                            for j in first..cell_start[cell + len] as usize {
                                if !is_large(j) {
                                    consider(candidate, j, entries, images);
                                }
                            }
                        }
                    }
                }
                for &j in &large {
                    consider(candidate, j, entries, images);
                }
                counts.push((entries.len() - before) as u32);
            }
        },
        |lists, _| lists,
    );
}

/// The list's CSR arrays from the chunks' pairs, with history, visit order and build gaps
/// reset for them.
fn assemble_entries(list: &mut NeighborList, scratch: &RebuildScratch) {
    let n: usize = scratch.chunk_counts.iter().map(Vec::len).sum();
    list.offsets.clear();
    list.offsets.reserve(n + 1);
    list.offsets.push(0);
    list.entries.clear();
    list.image.clear();
    for ((entries, images), counts) in scratch
        .chunk_entries
        .iter()
        .zip(&scratch.chunk_images)
        .zip(&scratch.chunk_counts)
    {
        for &c in counts {
            let last = *list.offsets.last().unwrap();
            list.offsets.push(last + c);
        }
        list.entries.extend_from_slice(entries);
        list.image.extend_from_slice(images);
    }
    places_in_chunk(&list.offsets, &mut list.entry_owner);
    list.history.clear();
    list.history
        .resize(list.entries.len(), [0.0; HISTORY_VALUES]);
    list.visit_order.clear();
    list.visit_order.resize(list.entries.len(), 0);
    list.build_gap.clear();
    list.build_gap.resize(list.entries.len(), 0.0);
}

/// Carries each touching pair's history over from the old list (left in `scratch`), and
/// sets each entry's build gap and the first visit order.
fn carry_history(
    p: &Particles,
    list: &mut NeighborList,
    domain: &Domain,
    layout: &HistoryLayout,
    scratch: &RebuildScratch,
    had_list: bool,
) {
    let n = p.len();
    let n_chunks = n.div_ceil(CHUNK);
    let shifts = domain.image_shifts();
    let bulk = list.bulk_contact_distance;
    // Carry the history over: new entry (i, j) is the old pair (old(i), old(j)), stored
    // under the smaller old index; seen from the other side, each value by its rule (ξ
    // changes sign). Then each entry's gap,
    // and the first visit order: touching pairs in list order, then the others by gap.
    {
        let old_index = |k: usize| scratch.order[k] as usize;
        let old_offsets = &scratch.old_offsets;
        let old_entries = &scratch.old_entries;
        let old_history = &scratch.old_history;
        let find = |owner: usize, other: usize| {
            (old_offsets[owner] as usize..old_offsets[owner + 1] as usize)
                .find(|&ok| old_entries[ok] == (other as u32 | TOUCHING))
        };
        let (offsets, image) = (&list.offsets, &list.image);
        let entries_out = SharedMut::new(&mut list.entries);
        let history_out = SharedMut::new(&mut list.history);
        let order_out = SharedMut::new(&mut list.visit_order);
        let gap_out = SharedMut::new(&mut list.build_gap);
        for_each_chunk(n_chunks, |chunk| {
            let particles = chunk_range(chunk, n);
            let base = offsets[particles.start] as usize;
            let range = base..offsets[particles.end] as usize;
            // SAFETY: chunks own disjoint particle ranges, hence disjoint entry ranges.
            let (entries, history, order, gap) = unsafe {
                (
                    entries_out.slice(range.clone()),
                    history_out.slice(range.clone()),
                    order_out.slice(range.clone()),
                    gap_out.slice(range),
                )
            };
            for i in particles {
                let oi = old_index(i);
                for k in offsets[i] as usize - base..offsets[i + 1] as usize - base {
                    let j = entries[k] as usize;
                    let r = (p.position[i] - p.position[j]) + shifts[image[base + k] as usize];
                    let contact = p.radius[i] + p.radius[j];
                    let apart = r.length() - contact;
                    // Beyond the bulk's contact distance the skin is wider: the gap is kept
                    // on the bulk's scale, so the force loop's test against the reach holds.
                    gap[k] = gap_below(if contact > bulk {
                        apart * (bulk / contact)
                    } else {
                        apart
                    });
                    if !had_list {
                        continue;
                    }
                    let oj = old_index(j);
                    let carried = if oi < oj {
                        find(oi, oj).map(|ok| old_history[ok])
                    } else {
                        find(oj, oi).map(|ok| layout.seen_from_other_side(old_history[ok]))
                    };
                    if let Some(carried) = carried {
                        entries[k] |= TOUCHING;
                        history[k] = carried;
                        // Touching at the last evaluation: looked at until it opens,
                        // whatever its gap now, so that its ξ is dropped when it does.
                        gap[k] = f32::NEG_INFINITY;
                    }
                }
            }
            let touching = |k: usize| entries[k] & TOUCHING != 0;
            let listed = (0..order.len()).filter(|&k| touching(k));
            let others = (0..order.len()).filter(|&k| !touching(k));
            for (o, k) in order.iter_mut().zip(listed.chain(others)) {
                *o = k as u32;
            }
            let apart = (0..order.len()).filter(|&k| touching(k)).count();
            order[apart..].sort_unstable_by(|&a, &b| {
                gap[a as usize].total_cmp(&gap[b as usize]).then(a.cmp(&b))
            });
        });
    }
}

/// The reverse index: for each particle the entries that name it as their j, in entry
/// order so that gathering is deterministic.
fn reverse_index(list: &mut NeighborList, n: usize, fill: &mut Vec<u32>) {
    list.reverse_offsets.clear();
    list.reverse_offsets.resize(n + 1, 0);
    for &e in &list.entries {
        list.reverse_offsets[(e & INDEX_MASK) as usize + 1] += 1;
    }
    for i in 0..n {
        list.reverse_offsets[i + 1] += list.reverse_offsets[i];
    }
    list.reverse_entries.clear();
    list.reverse_entries.resize(list.entries.len(), 0);
    {
        fill.clone_from(&list.reverse_offsets);
        for (k, &e) in list.entries.iter().enumerate() {
            let j = (e & INDEX_MASK) as usize;
            list.reverse_entries[fill[j] as usize] = k as u32;
            fill[j] += 1;
        }
    }
    places_in_chunk(&list.reverse_offsets, &mut list.reverse_owner);
}

/// What the rebuild rule and the force loop need of the build itself: the positions and
/// reference-flow velocities at the build, the walls' particles, the count.
fn record_build(particles: &Particles, list: &mut NeighborList, settings: &NeighborSettings) {
    let n = particles.len();
    list.pair_load.clear();
    list.pair_load.resize(list.entries.len(), PairLoad::ZERO);

    list.build_position.clone_from(&particles.position);
    list.build_flow_velocity.clear();
    match &settings.reference_flow {
        Some(flow) => particles
            .position
            .par_iter()
            .map(|x| flow.velocity(x.z))
            .collect_into_vec(&mut list.build_flow_velocity),
        None => list.build_flow_velocity.resize(n, 0.0),
    }
    list.age = 0.0;
    list.build_lipschitz = settings
        .reference_flow
        .as_ref()
        .map_or(0.0, ReferenceFlow::lipschitz);
    list.wall_particles.clear();
    list.wall_particles
        .extend((0..n as u32).filter(|&i| !particles.is_free(i as usize)));
    list.builds += 1;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bed with one intruder smaller than any bed sphere still bins the bed: none of its
    /// spheres is searched for directly, and the cells fit the largest of them.
    #[test]
    fn a_small_intruder_leaves_the_bed_binned() {
        let d = 5e-3;
        let mut p = Particles::default();
        for k in 0..200 {
            let r = d * (0.45 + 0.1 * (k as f64 / 199.0));
            let at = Vec3::new((k % 10) as f64, ((k / 10) % 10) as f64, (k / 100) as f64) * d;
            p.add_sphere(at, r, 2500.0, 0);
        }
        p.add_sphere(Vec3::splat(5.0 * d), 0.25 * d, 2500.0, 0);
        p.add_sphere(Vec3::splat(7.0 * d), 1.0 * d, 2500.0, 0);
        let domain = Domain {
            lo: Vec3::ZERO,
            hi: Vec3::splat(10.0 * d),
            periodic: [true, true, false],
        };
        let cells = Cells::of(&p, &domain, 0.2 * d);
        let large: Vec<f64> = p
            .radius
            .iter()
            .copied()
            .filter(|&r| r > cells.large_limit)
            .collect();
        assert_eq!(large, [1.0 * d]);
        assert!((cells.r_small_max - 0.55 * d).abs() < 1e-12 * d);
    }
}
