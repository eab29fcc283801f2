//! The linear (Hooke) normal law against the closed form of a damped linear spring
//! (docs/contact-law.md §3): a head-on impact of two identical spheres lasts π/ω_d whatever
//! the impact speed, peaks at δ_max = v/ω₀ when undamped, and rebounds with exactly the
//! requested restitution e.

mod common;
use common::*;
use segforce_engine::*;
use std::f64::consts::PI;

const RADIUS: f64 = 0.0025;
const DENSITY: f64 = 2500.0;
/// LIGGGHTS' characteristic velocity V [m/s]: sets k_n, not the impact speed.
const CHARACTERISTIC_VELOCITY: f64 = 0.5;

/// Two identical spheres 1 µm apart on the x axis, approaching at ±`speed` (id 0 at −x).
fn hooke_pair(material: Material, speed: f64, dt: f64) -> System {
    let mut p = Particles::default();
    let gap = 1e-6;
    p.add_sphere(Vec3::new(-RADIUS - gap, 0.0, 0.0), RADIUS, DENSITY, 0);
    p.add_sphere(Vec3::new(RADIUS + gap, 0.0, 0.0), RADIUS, DENSITY, 0);
    p.velocity[0] = Vec3::new(speed, 0.0, 0.0);
    p.velocity[1] = Vec3::new(-speed, 0.0, 0.0);
    let model = ContactModel::new(vec![material], TangentialScheme::Plain).with_normal(
        NormalModel::Hooke {
            characteristic_velocity: CHARACTERISTIC_VELOCITY,
        },
    );
    let settings = NeighborSettings {
        skin: 0.2 * RADIUS,
        ..Default::default()
    };
    System::new(
        p,
        vec![],
        open_box(20.0 * RADIUS),
        model,
        Vec3::ZERO,
        dt,
        settings,
    )
    .unwrap()
}

/// The closed form of the damped linear spring m* δ'' + γ_n δ' + k_n δ = 0.
struct LinearSpring {
    /// ω₀ = sqrt(k_n / m*) [1/s] and ω_d = ω₀ sqrt(1 − ζ²) [1/s].
    natural: f64,
    damped: f64,
    k_n: f64,
}

fn linear_spring(material: &Material) -> LinearSpring {
    let y_star = material.youngs_modulus / (2.0 * (1.0 - material.poisson_ratio.powi(2)));
    let m_star = 0.5 * DENSITY * 4.0 / 3.0 * PI * RADIUS.powi(3);
    let r_star = 0.5 * RADIUS;
    let v = CHARACTERISTIC_VELOCITY;
    let k_n = 16.0 / 15.0
        * r_star.sqrt()
        * y_star
        * (15.0 * m_star * v * v / (16.0 * r_star.sqrt() * y_star)).powf(0.2);
    let ln_e = material.restitution.ln();
    // ζ = |ln e| / sqrt(ln² e + π²): the damping ratio of γ_n² = 4 m* k_n / (1 + (π/ln e)²).
    let zeta = ln_e.abs() / (ln_e * ln_e + PI * PI).sqrt();
    let natural = (k_n / m_star).sqrt();
    LinearSpring {
        natural,
        damped: natural * (1.0 - zeta * zeta).sqrt(),
        k_n,
    }
}

/// Impact at relative speed 2 `speed`: (contact duration [s], rebound speed / approach
/// speed, peak overlap [m], peak force [N]).
fn impact(material: Material, speed: f64, dt: f64) -> (f64, f64, f64, f64) {
    let mut s = hooke_pair(material, speed, dt);
    let mut probe = ImpactProbe::default();
    run_until_separated(&mut s, &mut probe, 1_000_000);
    let v_out = s.particles.velocity[s.particles.index_of(1).unwrap()].x;
    (
        probe.contact_steps as f64 * dt,
        v_out / speed,
        probe.max_overlap,
        probe.max_force,
    )
}

#[test]
fn undamped_hooke_impact_matches_the_linear_spring() {
    let material = Material {
        restitution: 1.0,
        ..study_material()
    };
    let spring = linear_spring(&material);
    let duration = PI / spring.natural;
    let dt = duration / 400.0;
    for speed in [0.05, 0.25, 1.0] {
        let (measured, rebound, overlap, force) = impact(material, speed, dt);
        let max_overlap = 2.0 * speed / spring.natural;
        eprintln!(
            "v = 2 × {speed} m/s: duration {measured:.4e} s (closed form {duration:.4e}), \
             δ_max {overlap:.4e} m ({max_overlap:.4e}), rebound {rebound:.6}"
        );
        assert!(
            relative_error(measured, duration) < 5e-3,
            "duration {measured}"
        );
        assert!(
            relative_error(overlap, max_overlap) < 2e-3,
            "overlap {overlap}"
        );
        assert!(
            relative_error(force, spring.k_n * max_overlap) < 2e-3,
            "force {force}"
        );
        assert!((rebound - 1.0).abs() < 1e-3, "rebound {rebound}");
    }
}

#[test]
fn damped_hooke_impact_rebounds_with_the_requested_restitution_at_any_speed() {
    for e in [0.3, 0.6, 0.9] {
        let material = Material {
            restitution: e,
            ..study_material()
        };
        let spring = linear_spring(&material);
        let duration = PI / spring.damped;
        let dt = duration / 400.0;
        for speed in [0.05, 1.0] {
            let (measured, rebound, _, _) = impact(material, speed, dt);
            eprintln!("e = {e}, v = 2 × {speed} m/s: duration {measured:.4e} s ({duration:.4e}), rebound {rebound:.5}");
            assert!(
                relative_error(measured, duration) < 5e-3,
                "duration {measured}"
            );
            assert!((rebound - e).abs() < 2e-3, "e = {e}: rebound {rebound}");
        }
    }
}

/// The energy of the law lives with the law: halfway into an undamped impact, kinetic
/// plus ½ k_n δ² is the approach's kinetic energy.
#[test]
fn hooke_energy_is_conserved_through_an_undamped_impact() {
    let material = Material {
        restitution: 1.0,
        ..study_material()
    };
    let spring = linear_spring(&material);
    let dt = PI / spring.natural / 2000.0;
    let mut s = hooke_pair(material, 0.25, dt);
    let start = s.kinetic_energy();
    let mut deepest: f64 = 0.0;
    for _ in 0..3000 {
        s.step(&mut NoForcing).unwrap();
        let elastic = s.normal_elastic_energy();
        deepest = deepest.max(elastic);
        let total = s.kinetic_energy() + elastic;
        assert!(
            relative_error(total, start) < 1e-4,
            "energy {total} vs {start}"
        );
    }
    assert!(deepest > 0.9 * start, "the impact stored only {deepest} J");
}
