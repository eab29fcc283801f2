//! The inertial number and the μ(I) laws.

use segforce_model::rheology::{inertial_number, LinearRheology, MuIRheology};
use segforce_model::{Bed, LocalFlow, ModelError};

#[test]
fn inertial_number_scales_as_shear_rate_over_root_pressure() {
    let bed = Bed::STUDY;
    let at = |pressure: f64, shear_rate: f64| {
        inertial_number(
            &LocalFlow::new(pressure, 0.0, shear_rate, 0.0).unwrap(),
            &bed,
        )
    };
    let reference = at(1000.0, 30.0);
    assert!((at(1000.0, 60.0) / reference - 2.0).abs() < 1e-12);
    assert!((at(4000.0, 30.0) / reference - 0.5).abs() < 1e-12);
    // Dimensionless: the same I for a bed twice as coarse sheared half as fast.
    let coarse = Bed::new(2.0 * bed.diameter(), bed.density()).unwrap();
    let slow = LocalFlow::new(1000.0, 0.0, 15.0, 0.0).unwrap();
    assert!((inertial_number(&slow, &coarse) / reference - 1.0).abs() < 1e-12);
}

#[test]
fn reference_mu_of_i_runs_from_mu_s_to_mu_2_with_its_midpoint_at_i_0() {
    let law = MuIRheology::default();
    assert_eq!(law.friction(0.0), 0.36);
    assert!((law.friction(0.8) - 0.5 * (0.36 + 0.94)).abs() < 1e-12);
    assert!((law.friction(1e9) - 0.94).abs() < 1e-8);
    let mut previous = law.friction(0.0);
    for i in 1..100 {
        let mu = law.friction(0.01 * i as f64);
        assert!(mu > previous, "mu(I) increases");
        previous = mu;
    }
}

#[test]
fn inverse_mu_of_i_round_trips() {
    let law = MuIRheology::default();
    for inertial_number in [0.0, 0.004, 0.05, 0.138, 0.44, 3.0] {
        let back = law
            .inertial_number_at(law.friction(inertial_number))
            .unwrap();
        assert!((back - inertial_number).abs() < 1e-12 * inertial_number.max(1.0));
    }
    assert!(matches!(
        law.inertial_number_at(0.94),
        Err(ModelError::FrictionOutOfRange { .. })
    ));
    assert!(matches!(
        law.inertial_number_at(0.2),
        Err(ModelError::FrictionOutOfRange { .. })
    ));
}

#[test]
fn mu_of_i_parameters_are_validated() {
    assert!(matches!(
        MuIRheology::new(0.5, 0.4, 0.8),
        Err(ModelError::NotPositive {
            field: "mu_2 - mu_s",
            ..
        })
    ));
    assert!(matches!(
        MuIRheology::new(0.36, 0.94, 0.0),
        Err(ModelError::NotPositive { field: "I_0", .. })
    ));
}

#[test]
fn linear_law_is_linear() {
    let law = LinearRheology::new(0.36, 0.9).unwrap();
    assert_eq!(law.friction(0.0), law.mu_s());
    assert!((law.friction(0.2) - (0.36 + 0.18)).abs() < 1e-15);
}
