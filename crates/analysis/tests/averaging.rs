//! Averaging and differencing of synthetic profiles with known gradients.

mod common;

use common::synthetic_profile;
use segforce_analysis::averaging::{average_profiles, interpolate, Smoothing};
use segforce_samplers::Kernel;

const D: f64 = 0.005;
const BINS: usize = 30;

#[test]
fn linear_fields_are_recovered_exactly_in_every_bin() {
    let (shear_rate, slope, tau_slope) = (30.0, -1.0e4, -2.0e3);
    // Snapshots that differ, so that the time average matters: their mean is the field.
    let profiles: Vec<_> = (0..4)
        .map(|s| {
            let wobble = [1.0, -1.0, 0.5, -0.5][s];
            synthetic_profile(
                s as f64,
                0.0,
                D,
                BINS,
                |z| (shear_rate + wobble) * z,
                |z| 2000.0 + (slope + 100.0 * wobble) * z,
                |z| 500.0 + tau_slope * z,
            )
        })
        .collect();
    for smoothing in [
        Smoothing::MovingAverage { bins: 5 },
        Smoothing::MovingAverage { bins: 1 },
    ] {
        let a = average_profiles(&profiles, &smoothing, D, 2500.0, None).unwrap();
        assert_eq!(a.snapshots, 4);
        for k in 0..BINS {
            let z = a.z[k];
            assert!(
                (a.shear_rate[k] - shear_rate).abs() < 1e-9 * shear_rate,
                "{smoothing}: bin {k}"
            );
            assert!(
                a.shear_rate_gradient[k].abs() < 1e-6,
                "{smoothing}: bin {k}"
            );
            assert!((a.pressure_gradient[k] - slope).abs() < 1e-9 * slope.abs());
            assert!((a.shear_stress_gradient[k] - tau_slope).abs() < 1e-9 * tau_slope.abs());
            let p = 2000.0 + slope * z;
            assert!((a.pressure[k] - p).abs() < 1e-9 * p);
            let i = shear_rate * D * (2500.0 / p).sqrt();
            assert!((a.inertial_number[k] - i).abs() < 1e-9 * i);
            let mu = (500.0 + tau_slope * z) / p;
            assert!((a.friction[k] - mu).abs() < 1e-9 * mu);
        }
    }
}

/// `u = C z²/2`: the 5-bin average adds `C Δz² h(h+1)/6` where its window is whole, which no
/// derivative sees; the `edge_bins` bins at each end, where the window shrinks, are off.
#[test]
fn parabolic_velocity_gives_its_curvature_away_from_the_edges() {
    let curvature = 2.0e3;
    let z_lo = 0.01;
    let profiles = vec![synthetic_profile(
        0.0,
        z_lo,
        D,
        BINS,
        |z| 0.5 * curvature * z * z,
        |_| 1000.0,
        |_| 300.0,
    )];
    let a = average_profiles(&profiles, &Smoothing::default(), D, 2500.0, None).unwrap();
    assert_eq!(a.edge_bins, 4);
    let h = 2.0;
    let offset = curvature * D * D * h * (h + 1.0) / 6.0;
    for k in a.edge_bins..BINS - a.edge_bins {
        let z = a.z[k];
        assert!((a.fields[k].velocity.x - (0.5 * curvature * z * z + offset)).abs() < 1e-12);
        assert!(
            (a.shear_rate[k] - curvature * z).abs() < 1e-9 * curvature * z,
            "bin {k}"
        );
        assert!(
            (a.shear_rate_gradient[k] - curvature).abs() < 1e-6 * curvature,
            "bin {k}"
        );
    }
    // Next to the ends the shrinking window shows: the end bins are not exact.
    assert!((a.shear_rate_gradient[0] - curvature).abs() > 0.1 * curvature);
    assert!((a.shear_rate_gradient[BINS - 1] - curvature).abs() > 0.1 * curvature);
    // Without smoothing, the second-order differences are exact everywhere.
    let raw = average_profiles(
        &profiles,
        &Smoothing::MovingAverage { bins: 1 },
        D,
        2500.0,
        None,
    )
    .unwrap();
    for k in 0..BINS {
        assert!(
            (raw.shear_rate_gradient[k] - curvature).abs() < 1e-6 * curvature,
            "bin {k}"
        );
    }
    // Local values between bins: linear interpolation of γ̇ = C z is exact.
    let z_eq = 0.5 * (a.z[14] + a.z[15]) + 0.1 * D;
    let local = interpolate(&a.z, &a.shear_rate, z_eq).unwrap();
    assert!((local - curvature * z_eq).abs() < 1e-9 * curvature * z_eq);
    assert!(interpolate(&a.z, &a.shear_rate, a.z[0] - D).is_none());
}

/// A Gaussian kernel several bins wide leaves a linear field unchanged where it does not
/// reach the ends, and shifts a parabola by `C w²/2` plus the bins' own `C Δz²/24`.
#[test]
fn kernel_smoothing_keeps_linear_fields_and_curvature_inside() {
    let (curvature, width) = (2.0e3, 1.5 * D);
    let profiles = vec![synthetic_profile(
        0.0,
        0.0,
        D,
        40,
        |z| 0.5 * curvature * z * z,
        |z| 2000.0 - 1.0e4 * z,
        |_| 300.0,
    )];
    let kernel = Kernel::Gaussian { width };
    let a = average_profiles(&profiles, &Smoothing::Kernel(kernel), D, 2500.0, None).unwrap();
    let edge = a.edge_bins;
    assert!(edge >= (8.0 * width / D) as usize);
    for k in edge..40 - edge {
        assert!(
            (a.pressure_gradient[k] + 1.0e4).abs() < 1e-6 * 1.0e4,
            "bin {k}"
        );
        // The bins sample the kernel finely enough for a 1e-3 match of the curvature.
        assert!(
            (a.shear_rate_gradient[k] - curvature).abs() < 1e-3 * curvature,
            "bin {k}"
        );
    }
    assert!(average_profiles(
        &profiles,
        &Smoothing::MovingAverage { bins: 4 },
        D,
        2500.0,
        None
    )
    .is_err());
}

/// A bed of 20 bins under 10 empty ones: the bins above the bed, found from the lid's plane
/// or (without a lid) from the packing, are NaN, and smoothing and differences stop at the
/// bed's top, so that a linear field is recovered exactly in every bed bin up to the top.
#[test]
fn bins_beyond_the_bed_are_nan_and_smoothing_stops_at_its_top() {
    let (shear_rate, slope) = (30.0, -1.0e4);
    let mut profile = synthetic_profile(
        0.0,
        0.0,
        D,
        BINS,
        |z| shear_rate * z,
        |z| 2000.0 + slope * z,
        |_| 300.0,
    );
    for point in &mut profile.points[20..] {
        *point = Default::default();
    }
    let profiles = vec![profile];
    for (top, last) in [(None, 19), (Some(20.0 * D), 19), (Some(19.7 * D), 18)] {
        let a = average_profiles(&profiles, &Smoothing::default(), D, 2500.0, top).unwrap();
        for k in 0..BINS {
            assert_eq!(a.in_bed[k], k <= last, "{top:?}: bin {k}");
            if k > last {
                assert!(
                    a.pressure[k].is_nan() && a.shear_rate[k].is_nan(),
                    "bin {k}"
                );
                assert!(a.fields[k].packing_fraction.is_nan(), "bin {k}");
                continue;
            }
            assert!(
                (a.shear_rate[k] - shear_rate).abs() < 1e-9 * shear_rate,
                "{top:?}: bin {k}"
            );
            assert!(
                (a.pressure_gradient[k] - slope).abs() < 1e-9 * slope.abs(),
                "{top:?}: bin {k}"
            );
        }
        assert_eq!(a.bed_top, top.unwrap_or(20.0 * D));
    }
}
