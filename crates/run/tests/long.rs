//! The long tier: physics checks bin by bin over windows long enough that every bin's
//! average is well resolved. Minutes each, so outside CI: `scripts/test-long` runs them
//! (`cargo test --workspace --profile tests --test long -- --ignored`).

mod common;
use common::*;

/// Over a 2 s window, every bulk bin of a chute at 24° has μ = tan θ within 5 % and φ
/// within 3 % of the bulk mean (Silbert et al. 2001; docs/test-data.md).
#[test]
#[ignore = "long tier: scripts/test-long"]
fn chute_bulk_is_uniform_bin_by_bin() {
    let f = run(
        "version = 1\n[domain]\nlength = 12\nwidth = 8\ndepth = 20\n\
                 [flow]\ntype = \"chute\"\nangle = 24\n\
                 [time]\nsettling = 0.35\nshear_ramp = 0\ntransient = 0.5\naveraging = 2\n\
                 [sampling]\nsnapshot_interval = 0\n",
    );
    let d = f.scenario.bed.diameter;
    let info = f.run.read_run_info().unwrap();
    let (z, phi, mu) = (
        column(&f.profiles, "z"),
        column(&f.profiles, "packing_fraction"),
        column(&f.profiles, "friction"),
    );
    let surface = top_of_bed(&z, &phi);
    let bulk: Vec<usize> = (0..z.len())
        .filter(|&k| z[k] > info.bins.z_lo + 3.0 * d && z[k] < surface - 3.0 * d)
        .collect();
    let tan = 24f64.to_radians().tan();
    let mean_phi = bulk.iter().map(|&k| phi[k]).sum::<f64>() / bulk.len() as f64;
    for &k in &bulk {
        eprintln!("z = {:.4} m: μ = {:.4}, φ = {:.4}", z[k], mu[k], phi[k]);
        assert!(
            (mu[k] - tan).abs() < 0.05 * tan,
            "μ = {} at z = {}",
            mu[k],
            z[k]
        );
        assert!(
            (phi[k] - mean_phi).abs() < 0.03 * mean_phi,
            "φ = {} at z = {} (mean {mean_phi})",
            phi[k],
            z[k]
        );
    }
}

/// Over a 1 s window, every bin beyond 3 d from a wall follows the imposed quadratic
/// profile (C₀h/γ̇₀ = 2, with gravity) within 3 % of u(h) (docs/walls-and-flows.md §6).
#[test]
#[ignore = "long tier: scripts/test-long"]
fn controlled_velocity_profile_bin_by_bin() {
    let f = run(&controlled(2.0, 9.81, 0.4, 1.0));
    let segforce_scenario::Flow::ControlledVelocity(flow) = f.scenario.flow else {
        unreachable!()
    };
    let d = f.scenario.bed.diameter;
    let info = f.run.read_run_info().unwrap();
    let h = f.summary.flow_depth;
    let (z, u) = (column(&f.profiles, "z"), column(&f.profiles, "velocity_x"));
    let imposed = quadratic_profile(flow.shear_rate, 2.0, h);
    for k in 0..z.len() {
        let zr = z[k] - info.bins.z_lo;
        if zr > 3.0 * d && zr < h - 3.0 * d {
            let off = (u[k] - imposed(zr)).abs() / imposed(h);
            eprintln!(
                "z = {zr:.4} m: u = {:.4} m/s, off by {off:.4} of u(h)",
                u[k]
            );
            assert!(off < 0.03, "u off by {off} of u(h) at {zr} m");
        }
    }
}
