//! Samplers on a bed at rest under gravity, built and settled with the engine.

mod common;

use std::sync::OnceLock;

use common::{settled_bed, D, RHO};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use segforce_engine::{System, Vec3};
use segforce_samplers::{
    depth_profile, kernel_profile, sample_global, sample_intruder, BinGrid, ContactForce, Kernel,
    SymmetricTensor, Tether, Walls,
};

const G: f64 = 9.81;

fn bed() -> &'static System {
    static BED: OnceLock<System> = OnceLock::new();
    BED.get_or_init(|| settled_bed(6, 24, G, 7))
}

/// Total weight of the free particles [N].
fn free_weight(s: &System) -> f64 {
    let p = &s.particles;
    (0..p.len())
        .filter(|&i| p.is_free(i))
        .map(|i| p.mass[i] * G)
        .sum()
}

fn area(s: &System) -> f64 {
    let l = s.domain.hi - s.domain.lo;
    l.x * l.y
}

#[test]
fn bed_is_at_rest_and_the_wall_carries_its_weight() {
    let s = bed();
    let global = sample_global(
        s,
        &Walls {
            bottom: 0,
            top: None,
        },
    )
    .unwrap();
    let weight_pressure = free_weight(s) / area(s);
    assert!(global.contacts > 0);
    assert!(global.top_wall_height.is_nan() && global.top_wall_pressure.is_nan());
    assert!(
        (global.bottom_wall_pressure - weight_pressure).abs() < 0.01 * weight_pressure,
        "wall {} Pa, weight {} Pa",
        global.bottom_wall_pressure,
        weight_pressure
    );
    // Kinetic energy negligible against the potential energy of one diameter's drop.
    assert!(global.kinetic_energy < 1e-4 * free_weight(s) * D);
}

/// p(z) of 1d bins against the weight of the particles above, and its slope against
/// `φ ρ g`, away from the wall and the free surface. With each contact's stress spread along
/// its branch, a bin's p is the bin average of the force per area across its horizontal
/// planes: the weight above plus what the particles above still accelerate (Σ m a_z, from
/// their forces), within 0.1 % in every bin, unsmoothed, layering at the wall or not. The
/// settled bed still rings: that inertia reached 1.1 % of the weight near the surface.
#[test]
fn pressure_rises_with_depth_as_the_weight_above() {
    let s = bed();
    let grid = BinGrid::spanning(0.0, s.domain.hi.z, D).unwrap();
    let profile = depth_profile(s, &grid).unwrap();
    let p = &s.particles;
    let top = (0..p.len())
        .filter(|&i| p.is_free(i))
        .map(|i| p.position[i].z)
        .fold(0.0, f64::max);
    let pressure: Vec<f64> = profile.points.iter().map(|q| q.stress().zz()).collect();
    // The bin average over the free particles above of a per-particle force [Pa]: each
    // particle weighs in for the part of the bin that lies below its centre.
    let above = |value: &dyn Fn(usize) -> f64| -> Vec<f64> {
        (0..grid.count)
            .map(|k| {
                let lo = grid.z_lo + k as f64 * grid.width;
                (0..p.len())
                    .filter(|&i| p.is_free(i))
                    .map(|i| value(i) * ((p.position[i].z - lo) / grid.width).clamp(0.0, 1.0))
                    .sum::<f64>()
                    / area(s)
            })
            .collect()
    };
    let weight_above = above(&|i| p.mass[i] * G);
    // What the particles above still accelerate, Σ m a_z = Σ (F_contact,z − m g): at rest
    // zero, in a bed still ringing the difference between the pressure and the weight above.
    let inertia = above(&|i| p.force[i].z - p.mass[i] * G);
    // Bins from the first wholly above the wall's particles to one below the surface.
    let interior: Vec<usize> = (0..grid.count)
        .filter(|&k| grid.centre(k) > 1.5 * D && grid.centre(k) < top - D)
        .collect();
    assert!(interior.len() >= 8, "{} interior bins", interior.len());
    for &k in &interior {
        eprintln!(
            "bin at z = {:.4} m: p = {:.2} Pa, weight above {:.2} Pa, inertia above {:+.2} Pa",
            grid.centre(k),
            pressure[k],
            weight_above[k],
            inertia[k]
        );
        let expected = weight_above[k] + inertia[k];
        assert!(
            (pressure[k] - expected).abs() < 1e-3 * weight_above[k],
            "bin at z = {:.4} m: p = {:.2} Pa, weight and inertia above {expected:.2} Pa",
            grid.centre(k),
            pressure[k],
        );
        // Nearly at rest: what is left of the settling is a small part of the weight.
        assert!(
            inertia[k].abs() < 0.02 * weight_above[k],
            "bin at z = {:.4} m: inertia {:.2} Pa against a weight of {:.2} Pa",
            grid.centre(k),
            inertia[k],
            weight_above[k]
        );
    }
    // Least-squares slope of p(z) against −φ ρ g over the same bins.
    let n = interior.len() as f64;
    let z: Vec<f64> = interior.iter().map(|&k| grid.centre(k)).collect();
    let pz: Vec<f64> = interior.iter().map(|&k| pressure[k]).collect();
    let slope = segforce_model::fit::fit_line(&z, &pz).unwrap().slope;
    let phi = interior
        .iter()
        .map(|&k| profile.points[k].packing_fraction)
        .sum::<f64>()
        / n;
    let hydrostatic = -phi * RHO * G;
    eprintln!("dp/dz = {slope:.1} Pa/m, -phi rho g = {hydrostatic:.1} Pa/m (phi = {phi:.4})");
    assert!((slope - hydrostatic).abs() < 0.03 * hydrostatic.abs());
}

/// Σ_bins σ V = the contacts' total (wall contacts from the contact point to the free
/// particle's centre) + Σ m v' ⊗ v', with v' about each bin's mean velocity; coarsening
/// reproduces wider bins exactly.
#[test]
fn bin_stresses_add_up_to_the_system_total_and_coarsen_exactly() {
    let mut s = bed().clone();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // A shear flow with noise, so that the kinetic part and the bin means matter.
    let p = &mut s.particles;
    for i in 0..p.len() {
        if p.is_free(i) {
            let noise = Vec3::new(
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
            );
            p.velocity[i] = Vec3::new(20.0 * p.position[i].z, 0.0, 0.0) + noise;
        }
    }
    let width = D / 3.0;
    let grid = BinGrid::spanning(0.0, s.domain.hi.z, width).unwrap();
    let profile = depth_profile(&s, &grid).unwrap();
    let volume = area(&s) * width;
    let mut binned = SymmetricTensor::default();
    for point in &profile.points {
        binned += volume * point.stress();
    }
    let p = &s.particles;
    let mut total = contact_total(&s);
    let mut mass = vec![0.0; grid.count];
    let mut momentum = vec![Vec3::ZERO; grid.count];
    for i in (0..p.len()).filter(|&i| p.is_free(i)) {
        let k = grid
            .bin_of(p.position[i].z)
            .expect("every particle in a bin");
        mass[k] += p.mass[i];
        momentum[k] += p.mass[i] * p.velocity[i];
        total += p.mass[i] * SymmetricTensor::symmetric_outer(p.velocity[i], p.velocity[i]);
    }
    for k in 0..grid.count {
        if mass[k] > 0.0 {
            let u = momentum[k] / mass[k];
            total += (-mass[k]) * SymmetricTensor::symmetric_outer(u, u);
        }
    }
    for c in 0..6 {
        let scale = total.zz().abs();
        assert!(
            (binned.0[c] - total.0[c]).abs() < 1e-9 * scale,
            "component {c}: bins {} total {}",
            binned.0[c],
            total.0[c]
        );
    }
    // Three narrow bins merged are one wide bin.
    let wide = depth_profile(
        &s,
        &BinGrid::spanning(0.0, s.domain.hi.z, 3.0 * width).unwrap(),
    )
    .unwrap();
    let merged = profile.coarsen(3);
    assert_eq!(merged.points.len(), wide.points.len());
    for (a, b) in merged.points.iter().zip(&wide.points) {
        for (x, y) in a.to_values().iter().zip(b.to_values()) {
            assert!(
                (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1e-12),
                "{x} vs {y}"
            );
        }
    }
}

/// Σ sym(b ⊗ f) over the contacts: between free particles `b = r_ij`, between a free and a
/// wall particle `b` from the contact point to the free particle's centre.
fn contact_total(s: &System) -> SymmetricTensor {
    let p = &s.particles;
    let mut total = SymmetricTensor::default();
    for c in s.recorded_contacts() {
        total += match (p.is_free(c.i), p.is_free(c.j)) {
            (true, true) => SymmetricTensor::symmetric_outer(c.branch, c.force),
            (true, false) | (false, true) => {
                let (free, force) = if p.is_free(c.i) {
                    (c.i, c.force)
                } else {
                    (c.j, -c.force)
                };
                let distance = c.branch.length();
                let overlap = p.radius[c.i] + p.radius[c.j] - distance;
                let sign = if free == c.i { 1.0 } else { -1.0 };
                let branch = sign * (p.radius[free] - 0.5 * overlap) / distance * c.branch;
                SymmetricTensor::symmetric_outer(branch, force)
            }
            (false, false) => SymmetricTensor::default(),
        };
    }
    total
}

/// ∫ ρ dz A is the free mass and ∫ σ_contact dz A the contacts' total, with wall contacts
/// counted from the contact point to the free particle's centre.
#[test]
fn kernel_fields_integrate_to_the_system_totals() {
    let s = bed();
    let kernel = Kernel::Lucy { cutoff: 1.5 * D };
    let h = kernel.reach() / 60.0;
    let n = (s.domain.hi.z / h) as usize + 120;
    let heights: Vec<f64> = (0..n).map(|k| -kernel.reach() + k as f64 * h).collect();
    let profile = kernel_profile(s, &kernel, &heights).unwrap();
    let a = area(s);
    let p = &s.particles;
    let mass: f64 = (0..p.len())
        .filter(|&i| p.is_free(i))
        .map(|i| p.mass[i])
        .sum();
    let integrated_mass: f64 = profile.points.iter().map(|q| q.mass_density * h * a).sum();
    assert!((integrated_mass - mass).abs() < 1e-6 * mass);
    let total = contact_total(s);
    let mut integrated = SymmetricTensor::default();
    for q in &profile.points {
        integrated += (h * a) * q.stress_contact;
    }
    for c in 0..6 {
        assert!(
            (integrated.0[c] - total.0[c]).abs() < 1e-6 * total.zz().abs(),
            "component {c}: {} vs {}",
            integrated.0[c],
            total.0[c]
        );
    }
}

#[test]
fn intruder_contact_force_balances_its_weight_at_rest() {
    let s = bed();
    let p = &s.particles;
    // A free particle in the middle of the bed plays the intruder.
    let i = (0..p.len())
        .filter(|&i| p.is_free(i))
        .min_by(|&a, &b| {
            let mid = 8.0 * D;
            (p.position[a].z - mid)
                .abs()
                .total_cmp(&(p.position[b].z - mid).abs())
        })
        .unwrap();
    let id = p.id[i];
    let tether = Tether {
        stiffness: 100.0,
        anchor: p.position[i].z - 1e-4,
    };
    let recorded = sample_intruder(s, 0, id, Some(&tether), ContactForce::Recorded).unwrap();
    // The last step ran without a forcing, so the engine's force is the contacts' alone.
    let net = sample_intruder(
        s,
        0,
        id,
        Some(&tether),
        ContactForce::NetLessApplied(Vec3::ZERO),
    )
    .unwrap();
    assert!(
        (recorded.contact_force - net.contact_force).length() < 1e-9 * net.contact_force.length()
    );
    let weight = p.mass[i] * G;
    assert!((recorded.contact_force.z - weight).abs() < 0.01 * weight);
    assert!((recorded.spring_force + 100.0 * 1e-4).abs() < 1e-12);
    assert!((recorded.segregation_force - (100.0 * 1e-4 + weight)).abs() < 1e-12);
    let free = sample_intruder(s, 0, id, None, ContactForce::Recorded).unwrap();
    assert!(free.segregation_force.is_nan() && free.spring_force == 0.0);
    assert!(sample_intruder(s, 0, u32::MAX, None, ContactForce::Recorded).is_err());
}
