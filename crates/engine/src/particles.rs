use crate::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Marks a particle that is free (integrated), not part of a rigid wall.
pub const BODY_FREE: u32 = u32::MAX;

/// Per-particle data as structure of arrays. Index order changes when the
/// neighbour list sorts particles spatially; `id` stays with the particle.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Particles {
    /// Stable identity, unchanged by spatial sorting.
    pub id: Vec<u32>,
    /// Centre position [m]. Periodic coordinates are wrapped at each neighbour rebuild.
    pub position: Vec<Vec3>,
    /// Velocity [m/s].
    pub velocity: Vec<Vec3>,
    /// Angular velocity ω [rad/s].
    pub angular_velocity: Vec<Vec3>,
    /// Net force of the last step [N]: contacts plus the forcing's own forces, gravity excluded.
    pub force: Vec<Vec3>,
    /// Net torque of the last step [N m].
    pub torque: Vec<Vec3>,
    /// Radius r [m].
    pub radius: Vec<f64>,
    /// Mass m [kg] (nominal for frozen particles).
    pub mass: Vec<f64>,
    /// 1/m [1/kg]; zero for frozen (wall) particles.
    pub inv_mass: Vec<f64>,
    /// 1/I with I = 2/5 m r² [1/(kg m²)]; zero for frozen particles.
    pub inv_inertia: Vec<f64>,
    /// Index into the contact model's materials.
    pub material: Vec<u8>,
    /// Rigid body (wall) index, or [`BODY_FREE`].
    pub body: Vec<u32>,
    /// Id the next added particle gets.
    pub next_id: u32,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// The largest and the second largest radius [m]: their sum is the largest contact
    /// distance any pair can have.
    pub fn two_largest_radii(&self) -> (f64, f64) {
        two_largest(self.radius.iter().copied())
    }

    /// Adds a free sphere of density `density` [kg/m³]; returns its id.
    pub fn add_sphere(&mut self, position: Vec3, radius: f64, density: f64, material: u8) -> u32 {
        let mass = density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        self.push(position, radius, mass, material, BODY_FREE)
    }

    /// Adds a frozen sphere that moves with rigid body `body`; returns its id.
    pub fn add_frozen(
        &mut self,
        position: Vec3,
        radius: f64,
        density: f64,
        material: u8,
        body: u32,
    ) -> u32 {
        let mass = density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        self.push(position, radius, mass, material, body)
    }

    fn push(&mut self, position: Vec3, radius: f64, mass: f64, material: u8, body: u32) -> u32 {
        let id = self.next_id;
        self.next_id += 1;
        let free = body == BODY_FREE;
        self.id.push(id);
        self.position.push(position);
        self.velocity.push(Vec3::ZERO);
        self.angular_velocity.push(Vec3::ZERO);
        self.force.push(Vec3::ZERO);
        self.torque.push(Vec3::ZERO);
        self.radius.push(radius);
        self.mass.push(mass);
        self.inv_mass.push(if free { 1.0 / mass } else { 0.0 });
        self.inv_inertia.push(if free {
            1.0 / (0.4 * mass * radius * radius)
        } else {
            0.0
        });
        self.material.push(material);
        self.body.push(body);
        id
    }

    /// Current index of the particle with identity `id` (linear search: for set-up and samplers
    /// that cache it between rebuilds, not for per-pair work).
    pub fn index_of(&self, id: u32) -> Option<usize> {
        self.id.iter().position(|&x| x == id)
    }

    pub fn is_free(&self, i: usize) -> bool {
        self.body[i] == BODY_FREE
    }

    /// Keeps only the particles for which `keep(index)` is true, in order; ids are kept.
    pub fn retain(&mut self, keep: impl Fn(usize) -> bool) {
        let order: Vec<u32> = (0..self.len() as u32)
            .filter(|&i| keep(i as usize))
            .collect();
        self.permute(&order, &mut PermuteBuffers::default());
    }

    /// Reorders every array so that new index `k` holds old particle `order[k]`
    /// (particles missing from `order` are dropped). Each array swaps with a buffer of
    /// `buffers`, so that repeated reorderings reuse the same memory.
    pub(crate) fn permute(&mut self, order: &[u32], buffers: &mut PermuteBuffers) {
        fn apply<T: Copy + Send + Sync>(v: &mut Vec<T>, order: &[u32], tmp: &mut Vec<T>) {
            tmp.clear();
            order
                .par_iter()
                .map(|&o| v[o as usize])
                .collect_into_vec(tmp);
            std::mem::swap(v, tmp);
        }
        let b = buffers;
        apply(&mut self.position, order, &mut b.vectors);
        apply(&mut self.velocity, order, &mut b.vectors);
        apply(&mut self.angular_velocity, order, &mut b.vectors);
        apply(&mut self.force, order, &mut b.vectors);
        apply(&mut self.torque, order, &mut b.vectors);
        apply(&mut self.radius, order, &mut b.reals);
        apply(&mut self.mass, order, &mut b.reals);
        apply(&mut self.inv_mass, order, &mut b.reals);
        apply(&mut self.inv_inertia, order, &mut b.reals);
        apply(&mut self.id, order, &mut b.indices);
        apply(&mut self.body, order, &mut b.indices);
        apply(&mut self.material, order, &mut b.bytes);
    }
}

/// Working memory of [`Particles::permute`], one buffer per element type.
#[derive(Default)]
pub(crate) struct PermuteBuffers {
    vectors: Vec<Vec3>,
    reals: Vec<f64>,
    indices: Vec<u32>,
    bytes: Vec<u8>,
}

/// The largest and the second largest of `radii` (0 where there are fewer).
pub(crate) fn two_largest(radii: impl Iterator<Item = f64>) -> (f64, f64) {
    radii.fold(
        (0.0, 0.0),
        |(a, b), r| {
            if r > a {
                (r, a)
            } else {
                (a, b.max(r))
            }
        },
    )
}
