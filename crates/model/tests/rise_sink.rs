//! The paper's qualitative predictions for its two rise–sink flows (paper §3.2.2;
//! docs/model.md §10), computed from the local values it quotes.

use segforce_model::{
    predict, rise_sink_transitions, Coefficients, Intruder, PaperFlow, SizeRatioFactor, Verdict,
};

fn ratio(flow: PaperFlow, size_ratio: f64) -> f64 {
    let intruder = Intruder::new(size_ratio, 1.0).unwrap();
    predict(&Coefficients::jing2021(), &flow.conditions(), &intruder)
        .ratio
        .unwrap()
}

fn verdict(flow: PaperFlow, size_ratio: f64) -> Verdict {
    let intruder = Intruder::new(size_ratio, 1.0).unwrap();
    predict(&Coefficients::jing2021(), &flow.conditions(), &intruder).verdict
}

fn grid(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let n = ((hi - lo) / step).round() as usize;
    (0..=n).map(|i| lo + i as f64 * step).collect()
}

fn transitions(flow: PaperFlow, lo: f64, hi: f64) -> Vec<f64> {
    rise_sink_transitions(
        &Coefficients::jing2021(),
        &flow.conditions(),
        1.0,
        &grid(lo, hi, 0.001),
    )
    .unwrap()
}

#[test]
fn paper_flows_reproduce_the_quoted_local_values() {
    let chute = PaperFlow::InclinedChute24Deg.conditions();
    assert!((chute.flow.pressure_gradient() + 1.3e4).abs() < 1e-9);
    assert!((chute.flow.rescaled_curvature() + 0.6e4).abs() < 1e-9);
    assert!((chute.gravity_z() - 9.81 * 24.0_f64.to_radians().cos()).abs() < 1e-12);
    let wall = PaperFlow::WallDriven.conditions();
    assert!((wall.flow.pressure_gradient() + 0.4e4).abs() < 1e-9);
    assert!((wall.flow.rescaled_curvature() - 3.3e4).abs() < 1e-9);
    assert_eq!(wall.gravity_z(), 3.0);
}

/// Chute: intruders with `1 < R < ~4` rise, larger ones sink ("reverse" segregation).
#[test]
fn chute_intruders_rise_up_to_a_crossover_between_three_and_five_then_sink() {
    let flow = PaperFlow::InclinedChute24Deg;
    let crossings = transitions(flow, 1.0, 8.0);
    assert_eq!(
        crossings.len(),
        1,
        "one rise-sink transition above R = 1: {crossings:?}"
    );
    let crossover = crossings[0];
    assert!(
        (3.0..5.0).contains(&crossover),
        "crossover at R = {crossover}"
    );
    assert!((ratio(flow, crossover) - 1.0).abs() < 1e-9);
    for r in grid(1.01, 8.0, 0.01) {
        let expected = if r < crossover {
            Verdict::Rise
        } else {
            Verdict::Sink
        };
        assert_eq!(
            verdict(flow, r),
            expected,
            "R = {r}, ratio {}",
            ratio(flow, r)
        );
    }
}

/// Chute, small intruders: they sink, though the formulas put the lower transition slightly
/// below R = 1 rather than at it (an intruder of the bed's size is not exactly neutral because
/// `f_g(1) φ ≠ 1`).
#[test]
fn small_chute_intruders_sink() {
    let flow = PaperFlow::InclinedChute24Deg;
    let lower = transitions(flow, 0.2, 1.0);
    assert_eq!(lower.len(), 1, "{lower:?}");
    assert!(lower[0] < 1.0);
    for r in grid(0.2, lower[0] - 0.01, 0.01) {
        assert_eq!(verdict(flow, r), Verdict::Sink, "R = {r}");
    }
}

/// Wall-driven: the ratio is well above 1 for R > 1, except in a sliver just above R = 1
/// where `f_k` is still near zero and `f_g(1) (-∂p/∂z)/(ρ g_z) = f_g(1) × 0.53 < 1`.
#[test]
fn wall_driven_intruders_rise_for_all_size_ratios_above_one_but_a_sliver() {
    let flow = PaperFlow::WallDriven;
    let crossings = transitions(flow, 1.0, 8.0);
    assert_eq!(crossings.len(), 1, "{crossings:?}");
    assert!(
        crossings[0] - 1.0 < 0.05,
        "ratio reaches 1 only at R = {}",
        crossings[0]
    );
    for r in grid(1.05, 8.0, 0.01) {
        assert!(ratio(flow, r) > 1.0, "R = {r}: ratio {}", ratio(flow, r));
    }
    assert!(
        ratio(flow, 2.0) > 3.0,
        "well above one: {}",
        ratio(flow, 2.0)
    );
}

/// The paper says its model puts a wall-driven crossover at R ≈ 13; with the printed
/// coefficients the ratio instead tends to `(0.4e4 + f_inf × 3.3e4)/(ρ g_z) > 1` and never
/// returns to 1. (The paper's claim may rest on its unprinted refit of `f_k`.)
#[test]
fn wall_driven_ratio_never_returns_to_one_with_the_printed_coefficients() {
    let flow = PaperFlow::WallDriven;
    assert!(transitions(flow, 1.1, 200.0).is_empty());
    let conditions = flow.conditions();
    let f_inf = Coefficients::jing2021().f_k.parameters()[0];
    let limit = (-conditions.flow.pressure_gradient()
        + f_inf * conditions.flow.rescaled_curvature())
        / (conditions.bed.density() * conditions.gravity_z());
    assert!(limit > 1.0);
    assert!((ratio(flow, 1000.0) - limit).abs() < 1e-3);
}

/// The chute's quoted curvature is what a Bagnold profile gives: with `p ∝ (h - z)` and
/// `γ̇ ∝ (h - z)^½`, `(p/γ̇)(∂γ̇/∂z) = ½ ∂p/∂z` at every depth; here by finite differences of
/// `u(z) ∝ h^(3/2) - (h - z)^(3/2)` at mid-depth.
#[test]
fn chute_curvature_is_consistent_with_a_bagnold_profile() {
    let chute = PaperFlow::InclinedChute24Deg.conditions();
    let h = 40.0 * chute.bed.diameter();
    let z = 0.5 * h;
    let dz = 1e-4 * h;
    let u = |z: f64| h.powf(1.5) - (h - z).powf(1.5);
    let shear_rate = (u(z + dz) - u(z - dz)) / (2.0 * dz);
    let curvature = (u(z + dz) - 2.0 * u(z) + u(z - dz)) / (dz * dz);
    let pressure = -chute.flow.pressure_gradient() * (h - z);
    let bagnold = pressure / shear_rate * curvature;
    let quoted = chute.flow.rescaled_curvature();
    assert!(
        (bagnold / quoted - 1.0).abs() < 0.1,
        "Bagnold {bagnold} vs quoted {quoted} Pa/m"
    );
}
