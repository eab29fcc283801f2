//! Synthetic profiles with fields known in closed form.
#![allow(dead_code)]

use segforce_samplers::{PointFields, Profile, SymmetricTensor, Vec3};

/// Packing fraction of the synthetic profiles.
pub const PACKING: f64 = 0.6;

/// A profile at `time` on bins of width `dz` from `z_lo`, with `u_x(z)`, `p(z)` (all of it
/// in the contact stress's zz) and `τ(z)` (as `σ_xz = −τ`), packing fraction [`PACKING`].
pub fn synthetic_profile(
    time: f64,
    z_lo: f64,
    dz: f64,
    bins: usize,
    u: impl Fn(f64) -> f64,
    p: impl Fn(f64) -> f64,
    tau: impl Fn(f64) -> f64,
) -> Profile {
    let z: Vec<f64> = (0..bins).map(|k| z_lo + (k as f64 + 0.5) * dz).collect();
    let points = z
        .iter()
        .map(|&z| {
            let mut stress = SymmetricTensor::default();
            stress.0[2] = p(z);
            stress.0[4] = -tau(z);
            PointFields {
                number_density: 1e7,
                mass_density: PACKING * 2500.0,
                packing_fraction: PACKING,
                velocity: Vec3::new(u(z), 0.0, 0.0),
                stress_contact: stress,
                ..Default::default()
            }
        })
        .collect();
    // The synthetic runs step 1e-5 s.
    let step = (time / 1e-5).round() as u64;
    Profile {
        time,
        step,
        z,
        points,
    }
}
