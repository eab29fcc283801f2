//! Conservation laws: energy with e = 1 and no friction, momentum with no walls.

mod common;
use common::*;
use segforce_engine::*;

fn total_energy(s: &System) -> f64 {
    s.kinetic_energy() + s.normal_elastic_energy()
}

/// docs/test-data.md §4: with e = 1 and μ = 0 a dense packing conserves energy to the
/// integrator's order; the test requires a relative drift below 1e-4 over 10⁵ steps.
/// Velocity Verlet energy oscillates at O((ω dt)²) around a constant;
/// the drift is the change of the mean between the first and the last tenth of the run, and
/// the oscillation is bounded too.
#[test]
fn elastic_frictionless_packing_conserves_energy() {
    let frictionless = Material {
        restitution: 1.0,
        friction: 0.0,
        ..study_material()
    };
    let mut s = dense_periodic_packing(4, frictionless, 0.003, 0.1, 1);
    s.setup(&mut NoForcing);
    let contacts = s.neighbors.contact_count();
    assert!(
        contacts > s.particles.len(),
        "not dense: {contacts} contacts for {} spheres",
        s.particles.len()
    );
    let mut energy = Vec::new();
    for _ in 0..1_000 {
        s.run(100, &mut NoForcing).unwrap();
        energy.push(total_energy(&s));
    }
    let mean = |e: &[f64]| e.iter().sum::<f64>() / e.len() as f64;
    let (first, last) = (mean(&energy[..100]), mean(&energy[900..]));
    let drift = relative_error(last, first);
    let swing = energy
        .iter()
        .map(|&e| relative_error(e, first))
        .fold(0.0, f64::max);
    eprintln!("energy {first:.4e} J: drift {drift:.2e}, largest excursion {swing:.2e} over 1e5 steps, {} rebuilds", s.neighbors.builds);
    assert!(drift < 1e-4, "relative energy drift {drift}");
    assert!(swing < 1e-3, "energy excursion {swing}");
    // Contacts must have opened and closed for the test to mean anything.
    assert!(s.neighbors.builds > 1);
    // The kinetic part must be a real share of the total, not a rounding error beside it.
    assert!(s.kinetic_energy() > 0.05 * first);
}

/// With no walls and no gravity, the total linear momentum stays at its initial value
/// to rounding (every pair force is evaluated as an exact negative from both sides).
#[test]
fn momentum_is_conserved_without_walls() {
    let mut s = dense_periodic_packing(4, study_material(), 0.003, 0.2, 2);
    let p0 = s.momentum();
    let scale: f64 = (0..s.particles.len())
        .map(|i| s.particles.mass[i] * s.particles.velocity[i].length())
        .sum();
    s.run(5_000, &mut NoForcing).unwrap();
    let drift = (s.momentum() - p0).length() / scale;
    eprintln!("momentum drift {drift:.2e} of Σ m|v|");
    assert!(drift < 1e-13, "momentum drift {drift}");
}
