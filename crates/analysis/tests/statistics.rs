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
