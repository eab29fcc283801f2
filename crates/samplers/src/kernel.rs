//! Kernel coarse-graining in z (Goldhirsch 2010; Weinhart, Thornton, Luding & Bokhove 2012;
//! the MercuryCG conventions), resolved in z only: the kernel `ψ(z)` is a normalized function
//! of height alone, i.e. the three-dimensional kernel integrated over the xy-plane of the box,
//! which divides every field by the area `A = L_x L_y`. At a height `z`:
//!
//! - number density `n = Σ_i ψ(z − z_i) / A`, bulk density `ρ = Σ_i m_i ψ(z − z_i) / A`,
//!   packing fraction `φ = Σ_i V_i ψ(z − z_i) / A`;
//! - velocity `V = (Σ_i m_i v_i ψ(z − z_i) / A) / ρ` (momentum over density);
//! - kinetic stress `Σ_i m_i (v_i − V(z)) ⊗ (v_i − V(z)) ψ(z − z_i) / A`, the fluctuation
//!   taken about the coarse-grained velocity at the field point;
//! - contact stress `Σ_pairs sym(r_ij ⊗ f_ij) ∫_0^1 ψ(z − z_j − s (z_i − z_j)) ds / A`:
//!   each contact's stress spread along its branch with the line integral of the kernel,
//!   which in z alone is exact in closed form, `[Ψ(z − z_j) − Ψ(z − z_i)] / (z_i − z_j)` with
//!   `Ψ` the kernel's cumulative integral (no midpoint approximation). A contact with a wall
//!   particle spreads along the branch from the contact point to the free particle's centre
//!   only (Weinhart et al. 2012), so that no stress is put inside the wall.
//!
//! Only free particles count, as in the binned profiles.

use std::fmt;
use std::str::FromStr;

use segforce_engine::{System, Vec3};
use serde::{Deserialize, Serialize};

use crate::profile::{per_mass, PointFields, Profile};
use crate::tensor::SymmetricTensor;
use crate::{branch_stress, recorded_contacts, sphere_volume, xy_area, SamplerError};

/// Distance, in standard deviations, beyond which a Gaussian kernel is taken as zero
/// (`ψ(8w)/ψ(0) = e^{−32} ≈ 1e-14`).
const GAUSSIAN_REACH: f64 = 8.0;

/// A coarse-graining kernel in z, normalized to `∫ ψ dz = 1` [ψ in 1/m].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kernel {
    /// `ψ(z) = exp(−z²/2w²) / (sqrt(2π) w)`, with `width` the standard deviation `w` [m].
    Gaussian { width: f64 },
    /// Lucy's polynomial `ψ(z) = 5/(4c) (1 + 3|z|/c)(1 − |z|/c)³` for `|z| < c`, zero beyond,
    /// with `cutoff` the support radius `c` [m] (its standard deviation is `c sqrt(2/21)`).
    Lucy { cutoff: f64 },
}

impl Kernel {
    /// `ψ(z)` [1/m].
    pub fn density(&self, z: f64) -> f64 {
        match *self {
            Kernel::Gaussian { width } => {
                let s = z / width;
                (-0.5 * s * s).exp() / ((2.0 * std::f64::consts::PI).sqrt() * width)
            }
            Kernel::Lucy { cutoff } => {
                let r = z.abs() / cutoff;
                if r < 1.0 {
                    1.25 / cutoff * (1.0 + 3.0 * r) * (1.0 - r).powi(3)
                } else {
                    0.0
                }
            }
        }
    }

    /// `Ψ(z) = ∫_{−∞}^z ψ(s) ds` [-].
    pub fn cumulative(&self, z: f64) -> f64 {
        match *self {
            Kernel::Gaussian { width } => 0.5 * libm::erfc(-z / (width * std::f64::consts::SQRT_2)),
            Kernel::Lucy { cutoff } => {
                let r = (z.abs() / cutoff).min(1.0);
                // ∫_0^r (1 + 3t)(1 − t)³ dt = r − 2r³ + 2r⁴ − 3r⁵/5, which is 2/5 at r = 1.
                let half = 1.25 * (r - 2.0 * r.powi(3) + 2.0 * r.powi(4) - 0.6 * r.powi(5));
                0.5 + half.copysign(z)
            }
        }
    }

    /// Distance beyond which `ψ` is zero, or negligible for the Gaussian [m].
    pub fn reach(&self) -> f64 {
        match *self {
            Kernel::Gaussian { width } => GAUSSIAN_REACH * width,
            Kernel::Lucy { cutoff } => cutoff,
        }
    }

    fn size(&self) -> f64 {
        match *self {
            Kernel::Gaussian { width } => width,
            Kernel::Lucy { cutoff } => cutoff,
        }
    }
}

/// `gauss:W` or `lucy:C`, lengths in metres.
impl fmt::Display for Kernel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Kernel::Gaussian { width } => write!(f, "gauss:{width}"),
            Kernel::Lucy { cutoff } => write!(f, "lucy:{cutoff}"),
        }
    }
}

impl FromStr for Kernel {
    type Err = SamplerError;

    /// Parses `gauss:W` (standard deviation W [m]) or `lucy:C` (cutoff C [m]).
    fn from_str(text: &str) -> Result<Self, SamplerError> {
        let bad = || {
            SamplerError::Invalid(format!(
                "kernel '{text}' is not gauss:W or lucy:C with a positive length in metres"
            ))
        };
        let (name, length) = text.split_once(':').ok_or_else(bad)?;
        let length: f64 = length.trim().parse().map_err(|_| bad())?;
        if !(length > 0.0 && length.is_finite()) {
            return Err(bad());
        }
        match name.trim() {
            "gauss" | "gaussian" => Ok(Kernel::Gaussian { width: length }),
            "lucy" => Ok(Kernel::Lucy { cutoff: length }),
            _ => Err(bad()),
        }
    }
}

/// Running sums of one height.
#[derive(Clone, Copy, Default)]
struct Sums {
    number: f64,
    mass: f64,
    solid: f64,
    momentum: Vec3,
    second_moment: SymmetricTensor,
    contact: SymmetricTensor,
}

/// The kernel-coarse-grained profile of the system's current state at `heights` [m]
/// (strictly increasing). See the module docs for the fields; contact forces are needed as
/// for [`crate::depth_profile`].
pub fn kernel_profile(
    system: &System,
    kernel: &Kernel,
    heights: &[f64],
) -> Result<Profile, SamplerError> {
    if !(kernel.size() > 0.0 && kernel.size().is_finite()) {
        return Err(SamplerError::Invalid(format!(
            "kernel {kernel} needs a positive width"
        )));
    }
    if heights.is_empty()
        || heights.iter().any(|z| !z.is_finite())
        || heights.windows(2).any(|w| w[1] <= w[0])
    {
        return Err(SamplerError::Invalid(
            "kernel profile heights must be finite and strictly increasing".into(),
        ));
    }
    let contacts = recorded_contacts(system);
    let p = &system.particles;
    let reach = kernel.reach();
    // Heights within the kernel's reach of [lo, hi].
    let near = |lo: f64, hi: f64| {
        heights.partition_point(|&h| h < lo - reach)..heights.partition_point(|&h| h <= hi + reach)
    };
    let mut sums = vec![Sums::default(); heights.len()];
    for i in (0..p.len()).filter(|&i| p.is_free(i)) {
        let (z, m, v) = (p.position[i].z, p.mass[i], p.velocity[i]);
        let vv = SymmetricTensor::symmetric_outer(v, v);
        for g in near(z, z) {
            let w = kernel.density(heights[g] - z);
            let s = &mut sums[g];
            s.number += w;
            s.mass += m * w;
            s.solid += sphere_volume(p.radius[i]) * w;
            s.momentum += m * w * v;
            s.second_moment += (m * w) * vv;
        }
    }
    // Spreads `tensor` along the branch from height `from` to height `to`.
    let mut spread = |from: f64, to: f64, tensor: SymmetricTensor| {
        let dz = to - from;
        for g in near(from.min(to), from.max(to)) {
            let h = heights[g];
            let weight = if dz.abs() > 1e-9 * kernel.size() {
                (kernel.cumulative(h - from) - kernel.cumulative(h - to)) / dz
            } else {
                kernel.density(h - 0.5 * (from + to))
            };
            sums[g].contact += weight * tensor;
        }
    };
    for b in contacts.iter().filter_map(|c| branch_stress(system, c)) {
        spread(b.from, b.to, b.tensor);
    }
    let area = xy_area(system);
    let points = sums
        .iter()
        .map(|s| {
            let mass_density = s.mass / area;
            let velocity = if s.mass > 0.0 {
                s.momentum / s.mass
            } else {
                Vec3::ZERO
            };
            let stress_kinetic = (1.0 / area) * s.second_moment
                + (-mass_density) * SymmetricTensor::symmetric_outer(velocity, velocity);
            PointFields {
                number_density: s.number / area,
                mass_density,
                packing_fraction: s.solid / area,
                velocity,
                fluctuation: per_mass(stress_kinetic, mass_density),
                stress_kinetic,
                stress_contact: (1.0 / area) * s.contact,
            }
        })
        .collect();
    Ok(Profile {
        time: system.time(),
        step: system.step,
        z: heights.to_vec(),
        points,
    })
}
