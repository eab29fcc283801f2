//! The study's flows, small and short: imposed profiles are followed, the lid holds P₀, the
//! pressure grows with depth at φ ρ g_z, a silo localizes its shear, a run resumes bitwise.

use segforce_analysis::table::Table;
use segforce_analysis::{RunDir, Summary};
use segforce_flows::run::{self as runner, Outcome, RunControl};
use std::sync::atomic::AtomicBool;

struct Finished {
    scenario: segforce_scenario::Scenario,
    summary: Summary,
    profiles: Table,
    _dir: tempfile::TempDir,
    run: RunDir,
}

fn run(text: &str) -> Finished {
    let scenario = segforce_scenario::parse(text).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (run, mut system, mut state) = runner::start(&scenario, &dir.path().join("run")).unwrap();
    let interrupt = AtomicBool::new(false);
    let outcome = runner::run(
        &scenario,
        &run,
        &mut system,
        &mut state,
        RunControl {
            interrupt: &interrupt,
            stop_at_step: None,
            progress: &mut |_| {},
        },
    )
    .unwrap();
    let Outcome::Finished(summary) = outcome else {
        panic!("stopped early")
    };
    let profiles = Table::read_csv(&run.root().join("profiles.csv")).unwrap();
    Finished {
        scenario,
        summary: *summary,
        profiles,
        _dir: dir,
        run,
    }
}

/// Height of the highest bin that is still a packing (φ > 0.3) [m].
fn top_of_bed(z: &[f64], phi: &[f64]) -> f64 {
    z.iter()
        .zip(phi)
        .filter(|(_, &f)| f > 0.3)
        .map(|(&z, _)| z)
        .fold(f64::MIN, f64::max)
}

fn column(t: &Table, name: &str) -> Vec<f64> {
    t.floats(name).unwrap_or_else(|| panic!("no column {name}"))
}

/// A small controlled-velocity bed: 10 d × 8 d × 20 d, short phases (transient and
/// averaging window in seconds).
fn controlled(curvature: f64, gravity: f64, transient: f64, averaging: f64) -> String {
    format!(
        "version = 1\n[domain]\nlength = 10\nwidth = 8\ndepth = 20\n\
         [flow]\ntype = \"controlled-velocity\"\nnormalized_curvature = {curvature}\ngravity = {gravity}\n\
         [time]\nsettling = 0.35\nshear_ramp = 0.02\ntransient = {transient}\naveraging = {averaging}\n\
         [sampling]\nsnapshot_interval = 0\n"
    )
}

/// Issue 4: the measured u(z) follows the imposed one within 5 % of u(h) everywhere beyond
/// 3 d from a wall, and γ̇ at mid-depth is γ̇₀ within 5 %, for C₀h/γ̇₀ ∈ {−2, 0, 2}.
#[test]
fn controlled_velocity_follows_the_imposed_profile() {
    for curvature in [-2.0, 0.0, 2.0] {
        let f = run(&controlled(curvature, 0.0, 0.1, 0.2));
        let segforce_scenario::Flow::ControlledVelocity { shear_rate, .. } = f.scenario.flow else {
            unreachable!()
        };
        let d = f.scenario.bed.diameter;
        let info = f.run.read_run_info().unwrap();
        let log = std::fs::read_to_string(f.run.root().join("log.txt")).unwrap();
        let h: f64 = log
            .split("h = ")
            .nth(1)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse::<f64>()
            .unwrap()
            * d;
        let z_bottom = info.bins.z_lo;
        let (z, u, rate) = (
            column(&f.profiles, "z"),
            column(&f.profiles, "velocity_x"),
            column(&f.profiles, "shear_rate"),
        );
        let c0 = curvature * shear_rate / h;
        let imposed = |z: f64| (shear_rate - 0.5 * c0 * h) * z + 0.5 * c0 * z * z;
        let u_top = imposed(h);
        let mut worst: f64 = 0.0;
        for k in 0..z.len() {
            let zr = z[k] - z_bottom;
            if zr > 3.0 * d && zr < h - 3.0 * d {
                worst = worst.max((u[k] - imposed(zr)).abs() / u_top);
            }
        }
        let mid = segforce_analysis::averaging::interpolate(&z, &rate, z_bottom + 0.5 * h).unwrap();
        eprintln!("C0 h/γ̇0 = {curvature}: worst |u − u_imposed| / u(h) = {worst:.4}, γ̇(h/2) = {mid:.2} 1/s");
        assert!(
            worst < 0.05,
            "C0 h/γ̇0 = {curvature}: profile off by {worst} of u(h)"
        );
        assert!(
            (mid - shear_rate).abs() < 0.05 * shear_rate,
            "C0 h/γ̇0 = {curvature}: γ̇(h/2) = {mid}"
        );
    }
}

/// Issue 4: the lid holds P₀ within 1 % on average, whatever its mass and damping (which
/// leave the segregation force unchanged within its error), and with g_z > 0 the pressure
/// grows linearly with depth at φ ρ g_z within 3 %. The tethered intruder is a point force
/// on the bed: the pressure steps by its spring force over the box's area across it, so the
/// slope is fitted to p with that step (known from the intruder's record) taken off. (A fit
/// with the step free put the slope of one run 4 % off; the steps it fitted over five runs,
/// 4–32 Pa off the spring's −15 to 9 Pa, come from the packing's structure around the
/// intruder more than from its tether, and are not checked.) The profile is sampled every
/// 1 ms (400 snapshots); at 10 ms (40) the slope came out up to 6 % off.
#[test]
fn lid_holds_the_overburden_and_pressure_grows_with_depth() {
    let gravity = 9.81;
    // The pressure profile needs the bed's dilation after shear start to have settled.
    let scenario = controlled(0.0, gravity, 0.3, 0.4)
        .replace("[sampling]\n", "[sampling]\nprofile_interval = 0.001\n");
    let f = run(&scenario);
    let p0 = 1000.0;
    let held = f.summary.global.top_wall_pressure;
    eprintln!("lid pressure {held:.2} Pa for P0 = {p0} Pa");
    assert!((held - p0).abs() < 0.01 * p0, "lid holds {held} Pa");
    let lid = f.scenario.lid.unwrap();
    let other = run(&format!(
        "{}[lid]\nmass = {}\ndamping = {}\n",
        controlled(0.0, gravity, 0.3, 0.4),
        0.5 * lid.mass,
        2.0 * lid.damping
    ));
    let held_other = other.summary.global.top_wall_pressure;
    let (a, b) = (
        &f.summary.segregation_force,
        &other.summary.segregation_force,
    );
    let sigma = (a.stderr.powi(2) + b.stderr.powi(2)).sqrt();
    eprintln!(
        "lid ×½ mass, ×2 damping: pressure {held_other:.2} Pa; F_seg {:.4e} ± {:.1e} N vs {:.4e} ± {:.1e} N",
        b.mean, b.stderr, a.mean, a.stderr
    );
    assert!(
        (held_other - p0).abs() < 0.01 * p0,
        "lighter lid holds {held_other} Pa"
    );
    assert!(
        (a.mean - b.mean).abs() < 3.0 * sigma,
        "F_seg depends on the lid: {} vs {} (σ {sigma})",
        a.mean,
        b.mean
    );
    // The raw bins averaged over the window, p = σ_zz (contact + kinetic).
    let d = f.scenario.bed.diameter;
    let info = f.run.read_run_info().unwrap();
    let raw = Table::read_csv(&f.run.root().join("profiles_raw.csv")).unwrap();
    let (time, z_raw) = (column(&raw, "time"), column(&raw, "z"));
    let fields = [
        column(&raw, "stress_contact_zz"),
        column(&raw, "stress_kinetic_zz"),
        column(&raw, "packing_fraction"),
    ];
    let bins = info.bins.count;
    let mut mean = vec![[0.0; 3]; bins];
    let mut count = vec![0.0; bins];
    for row in (0..raw.rows()).filter(|&r| time[r] >= f.summary.window.start - 1e-12) {
        let k = info.bins.bin_of(z_raw[row]).unwrap();
        for (m, field) in mean[k].iter_mut().zip(&fields) {
            *m += field[row];
        }
        count[k] += 1.0;
    }
    let z: Vec<f64> = (0..bins).map(|k| info.bins.centre(k)).collect();
    let p: Vec<f64> = (0..bins)
        .map(|k| (mean[k][0] + mean[k][1]) / count[k])
        .collect();
    let phi: Vec<f64> = (0..bins).map(|k| mean[k][2] / count[k]).collect();
    let (top, z_eq) = (top_of_bed(&z, &phi), f.summary.z_eq);
    // Two bed diameters from the bottom wall and the lid, and clear of the intruder.
    let fitted: Vec<usize> = (0..bins)
        .filter(|&k| z[k] > info.bins.z_lo + 2.0 * d && z[k] < top - 2.0 * d)
        .filter(|&k| (z[k] - z_eq).abs() > 1.5 * d)
        .collect();
    assert!(fitted.len() >= 8, "{} bins to fit", fitted.len());
    // The box's xy-area [m²] (its sides are given in bed diameters).
    let area = f.scenario.domain[0] * d * f.scenario.domain[1] * d;
    // The tether's mean force on the bed over the window, from the intruder's own record.
    let spring = (a.mean - a.weight) / area;
    let below = |k: usize| f64::from(u8::from(z[k] < z_eq));
    // The slope: least squares p − spring [z < z_eq] = a + s z.
    let rows: Vec<[f64; 2]> = fitted.iter().map(|&k| [1.0, z[k]]).collect();
    let values: Vec<f64> = fitted.iter().map(|&k| p[k] - spring * below(k)).collect();
    let ([_, slope], [_, slope_error]) = least_squares(&rows, &values);
    let mean_phi = fitted.iter().map(|&k| phi[k]).sum::<f64>() / fitted.len() as f64;
    let expected = -mean_phi * f.scenario.bed.density * gravity;
    eprintln!(
        "dp/dz = {slope:.1} ± {slope_error:.1} Pa/m, −φ ρ g_z = {expected:.1} Pa/m \
         (φ = {mean_phi:.4}, {} bins; the spring's step {spring:.1} Pa taken off)",
        fitted.len()
    );
    assert!(
        (slope - expected).abs() < 0.03 * expected.abs(),
        "dp/dz {slope} vs {expected}"
    );
}

/// Least squares of `values` on `rows` (N unknowns): the coefficients and their standard
/// errors, from the residuals' variance and (XᵀX)⁻¹ (Gauss–Jordan on the normal equations).
fn least_squares<const N: usize>(rows: &[[f64; N]], values: &[f64]) -> ([f64; N], [f64; N]) {
    let mut m = [[0.0; N]; N];
    let mut inverse = [[0.0; N]; N];
    let mut v = [0.0; N];
    for (row, y) in rows.iter().zip(values) {
        for i in 0..N {
            v[i] += row[i] * y;
            for j in 0..N {
                m[i][j] += row[i] * row[j];
            }
        }
    }
    for (i, row) in inverse.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for c in 0..N {
        let pivot = (c..N)
            .max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))
            .unwrap();
        m.swap(c, pivot);
        inverse.swap(c, pivot);
        let scale = m[c][c];
        for j in 0..N {
            m[c][j] /= scale;
            inverse[c][j] /= scale;
        }
        for r in (0..N).filter(|&r| r != c) {
            let factor = m[r][c];
            for j in 0..N {
                m[r][j] -= factor * m[c][j];
                inverse[r][j] -= factor * inverse[c][j];
            }
        }
    }
    let coefficients: [f64; N] =
        std::array::from_fn(|i| (0..N).map(|j| inverse[i][j] * v[j]).sum());
    let residuals: f64 = rows
        .iter()
        .zip(values)
        .map(|(row, y)| (y - (0..N).map(|j| row[j] * coefficients[j]).sum::<f64>()).powi(2))
        .sum();
    let variance = residuals / (rows.len() - N) as f64;
    (
        coefficients,
        std::array::from_fn(|i| (variance * inverse[i][i]).sqrt()),
    )
}

/// Issue 4: a vertical silo (θ = 90°, g_z = 0) shears near its bottom wall and moves as a
/// plug above it.
#[test]
fn vertical_silo_localizes_shear_at_the_bottom() {
    let text = "version = 1\n[domain]\nlength = 10\nwidth = 8\ndepth = 20\n\
                [flow]\ntype = \"wall-driven\"\nangle = 90\n\
                [time]\nsettling = 0.35\nshear_ramp = 0.02\ntransient = 0.15\naveraging = 0.2\n\
                [sampling]\nsnapshot_interval = 0\n";
    let f = run(text);
    let d = f.scenario.bed.diameter;
    let info = f.run.read_run_info().unwrap();
    let (z, rate, phi) = (
        column(&f.profiles, "z"),
        column(&f.profiles, "shear_rate"),
        column(&f.profiles, "packing_fraction"),
    );
    let top = top_of_bed(&z, &phi);
    let h = top - info.bins.z_lo;
    let mean = |lo: f64, hi: f64| {
        let v: Vec<f64> = (0..z.len())
            .filter(|&k| (lo..hi).contains(&(z[k] - info.bins.z_lo)))
            .map(|k| rate[k])
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (bottom, upper) = (mean(2.0 * d, 0.3 * h), mean(0.5 * h, h - 3.0 * d));
    eprintln!("silo: mean γ̇ near the bottom {bottom:.2} 1/s, upper half {upper:.2} 1/s");
    assert!(
        bottom > 3.0 * upper.abs(),
        "shear not localized: {bottom} vs {upper}"
    );
}

/// Issue 4 and CHECKS.md (Silbert et al. 2001): a chute at θ = 24° reaches a steady
/// Bagnold-like flow — neither arresting nor accelerating, μ = τ/p = tan θ through the
/// bulk (the momentum balance of a steady uniform layer), a packing fraction constant with
/// depth, and a shear rate that falls towards the surface like sqrt(h − z).
#[test]
fn chute_at_24_degrees_flows_steadily_with_a_bagnold_profile() {
    let text = "version = 1\n[domain]\nlength = 12\nwidth = 8\ndepth = 20\n\
                [flow]\ntype = \"chute\"\nangle = 24\n\
                [time]\nsettling = 0.35\nshear_ramp = 0\ntransient = 0.5\naveraging = 0.5\n\
                [sampling]\nsnapshot_interval = 0\n";
    let f = run(text);
    let d = f.scenario.bed.diameter;
    let info = f.run.read_run_info().unwrap();
    let global = Table::read_csv(&f.run.root().join("global.csv")).unwrap();
    let (t, ke) = (column(&global, "time"), column(&global, "kinetic_energy"));
    let window: Vec<f64> = t
        .iter()
        .zip(&ke)
        .filter(|(&t, _)| t >= info.steady_start)
        .map(|(_, &k)| k)
        .collect();
    let tenth = window.len() / 10;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (early, late) = (
        mean(&window[..tenth]),
        mean(&window[window.len() - tenth..]),
    );
    eprintln!("chute kinetic energy over the window: {early:.4} J → {late:.4} J");
    assert!(late > 0.5 * early, "the flow arrests: {early} → {late} J");
    assert!(
        (late - early).abs() < 0.15 * early,
        "the flow is not steady: {early} → {late} J"
    );

    let (z, phi, mu, rate) = (
        column(&f.profiles, "z"),
        column(&f.profiles, "packing_fraction"),
        column(&f.profiles, "friction"),
        column(&f.profiles, "shear_rate"),
    );
    let surface = top_of_bed(&z, &phi);
    let bulk: Vec<usize> = (0..z.len())
        .filter(|&k| z[k] > info.bins.z_lo + 3.0 * d && z[k] < surface - 3.0 * d)
        .collect();
    let tan = 24f64.to_radians().tan();
    for &k in &bulk {
        assert!(
            (mu[k] - tan).abs() < 0.05 * tan,
            "μ = {} at z = {} (tan θ = {tan})",
            mu[k],
            z[k]
        );
    }
    let mean_phi = bulk.iter().map(|&k| phi[k]).sum::<f64>() / bulk.len() as f64;
    for &k in &bulk {
        assert!(
            (phi[k] - mean_phi).abs() < 0.03 * mean_phi,
            "φ = {} at z = {} (mean {mean_phi})",
            phi[k],
            z[k]
        );
    }
    let (low, high) = (bulk[bulk.len() / 4], bulk[3 * bulk.len() / 4]);
    let bagnold = ((surface - z[low]) / (surface - z[high])).sqrt();
    eprintln!(
        "chute: φ = {mean_phi:.3}, γ̇ {:.2} → {:.2} 1/s (ratio {:.2}, Bagnold {bagnold:.2})",
        rate[low],
        rate[high],
        rate[low] / rate[high]
    );
    assert!(
        (rate[low] / rate[high] - bagnold).abs() < 0.3 * bagnold,
        "shear-rate profile not Bagnold-like"
    );
}

/// Issue 4: the random insertion fills h with about φ ≈ 0.58 worth of spheres, none
/// overlapping, and the quick version of every flow with intruders up to R = 10 builds (its
/// box, R + 6 bed diameters wide, holds the intruder's neighbour cut-off, and its settling
/// time covers the pour).
#[test]
fn randomly_inserted_beds_build_for_every_flow_and_large_intruders() {
    for flow in ["controlled-velocity", "wall-driven", "chute"] {
        for size_ratio in [0.5, 2.0, 6.0, 10.0] {
            // A small intruder's Rayleigh time asks for a shorter step.
            let time_step = if size_ratio < 1.0 { 4e-6 } else { 1e-5 };
            let text = format!(
                "version = 1\n[flow]\ntype = \"{flow}\"\n[intruder]\nsize_ratio = {size_ratio}\n\
                 [time]\ntime_step = {time_step}\n"
            );
            let scenario = segforce_scenario::parse(&text).unwrap().quick();
            let (system, state, _) = runner::build(&scenario)
                .unwrap_or_else(|e| panic!("{flow}, R = {size_ratio}: {e}"));
            let p = &system.particles;
            let d = scenario.bed.diameter;
            let [lx, ly, h] = scenario.domain.map(|v| v * d);
            let free: Vec<usize> = (0..p.len()).filter(|&i| p.is_free(i)).collect();
            let volume: f64 = free
                .iter()
                .filter(|&&i| p.id[i] != state.intruder_id)
                .map(|&i| 4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3))
                .sum();
            // The bed's free spheres (the intruder took the place of a few) as the packing
            // fraction they would have over h less the walls' half diameters.
            let walls = if flow == "chute" { 0.5 * d } else { d };
            let phi = volume / (lx * ly * (h - walls));
            assert!(
                (0.55..0.62).contains(&phi),
                "{flow}, R = {size_ratio}: φ over h {phi}"
            );
            // No two spheres overlap (brute force, periodic in x and y).
            for (a, &i) in free.iter().enumerate() {
                for &j in &free[a + 1..] {
                    let mut r = p.position[i] - p.position[j];
                    r.x -= lx * (r.x / lx).round();
                    r.y -= ly * (r.y / ly).round();
                    assert!(
                        r.length() >= p.radius[i] + p.radius[j] - 1e-12,
                        "{flow}, R = {size_ratio}: spheres {i} and {j} overlap"
                    );
                }
            }
            assert!(
                state.z_top_built > state.z_bottom + h,
                "a loose start deeper than h"
            );
        }
    }
}
