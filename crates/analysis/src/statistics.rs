//! The mean of a series of autocorrelated samples and its uncertainty.
//!
//! Two estimators of the standard error of the mean, side by side:
//!
//! - N. F. Zhang, "Calculation of the uncertainty of the mean of autocorrelated
//!   measurements", Metrologia 43 (2006) S276:
//!   `Var(x̄) = s²/n · [1 + 2 Σ_{k=1}^{K} (1 − k/n) ρ_k]`, with `s²` the sample variance and
//!   `ρ_k = c_k / c_0`, `c_k = (1/n) Σ_t (x_t − x̄)(x_{t+k} − x̄)`, the sample
//!   autocorrelation. Cut-off: the sum runs over the lags before the first `k` at which
//!   `ρ_k` drops below `2/√n`, the two-sigma noise level of a sample autocorrelation of
//!   uncorrelated data (so it also stops at the first negative `ρ_k`). Truncating an
//!   exponential tail there costs a relative `≈ (2/√n) τ / (½ + τ)` of the variance, under
//!   2 % for the lengths used here.
//! - Blocking (H. Flyvbjerg & H. G. Petersen, J. Chem. Phys. 91 (1989) 461): average
//!   neighbouring pairs again and again; at each level with `n'` blocks,
//!   `σ'² = c'_0 / (n' − 1)` estimates `Var(x̄)`, with relative error `1/sqrt(2(n' − 1))` on
//!   `σ'`. It rises with the block size until blocks are longer than the correlation time;
//!   the reported level is the first whose two successors both lie within their own error
//!   bars above it (the plateau). Without a plateau the largest estimate with at least 16
//!   blocks is reported and [`MeanEstimate::block_plateau`] is false.
//!
//! Derived: the statistical inefficiency `g = 1 + 2 Σ (1 − k/n) ρ_k`, the effective number
//! of samples `n_eff = n / g`, and the integrated correlation time
//! `τ_int = Δt (½ + Σ_{k=1}^{K} ρ_k)` [s], which is the `τ` of a correlation `e^{−t/τ}`
//! sampled finely.

use serde::{Deserialize, Serialize};

/// Fewest blocks for a fallback blocking estimate (its own error is then ≤ 18 %).
const FALLBACK_MIN_BLOCKS: usize = 16;

/// A mean with its uncertainty (units of the series; times in s).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeanEstimate {
    /// Number of samples `n`.
    pub samples: usize,
    /// Sample mean `x̄`.
    pub mean: f64,
    /// Zhang's standard error of the mean, `sqrt(Var(x̄))`.
    pub stderr: f64,
    /// `s/√n`, what the samples would give if they were independent.
    pub naive_stderr: f64,
    /// `g = 1 + 2 Σ (1 − k/n) ρ_k`.
    pub statistical_inefficiency: f64,
    /// `n_eff = n / g`.
    pub effective_samples: f64,
    /// `τ_int = Δt (½ + Σ ρ_k)` [s].
    pub correlation_time: f64,
    /// Lags `K` in the sum.
    pub lags: usize,
    /// Blocking estimate of the standard error.
    pub block_stderr: f64,
    /// Samples per block at the reported blocking level.
    pub block_size: usize,
    /// Whether the blocking estimates reached a plateau.
    pub block_plateau: bool,
}

/// The estimate for `series` sampled every `interval` [s]; `None` for fewer than 4 samples
/// or a non-finite value.
pub fn mean_estimate(series: &[f64], interval: f64) -> Option<MeanEstimate> {
    let n = series.len();
    if n < 4 || series.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let nf = n as f64;
    let mean = series.iter().sum::<f64>() / nf;
    let deviation: Vec<f64> = series.iter().map(|x| x - mean).collect();
    let c0 = deviation.iter().map(|d| d * d).sum::<f64>() / nf;
    let variance = c0 * nf / (nf - 1.0);
    let threshold = 2.0 / nf.sqrt();
    let (mut weighted, mut plain, mut lags) = (0.0, 0.0, 0);
    if c0 > 0.0 {
        for k in 1..n - 1 {
            let ck = deviation[..n - k]
                .iter()
                .zip(&deviation[k..])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / nf;
            let rho = ck / c0;
            if rho < threshold {
                break;
            }
            weighted += (1.0 - k as f64 / nf) * rho;
            plain += rho;
            lags = k;
        }
    }
    let inefficiency = 1.0 + 2.0 * weighted;
    let blocking = block_average(series);
    Some(MeanEstimate {
        samples: n,
        mean,
        stderr: (variance / nf * inefficiency).sqrt(),
        naive_stderr: (variance / nf).sqrt(),
        statistical_inefficiency: inefficiency,
        effective_samples: nf / inefficiency,
        correlation_time: interval * (0.5 + plain),
        lags,
        block_stderr: blocking.stderr,
        block_size: blocking.block_size,
        block_plateau: blocking.plateau,
    })
}

/// One level of the blocking transformation.
#[derive(Clone, Copy, Debug)]
struct BlockLevel {
    block_size: usize,
    blocks: usize,
    stderr: f64,
    /// Standard error of `stderr`.
    error: f64,
}

struct Blocking {
    stderr: f64,
    block_size: usize,
    plateau: bool,
}

fn block_average(series: &[f64]) -> Blocking {
    let mut levels = Vec::new();
    let mut blocks = series.to_vec();
    let mut block_size = 1;
    while blocks.len() >= 2 {
        let n = blocks.len() as f64;
        let mean = blocks.iter().sum::<f64>() / n;
        let c0 = blocks.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        let stderr = (c0 / (n - 1.0)).sqrt();
        levels.push(BlockLevel {
            block_size,
            blocks: blocks.len(),
            stderr,
            error: stderr / (2.0 * (n - 1.0)).sqrt(),
        });
        blocks = blocks
            .chunks_exact(2)
            .map(|p| 0.5 * (p[0] + p[1]))
            .collect();
        block_size *= 2;
    }
    let plateau = (0..levels.len().saturating_sub(2)).find(|&m| {
        levels[m + 1..m + 3]
            .iter()
            .all(|next| next.stderr <= levels[m].stderr + next.error)
    });
    let chosen = match plateau {
        Some(m) => levels[m],
        None => levels
            .iter()
            .filter(|l| l.blocks >= FALLBACK_MIN_BLOCKS)
            .copied()
            .max_by(|a, b| a.stderr.total_cmp(&b.stderr))
            .unwrap_or(levels[0]),
    };
    Blocking {
        stderr: chosen.stderr,
        block_size: chosen.block_size,
        plateau: plateau.is_some(),
    }
}

/// The least-squares slope of a series `(t, v)` times its span: its drift, insensitive to
/// the fluctuations; NaN for fewer than three points.
pub fn drift(series: impl Iterator<Item = (f64, f64)>) -> f64 {
    let (t, v): (Vec<f64>, Vec<f64>) = series.unzip();
    match (segforce_model::fit::fit_line(&t, &v), t.first(), t.last()) {
        (Ok(fit), Some(first), Some(last)) => fit.slope * (last - first),
        _ => f64::NAN,
    }
}
