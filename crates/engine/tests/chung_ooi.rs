//! Chung & Ooi (2011) impact benchmarks for Hertz–Mindlin spheres (their tests 1–7;
//! docs/test-data.md) and the sliding-to-rolling closed form.
//! Expected values are recomputed from the closed forms or read from the digitised curves in
//! `tests/data/chung-ooi` (their source in its README); none is typed in.

mod common;
use common::*;
use segforce_engine::*;
use std::f64::consts::PI;

fn sphere_mass(radius: f64, density: f64) -> f64 {
    density * 4.0 / 3.0 * PI * radius.powi(3)
}

/// Peak overlap and force within 0.2 % of Hertz, contact duration within 0.5 % (the
/// duration is counted in whole steps of `dt`).
fn assert_matches_hertz(name: &str, probe: &ImpactProbe, expected: &Hertz, dt: f64) {
    let duration = probe.contact_steps as f64 * dt;
    assert!(
        relative_error(probe.max_overlap, expected.max_overlap) < 2e-3,
        "{name} overlap {} vs {}",
        probe.max_overlap,
        expected.max_overlap
    );
    assert!(
        relative_error(probe.max_force, expected.max_force) < 2e-3,
        "{name} force {} vs {}",
        probe.max_force,
        expected.max_force
    );
    assert!(
        relative_error(duration, expected.duration) < 5e-3,
        "{name} duration {duration} vs {}",
        expected.duration
    );
}

/// Two identical spheres `gap` apart on the x axis, approaching at ±`speed` with spins ±`spin`
/// (sphere id 0 at −x, id 1 at +x).
fn head_on_pair(
    m: Material,
    radius: f64,
    rho: f64,
    gap: f64,
    speed: f64,
    spin: Vec3,
    dt: f64,
) -> System {
    let mut p = Particles::default();
    p.add_sphere(Vec3::new(-radius - gap, 0.0, 0.0), radius, rho, 0);
    p.add_sphere(Vec3::new(radius + gap, 0.0, 0.0), radius, rho, 0);
    p.velocity[0] = Vec3::new(speed, 0.0, 0.0);
    p.velocity[1] = Vec3::new(-speed, 0.0, 0.0);
    p.angular_velocity[0] = spin;
    p.angular_velocity[1] = -spin;
    let settings = NeighborSettings {
        skin: 0.2 * radius,
        ..Default::default()
    };
    let model = ContactModel::new(vec![m], TangentialScheme::Plain);
    System::new(
        p,
        vec![],
        open_box(20.0 * radius),
        model,
        Vec3::ZERO,
        dt,
        settings,
    )
    .unwrap()
}

/// Test 1: two identical spheres head-on at ±10 m/s, elastic.
#[test]
fn test1_elastic_sphere_sphere_impact_matches_hertz() {
    let radius = 0.010;
    let data = chung_ooi_curves("test1-max-normal-force.csv");
    let published_limestone_force = data[0].1[0].1;
    for (name, e_mod, nu, rho) in [
        ("glass", 48e9, 0.20, 2800.0),
        ("limestone", 20e9, 0.25, 2500.0),
    ] {
        let m = material(e_mod, nu, 1.0, 0.3);
        let y_star = e_mod / (2.0 * (1.0 - nu * nu));
        let m_star = 0.5 * sphere_mass(radius, rho);
        let expected = hertz(m_star, 0.5 * radius, y_star, 20.0);
        let dt = expected.duration / 400.0;
        let mut s = head_on_pair(m, radius, rho, 1e-4, 10.0, Vec3::ZERO, dt);
        let mut probe = ImpactProbe::default();
        run_until_separated(&mut s, &mut probe, 100_000);
        assert_matches_hertz(name, &probe, &expected, dt);
        if name == "limestone" {
            assert!(
                relative_error(probe.max_force, published_limestone_force) < 5e-3,
                "published {published_limestone_force} N"
            );
        }
        // Elastic: the spheres leave with their approach speed.
        let v_out = s.particles.velocity[s.particles.index_of(1).unwrap()].x;
        assert!(relative_error(v_out, 10.0) < 1e-3, "{name} rebound {v_out}");
    }
}

/// Test 2: sphere on a rigid plane at 0.2 m/s, elastic.
#[test]
fn test2_elastic_sphere_plane_impact_matches_hertz() {
    let radius = 0.10;
    let published_mg_force = chung_ooi_curves("test2-max-normal-force.csv")[0].1[0].1;
    for (name, e_mod, nu, rho) in [
        ("Al alloy", 70e9, 0.30, 2699.0),
        ("Mg alloy", 40e9, 0.35, 1800.0),
    ] {
        let sphere = material(e_mod, nu, 1.0, 0.0);
        let r_star = radius * PLANE_RADIUS_FACTOR / (1.0 + PLANE_RADIUS_FACTOR);
        let expected = hertz(
            sphere_mass(radius, rho),
            r_star,
            e_mod / (1.0 - nu * nu),
            0.2,
        );
        let dt = expected.duration / 400.0;
        let mut s = sphere_on_plane(
            sphere,
            rigid(0.0, 1.0),
            radius,
            rho,
            Vec3::new(0.0, 0.0, radius + 1e-5),
            dt,
            Vec3::ZERO,
        );
        s.particles.velocity[0] = Vec3::new(0.0, 0.0, -0.2);
        let mut probe = ImpactProbe::default();
        run_until_separated(&mut s, &mut probe, 100_000);
        assert_matches_hertz(name, &probe, &expected, dt);
        if name == "Mg alloy" {
            assert!(
                relative_error(probe.max_force, published_mg_force) < 5e-3,
                "published {published_mg_force} N, got {}",
                probe.max_force
            );
        }
    }
}

/// Normal restitution of a sphere dropped on a rigid plane at `speed`.
fn normal_restitution(
    sphere: Material,
    radius: f64,
    rho: f64,
    speed: f64,
    limit_normal_force: bool,
) -> f64 {
    let rebound = oblique_impact(
        sphere,
        radius,
        rho,
        Vec3::new(0.0, 0.0, -speed),
        Vec3::ZERO,
        limit_normal_force,
    );
    rebound.velocity.z / speed
}

/// Test 3: damped normal impact: the rebound restitution is the requested e, at any speed.
#[test]
fn test3_damped_impact_restitution_equals_requested() {
    for (name, e_mod, nu, rho) in [
        ("Al2O3", 380e9, 0.23, 4000.0),
        ("cast iron", 100e9, 0.25, 7000.0),
    ] {
        for e in [0.2, 0.4, 0.6, 0.8, 1.0] {
            let m = material(e_mod, nu, e, 0.0);
            let measured = normal_restitution(m, 0.0025, rho, 3.9, false);
            // Reported in the closing note: the LIGGGHTS damping law gives e to within this.
            assert!(
                (measured - e).abs() < 0.02 * e.max(0.5),
                "{name} e = {e}: rebound {measured}"
            );
            for speed in [0.39, 39.0] {
                let other = normal_restitution(m, 0.0025, rho, speed, false);
                assert!(
                    (other - measured).abs() < 1e-3,
                    "{name} e = {e}: {other} at {speed} m/s vs {measured} at 3.9 m/s"
                );
            }
        }
    }
}

/// Rebound of a sphere (no gravity) hitting a rigid plane with centre velocity `v` and spin `w`.
struct Rebound {
    velocity: Vec3,
    spin: Vec3,
}

fn oblique_impact(
    sphere: Material,
    radius: f64,
    rho: f64,
    v: Vec3,
    w: Vec3,
    limit_normal_force: bool,
) -> Rebound {
    let r_star = radius * PLANE_RADIUS_FACTOR / (1.0 + PLANE_RADIUS_FACTOR);
    let duration = hertz(
        sphere_mass(radius, rho),
        r_star,
        sphere.youngs_modulus / (1.0 - sphere.poisson_ratio.powi(2)),
        -v.z,
    )
    .duration;
    let dt = duration / 500.0;
    let mut s = sphere_on_plane(
        sphere,
        rigid(sphere.friction, sphere.restitution),
        radius,
        rho,
        Vec3::new(0.0, 0.0, radius + 1e-9),
        dt,
        Vec3::ZERO,
    );
    s.contact.limit_normal_force = limit_normal_force;
    s.particles.velocity[0] = v;
    s.particles.angular_velocity[0] = w;
    run_until_separated(&mut s, &mut NoForcing, 1_000_000);
    let i = s.particles.index_of(0).unwrap();
    Rebound {
        velocity: s.particles.velocity[i],
        spin: s.particles.angular_velocity[i],
    }
}

/// Contact-point tangential velocity (x) of a sphere above a plane: v_x − ω_y R.
fn contact_point_velocity(r: &Rebound, radius: f64) -> f64 {
    r.velocity.x - r.spin.y * radius
}

/// Test 4: oblique impact at 3.9 m/s, 5°–85°: gross sliding closed form at large angles
/// and the published curves at all angles.
#[test]
fn test4_oblique_impact_matches_closed_form_and_published_curves() {
    let (radius, mu, e) = (0.0025, 0.092, 0.98);
    let restitution_curves = chung_ooi_curves("test4-tangential-restitution-vs-angle.csv");
    let spin_curves = chung_ooi_curves("test4-final-angular-velocity-vs-angle.csv");
    for (name, block, e_mod, nu, rho) in [
        ("Al2O3", 0, 380e9, 0.23, 4000.0),
        ("Al alloy", 1, 70e9, 0.33, 2700.0),
    ] {
        let sphere = material(e_mod, nu, e, mu);
        let e_measured = normal_restitution(sphere, radius, rho, 3.9, false);
        let mut worst_curve: f64 = 0.0;
        for deg in (5..=85).step_by(5) {
            let theta = (deg as f64).to_radians();
            let v = 3.9 * Vec3::new(theta.sin(), 0.0, -theta.cos());
            let r = oblique_impact(sphere, radius, rho, v, Vec3::ZERO, false);
            let tangential_restitution = r.velocity.x / v.x;
            let spin = r.spin.y;
            if theta.tan() >= 3.5 * mu * (1.0 + e_measured) * 1.05 {
                let v_n = -v.z;
                let closed_t = 1.0 - mu * (1.0 + e_measured) / theta.tan();
                let closed_w = 2.5 * mu * (1.0 + e_measured) * v_n / radius;
                assert!(
                    relative_error(tangential_restitution, closed_t) < 5e-3,
                    "{name} {deg}°: v't/vt {tangential_restitution} vs {closed_t}"
                );
                assert!(
                    relative_error(spin, closed_w) < 5e-3,
                    "{name} {deg}°: ω' {spin} vs {closed_w}"
                );
            }
            // The published curves (digitised, sign of ω' negative there).
            let ref_t = interpolate(&restitution_curves[block].1, deg as f64);
            let ref_w = -interpolate(&spin_curves[block].1, deg as f64);
            let err_t = (tangential_restitution - ref_t).abs() / ref_t.abs().max(0.2);
            let err_w = (spin - ref_w).abs() / ref_w.abs().max(100.0);
            worst_curve = worst_curve.max(err_t).max(err_w);
            assert!(
                err_t < 0.10,
                "{name} {deg}°: v't/vt {tangential_restitution} vs published {ref_t}"
            );
            assert!(
                err_w < 0.10,
                "{name} {deg}°: ω' {spin} vs published {ref_w}"
            );
        }
        eprintln!("test 4 {name}: worst relative deviation from published curves {worst_curve:.3}");
    }
}

/// Test 5: oblique impact at v_n = 5 m/s with the tangential speed varied, elastic (e = 1,
/// so no damping of either kind): the normalised recoil V'st/(μ V'cn) and spin R ω'/(μ Vcn)
/// against the gross-sliding closed forms x − 7 and 5 and the published curves for x > 7,
/// where the contact slides throughout. Below that it sticks for part of the impact, and
/// there the LIGGGHTS law
/// (F_t = −k_t(δ) ξ, the whole spring rescaled as δ changes) returns less of the stored
/// tangential energy than the incremental Mindlin–Deresiewicz models behind the curves: the
/// contact point does not reverse (recoil +0.48 at x = 0.5 against −0.39 published). That
/// regime is reported, not asserted.
#[test]
fn test5_elastic_oblique_impact_matches_published_curves() {
    let (radius, mu, v_n) = (1e-5, 0.3, 5.0);
    let recoil_curves = chung_ooi_curves("test5-normalised-recoil-vs-normalised-incident.csv");
    let spin_curves =
        chung_ooi_curves("test5-normalised-angular-velocity-vs-normalised-incident.csv");
    for (name, block, e_mod, nu, rho) in [
        ("steel", 0, 208e9, 0.30, 7850.0),
        ("polyethylene", 1, 1e9, 0.40, 1400.0),
    ] {
        let sphere = material(e_mod, nu, 1.0, mu);
        let mut worst: f64 = 0.0;
        for x in [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0] {
            let r = oblique_impact(
                sphere,
                radius,
                rho,
                Vec3::new(x * mu * v_n, 0.0, -v_n),
                Vec3::ZERO,
                false,
            );
            let recoil = contact_point_velocity(&r, radius) / (mu * r.velocity.z);
            let spin = radius * r.spin.y / (mu * v_n);
            if x > 7.0 {
                assert!(
                    (recoil - (x - 7.0)).abs() < 0.02 * x,
                    "{name} x = {x}: recoil {recoil} vs {}",
                    x - 7.0
                );
                assert!(
                    (spin - 5.0).abs() < 0.02 * 5.0,
                    "{name} x = {x}: spin {spin} vs 5"
                );
            }
            let ref_recoil = interpolate(&recoil_curves[block].1, x);
            let ref_spin = -interpolate(&spin_curves[block].1, x);
            let err = ((recoil - ref_recoil).abs() / ref_recoil.abs().max(1.0))
                .max((spin - ref_spin).abs() / ref_spin.abs().max(1.0));
            if x > 7.0 {
                assert!(err < 0.10, "{name} x = {x}: recoil {recoil} (published {ref_recoil}), spin {spin} (published {ref_spin})");
            } else {
                worst = worst.max(err);
            }
        }
        eprintln!(
            "test 5 {name}: partial sticking (x < 7) up to {worst:.2} from the published curves"
        );
    }
}

/// Test 6: spinning sphere on a plane, v_n = 0.2 m/s, no centre tangential velocity.
///
/// Run with the normal force limited at zero (LIGGGHTS `limitForce on`): with e = 0.5 the
/// damping would otherwise pull at the end of the contact and, through |F_n|, add friction
/// the closed form does not have (17 % here).
/// With e = 0.5 the LIGGGHTS law (tangential damping added in steps that stick, Coulomb
/// limit on the spring alone) lets the friction impulse exceed μ × normal impulse near the
/// start of the contact, so the gross-sliding closed form holds to 10 % here, not to the
/// 0.5 % of test 4 (e = 0.98). At large χ (sticking) the published curves come from models
/// without tangential damping; that regime is reported, not asserted.
#[test]
fn test6_spinning_sphere_on_plane() {
    let (radius, mu, e) = (0.1, 0.4, 0.5);
    let beta_curves = chung_ooi_curves("test6-beta-vs-chi.csv");
    for (name, block, e_mod, nu, rho) in [
        ("Al alloy", 0, 70e9, 0.33, 2700.0),
        ("nylon", 1, 2.5e9, 0.40, 1000.0),
    ] {
        let sphere = material(e_mod, nu, e, mu);
        let e_measured = normal_restitution(sphere, radius, rho, 0.2, true);
        let v_n = 0.2;
        let mut worst_sliding: f64 = 0.0;
        let mut worst_sticking: f64 = 0.0;
        for deg in (5..=85).step_by(5) {
            let v_st = v_n * (deg as f64).to_radians().tan();
            // Contact-point velocity v_x − ω_y R = v_st with v_x = 0.
            let r = oblique_impact(
                sphere,
                radius,
                rho,
                Vec3::new(0.0, 0.0, -v_n),
                Vec3::new(0.0, -v_st / radius, 0.0),
                true,
            );
            let beta = -contact_point_velocity(&r, radius) / v_st;
            let chi = 3.5 * mu * (1.0 + e_measured) * v_n / v_st;
            if chi < 0.8 {
                // Gross sliding: |v_x'| = μ(1+e) v_n, ω' = ω₀ + 2.5 μ (1+e) v_n / R, β = χ − 1.
                let closed_v = mu * (1.0 + e_measured) * v_n;
                let closed_spin_change = 2.5 * closed_v / radius;
                let err_v = relative_error(-r.velocity.x, closed_v);
                worst_sliding = worst_sliding.max(err_v);
                assert!(
                    err_v < 0.10,
                    "{name} {deg}°: v_x' {} vs {closed_v}",
                    r.velocity.x
                );
                let spin_change = r.spin.y + v_st / radius;
                assert!(
                    relative_error(spin_change, closed_spin_change) < 0.10,
                    "{name} {deg}°: ω' − ω₀ {spin_change} vs {closed_spin_change}"
                );
                assert!(
                    (beta - (chi - 1.0)).abs() < 0.10,
                    "{name}: β {beta} vs χ − 1 = {}",
                    chi - 1.0
                );
            }
            let curve = &beta_curves[block].1;
            let (lo, hi) = curve
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                    (a.min(p.0), b.max(p.0))
                });
            if (lo..=hi).contains(&chi) {
                let reference = interpolate(curve, chi);
                let deviation = (beta - reference).abs();
                if chi < 0.8 {
                    assert!(
                        deviation < 0.10,
                        "{name} χ = {chi:.3}: β {beta} vs published {reference}"
                    );
                } else {
                    worst_sticking = worst_sticking.max(deviation);
                }
            }
        }
        eprintln!("test 6 {name}: gross sliding within {worst_sliding:.3} of the closed form; sticking regime β up to {worst_sticking:.3} from the published curve");
    }
}

/// Test 7: two spheres at ±0.2 m/s with equal and opposite spin about the normal of the
/// plane of motion: the contact points move together, so nothing slips and nothing changes.
#[test]
fn test7_opposite_spins_do_not_slip() {
    let radius = 0.1;
    let final_velocity =
        chung_ooi_curves("test7-final-tangential-velocity-vs-initial-angular-velocity.csv");
    let final_spin =
        chung_ooi_curves("test7-final-angular-velocity-vs-initial-angular-velocity.csv");
    for (name, e_mod, nu, rho) in [
        ("Al alloy", 70e9, 0.33, 2700.0),
        ("copper", 120e9, 0.35, 8900.0),
    ] {
        let m = material(e_mod, nu, 0.5, 0.4);
        for (&(w0, v_ref), &(_, w_ref)) in final_velocity[0].1.iter().zip(&final_spin[0].1) {
            let expected = hertz(
                0.5 * sphere_mass(radius, rho),
                0.5 * radius,
                e_mod / (2.0 * (1.0 - nu * nu)),
                0.4,
            );
            let spin = Vec3::new(0.0, w0, 0.0);
            let mut s = head_on_pair(m, radius, rho, 1e-6, 0.2, spin, expected.duration / 400.0);
            run_until_separated(&mut s, &mut NoForcing, 100_000);
            let a = s.particles.index_of(0).unwrap();
            assert!(
                (s.particles.velocity[a].z - v_ref).abs() < 1e-9,
                "{name} ω0 {w0}: v_t {}",
                s.particles.velocity[a].z
            );
            assert!(
                (s.particles.angular_velocity[a].y - w_ref).abs() < 1e-9 * w_ref.abs().max(1.0),
                "{name} ω0 {w0}"
            );
        }
    }
}

/// A sphere launched sliding on a plane ends rolling at u = 5 u₀ / 7.
#[test]
fn sliding_becomes_rolling_at_five_sevenths() {
    let (radius, rho, u0, g) = (0.0025, 2500.0, 0.2, 9.81);
    let m = study_material();
    let y_star = 1.0 / ((1.0 - m.poisson_ratio.powi(2)) / m.youngs_modulus);
    let r_star = radius * PLANE_RADIUS_FACTOR / (1.0 + PLANE_RADIUS_FACTOR);
    // Start at the static overlap, so only the sliding phase matters.
    let weight = sphere_mass(radius, rho) * g;
    let overlap = (weight / (4.0 / 3.0 * y_star * r_star.sqrt())).powf(2.0 / 3.0);
    let mut s = sphere_on_plane(
        m,
        rigid(m.friction, m.restitution),
        radius,
        rho,
        Vec3::new(0.0, 0.0, radius - overlap),
        1e-6,
        Vec3::new(0.0, 0.0, -g),
    );
    s.particles.velocity[0] = Vec3::new(u0, 0.0, 0.0);
    // Sliding lasts 2 u0 / (7 μ g); run three times that.
    let steps = (3.0 * 2.0 * u0 / (7.0 * m.friction * g) / s.dt) as u64;
    s.run(steps, &mut NoForcing).unwrap();
    let i = s.particles.index_of(0).unwrap();
    let u = s.particles.velocity[i].x;
    let rolling = s.particles.angular_velocity[i].y * radius;
    assert!(
        relative_error(u, 5.0 * u0 / 7.0) < 2e-3,
        "final u {u}, expected {}",
        5.0 * u0 / 7.0
    );
    assert!(
        relative_error(rolling, u) < 2e-3,
        "not rolling: ω R {rolling} vs u {u}"
    );
}
