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
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub mean: f64,
    /// Zhang's standard error of the mean, `sqrt(Var(x̄))`.
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub stderr: f64,
    /// `s/√n`, what the samples would give if they were independent.
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub naive_stderr: f64,
    /// `g = 1 + 2 Σ (1 − k/n) ρ_k`.
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub statistical_inefficiency: f64,
    /// `n_eff = n / g`.
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub effective_samples: f64,
    /// `τ_int = Δt (½ + Σ ρ_k)` [s].
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub correlation_time: f64,
    /// Lags `K` in the sum.
    pub lags: usize,
    /// Blocking estimate of the standard error.
    #[serde(deserialize_with = "crate::nullable::f64")]
    pub block_stderr: f64,
    /// Samples per block at the reported blocking level.
    pub block_size: usize,
    /// Whether the blocking estimates reached a plateau.
    pub block_plateau: bool,
}

/// The estimate for `series` sampled every `interval` [s]; `None` for fewer than 4 samples
/// or a non-finite value.
pub fn mean_estimate(series: &[f64], interval: f64) -> Option<MeanEstimate> {
    let mut estimator = MeanEstimator::new();
    while estimator.wants_pass() {
        series.iter().for_each(|&x| estimator.add(x));
        estimator.end_pass();
    }
    estimator.finish(interval)
}

/// Lags of the autocovariance accumulated in one pass: the first pass that needs them takes
/// lags 1 to this, each further one twice as many as all before (at 16 bytes a lag).
const FIRST_LAGS: usize = 2048;

/// [`mean_estimate`] over a series read in passes, holding none of it: for a series too
/// long to keep, such as the intruder table of a long run read back from disk. Feed the
/// whole series with [`MeanEstimator::add`], then call [`MeanEstimator::end_pass`], for as
/// long as [`MeanEstimator::wants_pass`]; [`MeanEstimator::finish`] gives the estimate,
/// bit for bit that of [`mean_estimate`] (every sum is taken in the series' order).
///
/// The first pass gives the mean and the means of the blocking levels, the second the
/// variance, the levels' variances and the autocovariances up to [`FIRST_LAGS`]; further
/// passes follow only where Zhang's cut-off lies beyond the lags so far.
#[derive(Clone, Debug)]
pub struct MeanEstimator {
    pass: usize,
    finished: bool,
    n: usize,
    sum: f64,
    finite: bool,
    mean: f64,
    /// `Σ (x − x̄)²`, then `c_0` once the second pass has ended.
    c0: f64,
    /// `n c_k` for the lags done, from lag 1.
    lag_sums: Vec<f64>,
    /// The lags of this pass, `lo..=hi`, their running sums and the last `hi` deviations
    /// (twice, so that they always lie in one slice).
    lags: Option<LagPass>,
    levels: Vec<Level>,
}

#[derive(Clone, Debug)]
struct LagPass {
    lo: usize,
    hi: usize,
    sums: Vec<f64>,
    recent: Vec<f64>,
    seen: usize,
}

/// One blocking level: its values arrive in order as the means of pairs of the level below.
#[derive(Clone, Debug)]
struct Level {
    unpaired: Option<f64>,
    count: usize,
    sum: f64,
    mean: f64,
    squares: f64,
}

impl Default for MeanEstimator {
    fn default() -> MeanEstimator {
        MeanEstimator::new()
    }
}

impl MeanEstimator {
    pub fn new() -> MeanEstimator {
        MeanEstimator {
            pass: 0,
            finished: false,
            n: 0,
            sum: -0.0,
            finite: true,
            mean: f64::NAN,
            c0: -0.0,
            lag_sums: Vec::new(),
            lags: None,
            levels: Vec::new(),
        }
    }

    /// Whether the series must be fed (again).
    pub fn wants_pass(&self) -> bool {
        !self.finished
    }

    /// The next sample of the series in this pass.
    pub fn add(&mut self, x: f64) {
        match self.pass {
            0 => {
                self.n += 1;
                self.sum += x;
                self.finite &= x.is_finite();
                self.block(x, 0, |level, v| level.sum += v);
            }
            1 => {
                let d = x - self.mean;
                self.c0 += d * d;
                self.lag(d);
                self.block(x, 0, |level, v| level.squares += (v - level.mean).powi(2));
            }
            _ => self.lag(x - self.mean),
        }
    }

    /// Adds `v` to blocking level `m` and the mean of each completed pair to the levels above.
    fn block(&mut self, mut v: f64, mut m: usize, each: impl Fn(&mut Level, f64)) {
        loop {
            if m == self.levels.len() {
                // The levels were all found in the first pass; a later one ends at the last
                // level of two blocks or more.
                if self.pass > 0 {
                    return;
                }
                self.levels.push(Level {
                    unpaired: None,
                    count: 0,
                    sum: -0.0,
                    mean: f64::NAN,
                    squares: -0.0,
                });
            }
            let level = &mut self.levels[m];
            if self.pass == 0 {
                level.count += 1;
            }
            each(level, v);
            match level.unpaired.take() {
                Some(first) => {
                    v = 0.5 * (first + v);
                    m += 1;
                }
                None => {
                    level.unpaired = Some(v);
                    return;
                }
            }
        }
    }

    fn lag(&mut self, d: f64) {
        let Some(pass) = self.lags.as_mut() else {
            return;
        };
        let (lo, hi) = (pass.lo, pass.hi);
        // `recent[q..q + hi]` holds the deviations of the `hi` samples before this one.
        let q = pass.seen % hi;
        let window = &pass.recent[q..q + hi];
        let available = pass.seen.min(hi);
        if available >= lo {
            // Lag `lo + i` pairs this sample with `window[hi − lo − i]`.
            let earlier = window[hi - available..=hi - lo].iter().rev();
            for (sum, &e) in pass.sums.iter_mut().zip(earlier) {
                *sum += e * d;
            }
        }
        pass.recent[q] = d;
        pass.recent[q + hi] = d;
        pass.seen += 1;
    }

    /// Ends a pass through the series.
    pub fn end_pass(&mut self) {
        let nf = self.n as f64;
        match self.pass {
            0 => {
                if self.n < 4 || !self.finite {
                    self.finished = true;
                    return;
                }
                self.mean = self.sum / nf;
                // A level of a single block has no variance: it is not kept.
                self.levels.retain(|level| level.count >= 2);
                for level in &mut self.levels {
                    level.mean = level.sum / level.count as f64;
                    level.unpaired = None;
                }
                self.start_lags(1, FIRST_LAGS);
            }
            _ => {
                if self.pass == 1 {
                    self.c0 /= nf;
                }
                if let Some(pass) = self.lags.take() {
                    self.lag_sums.extend(pass.sums);
                }
                for level in &mut self.levels {
                    level.unpaired = None;
                }
                let cut = self
                    .lag_sums
                    .iter()
                    .any(|&s| s / nf / self.c0 < self.threshold());
                let done = self.lag_sums.len();
                if self.c0 > 0.0 && !cut && done < self.n - 2 {
                    self.start_lags(done + 1, 2 * done);
                } else {
                    self.finished = true;
                }
            }
        }
        self.pass += 1;
    }

    fn threshold(&self) -> f64 {
        2.0 / (self.n as f64).sqrt()
    }

    /// Accumulates lags `lo..=hi` (at most `n − 2`) in the next pass.
    fn start_lags(&mut self, lo: usize, hi: usize) {
        let hi = hi.min(self.n - 2);
        self.lags = (lo <= hi).then(|| LagPass {
            lo,
            hi,
            sums: vec![-0.0; hi - lo + 1],
            recent: vec![0.0; 2 * hi],
            seen: 0,
        });
    }

    /// The estimate, once no further pass is wanted; `None` for fewer than 4 samples or a
    /// non-finite value.
    pub fn finish(self, interval: f64) -> Option<MeanEstimate> {
        assert!(self.finished, "the series was not fed to its end");
        if self.n < 4 || !self.finite {
            return None;
        }
        let nf = self.n as f64;
        let variance = self.c0 * nf / (nf - 1.0);
        let threshold = self.threshold();
        let (mut weighted, mut plain, mut lags) = (0.0, 0.0, 0);
        if self.c0 > 0.0 {
            for (i, &sum) in self.lag_sums.iter().enumerate() {
                let k = i + 1;
                let rho = sum / nf / self.c0;
                if rho < threshold {
                    break;
                }
                weighted += (1.0 - k as f64 / nf) * rho;
                plain += rho;
                lags = k;
            }
        }
        let inefficiency = 1.0 + 2.0 * weighted;
        let blocking = blocking(&self.levels);
        Some(MeanEstimate {
            samples: self.n,
            mean: self.mean,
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

fn blocking(accumulated: &[Level]) -> Blocking {
    let levels: Vec<BlockLevel> = accumulated
        .iter()
        .enumerate()
        .map(|(m, level)| {
            let n = level.count as f64;
            let stderr = (level.squares / n / (n - 1.0)).sqrt();
            BlockLevel {
                block_size: 1 << m,
                blocks: level.count,
                stderr,
                error: stderr / (2.0 * (n - 1.0)).sqrt(),
            }
        })
        .collect();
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

/// The largest drift a steady series may show, when `tests` such series are judged at once:
/// `t √12 stderr`, with `stderr` the standard error of the mean of its noise, the series less
/// its fitted line ([`LineDrift::residual`]; the series itself would count a trend as noise),
/// and `effective_samples` that noise's.
///
/// The drift (least-squares slope times span) of stationary noise has the standard error
/// `√12 σ/√n` (the slope's variance is `σ²/Σ(t − t̄)²`, and `Σ(t − t̄)² = n T²/12`): `√12`
/// times the error of the mean, with `n` the effective samples where the series is
/// correlated. `t` is the two-sided quantile that keeps the chance of any false alarm among
/// the `tests` at [`STEADY_FALSE_ALARM`] (Šidák: each at `1 − (1 − α)^{1/tests}`), of
/// Student's distribution with `n − 2` degrees of freedom, since the error is itself
/// estimated from `n` effective samples (the normal quantile `z`, widened by the
/// Cornish–Fisher terms to `ν⁻³`).
pub fn drift_limit(stderr: f64, effective_samples: f64, tests: usize) -> f64 {
    let each = 1.0 - (1.0 - STEADY_FALSE_ALARM).powf(1.0 / tests.max(1) as f64);
    // P(|Z| > z) = erfc(z/√2) falls with z: bisect for `each`.
    let (mut lo, mut hi) = (0.0, 40.0);
    for _ in 0..100 {
        let z = 0.5 * (lo + hi);
        if libm::erfc(z / std::f64::consts::SQRT_2) > each {
            lo = z;
        } else {
            hi = z;
        }
    }
    let z = 0.5 * (lo + hi);
    // At least three degrees of freedom, where the expansion still holds to a few per cent.
    let nu = (effective_samples - 2.0).max(3.0);
    let t = z
        + (z.powi(3) + z) / (4.0 * nu)
        + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * nu.powi(2))
        + (3.0 * z.powi(7) + 19.0 * z.powi(5) + 17.0 * z.powi(3) - 15.0 * z) / (384.0 * nu.powi(3));
    t * 12f64.sqrt() * stderr
}

/// The chance that a steady flow is called drifting, of all its series judged together.
pub const STEADY_FALSE_ALARM: f64 = 0.05;

/// The drift of a series `(t, v)`: its least-squares slope times its span, insensitive to
/// the fluctuations. Read twice, holding none of it: feed every point with pass 0, then
/// every point again with pass 1. The slope is that of an ordinary least-squares fit
/// (`segforce_model::fit::fit_line`), bit for bit; fewer than three points, a non-finite
/// one or a constant `t` give NaN.
#[derive(Clone, Copy, Debug)]
pub struct LineDrift {
    n: usize,
    t_sum: f64,
    v_sum: f64,
    finite: bool,
    first: f64,
    last: f64,
    txx: f64,
    txv: f64,
}

impl Default for LineDrift {
    fn default() -> LineDrift {
        LineDrift::new()
    }
}

impl LineDrift {
    pub fn new() -> LineDrift {
        LineDrift {
            n: 0,
            t_sum: -0.0,
            v_sum: -0.0,
            finite: true,
            first: f64::NAN,
            last: f64::NAN,
            txx: -0.0,
            txv: -0.0,
        }
    }

    pub fn add(&mut self, pass: usize, t: f64, v: f64) {
        if pass == 0 {
            if self.n == 0 {
                self.first = t;
            }
            self.n += 1;
            self.t_sum += t;
            self.v_sum += v;
            self.finite &= t.is_finite() && v.is_finite();
            self.last = t;
        } else {
            let n = self.n as f64;
            let (dt, dv) = (t - self.t_sum / n, v - self.v_sum / n);
            self.txx += dt.powi(2);
            self.txv += dt * dv;
        }
    }

    pub fn drift(&self) -> f64 {
        if self.n < 3 || !self.finite || self.txx == 0.0 {
            return f64::NAN;
        }
        self.txv / self.txx * (self.last - self.first)
    }

    /// `v` less the fitted line at `t`, once both passes are done: the noise about the
    /// drift, whose mean's error is what a drift is judged against ([`drift_limit`]).
    pub fn residual(&self, t: f64, v: f64) -> f64 {
        let n = self.n as f64;
        v - (self.v_sum / n + self.txv / self.txx * (t - self.t_sum / n))
    }
}

#[cfg(test)]
mod tests {
    use super::{drift_limit, LineDrift};

    #[test]
    fn the_drift_limit_is_the_normal_quantile_split_among_the_tests() {
        let sqrt12 = 12f64.sqrt();
        let many = 1e12;
        assert!((drift_limit(1.0, many, 1) / sqrt12 - 1.959964).abs() < 1e-5);
        // Šidák over 24 series: each at 0.2135 %, z = 3.0708.
        assert!((drift_limit(1.0, many, 24) / sqrt12 - 3.0708).abs() < 1e-4);
        assert_eq!(drift_limit(2.0, many, 1), 2.0 * drift_limit(1.0, many, 1));
        // Student's t at 97.5 %: 2.228 for 10 degrees of freedom, 2.086 for 20.
        assert!((drift_limit(1.0, 12.0, 1) / sqrt12 - 2.228).abs() < 1e-3);
        assert!((drift_limit(1.0, 22.0, 1) / sqrt12 - 2.086).abs() < 1e-3);
    }

    #[test]
    fn the_drift_read_twice_is_the_least_squares_slope_times_the_span() {
        let t: Vec<f64> = (0..500).map(|i| 0.3 + 2e-3 * f64::from(i)).collect();
        let v: Vec<f64> = t.iter().map(|t| 4.0 * t + (1e3 * t).sin()).collect();
        let drift = |t: &[f64], v: &[f64]| {
            let mut line = LineDrift::new();
            for pass in 0..2 {
                t.iter().zip(v).for_each(|(&t, &v)| line.add(pass, t, v));
            }
            line.drift()
        };
        let fit = segforce_model::fit::fit_line(&t, &v).unwrap();
        assert_eq!(drift(&t, &v), fit.slope * (t[499] - t[0]));
        assert!(drift(&t[..2], &v[..2]).is_nan());
        assert!(drift(&[1.0; 5], &v[..5]).is_nan());
        let mut gap = v.clone();
        gap[7] = f64::NAN;
        assert!(drift(&t, &gap).is_nan());
    }
}
