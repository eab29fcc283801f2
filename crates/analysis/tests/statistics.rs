//! The error of the mean of AR(1) series `x_t = a x_{t−1} + e_t` against its closed form.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use segforce_analysis::mean_estimate;

/// A stationary AR(1) series of `n` samples, innovations of unit variance.
fn ar1(a: f64, n: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, 1.0).unwrap();
    let mut x = normal.sample(&mut rng) / (1.0 - a * a).sqrt();
    (0..n)
        .map(|_| {
            x = a * x + normal.sample(&mut rng);
            x
        })
        .collect()
}

/// `Var(x̄)` of n samples of a stationary AR(1) process, exactly:
/// `σ²/n [1 + 2 Σ_{k=1}^{n−1} (1 − k/n) a^k]` with `σ² = 1/(1 − a²)`.
fn exact_variance_of_mean(a: f64, n: usize) -> f64 {
    let nf = n as f64;
    let variance = 1.0 / (1.0 - a * a);
    let sum = (1.0 + a) / (1.0 - a) - 2.0 * a * (1.0 - a.powi(n as i32)) / (nf * (1.0 - a).powi(2));
    variance / nf * sum
}

#[test]
fn zhang_and_blocking_errors_match_ar1_and_the_naive_one_is_off_by_the_known_factor() {
    let n = 1 << 18;
    let seeds = 24;
    let interval = 1e-3;
    for a in [0.5, 0.9, 0.98] {
        let exact = exact_variance_of_mean(a, n).sqrt();
        let (mut zhang, mut block, mut naive, mut tau, mut means) =
            (0.0, 0.0, 0.0, 0.0, Vec::new());
        for seed in 0..seeds {
            let e = mean_estimate(&ar1(a, n, seed), interval).unwrap();
            zhang += e.stderr / seeds as f64;
            block += e.block_stderr / seeds as f64;
            naive += e.naive_stderr / seeds as f64;
            tau += e.correlation_time / seeds as f64;
            means.push(e.mean);
            assert!(
                (e.effective_samples * e.statistical_inefficiency - n as f64).abs()
                    < 1e-6 * n as f64
            );
        }
        let factor = ((1.0 + a) / (1.0 - a)).sqrt();
        // τ of the process: Δt (½ + Σ a^k) = Δt (1 + a) / (2 (1 − a)).
        let tau_exact = interval * (1.0 + a) / (2.0 * (1.0 - a));
        let spread = (means.iter().map(|m| m * m).sum::<f64>() / seeds as f64).sqrt();
        eprintln!(
            "a = {a}: Zhang/exact {:.4}, blocking/exact {:.4}, naive/exact {:.4} (expected {:.4}), \
             tau/exact {:.4}, spread of means/exact {:.3}",
            zhang / exact,
            block / exact,
            naive / exact,
            1.0 / factor,
            tau / tau_exact,
            spread / exact
        );
        assert!((zhang / exact - 1.0).abs() < 0.1, "Zhang at a = {a}");
        assert!((block / exact - 1.0).abs() < 0.1, "blocking at a = {a}");
        assert!(
            (naive * factor / exact - 1.0).abs() < 0.05,
            "naive at a = {a}"
        );
        assert!((tau / tau_exact - 1.0).abs() < 0.1, "tau at a = {a}");
        // The reported error is the real spread of the mean: an RMS of 24 means is itself
        // uncertain by 1/sqrt(48) ≈ 14 %, so this allows 2.5 of its standard deviations.
        assert!((spread / exact - 1.0).abs() < 0.35, "spread at a = {a}");
    }
}

#[test]
fn independent_samples_have_one_effective_sample_each() {
    let e = mean_estimate(&ar1(0.0, 20_000, 1), 0.5).unwrap();
    assert!((e.statistical_inefficiency - 1.0).abs() < 0.05);
    assert!((e.correlation_time - 0.25).abs() < 0.025);
    assert!((e.stderr / e.naive_stderr - 1.0).abs() < 0.03);
    assert!(mean_estimate(&[1.0, 2.0, 3.0], 1.0).is_none());
    assert!(mean_estimate(&[1.0, 2.0, f64::NAN, 3.0, 4.0], 1.0).is_none());
    // A constant series: no spread, no correlation sum, no error.
    let constant = mean_estimate(&[2.5; 64], 1.0).unwrap();
    assert_eq!(
        (constant.mean, constant.stderr, constant.lags),
        (2.5, 0.0, 0)
    );
}

/// The estimator reads its series in passes, holding none of it, and takes further passes
/// where Zhang's cut-off lies beyond the lags of the first ones: its sums are those of the
/// formulas written out over the whole series, in the same order, so the results are the
/// same to the bit. At a = 0.9995 the cut-off lies beyond 4,096 lags: three passes take them.
#[test]
fn the_estimate_in_passes_is_the_direct_sums_to_the_bit() {
    for (a, n) in [(0.9995, 60_000), (0.9, 5_000), (0.0, 7)] {
        let x = ar1(a, n, 3);
        let e = mean_estimate(&x, 1.0).unwrap();
        let nf = n as f64;
        let mean = x.iter().sum::<f64>() / nf;
        let d: Vec<f64> = x.iter().map(|v| v - mean).collect();
        let c0 = d.iter().map(|v| v * v).sum::<f64>() / nf;
        let (mut weighted, mut lags) = (0.0, 0);
        for k in 1..n - 1 {
            let ck = (0..n - k).map(|t| d[t] * d[t + k]).sum::<f64>() / nf;
            if ck / c0 < 2.0 / nf.sqrt() {
                break;
            }
            weighted += (1.0 - k as f64 / nf) * (ck / c0);
            lags = k;
        }
        let stderr = (c0 * nf / (nf - 1.0) / nf * (1.0 + 2.0 * weighted)).sqrt();
        assert_eq!((e.mean, e.stderr, e.lags), (mean, stderr, lags), "a = {a}");
        if a > 0.999 {
            assert!(
                lags > 2 * 2048,
                "the cut-off lies beyond the first passes' lags"
            );
        }
        // Blocking: the levels' standard errors, the reported one among them.
        let (mut blocks, mut levels) = (x.clone(), Vec::new());
        while blocks.len() >= 2 {
            let m = blocks.len() as f64;
            let level_mean = blocks.iter().sum::<f64>() / m;
            let c = blocks.iter().map(|v| (v - level_mean).powi(2)).sum::<f64>() / m;
            levels.push((c / (m - 1.0)).sqrt());
            blocks = blocks
                .chunks_exact(2)
                .map(|p| 0.5 * (p[0] + p[1]))
                .collect();
        }
        let level = e.block_size.trailing_zeros() as usize;
        assert_eq!(e.block_stderr, levels[level], "a = {a}");
    }
}

/// The steady-state check's drift limit flags a steady series at most about 5 % of the time
/// (AR(1) noise as long as the transient's second half of a run: 5,000 samples, n_eff ≈ 25),
/// and a series that drifts by four times the limit's noise nearly always. Each drift is
/// judged against the limit from the error of the mean of its noise about the fitted line,
/// as the run does.
#[test]
fn the_drift_limit_flags_steady_noise_one_time_in_twenty_and_a_trend_nearly_always() {
    use segforce_analysis::statistics::{drift_limit, LineDrift};
    let (runs, n) = (400, 5000);
    // The error of the mean of this noise, about: σ sqrt(g/n) with g = (1 + a)/(1 − a).
    let typical = (1.0 / (1.0 - 0.99f64.powi(2)) * 199.0 / n as f64).sqrt();
    let trend = 4.0 * 1.96 * 12f64.sqrt() * typical;
    let (mut steady, mut drifting, mut at_two_errors) = (0, 0, 0);
    for seed in 0..runs {
        let x = ar1(0.99, n, 5000 + seed);
        let flagged = |ramp: f64| {
            let v: Vec<f64> = (0..n).map(|t| x[t] + ramp * t as f64 / n as f64).collect();
            let mut line = LineDrift::new();
            for pass in 0..2 {
                v.iter()
                    .enumerate()
                    .for_each(|(t, &v)| line.add(pass, t as f64, v));
            }
            let noise: Vec<f64> = (0..n).map(|t| line.residual(t as f64, v[t])).collect();
            let e = mean_estimate(&noise, 1.0).unwrap();
            let stderr = e.stderr.max(e.block_stderr);
            let drift = line.drift().abs();
            (
                drift > drift_limit(stderr, e.effective_samples, 1),
                drift > 2.0 * stderr,
            )
        };
        let (flag, two) = flagged(0.0);
        steady += usize::from(flag);
        at_two_errors += usize::from(two);
        drifting += usize::from(flagged(trend).0);
    }
    let rate = |k: usize| k as f64 / runs as f64;
    eprintln!(
        "flagged {:.3} of steady series (at two errors of the mean, as before: {:.3}), {:.3} \
         of drifting ones",
        rate(steady),
        rate(at_two_errors),
        rate(drifting)
    );
    // 5 % plus three binomial spreads of the rate over 400 runs (0.011 each).
    assert!(rate(steady) <= 0.083, "false alarms {}", rate(steady));
    assert!(
        rate(drifting) >= 0.9,
        "missed trends {}",
        1.0 - rate(drifting)
    );
}
