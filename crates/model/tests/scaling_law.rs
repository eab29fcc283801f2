//! The scaling law's shape and the force components, checked against properties the paper
//! states in words (signs, limits, peaks) and against identities, not against its numbers.

use proptest::prelude::*;
use segforce_model::{
    free_surface_force, predict, Bed, Coefficients, Intruder, LocalConditions, LocalFlow,
    LocalFlowErrors, ModelError, SizeRatioFactor, Verdict,
};

fn coefficients() -> Coefficients {
    Coefficients::jing2021()
}

/// `R` on `[lo, hi]` in steps of `step`.
fn grid(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let n = ((hi - lo) / step).round() as usize;
    (0..=n).map(|i| lo + i as f64 * step).collect()
}

fn argmax(values: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    values
        .iter()
        .copied()
        .max_by(|a, b| f(*a).total_cmp(&f(*b)))
        .unwrap()
}

#[test]
fn kinematic_factor_vanishes_for_a_monodisperse_bed() {
    assert_eq!(coefficients().f_k.value(1.0), 0.0);
}

#[test]
fn kinematic_factor_is_negative_below_one_and_positive_above() {
    let f_k = coefficients().f_k;
    for r in grid(0.2, 0.99, 0.01) {
        assert!(f_k.value(r) < 0.0, "f_k({r}) = {}", f_k.value(r));
    }
    for r in grid(1.01, 50.0, 0.01) {
        assert!(f_k.value(r) > 0.0, "f_k({r}) = {}", f_k.value(r));
    }
}

#[test]
fn both_factors_peak_near_a_size_ratio_of_two() {
    let c = coefficients();
    let rs = grid(0.2, 20.0, 0.001);
    let peak_g = argmax(&rs, |r| c.f_g.value(r));
    let peak_k = argmax(&rs, |r| c.f_k.value(r));
    // The formulas put the peaks at R ≈ 1.97 (f_g) and R ≈ 2.17 (f_k).
    assert!((1.5..=2.7).contains(&peak_g), "f_g peaks at R = {peak_g}");
    assert!((1.5..=2.7).contains(&peak_k), "f_k peaks at R = {peak_k}");
}

#[test]
fn gravity_factor_tends_to_archimedes_for_large_intruders() {
    let f_g = coefficients().f_g;
    for r in [50.0, 100.0] {
        assert!(
            (f_g.value(r) - 1.0).abs() < 1e-5,
            "f_g({r}) = {}",
            f_g.value(r)
        );
    }
}

#[test]
fn kinematic_factor_tends_to_its_large_size_limit() {
    let f_k = coefficients().f_k;
    let f_inf = f_k.parameters()[0];
    assert!((f_k.value(200.0) - f_inf).abs() < 1e-6 * f_inf);
}

/// An intruder identical to the bed particles must be neutrally buoyant: its gravity force
/// `f_g(1) φ ρ g_z V` should match its weight `ρ g_z V`, so `f_g(1) φ ≈ 1` at dense packing.
#[test]
fn monodisperse_intruder_is_nearly_neutrally_buoyant() {
    let f_g_at_1 = coefficients().f_g.value(1.0);
    for phi in grid(0.55, 0.60, 0.01) {
        let balance = f_g_at_1 * phi;
        assert!(
            (balance - 1.0).abs() < 0.1,
            "f_g(1) phi = {balance} at phi = {phi}"
        );
    }
}

fn flow(pressure_gradient: f64, shear_rate_gradient: f64) -> LocalFlow {
    LocalFlow::new(1000.0, pressure_gradient, 30.0, shear_rate_gradient).unwrap()
}

fn conditions(flow: LocalFlow, gravity_z: f64) -> LocalConditions {
    LocalConditions::new(flow, Bed::STUDY, gravity_z).unwrap()
}

/// Without gravity, large intruders go toward higher shear rate and small ones away (paper
/// §3.1.1 and §3.2.1): with `∂γ̇/∂z > 0` higher shear is up.
#[test]
fn kinematic_force_pushes_large_intruders_toward_higher_shear() {
    let c = coefficients();
    let up_shear = conditions(flow(0.0, 200.0), 0.0);
    let large = predict(&c, &up_shear, &Intruder::new(2.0, 1.0).unwrap());
    let small = predict(&c, &up_shear, &Intruder::new(0.5, 1.0).unwrap());
    assert!(large.kinematic > 0.0 && large.gravity == 0.0);
    assert_eq!(large.verdict, Verdict::Rise);
    assert!(small.kinematic < 0.0);
    assert_eq!(small.verdict, Verdict::Sink);
    assert_eq!(large.ratio, None, "no ratio without gravity");
}

#[test]
fn gravity_force_is_buoyancy_like_and_upward_in_a_hydrostatic_bed() {
    let c = coefficients();
    let intruder = Intruder::new(1.5, 1.0).unwrap();
    let p = predict(&c, &conditions(flow(-1.2e4, 0.0), 9.81), &intruder);
    assert!(p.gravity > 0.0 && p.kinematic == 0.0);
    assert_eq!(p.total, p.gravity + p.kinematic);
    let volume = intruder.volume(&Bed::STUDY);
    assert!((p.gravity_scale - 1.2e4 * volume).abs() < 1e-12 * p.gravity_scale);
    assert!((p.gravity - p.f_g * p.gravity_scale).abs() < 1e-15);
}

#[test]
fn free_surface_form_is_the_gravity_component_alone() {
    let c = coefficients();
    let intruder = Intruder::new(3.0, 2.0).unwrap();
    let full = predict(&c, &conditions(flow(-1.3e4, -40.0), 9.81), &intruder);
    let buoyancy = free_surface_force(&c.f_g, -1.3e4, &intruder, &Bed::STUDY);
    assert!((buoyancy - full.gravity).abs() <= 1e-14 * buoyancy.abs());
}

#[test]
fn intruder_volume_and_mass_follow_their_definitions() {
    let bed = Bed::new(0.004, 2000.0).unwrap();
    let intruder = Intruder::new(2.0, 3.0).unwrap();
    let diameter = 0.008_f64;
    let volume = 4.0 / 3.0 * std::f64::consts::PI * (diameter / 2.0).powi(3);
    assert!((intruder.volume(&bed) - volume).abs() < 1e-15);
    assert!((intruder.mass(&bed) - 6000.0 * volume).abs() < 1e-12);
}

#[test]
fn balanced_when_nothing_acts() {
    let p = predict(
        &coefficients(),
        &conditions(flow(0.0, 0.0), 0.0),
        &Intruder::new(2.0, 1.0).unwrap(),
    );
    assert_eq!(p.verdict, Verdict::Balanced);
}

/// The propagated error is the one of a first-order expansion: against central differences
/// of the prediction in each input, added in quadrature.
#[test]
fn errors_propagate_to_the_force_as_first_order_differences_say() {
    let c = coefficients();
    let intruder = Intruder::new(2.0, 1.0).unwrap();
    let inputs: [f64; 4] = [1500.0, -4000.0, 20.0, 350.0];
    let sigmas = [30.0, 500.0, 0.8, 40.0];
    let total = |x: [f64; 4]| {
        let flow = LocalFlow::new(x[0], x[1], x[2], x[3]).unwrap();
        predict(&c, &conditions(flow, 3.0), &intruder).total
    };
    let variance: f64 = (0..4)
        .map(|i| {
            let step = 1e-4 * inputs[i].abs();
            let (mut up, mut down) = (inputs, inputs);
            up[i] += step;
            down[i] -= step;
            ((total(up) - total(down)) / (2.0 * step) * sigmas[i]).powi(2)
        })
        .sum();
    let flow = LocalFlow::new(inputs[0], inputs[1], inputs[2], inputs[3]).unwrap();
    let errors = LocalFlowErrors {
        pressure: sigmas[0],
        pressure_gradient: sigmas[1],
        shear_rate: sigmas[2],
        shear_rate_gradient: sigmas[3],
    };
    let p = predict(&c, &conditions(flow, 3.0), &intruder).with_errors(
        &conditions(flow, 3.0),
        &intruder,
        &errors,
    );
    assert!(
        (p.stderr - variance.sqrt()).abs() < 1e-6 * p.stderr,
        "propagated {} N, by differences {} N",
        p.stderr,
        variance.sqrt()
    );
    assert_eq!(
        p.verdict,
        Verdict::Rise,
        "{} ± {} N",
        p.net_force(),
        p.stderr
    );
}

/// A verdict needs the net force beyond two standard errors; no error leaves the sign.
#[test]
fn the_verdict_is_undecided_within_two_standard_errors() {
    assert_eq!(Verdict::of(1.9, 1.0), Verdict::Undecided);
    assert_eq!(Verdict::of(-1.9, 1.0), Verdict::Undecided);
    assert_eq!(Verdict::of(2.1, 1.0), Verdict::Rise);
    assert_eq!(Verdict::of(-2.1, 1.0), Verdict::Sink);
    assert_eq!(Verdict::of(1e-12, 0.0), Verdict::Rise);
    assert_eq!(Verdict::of(0.0, 0.0), Verdict::Balanced);
    assert_eq!(Verdict::of(0.0, 1.0), Verdict::Undecided);
    let none = predict(
        &coefficients(),
        &conditions(flow(-1.2e4, 0.0), 9.81),
        &Intruder::new(2.0, 1.0).unwrap(),
    );
    let zero = none.with_errors(
        &conditions(flow(-1.2e4, 0.0), 9.81),
        &Intruder::new(2.0, 1.0).unwrap(),
        &LocalFlowErrors::default(),
    );
    assert_eq!(zero, none, "zero errors change nothing");
    let negative = LocalFlowErrors {
        shear_rate: -1.0,
        ..Default::default()
    };
    assert!(negative
        .checked()
        .unwrap_err()
        .to_string()
        .contains("shear_rate_stderr"));
}

/// Every invalid input names its field.
#[test]
fn invalid_inputs_name_their_field() {
    let field = |result: Result<(), ModelError>| match result {
        Err(ModelError::NotPositive { field, .. })
        | Err(ModelError::Negative { field, .. })
        | Err(ModelError::NotFinite { field, .. }) => field,
        other => panic!("expected a field error, got {other:?}"),
    };
    assert_eq!(field(Intruder::new(0.0, 1.0).map(drop)), "size_ratio");
    assert_eq!(field(Intruder::new(-2.0, 1.0).map(drop)), "size_ratio");
    assert_eq!(field(Intruder::new(2.0, 0.0).map(drop)), "density_ratio");
    assert_eq!(
        field(LocalFlow::new(0.0, 0.0, 1.0, 0.0).map(drop)),
        "pressure"
    );
    assert_eq!(
        field(LocalFlow::new(-1.0, 0.0, 1.0, 0.0).map(drop)),
        "pressure"
    );
    assert_eq!(
        field(LocalFlow::new(1.0, 0.0, 0.0, 0.0).map(drop)),
        "shear_rate"
    );
    assert_eq!(
        field(LocalFlow::new(1.0, 0.0, -3.0, 0.0).map(drop)),
        "shear_rate"
    );
    assert_eq!(
        field(LocalFlow::new(1.0, f64::NAN, 1.0, 0.0).map(drop)),
        "pressure_gradient"
    );
    assert_eq!(
        field(LocalFlow::new(1.0, 0.0, 1.0, f64::INFINITY).map(drop)),
        "shear_rate_gradient"
    );
    assert_eq!(field(Bed::new(0.0, 2500.0).map(drop)), "bed_diameter");
    assert_eq!(field(Bed::new(0.005, -1.0).map(drop)), "bed_density");
    let any_flow = flow(0.0, 0.0);
    assert_eq!(
        field(LocalConditions::new(any_flow, Bed::STUDY, -9.81).map(drop)),
        "gravity_z"
    );
}

#[test]
fn bundled_coefficient_file_loads() {
    let text = include_str!("../coefficients/jing2021.toml");
    assert_eq!(
        Coefficients::from_toml_str(text).unwrap(),
        Coefficients::jing2021()
    );
}

#[test]
fn coefficient_file_with_an_unknown_key_names_it_and_its_line() {
    let text = "[f_g]\nc1 = 1.43\nR1 = 0.92\nc2 = 3.55\nR2 = 2.94\nR3 = 1.0\n\
                [f_k]\nf_inf = 0.19\nR1 = 0.59\nc2 = 3.63\nR2 = 5.48\n";
    let message = Coefficients::from_toml_str(text).unwrap_err().to_string();
    assert!(
        message.contains("R3") && message.contains("line 6"),
        "{message}"
    );
    assert!(!message.contains('\n'), "one line: {message}");
}

#[test]
fn coefficient_file_with_a_missing_key_names_it() {
    let text = "[f_g]\nc1 = 1.43\nR1 = 0.92\nc2 = 3.55\nR2 = 2.94\n\
                [f_k]\nf_inf = 0.19\nc2 = 3.63\nR2 = 5.48\n";
    let message = Coefficients::from_toml_str(text).unwrap_err().to_string();
    assert!(message.contains("missing field `R1`"), "{message}");
}

#[test]
fn coefficient_file_with_a_non_positive_length_scale_is_rejected() {
    let text = "[f_g]\nc1 = 1.43\nR1 = 0.92\nc2 = 3.55\nR2 = 2.94\n\
                [f_k]\nf_inf = 0.19\nR1 = 0.59\nc2 = 3.63\nR2 = 0.0\n";
    let message = Coefficients::from_toml_str(text).unwrap_err().to_string();
    assert!(message.contains("f_k.R2 must be positive"), "{message}");
}

proptest! {
    /// `F_seg/(m_i g_z)` depends on `p`, `γ̇` and `∂γ̇/∂z` only through `(p/γ̇)(∂γ̇/∂z)`: what
    /// lets the paper quote only that combination.
    #[test]
    fn ratio_depends_only_on_the_rescaled_curvature(
        pressure in 100.0..5000.0_f64,
        shear_rate in 1.0..100.0_f64,
        rescaled_curvature in -5e4..5e4_f64,
        size_ratio in 0.2..8.0_f64,
    ) {
        let c = coefficients();
        let intruder = Intruder::new(size_ratio, 1.0).unwrap();
        let reference = LocalFlow::new(1000.0, -1e4, 30.0, rescaled_curvature * 30.0 / 1000.0).unwrap();
        let other = LocalFlow::new(pressure, -1e4, shear_rate, rescaled_curvature * shear_rate / pressure).unwrap();
        let a = predict(&c, &conditions(reference, 9.81), &intruder);
        let b = predict(&c, &conditions(other, 9.81), &intruder);
        prop_assert!((a.ratio.unwrap() - b.ratio.unwrap()).abs() <= 1e-9 * a.ratio.unwrap().abs().max(1.0));
    }

    /// Doubling both `d` and `d_i` multiplies the force by eight (paper §3.1.1), and the
    /// verdict does not depend on the bed's grain size at all.
    #[test]
    fn force_scales_with_the_intruder_volume(
        diameter in 1e-4..1e-2_f64,
        size_ratio in 0.2..8.0_f64,
        density_ratio in 0.1..10.0_f64,
    ) {
        let c = coefficients();
        let intruder = Intruder::new(size_ratio, density_ratio).unwrap();
        let at = |d: f64| {
            let bed = Bed::new(d, 2500.0).unwrap();
            predict(&c, &LocalConditions::new(flow(-1e4, 300.0), bed, 9.81).unwrap(), &intruder)
        };
        let (small, large) = (at(diameter), at(2.0 * diameter));
        prop_assert!((large.total - 8.0 * small.total).abs() <= 1e-12 * large.total.abs());
        prop_assert_eq!(large.verdict, small.verdict);
    }
}
