//! Profiles of regular lattices with prescribed velocity fields, against closed forms.

mod common;

use std::f64::consts::PI;

use common::{fcc_lattice, impose_velocity, D};
use segforce_samplers::{depth_profile, kernel_profile, BinGrid, Kernel};

/// Lattice constant: nearest neighbours `a/√2 = d` apart.
const A: f64 = std::f64::consts::SQRT_2 * D;
/// Spheres a little smaller than the spacing, so that none touch.
const RADIUS: f64 = 0.49 * D;

fn layer_grid(layers: usize) -> BinGrid {
    BinGrid::spanning(0.0, layers as f64 * 0.5 * A, 0.5 * A).unwrap()
}

#[test]
fn fcc_lattice_gives_its_packing_fraction_in_every_bin() {
    let system = fcc_lattice(4, 4, A, RADIUS);
    let grid = layer_grid(8);
    assert_eq!(grid.count, 8);
    let profile = depth_profile(&system, &grid).unwrap();
    // Four spheres per cubic cell.
    let expected = 4.0 * (4.0 / 3.0) * PI * RADIUS.powi(3) / A.powi(3);
    let per_layer = 2.0 * 16.0;
    let volume = 16.0 * A * A * 0.5 * A;
    for (k, point) in profile.points.iter().enumerate() {
        assert!(
            (point.packing_fraction - expected).abs() < 1e-12 * expected,
            "bin {k}: phi = {} instead of {expected}",
            point.packing_fraction
        );
        assert!((point.number_density * volume - per_layer).abs() < 1e-9);
    }
}

#[test]
fn binned_velocity_follows_linear_and_parabolic_fields() {
    let mut system = fcc_lattice(3, 4, A, RADIUS);
    let grid = layer_grid(8);
    let shear_rate = 30.0;
    let curvature = 2.0e3;
    for (u, name) in [
        (
            Box::new(move |z: f64| shear_rate * z) as Box<dyn Fn(f64) -> f64>,
            "linear",
        ),
        (Box::new(move |z: f64| 0.5 * curvature * z * z), "parabolic"),
    ] {
        impose_velocity(&mut system, &u);
        let profile = depth_profile(&system, &grid).unwrap();
        for (z, point) in profile.z.iter().zip(&profile.points) {
            // One layer per bin, at its centre: the bin mean is the field there, and
            // nothing fluctuates about it.
            assert!(
                (point.velocity.x - u(*z)).abs() < 1e-12,
                "{name} at z = {z}"
            );
            assert!(point.stress_kinetic.0.iter().all(|c| c.abs() < 1e-9));
        }
    }
}

/// A Gaussian at least 1.5 layer spacings wide sees the lattice as a continuum: the aliasing
/// of a sum over layers `s` apart is of order `exp(−2π² w²/s²)` ≈ 1e-19.
#[test]
fn gaussian_coarse_graining_of_a_lattice_is_the_continuum_field_convolved() {
    let mut system = fcc_lattice(3, 20, A, RADIUS);
    let spacing = 0.5 * A;
    let width = 1.5 * spacing;
    let kernel = Kernel::Gaussian { width };
    let top = 40.0 * spacing;
    // Points far enough from the lattice's ends that the kernel does not see them.
    let heights: Vec<f64> = (0..=40)
        .map(|k| 14.0 * spacing + k as f64 * 12.0 * spacing / 40.0)
        .collect();
    assert!(heights[0] - 9.0 * width >= 0.0 && heights[40] + 9.0 * width <= top);
    let phi = 4.0 * (4.0 / 3.0) * PI * RADIUS.powi(3) / A.powi(3);
    let bulk_density = phi * common::RHO;
    let shear_rate = 30.0;
    impose_velocity(&mut system, |z| shear_rate * z);
    let linear = kernel_profile(&system, &kernel, &heights).unwrap();
    let curvature = 2.0e3;
    impose_velocity(&mut system, |z| 0.5 * curvature * z * z);
    let parabolic = kernel_profile(&system, &kernel, &heights).unwrap();
    for (k, &z) in heights.iter().enumerate() {
        let (l, q) = (&linear.points[k], &parabolic.points[k]);
        assert!((l.packing_fraction - phi).abs() < 1e-9 * phi, "phi at {z}");
        assert!((l.mass_density - bulk_density).abs() < 1e-9 * bulk_density);
        assert!((l.velocity.x - shear_rate * z).abs() < 1e-9 * shear_rate * z);
        // The kernel's own variance w² shows as a fluctuation γ̇² w² of a linear field and as
        // the shift (C/2) w² of a parabolic one.
        let fluctuation = (shear_rate * width).powi(2);
        assert!((l.fluctuation.xx() - fluctuation).abs() < 1e-7 * fluctuation);
        let expected = 0.5 * curvature * (z * z + width * width);
        assert!(
            (q.velocity.x - expected).abs() < 1e-9 * expected,
            "u at {z}"
        );
    }
    // Second differences of the parabolic field: its constant curvature.
    let h = heights[1] - heights[0];
    for w in parabolic.points.windows(3) {
        let second = (w[2].velocity.x - 2.0 * w[1].velocity.x + w[0].velocity.x) / (h * h);
        assert!((second - curvature).abs() < 1e-4 * curvature, "{second}");
    }
}

#[test]
fn kernels_are_normalized_and_their_cumulatives_integrate_them() {
    for kernel in [
        Kernel::Gaussian { width: 0.003 },
        Kernel::Lucy { cutoff: 0.01 },
    ] {
        let reach = kernel.reach();
        let n = 20_000;
        let h = 2.0 * reach / n as f64;
        let mut integral = 0.0;
        for k in 0..n {
            let z = -reach + (k as f64 + 0.5) * h;
            integral += kernel.density(z) * h;
            let exact = kernel.cumulative(z + 0.5 * h) - kernel.cumulative(z - 0.5 * h);
            // The midpoint rule's error, h² ψ''/24 per unit length, is below 1e-6 of ψ(0) h.
            assert!((kernel.density(z) * h - exact).abs() < 1e-6 * kernel.density(0.0) * h);
        }
        assert!((integral - 1.0).abs() < 1e-8, "{kernel}: {integral}");
        assert!(kernel.cumulative(-2.0 * reach) < 1e-15);
        assert!((kernel.cumulative(2.0 * reach) - 1.0).abs() < 1e-15);
        assert_eq!(kernel.to_string().parse::<Kernel>().unwrap(), kernel);
    }
    assert!("tophat:0.1".parse::<Kernel>().is_err());
    assert!("gauss:-1".parse::<Kernel>().is_err());
}
