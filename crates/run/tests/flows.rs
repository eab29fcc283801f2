//! The statistical tier of the flow tests: the study's flows, small and short, judged by
//! aggregate statistics over several seeds (the bed's random packing), each against a
//! physical tolerance that the seeds' spread must resolve (`common::OverSeeds`). A change
//! that only reorders a sum gives new trajectories and new draws of these statistics, not
//! a failure; a change of the physics beyond the tolerance fails. The per-bin versions with
//! long windows are the long tier (`tests/long.rs`, `scripts/test-long`).

mod common;
use common::*;
use segforce_analysis::table::Table;
use segforce_run as runner;

/// The measured u(z) follows the imposed one (docs/walls-and-flows.md §6): over the bins
/// beyond 3 d from a wall, the root-mean-square deviation is within 5 % of u(h), and γ̇ at
/// mid-depth is γ̇₀ within 5 %, for C₀h/γ̇₀ ∈ {−2, 0, 2}, each over three seeds.
#[test]
fn controlled_velocity_follows_the_imposed_profile() {
    let curvatures = [-2.0, 0.0, 2.0];
    let texts: Vec<String> = curvatures
        .iter()
        .flat_map(|&c| (1..=3).map(move |seed| seeded(&controlled(c, 0.0, 0.1, 0.2), seed)))
        .collect();
    let mut runs = run_all(&texts).into_iter();
    for curvature in curvatures {
        let mut deviation = OverSeeds::new("rms |u − u_imposed| / u(h)");
        let mut mid_rate = OverSeeds::new("γ̇(h/2) / γ̇₀");
        for f in runs.by_ref().take(3) {
            let segforce_scenario::Flow::ControlledVelocity(flow) = f.scenario.flow else {
                unreachable!()
            };
            let shear_rate = flow.shear_rate;
            let d = f.scenario.bed.diameter;
            let info = f.run.read_run_info().unwrap();
            let h = f.summary.flow_depth;
            let z_bottom = info.bins.z_lo;
            let (z, u, rate) = (
                column(&f.profiles, "z"),
                column(&f.profiles, "velocity_x"),
                column(&f.profiles, "shear_rate"),
            );
            let imposed = quadratic_profile(shear_rate, curvature, h);
            let u_top = imposed(h);
            let squares: Vec<f64> = (0..z.len())
                .filter(|&k| z[k] - z_bottom > 3.0 * d && z[k] - z_bottom < h - 3.0 * d)
                .map(|k| ((u[k] - imposed(z[k] - z_bottom)) / u_top).powi(2))
                .collect();
            deviation
                .values
                .push((squares.iter().sum::<f64>() / squares.len() as f64).sqrt());
            let mid =
                segforce_analysis::averaging::interpolate(&z, &rate, z_bottom + 0.5 * h).unwrap();
            mid_rate.values.push(mid / shear_rate);
        }
        eprintln!("C0 h/γ̇0 = {curvature}:");
        deviation.assert_within(0.0, 0.05);
        mid_rate.assert_within(1.0, 0.05);
    }
}

/// The flow depth follows the sheared bed (docs/walls-and-flows.md): over the averaging
/// window the lid's mean plane lies within 0.25 d of z_bottom + h and the intruder's mean
/// height within 0.25 d of its anchor h/2, with and without gravity, over three seeds.
#[test]
fn lid_and_intruder_sit_where_the_flow_depth_puts_them() {
    let gravities = [0.0, 9.81];
    let texts: Vec<String> = gravities
        .iter()
        .flat_map(|&g| (1..=3).map(move |seed| seeded(&controlled(0.0, g, 0.5, 0.3), seed)))
        .collect();
    let mut runs = run_all(&texts).into_iter();
    for gravity in gravities {
        let mut lid = OverSeeds::new("(lid's mean plane − h) / d");
        let mut intruder = OverSeeds::new("(intruder's mean height − h/2) / d");
        for f in runs.by_ref().take(3) {
            let d = f.scenario.bed.diameter;
            let info = f.run.read_run_info().unwrap();
            let h = f.summary.flow_depth;
            lid.values.push((f.summary.global.lid_height - h) / d);
            intruder
                .values
                .push((f.summary.intruders[0].z_eq - info.bins.z_lo - 0.5 * h) / d);
        }
        eprintln!("g = {gravity} m/s²:");
        lid.assert_within(0.0, 0.25);
        intruder.assert_within(0.0, 0.25);
    }
}

/// The lid holds P₀ (docs/walls-and-flows.md §4) within 1 % on average, whatever its mass
/// and damping; and with g_z > 0 the pressure grows linearly with depth at φ ρ g_z within
/// 3 %. The tethered intruder is a point force on the bed: the pressure steps by its spring
/// force over the box's area across it, so the slope is fitted to p with that step (known
/// from the intruder's record) taken off. The profile is sampled every 1 ms (400
/// snapshots); at 10 ms (40) one run's slope came out up to 6 % off. Whether the lid's mass
/// and damping leave the segregation force unchanged is not judged here: over these 0.4 s
/// windows one intruder's F_seg differs between the two lids with a standard error over the
/// seeds of about 1.5 times the intruder's weight, too wide to resolve a change that matters.
#[test]
fn lid_holds_the_overburden_and_pressure_grows_with_depth() {
    let gravity = 9.81;
    let p0 = 1000.0;
    let mut held = OverSeeds::new("lid pressure / P0");
    let mut held_other = OverSeeds::new("lighter, more damped lid: pressure / P0");
    let mut slope_ratio = OverSeeds::new("dp/dz / (−φ ρ g_z)");
    // Each seed twice: the default lid (its profile sampled every millisecond), and a lid
    // of half its mass and twice its damping.
    let lid = segforce_scenario::parse(&controlled(0.0, gravity, 0.3, 0.4))
        .unwrap()
        .lid
        .unwrap();
    let texts: Vec<String> = (1..=4)
        .flat_map(|seed| {
            // The pressure profile needs the bed's dilation after shear start to have settled.
            let text = seeded(&controlled(0.0, gravity, 0.3, 0.4), seed);
            [
                text.replace("[sampling]\n", "[sampling]\nprofile_interval = 0.001\n"),
                format!(
                    "{text}[lid]\nmass = {}\ndamping = {}\n",
                    0.5 * lid.mass,
                    2.0 * lid.damping
                ),
            ]
        })
        .collect();
    let mut runs = run_all(&texts).into_iter();
    while let (Some(f), Some(other)) = (runs.next(), runs.next()) {
        held.values.push(f.summary.global.top_wall_pressure / p0);
        held_other
            .values
            .push(other.summary.global.top_wall_pressure / p0);
        slope_ratio.values.push(pressure_slope_ratio(&f, gravity));
    }
    held.assert_within(1.0, 0.01);
    held_other.assert_within(1.0, 0.01);
    slope_ratio.assert_within(1.0, 0.03);
}

/// dp/dz over the bulk of a run's averaged raw bins, p = σ_zz (contact + kinetic), with the
/// tether's step taken off, over −φ ρ g_z.
fn pressure_slope_ratio(f: &Finished, gravity: f64) -> f64 {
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
    let (top, z_eq) = (top_of_bed(&z, &phi), f.summary.intruders[0].z_eq);
    // Two bed diameters from the bottom wall and the lid, and clear of the intruder.
    let fitted: Vec<usize> = (0..bins)
        .filter(|&k| z[k] > info.bins.z_lo + 2.0 * d && z[k] < top - 2.0 * d)
        .filter(|&k| (z[k] - z_eq).abs() > 1.5 * d)
        .collect();
    assert!(fitted.len() >= 8, "{} bins to fit", fitted.len());
    // The box's xy-area [m²] (its sides are given in bed diameters).
    let area = f.scenario.domain[0] * d * f.scenario.domain[1] * d;
    // The tether's mean force on the bed over the window, from the intruder's own record.
    let force = &f.summary.intruders[0].segregation_force;
    let spring = (force.value - force.weight) / area;
    let below = |k: usize| f64::from(u8::from(z[k] < z_eq));
    let heights: Vec<f64> = fitted.iter().map(|&k| z[k]).collect();
    let values: Vec<f64> = fitted.iter().map(|&k| p[k] - spring * below(k)).collect();
    let slope = segforce_model::fit::fit_line(&heights, &values)
        .unwrap()
        .slope;
    let mean_phi = fitted.iter().map(|&k| phi[k]).sum::<f64>() / fitted.len() as f64;
    slope / (-mean_phi * f.scenario.bed.density * gravity)
}

/// A vertical silo (θ = 90°, g_z = 0) shears near its bottom wall and moves as a plug
/// above it (docs/walls-and-flows.md §7): over three seeds, the mean shear rate of the
/// upper half is less than a third of that near the bottom.
#[test]
fn vertical_silo_localizes_shear_at_the_bottom() {
    let text = "version = 1\n[domain]\nlength = 10\nwidth = 8\ndepth = 20\n\
                [flow]\ntype = \"wall-driven\"\nangle = 90\n\
                [time]\nsettling = 0.35\nshear_ramp = 0.02\ntransient = 0.15\naveraging = 0.2\n\
                [sampling]\nsnapshot_interval = 0\n";
    let mut localization = OverSeeds::new("|γ̇ upper half| / γ̇ near the bottom");
    let texts: Vec<String> = (1..=3).map(|seed| seeded(text, seed)).collect();
    for (f, seed) in run_all(&texts).into_iter().zip(1..) {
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
        eprintln!(
            "silo seed {seed}: mean γ̇ near the bottom {bottom:.2} 1/s, upper half {upper:.2} 1/s"
        );
        localization.values.push(upper.abs() / bottom);
    }
    // Between 0 and 1/3: within 1/6 of 1/6.
    localization.assert_within(1.0 / 6.0, 1.0 / 6.0);
}

/// A chute at θ = 24° reaches a steady Bagnold-like flow (Silbert et al. 2001;
/// docs/test-data.md): neither arresting nor accelerating, μ = τ/p = tan θ through the
/// bulk (the momentum balance of a steady uniform layer), a packing fraction constant with
/// depth, and a shear rate that falls towards the surface like sqrt(h − z); each judged
/// over four seeds by a bulk statistic (not bin by bin).
#[test]
fn chute_at_24_degrees_flows_steadily_with_a_bagnold_profile() {
    let text = "version = 1\n[domain]\nlength = 12\nwidth = 8\ndepth = 20\n\
                [flow]\ntype = \"chute\"\nangle = 24\n\
                [time]\nsettling = 0.35\nshear_ramp = 0\ntransient = 0.5\naveraging = 0.5\n\
                [sampling]\nsnapshot_interval = 0\n";
    let tan = 24f64.to_radians().tan();
    let mut drift = OverSeeds::new("kinetic energy, last tenth / first tenth of the window");
    let mut friction = OverSeeds::new("bulk μ / tan θ");
    let mut packing = OverSeeds::new("rms deviation of φ from the bulk mean / φ");
    let mut bagnold = OverSeeds::new("γ̇ ratio (quarter / three quarters of the bulk) / Bagnold's");
    let texts: Vec<String> = (1..=4).map(|seed| seeded(text, seed)).collect();
    for f in run_all(&texts) {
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
        drift
            .values
            .push(mean(&window[window.len() - tenth..]) / mean(&window[..tenth]));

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
        let of = |v: &[f64]| bulk.iter().map(|&k| v[k]).collect::<Vec<f64>>();
        friction.values.push(mean(&of(&mu)) / tan);
        // Every bulk bin within 3 % of the bulk's mean, as a root mean square over the bins.
        let bulk_phi = of(&phi);
        let mean_phi = mean(&bulk_phi);
        let squares: Vec<f64> = bulk_phi
            .iter()
            .map(|f| (f / mean_phi - 1.0).powi(2))
            .collect();
        packing.values.push(mean(&squares).sqrt());
        let (low, high) = (bulk[bulk.len() / 4], bulk[3 * bulk.len() / 4]);
        let expected = ((surface - z[low]) / (surface - z[high])).sqrt();
        bagnold.values.push(rate[low] / rate[high] / expected);
    }
    drift.assert_within(1.0, 0.15);
    friction.assert_within(1.0, 0.05);
    packing.assert_within(0.0, 0.03);
    bagnold.assert_within(1.0, 0.3);
}

/// The random insertion (docs/walls-and-flows.md §3) fills h with about φ ≈ 0.58 worth of spheres, none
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
            let (system, state, built) = runner::build(&scenario)
                .unwrap_or_else(|e| panic!("{flow}, R = {size_ratio}: {e}"));
            // The check a campaign makes before it builds anything, from the spheres the
            // scenario can hold, is the built bed's or a little stricter.
            let planned = segforce_run::setup::check_time_step(&scenario).unwrap();
            let tight = |planned: f64, built: f64| {
                // Exact where the intruder limits the step (smaller than any bed sphere).
                let smallest_bed = 1.0 - scenario.bed.polydispersity;
                let slack = if size_ratio < smallest_bed {
                    1e-12
                } else {
                    0.02
                };
                planned <= built * (1.0 + 1e-12) && planned >= built * (1.0 - slack)
            };
            assert!(
                tight(planned.rayleigh_time, built.rayleigh_time)
                    && tight(planned.collision_time, built.collision_time),
                "{flow}, R = {size_ratio}: planned {planned}, built {built}"
            );
            let p = &system.particles;
            let d = scenario.bed.diameter;
            let [lx, ly, h] = scenario.domain.map(|v| v * d);
            let free: Vec<usize> = (0..p.len()).filter(|&i| p.is_free(i)).collect();
            let volume: f64 = free
                .iter()
                .filter(|&&i| !state.intruder_ids.contains(&p.id[i]))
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
