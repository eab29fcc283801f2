//! The fits recover known parameters from synthetic noisy data, and their reported standard
//! errors mean what they say: about 68 % of seeds land within 1σ, essentially all within 3σ.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use segforce_model::fit::{
    fit_factor, fit_force_scales, fit_line, fit_proportional, FactorSample, ForcePoint,
};
use segforce_model::{GravityFactor, KinematicFactor, ModelError, SizeRatioFactor};

const SEEDS: u64 = 300;

/// Fraction of `hits` out of `trials` lies in the band a 68.3 % coverage allows for that many
/// trials (four binomial standard deviations either side).
fn assert_one_sigma_coverage(hits: usize, trials: usize, what: &str) {
    let p = 0.6827;
    let sd = (p * (1.0 - p) / trials as f64).sqrt();
    let fraction = hits as f64 / trials as f64;
    assert!(
        (fraction - p).abs() < 4.0 * sd,
        "{what}: {fraction:.3} of {trials} within 1 sigma, expected about {p}"
    );
}

fn noise(rng: &mut ChaCha8Rng, sigma: f64) -> f64 {
    Normal::new(0.0, sigma).unwrap().sample(rng)
}

#[test]
fn weighted_proportional_fit_recovers_the_slope() {
    let slope = 0.57;
    let x: Vec<f64> = (1..=15).map(|i| -2.0 + 0.3 * i as f64).collect();
    let sigma: Vec<f64> = x.iter().map(|xi| 0.05 + 0.02 * xi.abs()).collect();
    let mut hits = 0;
    for seed in 0..SEEDS {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let y: Vec<f64> = x
            .iter()
            .zip(&sigma)
            .map(|(xi, s)| slope * xi + noise(&mut rng, *s))
            .collect();
        let fit = fit_proportional(&x, &y, Some(&sigma)).unwrap();
        assert!(
            (fit.slope - slope).abs() < 5.0 * fit.slope_error,
            "seed {seed}: {fit:?}"
        );
        assert!(fit.reduced_chi_squared.unwrap() < 4.0);
        hits += usize::from((fit.slope - slope).abs() < fit.slope_error);
    }
    assert_one_sigma_coverage(hits, SEEDS as usize, "weighted slope");
}

#[test]
fn unweighted_proportional_fit_recovers_the_slope() {
    let slope = 2.28;
    let x: Vec<f64> = (0..15).map(|i| 0.1 + 0.2 * i as f64).collect();
    let mut hits = 0;
    for seed in 0..SEEDS {
        let mut rng = ChaCha8Rng::seed_from_u64(500 + seed);
        let y: Vec<f64> = x
            .iter()
            .map(|xi| slope * xi + noise(&mut rng, 0.1))
            .collect();
        let fit = fit_proportional(&x, &y, None).unwrap();
        assert!(
            (fit.slope - slope).abs() < 5.0 * fit.slope_error,
            "seed {seed}: {fit:?}"
        );
        assert!(fit.reduced_chi_squared.is_none());
        hits += usize::from((fit.slope - slope).abs() < fit.slope_error);
    }
    // The error comes from the residuals (a t distribution with 14 dof), whose 1-sigma
    // coverage is 66.5 %, inside the same band.
    assert_one_sigma_coverage(hits, SEEDS as usize, "unweighted slope");
}

#[test]
fn line_fit_recovers_slope_and_intercept() {
    let (slope, intercept, sigma) = (2.28, -0.3, 0.2);
    let x: Vec<f64> = (0..20).map(|i| 0.25 * i as f64).collect();
    let (mut slope_hits, mut intercept_hits) = (0, 0);
    for seed in 0..SEEDS {
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
        let y: Vec<f64> = x
            .iter()
            .map(|xi| slope * xi + intercept + noise(&mut rng, sigma))
            .collect();
        let fit = fit_line(&x, &y).unwrap();
        assert!(
            (fit.slope - slope).abs() < 5.0 * fit.slope_error,
            "seed {seed}: {fit:?}"
        );
        assert!(
            (fit.intercept - intercept).abs() < 5.0 * fit.intercept_error,
            "seed {seed}: {fit:?}"
        );
        slope_hits += usize::from((fit.slope - slope).abs() < fit.slope_error);
        intercept_hits += usize::from((fit.intercept - intercept).abs() < fit.intercept_error);
    }
    assert_one_sigma_coverage(slope_hits, SEEDS as usize, "line slope");
    assert_one_sigma_coverage(intercept_hits, SEEDS as usize, "line intercept");
}

#[test]
fn line_fit_is_exact_on_exact_data() {
    let x = [1.0, 2.0, 4.0, 7.0];
    let y = x.map(|xi| 3.0 * xi - 1.5);
    let fit = fit_line(&x, &y).unwrap();
    assert!((fit.slope - 3.0).abs() < 1e-12 && (fit.intercept + 1.5).abs() < 1e-12);
    assert!(fit.residual_std < 1e-12);
}

/// Draws noisy samples of `truth` on `0.2 ≤ R ≤ 8`, fits from a start 15 % off, and checks
/// each parameter's recovery against its reported error, over many seeds. The noise is small
/// enough for the linearised covariance to hold; with much more, the strongly correlated
/// pairs (c2, R2) grow non-Gaussian tails.
fn check_factor_recovery<F: SizeRatioFactor + std::fmt::Debug>(
    truth: F,
    sigma: f64,
    seed_base: u64,
) {
    let size_ratios: Vec<f64> = (0..40).map(|i| 0.2 + 0.2 * i as f64).collect();
    let start = F::from_parameters(truth.parameters().map(|p| 1.15 * p)).unwrap();
    let mut hits = [0usize; 4];
    let mut beyond_three_sigma = 0;
    let mut reduced_chi_squared = 0.0;
    for seed in 0..SEEDS {
        let mut rng = ChaCha8Rng::seed_from_u64(seed_base + seed);
        let samples: Vec<FactorSample> = size_ratios
            .iter()
            .map(|&size_ratio| FactorSample {
                size_ratio,
                value: truth.value(size_ratio) + noise(&mut rng, sigma),
                uncertainty: sigma,
            })
            .collect();
        let fit = fit_factor(&samples, &start).unwrap();
        assert_eq!(fit.degrees_of_freedom, 36);
        reduced_chi_squared += fit.reduced_chi_squared() / SEEDS as f64;
        let fitted = fit.factor.parameters();
        for (k, true_value) in truth.parameters().into_iter().enumerate() {
            let off = (fitted[k] - true_value).abs() / fit.standard_errors[k];
            assert!(
                off < 5.0,
                "seed {seed}: {} off by {off:.2} sigma",
                F::PARAMETER_NAMES[k]
            );
            hits[k] += usize::from(off < 1.0);
            beyond_three_sigma += usize::from(off > 3.0);
        }
    }
    for (k, name) in F::PARAMETER_NAMES.iter().enumerate() {
        assert_one_sigma_coverage(hits[k], SEEDS as usize, name);
    }
    // A Gaussian puts 0.27 % beyond 3 sigma; allow up to 1 % of the 4 x SEEDS estimates.
    let trials = 4 * SEEDS as usize;
    assert!(
        beyond_three_sigma * 100 <= trials,
        "{beyond_three_sigma} of {trials} beyond 3 sigma"
    );
    assert!(
        (reduced_chi_squared - 1.0).abs() < 0.05,
        "mean chi2/dof {reduced_chi_squared}"
    );
}

#[test]
fn gravity_factor_fit_recovers_known_parameters() {
    let truth = GravityFactor::new(1.3, 0.8, 3.0, 3.2).unwrap();
    check_factor_recovery(truth, 0.02, 10_000);
}

#[test]
fn kinematic_factor_fit_recovers_known_parameters() {
    let truth = KinematicFactor::new(0.22, 0.5, 3.0, 5.0).unwrap();
    check_factor_recovery(truth, 0.005, 20_000);
}

#[test]
fn scaled_errors_follow_the_actual_scatter() {
    // Data scattered twice as much as their stated uncertainty: chi2/dof near 4, and the
    // scaled errors twice the unscaled ones.
    let truth = KinematicFactor::new(0.19, 0.59, 3.63, 5.48).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let samples: Vec<FactorSample> = (0..200)
        .map(|i| {
            let size_ratio = 0.2 + 0.04 * i as f64;
            FactorSample {
                size_ratio,
                value: truth.value(size_ratio) + noise(&mut rng, 0.02),
                uncertainty: 0.01,
            }
        })
        .collect();
    let fit = fit_factor(&samples, &truth).unwrap();
    let ratio = fit.scaled_standard_errors()[0] / fit.standard_errors[0];
    assert!(
        (fit.reduced_chi_squared() - 4.0).abs() < 1.0,
        "{}",
        fit.reduced_chi_squared()
    );
    assert!((ratio - 2.0).abs() < 0.25, "{ratio}");
}

#[test]
fn fits_reject_data_that_cannot_determine_them() {
    assert!(matches!(
        fit_proportional(&[0.0, 0.0], &[1.0, 2.0], None),
        Err(ModelError::FitData(_))
    ));
    assert!(matches!(
        fit_proportional(&[1.0], &[1.0], None),
        Err(ModelError::FitData(_))
    ));
    assert!(matches!(
        fit_proportional(&[1.0, 2.0], &[1.0, 2.0], Some(&[0.1, 0.0])),
        Err(ModelError::FitData(_))
    ));
    assert!(matches!(
        fit_line(&[2.0, 2.0, 2.0], &[1.0, 2.0, 3.0]),
        Err(ModelError::FitData(_))
    ));
    let four = [1.0, 2.0, 3.0, 4.0].map(|size_ratio| FactorSample {
        size_ratio,
        value: 1.0,
        uncertainty: 0.1,
    });
    let start = GravityFactor::new(1.43, 0.92, 3.55, 2.94).unwrap();
    assert!(matches!(
        fit_factor(&four, &start),
        Err(ModelError::FitData(_))
    ));
}

#[test]
fn the_force_scale_fit_without_scale_errors_is_the_weighted_proportional_fit() {
    let x: Vec<f64> = (1..=12).map(|i| 0.004 * i as f64 - 0.02).collect();
    let sigma: Vec<f64> = x.iter().map(|xi| 0.002 + 0.1 * xi.abs()).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let y: Vec<f64> = x
        .iter()
        .zip(&sigma)
        .map(|(xi, s)| 0.57 * xi + noise(&mut rng, *s))
        .collect();
    let points: Vec<ForcePoint<1>> = (0..x.len())
        .map(|i| ForcePoint {
            force: y[i],
            force_error: sigma[i],
            scales: [x[i]],
            scale_errors: [0.0],
        })
        .collect();
    let fit = fit_force_scales(&points).unwrap();
    let reference = fit_proportional(&x, &y, Some(&sigma)).unwrap();
    assert!((fit.coefficients[0] - reference.slope).abs() < 1e-12 * reference.slope.abs());
    assert!((fit.standard_errors()[0] - reference.slope_error).abs() < 1e-12);
    let chi = reference.reduced_chi_squared.unwrap();
    assert!((fit.reduced_chi_squared() - chi).abs() < 1e-9 * chi);
}

/// Both scales noisy as well as the force, in the proportions of the study's runs: the two
/// coefficients come back within their errors as often as the errors say, and χ² per
/// degree of freedom stays near 1 because the scales' errors enter the weights.
#[test]
fn the_two_scale_fit_with_errors_on_every_axis_covers_its_coefficients() {
    let (f_g, f_k) = (2.28, 0.57);
    let trials = SEEDS as usize;
    let (mut hits_g, mut hits_k, mut chi_sum) = (0, 0, 0.0);
    for seed in 0..SEEDS {
        let mut rng = ChaCha8Rng::seed_from_u64(9000 + seed);
        let points: Vec<ForcePoint<2>> = (0..40)
            .map(|i| {
                let gravity = 0.002 * (i % 4) as f64;
                let kinematic = 0.001 * (i as f64 - 20.0);
                let scale_errors = [0.3e-3, 0.8e-3];
                let force_error = 2e-3;
                ForcePoint {
                    force: f_g * gravity + f_k * kinematic + noise(&mut rng, force_error),
                    force_error,
                    scales: [
                        gravity + noise(&mut rng, scale_errors[0]),
                        kinematic + noise(&mut rng, scale_errors[1]),
                    ],
                    scale_errors,
                }
            })
            .collect();
        let fit = fit_force_scales(&points).unwrap();
        let errors = fit.standard_errors();
        hits_g += usize::from((fit.coefficients[0] - f_g).abs() < errors[0]);
        hits_k += usize::from((fit.coefficients[1] - f_k).abs() < errors[1]);
        chi_sum += fit.reduced_chi_squared();
    }
    assert_one_sigma_coverage(hits_g, trials, "f_g of the two-scale fit");
    assert_one_sigma_coverage(hits_k, trials, "f_k of the two-scale fit");
    let chi_mean = chi_sum / trials as f64;
    assert!((chi_mean - 1.0).abs() < 0.1, "mean reduced chi2 {chi_mean}");
}

#[test]
fn the_force_scale_fit_refuses_what_cannot_determine_it() {
    let point = |force, scales: [f64; 2]| ForcePoint {
        force,
        force_error: 1e-3,
        scales,
        scale_errors: [0.0; 2],
    };
    // The gravity scale zero everywhere (g_z = 0 runs): f_g is undetermined.
    let flat: Vec<_> = (0..5)
        .map(|i| point(0.01 * i as f64, [0.0, 0.01 * i as f64]))
        .collect();
    assert!(matches!(
        fit_force_scales(&flat),
        Err(ModelError::FitData(_))
    ));
    assert!(matches!(
        fit_force_scales(&flat[..2]),
        Err(ModelError::FitData(_))
    ));
}
