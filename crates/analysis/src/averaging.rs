//! Averaged depth profiles and their gradients, after the paper's §2.3: each snapshot's
//! binned profile is smoothed with a moving average over `N` equally weighted bins
//! (default 5), the snapshots of the window are averaged, and gradients are taken by
//! central differences. Smoothing and time averaging are both linear, so they commute:
//! the time average is taken first, which gives the same numbers with less work.
//!
//! Derived columns (docs/measurement.md §5; z up):
//! - `p = σ_zz` and `τ = −σ_xz`, from the total (kinetic plus contact) compressive-positive
//!   stress. The sign of `τ`: in a flow with `γ̇ = ∂u/∂z > 0` the layers above drag those
//!   below forward, so the compressive-positive `σ_xz` is negative there; `τ = −σ_xz` is
//!   the shear stress that is positive with `γ̇` and gives `μ = τ/p > 0` to compare with
//!   `μ(I)` (`τ = σ_xz` holds in the tensile-positive convention; docs/measurement.md §5);
//! - `γ̇ = ∂u_x/∂z`, `∂γ̇/∂z`, `∂p/∂z`, `∂τ/∂z` by central differences
//!   `(f_{k+1} − f_{k−1}) / 2Δz`, and at the two end bins the second-order one-sided
//!   `(∓3 f_0 ± 4 f_1 ∓ f_2) / 2Δz`, so a linear or parabolic profile is differentiated
//!   exactly in every bin;
//! - `I = |γ̇| d sqrt(ρ/p)` (a rate of deformation, whatever the shear's sense) and
//!   `μ = τ/p` (NaN where `p ≤ 0`).
//!
//! The edges. The moving average keeps its window symmetric: bin `k` averages over
//! `min(h, k, n − 1 − k)` bins on each side (`h = (N − 1)/2`), so the end bins are not
//! smoothed at all. A linear profile is left exactly as it is everywhere. A parabolic
//! `u = C z²/2` gains the constant `C Δz² h(h+1)/6` where the window is whole, which no
//! derivative sees, but a smaller constant within `h` bins of an end: `γ̇` is then off in
//! the `h + 1` bins nearest each end and `∂γ̇/∂z` in the `h + 2` nearest, the number
//! [`AveragedProfile::edge_bins`] gives. The kernel alternative weights the bins with the kernel's
//! integral over each, renormalized where the kernel reaches past the profile's ends, and
//! is biased there in the same way.

use segforce_samplers::{Kernel, PointFields, Profile, FIELD_COUNT};
use serde::{Deserialize, Serialize};

use crate::AnalysisError;

/// How each snapshot's profile is smoothed in z.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Smoothing {
    /// Moving average over `bins` equally weighted bins (odd; 1 leaves the profile as is).
    MovingAverage { bins: usize },
    /// Bins weighted by the kernel's integral over each.
    Kernel(Kernel),
}

impl Default for Smoothing {
    /// The paper's five-bin moving average.
    fn default() -> Self {
        Smoothing::MovingAverage { bins: 5 }
    }
}

impl std::fmt::Display for Smoothing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Smoothing::MovingAverage { bins } => write!(f, "moving average over {bins} bins"),
            Smoothing::Kernel(kernel) => write!(f, "kernel {kernel}"),
        }
    }
}

/// The time-averaged, smoothed profile with its derived columns, all at heights `z`.
#[derive(Clone, Debug, PartialEq)]
pub struct AveragedProfile {
    /// Heights [m] (bin centres).
    pub z: Vec<f64>,
    /// Whether each bin is in the bed (below the lid or the free surface); every value of
    /// the others is NaN.
    pub in_bed: Vec<bool>,
    /// The bed's top [m]: the lid's mean plane, or the top of the free surface's bin.
    pub bed_top: f64,
    /// Averaged fields.
    pub fields: Vec<PointFields>,
    /// `p = σ_zz` [Pa].
    pub pressure: Vec<f64>,
    /// `τ = −σ_xz` [Pa].
    pub shear_stress: Vec<f64>,
    /// `γ̇ = ∂u_x/∂z` [1/s].
    pub shear_rate: Vec<f64>,
    /// `∂γ̇/∂z` [1/(m s)].
    pub shear_rate_gradient: Vec<f64>,
    /// `∂p/∂z` [Pa/m].
    pub pressure_gradient: Vec<f64>,
    /// `∂τ/∂z` [Pa/m].
    pub shear_stress_gradient: Vec<f64>,
    /// `I = |γ̇| d sqrt(ρ/p)` [-].
    pub inertial_number: Vec<f64>,
    /// `μ = τ/p` [-].
    pub friction: Vec<f64>,
    /// Snapshots averaged.
    pub snapshots: usize,
    /// Bins at each end where smoothing and differencing are not exact for a curved
    /// profile: the smoothing's half-width plus 2.
    pub edge_bins: usize,
}

/// Local values by linear interpolation at `z` [m]; `None` outside the profile.
pub fn interpolate(heights: &[f64], values: &[f64], z: f64) -> Option<f64> {
    let n = heights.len();
    if n < 2 || !(heights[0]..=heights[n - 1]).contains(&z) {
        return None;
    }
    let k = heights.partition_point(|&h| h <= z).clamp(1, n - 1);
    let w = (z - heights[k - 1]) / (heights[k] - heights[k - 1]);
    Some(values[k - 1] + w * (values[k] - values[k - 1]))
}

/// Second-order gradient on the uniform grid of spacing `dz` (at least 3 points).
pub fn gradient(values: &[f64], dz: f64) -> Vec<f64> {
    let n = values.len();
    (0..n)
        .map(|k| match k {
            0 => (-3.0 * values[0] + 4.0 * values[1] - values[2]) / (2.0 * dz),
            k if k == n - 1 => (3.0 * values[k] - 4.0 * values[k - 1] + values[k - 2]) / (2.0 * dz),
            k => (values[k + 1] - values[k - 1]) / (2.0 * dz),
        })
        .collect()
}

/// Each bin's smoothing weights: (bin, weight) pairs that add up to 1.
type WeightRows = Vec<Vec<(usize, f64)>>;

/// Row-normalized smoothing weights of the `n` bins at heights `z` (spacing `dz`), and
/// the smoothing's half-width in bins.
fn smoothing_weights(
    smoothing: &Smoothing,
    z: &[f64],
    dz: f64,
) -> Result<(WeightRows, usize), AnalysisError> {
    let n = z.len();
    match *smoothing {
        Smoothing::MovingAverage { bins } => {
            if bins % 2 == 0 {
                return Err(AnalysisError::Invalid(format!(
                    "the moving average needs an odd number of bins, got {bins}"
                )));
            }
            if bins > n {
                return Err(AnalysisError::Invalid(format!(
                    "a moving average over {bins} bins is wider than the profile's {n} bins"
                )));
            }
            let half = bins / 2;
            let rows = (0..n)
                .map(|k| {
                    let h = half.min(k).min(n - 1 - k);
                    let w = 1.0 / (2 * h + 1) as f64;
                    (k - h..=k + h).map(|j| (j, w)).collect()
                })
                .collect();
            Ok((rows, half))
        }
        Smoothing::Kernel(kernel) => {
            let rows = (0..n)
                .map(|k| {
                    let row: Vec<(usize, f64)> = (0..n)
                        .map(|j| {
                            let (lo, hi) = (z[j] - 0.5 * dz - z[k], z[j] + 0.5 * dz - z[k]);
                            (j, kernel.cumulative(hi) - kernel.cumulative(lo))
                        })
                        .filter(|&(_, w)| w > 0.0)
                        .collect();
                    let total: f64 = row.iter().map(|(_, w)| w).sum();
                    row.into_iter().map(|(j, w)| (j, w / total)).collect()
                })
                .collect();
            Ok((rows, (kernel.reach() / dz).ceil() as usize))
        }
    }
}

/// The last bin of the bed (the bins start at the bottom wall's plane): the last wholly
/// below `top` (the lid's mean plane [m]) or, without a lid, the last before the packing
/// fraction first falls below half its largest value (the free surface).
fn last_bed_bin(mean: &[[f64; FIELD_COUNT]], z: &[f64], dz: f64, top: Option<f64>) -> usize {
    let n = z.len();
    let last = match top {
        Some(top) => (0..n).rev().find(|&k| z[k] + 0.5 * dz <= top),
        None => {
            let phi: Vec<f64> = mean
                .iter()
                .map(|m| PointFields::from_values(m).packing_fraction)
                .collect();
            let densest = phi.iter().copied().fold(0.0, f64::max);
            let peak = phi.iter().position(|&f| f == densest).unwrap_or(0);
            Some(
                (peak..n)
                    .find(|&k| phi[k] < 0.5 * densest)
                    .map_or(n - 1, |k| k.saturating_sub(1)),
            )
        }
    };
    last.unwrap_or(0)
}

/// The time average of snapshots of one bin grid, accumulated one snapshot at a time in the
/// order given: each snapshot's values divided by the known count `snapshots` and added, so
/// that a stream gives the bits a slice does.
#[derive(Clone, Debug)]
pub struct TimeMean {
    z: Vec<f64>,
    first_time: f64,
    snapshots: usize,
    added: usize,
    mean: Vec<[f64; FIELD_COUNT]>,
}

impl TimeMean {
    /// An empty mean of `snapshots` snapshots to come.
    pub fn new(snapshots: usize) -> Self {
        TimeMean {
            z: Vec::new(),
            first_time: f64::NAN,
            snapshots,
            added: 0,
            mean: Vec::new(),
        }
    }

    /// Adds one snapshot; its heights must be the first one's.
    pub fn add(&mut self, profile: &Profile) -> Result<(), AnalysisError> {
        if self.added == 0 {
            self.z = profile.z.clone();
            self.first_time = profile.time;
            self.mean = vec![[0.0; FIELD_COUNT]; profile.z.len()];
        } else if profile.z != self.z {
            return Err(AnalysisError::Invalid(format!(
                "the snapshot at t = {} s has other heights than the first",
                profile.time
            )));
        }
        for (m, point) in self.mean.iter_mut().zip(&profile.points) {
            for (a, b) in m.iter_mut().zip(point.to_values()) {
                *a += b / self.snapshots as f64;
            }
        }
        self.added += 1;
        Ok(())
    }
}

/// Averages `profiles` (same heights, uniformly spaced, at least 3) over time, smooths in z
/// and derives the columns above, for a bed of diameter `d` [m] and density `ρ` [kg/m³]
/// whose top is the lid's mean plane `top` [m] (None: a free surface, found from the
/// packing). Smoothing and differences stay within the bed's bins; every value beyond them
/// is NaN.
pub fn average_profiles(
    profiles: &[Profile],
    smoothing: &Smoothing,
    bed_diameter: f64,
    bed_density: f64,
    top: Option<f64>,
) -> Result<AveragedProfile, AnalysisError> {
    let mut mean = TimeMean::new(profiles.len());
    for profile in profiles {
        mean.add(profile)?;
    }
    derive(&mean, smoothing, bed_diameter, bed_density, top)
}

/// [`average_profiles`] of the snapshots accumulated in `mean`.
pub fn derive(
    mean: &TimeMean,
    smoothing: &Smoothing,
    bed_diameter: f64,
    bed_density: f64,
    top: Option<f64>,
) -> Result<AveragedProfile, AnalysisError> {
    if mean.added == 0 {
        return Err(AnalysisError::Invalid(
            "no profile snapshot in the window".into(),
        ));
    }
    debug_assert_eq!(
        mean.added, mean.snapshots,
        "a mean of every snapshot it expects"
    );
    let z = mean.z.clone();
    let n = z.len();
    if n < 3 {
        return Err(AnalysisError::Invalid(format!(
            "profiles need at least 3 bins to differentiate, got {n}"
        )));
    }
    let dz = (z[n - 1] - z[0]) / (n - 1) as f64;
    if !(dz.is_finite() && dz > 0.0) || z.windows(2).any(|w| ((w[1] - w[0]) - dz).abs() > 1e-6 * dz)
    {
        return Err(AnalysisError::Invalid(
            "profile heights are not uniformly spaced".into(),
        ));
    }
    let mean_snapshots = mean.added;
    let mean = &mean.mean;
    let hi = last_bed_bin(mean, &z, dz, top);
    let bed = hi + 1;
    if bed < 3 {
        return Err(AnalysisError::Invalid(format!(
            "the bed spans {bed} bins of the profile, too few to differentiate"
        )));
    }
    let (weights, half_width) = smoothing_weights(smoothing, &z[..=hi], dz)?;
    let mut fields = vec![PointFields::from_values(&[f64::NAN; FIELD_COUNT]); n];
    for (k, row) in weights.iter().enumerate() {
        let mut v = [0.0; FIELD_COUNT];
        for &(j, w) in row {
            for (a, b) in v.iter_mut().zip(mean[j]) {
                *a += w * b;
            }
        }
        fields[k] = PointFields::from_values(&v);
    }
    let in_bed: Vec<bool> = (0..n).map(|k| k <= hi).collect();
    let pressure: Vec<f64> = fields.iter().map(|f| f.stress().zz()).collect();
    let shear_stress: Vec<f64> = fields.iter().map(|f| -f.stress().xz()).collect();
    let velocity: Vec<f64> = fields.iter().map(|f| f.velocity.x).collect();
    // Differences within the bed only: one-sided at its edges, NaN beyond.
    let within = |values: &[f64]| {
        let mut out = vec![f64::NAN; n];
        out[..=hi].copy_from_slice(&gradient(&values[..=hi], dz));
        out
    };
    let shear_rate = within(&velocity);
    let shear_rate_gradient = within(&shear_rate);
    let pressure_gradient = within(&pressure);
    let shear_stress_gradient = within(&shear_stress);
    let positive = |p: f64, x: f64| if p > 0.0 { x } else { f64::NAN };
    let inertial_number = (0..n)
        .map(|k| {
            let p = pressure[k];
            positive(
                p,
                shear_rate[k].abs() * bed_diameter * (bed_density / p).sqrt(),
            )
        })
        .collect();
    let friction = (0..n)
        .map(|k| positive(pressure[k], shear_stress[k] / pressure[k]))
        .collect();
    Ok(AveragedProfile {
        bed_top: top.unwrap_or(z[hi] + 0.5 * dz),
        z,
        in_bed,
        fields,
        pressure,
        shear_stress,
        shear_rate,
        shear_rate_gradient,
        pressure_gradient,
        shear_stress_gradient,
        inertial_number,
        friction,
        snapshots: mean_snapshots,
        edge_bins: half_width.saturating_add(2),
    })
}
