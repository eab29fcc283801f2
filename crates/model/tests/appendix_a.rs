//! Appendix A: with a linear local rheology `μ = μ_s + b I`, the shear-rate-gradient form and
//! the stress-gradient form of Guillard et al. (2016) give the same force.

use proptest::prelude::*;
use segforce_model::guillard::{shear_stress_gradient, GuillardFactors};
use segforce_model::rheology::{inertial_number, LinearRheology};
use segforce_model::{
    predict, Bed, Coefficients, Intruder, LocalConditions, LocalFlow, ModelError,
};

/// A synthetic confined bed 40 d deep: hydrostatic pressure under an overburden (linear in
/// z) and a smooth, non-linear shear-rate profile.
struct SyntheticBed {
    bed: Bed,
    height: f64,
    overburden: f64,
    weight_per_depth: f64,
    rheology: LinearRheology,
}

impl SyntheticBed {
    fn new() -> Self {
        let bed = Bed::STUDY;
        Self {
            bed,
            height: 40.0 * bed.diameter(),
            overburden: 1000.0,
            weight_per_depth: 0.6 * bed.density() * 9.81,
            rheology: LinearRheology::new(0.36, 0.9).unwrap(),
        }
    }

    fn pressure(&self, z: f64) -> f64 {
        self.overburden + self.weight_per_depth * (self.height - z)
    }

    fn shear_rate(&self, z: f64) -> f64 {
        30.0 * (1.0 + 0.4 * (std::f64::consts::PI * z / self.height).sin() + 0.5 * z / self.height)
    }

    fn shear_rate_gradient(&self, z: f64) -> f64 {
        30.0 * (0.4 * std::f64::consts::PI / self.height
            * (std::f64::consts::PI * z / self.height).cos()
            + 0.5 / self.height)
    }

    fn local_flow(&self, z: f64) -> LocalFlow {
        LocalFlow::new(
            self.pressure(z),
            -self.weight_per_depth,
            self.shear_rate(z),
            self.shear_rate_gradient(z),
        )
        .unwrap()
    }

    /// `τ(z) = μ(I(z)) p(z)`, the local rheology evaluated pointwise.
    fn shear_stress(&self, z: f64) -> f64 {
        let flow = LocalFlow::new(self.pressure(z), 0.0, self.shear_rate(z), 0.0).unwrap();
        self.rheology.friction(inertial_number(&flow, &self.bed)) * self.pressure(z)
    }

    /// `∂τ/∂z` by a fourth-order central difference of `τ(z)`.
    fn shear_stress_gradient_numeric(&self, z: f64) -> f64 {
        let h = 1e-4 * self.height;
        let tau = |dz: f64| self.shear_stress(z + dz);
        (8.0 * (tau(h) - tau(-h)) - (tau(2.0 * h) - tau(-2.0 * h))) / (12.0 * h)
    }
}

#[test]
fn closed_form_shear_stress_gradient_matches_finite_differences() {
    let synthetic = SyntheticBed::new();
    for fraction in [0.1, 0.25, 0.5, 0.75, 0.9] {
        let z = fraction * synthetic.height;
        let numeric = synthetic.shear_stress_gradient_numeric(z);
        let closed = shear_stress_gradient(
            &synthetic.rheology,
            &synthetic.local_flow(z),
            &synthetic.bed,
        );
        assert!(
            (closed - numeric).abs() < 1e-6 * numeric.abs(),
            "z/h = {fraction}: closed form {closed} vs finite difference {numeric}"
        );
    }
}

#[test]
fn stress_gradient_form_gives_the_same_force() {
    let synthetic = SyntheticBed::new();
    let coefficients = Coefficients::jing2021();
    for fraction in [0.2, 0.5, 0.8] {
        let z = fraction * synthetic.height;
        let flow = synthetic.local_flow(z);
        let mu = synthetic
            .rheology
            .friction(inertial_number(&flow, &synthetic.bed));
        let conditions = LocalConditions::new(flow, synthetic.bed, 9.81).unwrap();
        for size_ratio in [0.5, 1.0, 2.0, 5.0] {
            let intruder = Intruder::new(size_ratio, 1.0).unwrap();
            let direct = predict(&coefficients, &conditions, &intruder).total;
            let factors =
                GuillardFactors::new(&coefficients, size_ratio, mu, synthetic.rheology.mu_s())
                    .unwrap();
            let via_stress = factors.force(
                flow.pressure_gradient(),
                synthetic.shear_stress_gradient_numeric(z),
                intruder.volume(&synthetic.bed),
            );
            assert!(
                (via_stress - direct).abs() < 1e-6 * direct.abs(),
                "z/h = {fraction}, R = {size_ratio}: {via_stress} vs {direct}"
            );
        }
    }
}

#[test]
fn quasistatic_friction_is_an_error() {
    let error = GuillardFactors::new(&Coefficients::jing2021(), 2.0, 0.36, 0.36).unwrap_err();
    assert!(
        matches!(error, ModelError::QuasistaticLimit { .. }),
        "{error:?}"
    );
}

proptest! {
    /// The identity is algebraic: it holds for any linear rheology and any local flow.
    #[test]
    fn forms_agree_for_any_linear_rheology(
        mu_s in 0.1..0.6_f64,
        b in 0.1..2.0_f64,
        pressure in 100.0..5000.0_f64,
        pressure_gradient in -3e4..3e4_f64,
        shear_rate in 1.0..100.0_f64,
        shear_rate_gradient in -3000.0..3000.0_f64,
        size_ratio in 0.2..8.0_f64,
    ) {
        let coefficients = Coefficients::jing2021();
        let rheology = LinearRheology::new(mu_s, b).unwrap();
        let bed = Bed::STUDY;
        let flow = LocalFlow::new(pressure, pressure_gradient, shear_rate, shear_rate_gradient).unwrap();
        let mu = rheology.friction(inertial_number(&flow, &bed));
        let intruder = Intruder::new(size_ratio, 1.0).unwrap();
        let direct = predict(&coefficients, &LocalConditions::new(flow, bed, 0.0).unwrap(), &intruder).total;
        let via_stress = GuillardFactors::new(&coefficients, size_ratio, mu, mu_s).unwrap().force(
            pressure_gradient,
            shear_stress_gradient(&rheology, &flow, &bed),
            intruder.volume(&bed),
        );
        // The two forms add terms of either sign; compare against the terms' size.
        let scale = (pressure_gradient.abs() + flow.rescaled_curvature().abs()) * intruder.volume(&bed);
        prop_assert!((via_stress - direct).abs() <= 1e-9 * scale);
    }
}
