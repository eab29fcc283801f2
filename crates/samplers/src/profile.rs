//! Depth profiles: the flow's fields as functions of the height z, each snapshot on its own.
//!
//! Binned profiles follow the paper (§2.3) and Silbert et al. (2001): bins of width `Δz`
//! spanning the xy-plane of the box, each particle counted in the bin of its centre, the
//! intruder included. Only free particles count: a wall (frozen) particle adds no mass,
//! volume, momentum or kinetic stress. Per bin of volume `V = L_x L_y Δz`:
//!
//! - packing fraction `φ = Σ_i (π d_i³/6) / V` (the volume of the particles whose centres
//!   lie in the bin, the paper's convention, so a sphere cut by a bin face counts whole);
//! - mean velocity `u = Σ m_i v_i / Σ m_i` (mass-weighted);
//! - stress, compressive-positive (docs/measurement.md §2),
//!   `σ = (1/V) [Σ_i m_i v'_i ⊗ v'_i + Σ_contacts w_k sym(r_ij ⊗ f_ij)]`, with `v' = v − u`
//!   relative to the bin's mean velocity, `r_ij = x_i − x_j`, `f_ij` the force on i from j,
//!   and `w_k` the fraction of the branch from `z_j` to `z_i` that lies in the bin (the
//!   Irving–Kirkwood line integral with a top-hat kernel; a wall contact spans the branch
//!   from its contact point to the free particle, as in [`crate::kernel_profile`]). So the
//!   contact stress of a bin is exactly the bin average of the force per area across the
//!   horizontal planes through it, and its gradient balances the weight (`∂p/∂z = −φ ρ g`)
//!   without the layering near walls showing up as a stress that splitting a contact
//!   between the two particles' bins would give. Kinetic and contact parts are kept apart.
//!
//! With `v'` taken about the bin mean, the mean shear across a bin (`γ̇ Δz`) counts as
//! fluctuation in the kinetic part; in dense flows that part is a few per cent of the
//! contact part, so this is the usual convention rather than an error worth correcting.

use segforce_engine::{System, Vec3};
use serde::{Deserialize, Serialize};

use crate::tensor::{SymmetricTensor, COMPONENTS};
use crate::{branch_stress, recorded_contacts, sphere_volume, xy_area, SamplerError};

/// Fields at one height of a depth profile (SI units).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointFields {
    /// Number density `n` of particle centres [1/m³] (a bin's count is `n V`).
    pub number_density: f64,
    /// Bulk density `Σ m / V` [kg/m³].
    pub mass_density: f64,
    /// Packing fraction `φ = Σ V_p / V` [-].
    pub packing_fraction: f64,
    /// Mass-weighted mean velocity `u = Σ m v / Σ m` [m/s]; zero where there is no mass.
    pub velocity: Vec3,
    /// Mass-weighted velocity fluctuations `⟨v' ⊗ v'⟩ = Σ m v' ⊗ v' / Σ m` [m²/s²].
    pub fluctuation: SymmetricTensor,
    /// Kinetic stress `Σ m v' ⊗ v' / V` [Pa], compressive-positive.
    pub stress_kinetic: SymmetricTensor,
    /// Contact stress `Σ ½ r_ij ⊗ f_ij / V` [Pa] (symmetric part), compressive-positive.
    pub stress_contact: SymmetricTensor,
}

/// Number of scalar values in [`PointFields`], the columns of a profile table.
pub const FIELD_COUNT: usize = 24;

/// Name and unit of each scalar of [`PointFields::to_values`], in that order.
pub fn field_names() -> [(String, &'static str); FIELD_COUNT] {
    let mut names: Vec<(String, &'static str)> = vec![
        ("number_density".into(), "1/m^3"),
        ("mass_density".into(), "kg/m^3"),
        ("packing_fraction".into(), "1"),
    ];
    names.extend(["x", "y", "z"].map(|c| (format!("velocity_{c}"), "m/s")));
    for (prefix, unit) in [
        ("fluctuation", "m^2/s^2"),
        ("stress_kinetic", "Pa"),
        ("stress_contact", "Pa"),
    ] {
        names.extend(COMPONENTS.map(|c| (format!("{prefix}_{c}"), unit)));
    }
    names.try_into().expect("FIELD_COUNT names")
}

impl PointFields {
    /// Total stress `σ` [Pa], kinetic plus contact.
    pub fn stress(&self) -> SymmetricTensor {
        self.stress_kinetic + self.stress_contact
    }

    /// The scalars in the order of [`field_names`].
    pub fn to_values(&self) -> [f64; FIELD_COUNT] {
        let mut v = [0.0; FIELD_COUNT];
        v[0] = self.number_density;
        v[1] = self.mass_density;
        v[2] = self.packing_fraction;
        v[3..6].copy_from_slice(&self.velocity.to_array());
        v[6..12].copy_from_slice(&self.fluctuation.0);
        v[12..18].copy_from_slice(&self.stress_kinetic.0);
        v[18..24].copy_from_slice(&self.stress_contact.0);
        v
    }

    /// The inverse of [`PointFields::to_values`].
    pub fn from_values(v: &[f64; FIELD_COUNT]) -> Self {
        let tensor = |k: usize| SymmetricTensor(v[k..k + 6].try_into().expect("6 components"));
        PointFields {
            number_density: v[0],
            mass_density: v[1],
            packing_fraction: v[2],
            velocity: Vec3::new(v[3], v[4], v[5]),
            fluctuation: tensor(6),
            stress_kinetic: tensor(12),
            stress_contact: tensor(18),
        }
    }
}

/// One snapshot's depth profile: fields at heights `z[k]`, increasing.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// Simulated time of the snapshot [s].
    pub time: f64,
    /// Its step: an exact key to join tables on.
    pub step: u64,
    /// Heights [m]: bin centres, or a kernel profile's grid points.
    pub z: Vec<f64>,
    /// Fields at each height.
    pub points: Vec<PointFields>,
}

impl Profile {
    /// The profile that bins `factor` times wider (from the same lower edge) would have
    /// measured, computed exactly from this one; bins left over at the top are dropped.
    ///
    /// Densities, packing fraction and contact stress are volume averages, so they average;
    /// the velocity averages with the mass as weight; the kinetic stress of the wide bin is
    /// taken about its own mean velocity `U`, which adds `ρ_k (u_k − U) ⊗ (u_k − U)` of each
    /// narrow bin to its own kinetic stress.
    pub fn coarsen(&self, factor: usize) -> Profile {
        assert!(factor > 0, "coarsening factor must be positive");
        if factor == 1 {
            return self.clone();
        }
        let groups = self.points.len() / factor;
        let mut z = Vec::with_capacity(groups);
        let mut points = Vec::with_capacity(groups);
        for g in 0..groups {
            let range = g * factor..(g + 1) * factor;
            let narrow = &self.points[range.clone()];
            let mean =
                |f: &dyn Fn(&PointFields) -> f64| narrow.iter().map(f).sum::<f64>() / factor as f64;
            let mass_density = mean(&|p| p.mass_density);
            let velocity = if mass_density > 0.0 {
                narrow
                    .iter()
                    .map(|p| p.mass_density * p.velocity)
                    .sum::<Vec3>()
                    / (factor as f64 * mass_density)
            } else {
                Vec3::ZERO
            };
            let mut stress_kinetic = SymmetricTensor::default();
            let mut stress_contact = SymmetricTensor::default();
            for p in narrow {
                let du = p.velocity - velocity;
                stress_kinetic +=
                    p.stress_kinetic + p.mass_density * SymmetricTensor::symmetric_outer(du, du);
                stress_contact += p.stress_contact;
            }
            let stress_kinetic = (1.0 / factor as f64) * stress_kinetic;
            z.push(self.z[range].iter().sum::<f64>() / factor as f64);
            points.push(PointFields {
                number_density: mean(&|p| p.number_density),
                mass_density,
                packing_fraction: mean(&|p| p.packing_fraction),
                velocity,
                fluctuation: per_mass(stress_kinetic, mass_density),
                stress_kinetic,
                stress_contact: (1.0 / factor as f64) * stress_contact,
            });
        }
        Profile {
            time: self.time,
            step: self.step,
            z,
            points,
        }
    }
}

/// `tensor / density`, zero where there is no mass.
pub(crate) fn per_mass(tensor: SymmetricTensor, density: f64) -> SymmetricTensor {
    if density > 0.0 {
        (1.0 / density) * tensor
    } else {
        SymmetricTensor::default()
    }
}

/// Bins of width `Δz` from `z_lo` up, spanning the box in x and y.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BinGrid {
    /// Lower edge of the lowest bin [m].
    pub z_lo: f64,
    /// Bin width `Δz` [m].
    pub width: f64,
    /// Number of bins.
    pub count: usize,
}

impl BinGrid {
    /// As many whole bins of `width` as fit in `[z_lo, z_hi]` (a remainder below 1e-9 of a
    /// bin counts as a whole bin, so that `z_hi − z_lo = n Δz` in floating point gives n).
    pub fn spanning(z_lo: f64, z_hi: f64, width: f64) -> Result<Self, SamplerError> {
        let valid = width > 0.0 && width.is_finite() && z_hi > z_lo && z_lo.is_finite();
        if !valid {
            return Err(SamplerError::Invalid(format!(
                "bins need width > 0 and z_hi > z_lo, got width {width} m over [{z_lo}, {z_hi}] m"
            )));
        }
        let count = ((z_hi - z_lo) / width + 1e-9).floor() as usize;
        if count == 0 {
            return Err(SamplerError::Invalid(format!(
                "no bin of width {width} m fits in [{z_lo}, {z_hi}] m"
            )));
        }
        Ok(BinGrid { z_lo, width, count })
    }

    /// Upper edge of the highest bin [m].
    pub fn z_hi(&self) -> f64 {
        self.z_lo + self.count as f64 * self.width
    }

    /// Centre of bin `k` [m].
    pub fn centre(&self, k: usize) -> f64 {
        self.z_lo + (k as f64 + 0.5) * self.width
    }

    /// The bin holding height `z`, if any (a bin holds its lower face, not its upper one).
    pub fn bin_of(&self, z: f64) -> Option<usize> {
        let k = ((z - self.z_lo) / self.width).floor();
        (k >= 0.0 && k < self.count as f64).then_some(k as usize)
    }
}

/// The binned depth profile of the system's current state (see the module docs).
///
/// Needs the contact forces of the last step (`System::recorded_contacts`); an error says
/// so when the engine recorded none.
pub fn depth_profile(system: &System, grid: &BinGrid) -> Result<Profile, SamplerError> {
    let contacts = recorded_contacts(system);
    let p = &system.particles;
    let volume = xy_area(system) * grid.width;
    let n = grid.count;
    let mut count = vec![0.0; n];
    let mut mass = vec![0.0; n];
    let mut solid = vec![0.0; n];
    let mut momentum = vec![Vec3::ZERO; n];
    let bin: Vec<Option<usize>> = (0..p.len())
        .map(|i| p.is_free(i).then(|| grid.bin_of(p.position[i].z)).flatten())
        .collect();
    for (i, k) in bin.iter().enumerate() {
        if let Some(k) = *k {
            count[k] += 1.0;
            mass[k] += p.mass[i];
            solid[k] += sphere_volume(p.radius[i]);
            momentum[k] += p.mass[i] * p.velocity[i];
        }
    }
    let velocity: Vec<Vec3> = (0..n)
        .map(|k| {
            if mass[k] > 0.0 {
                momentum[k] / mass[k]
            } else {
                Vec3::ZERO
            }
        })
        .collect();
    let mut kinetic = vec![SymmetricTensor::default(); n];
    for (i, k) in bin.iter().enumerate() {
        if let Some(k) = *k {
            let v = p.velocity[i] - velocity[k];
            kinetic[k] += p.mass[i] * SymmetricTensor::symmetric_outer(v, v);
        }
    }
    let mut contact = vec![SymmetricTensor::default(); n];
    for b in contacts.iter().filter_map(|c| branch_stress(system, c)) {
        let (lo, hi) = (b.from.min(b.to), b.from.max(b.to));
        let length = hi - lo;
        if length <= 1e-9 * grid.width {
            if let Some(k) = grid.bin_of(lo) {
                contact[k] += b.tensor;
            }
            continue;
        }
        // The bins the branch crosses, each with the length of branch inside it.
        let first = ((lo - grid.z_lo) / grid.width).floor().max(0.0) as usize;
        let last = (((hi - grid.z_lo) / grid.width).floor() as usize).min(n.saturating_sub(1));
        for (k, bin_stress) in contact.iter_mut().enumerate().take(last + 1).skip(first) {
            let bin_lo = grid.z_lo + k as f64 * grid.width;
            let inside = hi.min(bin_lo + grid.width) - lo.max(bin_lo);
            if inside > 0.0 {
                *bin_stress += (inside / length) * b.tensor;
            }
        }
    }
    let points = (0..n)
        .map(|k| {
            let stress_kinetic = (1.0 / volume) * kinetic[k];
            PointFields {
                number_density: count[k] / volume,
                mass_density: mass[k] / volume,
                packing_fraction: solid[k] / volume,
                velocity: velocity[k],
                fluctuation: per_mass(stress_kinetic, mass[k] / volume),
                stress_kinetic,
                stress_contact: (1.0 / volume) * contact[k],
            }
        })
        .collect();
    Ok(Profile {
        time: system.time(),
        step: system.step,
        z: (0..n).map(|k| grid.centre(k)).collect(),
        points,
    })
}
