//! Walls carry the bed's weight; checkpoints restart bitwise; results do not depend on the
//! number of threads; bad set-ups are refused before anything runs.

mod common;
use common::*;
use rand::{RngExt, SeedableRng};
use segforce_engine::*;

/// A bed settled under gravity on a bottom wall: the wall force equals the bed's weight
/// within 0.5 % (time average once the kinetic energy has decayed).
#[test]
fn settled_bed_weight_rests_on_bottom_wall() {
    let g = 9.81;
    let mut s = bed(&BedSpec {
        nx: 8,
        ny: 8,
        layers: 8,
        top: false,
        pressure: 0.0,
        wall_speed: 0.0,
        gravity: g,
        seed: 11,
    });
    let p = &s.particles;
    let weight: f64 = (0..p.len())
        .filter(|&i| p.is_free(i))
        .map(|i| p.mass[i] * g)
        .sum();
    let mut settled = false;
    for _ in 0..100 {
        s.run(1_000, &mut NoForcing).unwrap();
        if s.kinetic_energy() < 1e-9 * weight * D {
            settled = true;
            break;
        }
    }
    assert!(
        settled,
        "bed still moving after {} s: KE {}",
        s.time(),
        s.kinetic_energy()
    );
    let mut force = 0.0;
    let samples = 2_000;
    for _ in 0..samples {
        s.step(&mut NoForcing).unwrap();
        force += -s.bodies[0].force.z;
    }
    force /= samples as f64;
    eprintln!(
        "settled after {:.3} s: wall force {force:.6} N, weight {weight:.6} N",
        s.time()
    );
    assert!(
        relative_error(force, weight) < 5e-3,
        "wall force {force} N, weight {weight} N"
    );
}

fn sheared_bed() -> System {
    let mut s = bed(&BedSpec {
        nx: 8,
        ny: 7,
        layers: 8,
        top: true,
        pressure: 1000.0,
        wall_speed: 0.3,
        gravity: 9.81,
        seed: 3,
    });
    s.contact.scheme = TangentialScheme::Synchronized;
    s
}

/// Stops `bed()` at a random step, writes a checkpoint, reads it back and resumes: the
/// final state is bitwise that of a run that never stopped.
fn assert_restart_is_bitwise(bed: impl Fn() -> System, name: &str) {
    let total = 3_000;
    let mut reference = bed();
    reference.run(total, &mut NoForcing).unwrap();

    let stop = rand_chacha::ChaCha8Rng::seed_from_u64(99).random_range(1..total);
    let mut first = bed();
    first.run(stop, &mut NoForcing).unwrap();
    let dir = std::env::temp_dir().join(format!("segforce-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.ckpt");
    write_checkpoint(&path, &first, b"sampler state").unwrap();
    drop(first);
    let (mut resumed, payload) = read_checkpoint(&path).unwrap();
    assert_eq!(payload, b"sampler state");
    resumed.run(total - stop, &mut NoForcing).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(resumed.neighbors.contact_count() > 0);
    assert_eq!(
        resumed, reference,
        "{name}: resumed run (stopped at step {stop}) differs"
    );
}

/// Stop at a random step, write a checkpoint, read it back, resume: the final state is
/// bitwise that of a run that never stopped.
#[test]
fn restart_from_checkpoint_is_bitwise() {
    assert_restart_is_bitwise(sheared_bed, "restart");
}

/// Likewise with a reference flow for the neighbour list's rule (what every run has): the
/// checkpoint carries the flow's velocities at the build and its Lipschitz constant.
#[test]
fn restart_with_a_reference_flow_is_bitwise() {
    let bed = || {
        let mut s = sheared_bed();
        let top = s.domain.hi.z;
        s.set_reference_flow(Some(ReferenceFlow::sample(0.0, top, 20, |z| 0.3 * z / top)));
        s
    };
    assert!(bed().neighbor_settings.reference_flow.is_some());
    assert_restart_is_bitwise(bed, "restart-flow");
}

/// A checkpoint cut short (a full disk, a copy interrupted) or with one byte flipped is
/// refused with a reason, not read as something else and not a panic.
#[test]
fn damaged_checkpoint_is_refused() {
    let mut s = sheared_bed();
    s.run(50, &mut NoForcing).unwrap();
    let dir = std::env::temp_dir().join(format!("segforce-cut-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.ckpt");
    write_checkpoint(&path, &s, b"").unwrap();
    let bytes = std::fs::read(&path).unwrap();
    for keep in [13, 44, bytes.len() / 2, bytes.len() - 1] {
        std::fs::write(&path, &bytes[..keep]).unwrap();
        let err = read_checkpoint(&path).unwrap_err().to_string();
        assert!(err.contains("corrupt"), "{keep} bytes: {err}");
    }
    for at in [12, 50, bytes.len() / 3, bytes.len() - 1] {
        let mut flipped = bytes.clone();
        flipped[at] ^= 0x10;
        std::fs::write(&path, &flipped).unwrap();
        let err = read_checkpoint(&path).unwrap_err().to_string();
        assert!(err.contains("checksum"), "byte {at} flipped: {err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The sheared bed after `steps` steps on `threads` threads.
fn sheared_bed_after(steps: u64, threads: usize) -> System {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut s = sheared_bed();
        s.run(steps, &mut NoForcing).unwrap();
        s
    })
}

/// Same scenario and thread count: same numbers; and here also across thread counts,
/// since work is split in fixed chunks.
#[test]
fn results_are_bitwise_identical_across_runs_and_threads() {
    let run = |threads: usize| sheared_bed_after(2_000, threads);
    let one = run(1);
    assert_eq!(one, run(1));
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

/// The contact kernel's instruction set changes the speed only: every kernel this CPU runs
/// gives bitwise the trajectory of the baseline one, at one thread and at two.
#[test]
fn every_kernel_gives_bitwise_the_same_trajectory() {
    let run = |kernel: Kernel, threads: usize| {
        segforce_engine::select_kernel(kernel).unwrap();
        sheared_bed_after(1_000, threads)
    };
    let reference = run(Kernel::Baseline, 1);
    let available: Vec<Kernel> = Kernel::ALL
        .into_iter()
        .filter(|k| k.is_available())
        .collect();
    eprintln!("kernels this CPU runs: {available:?}");
    for &kernel in &available {
        for threads in [1, 2] {
            assert!(
                run(kernel, threads) == reference,
                "the {kernel} kernel at {threads} thread(s) left the baseline's trajectory"
            );
        }
    }
    segforce_engine::select_kernel(Kernel::best()).unwrap();
}

#[test]
fn checkpoint_of_another_version_or_garbage_is_refused() {
    let dir = std::env::temp_dir().join(format!("segforce-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.ckpt");
    std::fs::write(&path, b"not a checkpoint").unwrap();
    let err = read_checkpoint(&path).unwrap_err().to_string();
    assert!(err.contains("not a segforce checkpoint"), "{err}");
    let mut bytes = b"SEGFCKPT".to_vec();
    bytes.extend_from_slice(&(CHECKPOINT_VERSION + 1).to_le_bytes());
    std::fs::write(&path, &bytes).unwrap();
    let err = read_checkpoint(&path).unwrap_err().to_string();
    assert!(err.contains("format version"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// docs/contact-law.md §7: dt = 1e-5 s is about t_c/35 and 0.11 of the Rayleigh time for the
/// study's bed; a step twice the Rayleigh limit is refused with the limit in the message.
#[test]
fn time_step_guard_reports_and_refuses() {
    let mut s = sheared_bed();
    let report = s.check_time_step(0.15).unwrap();
    assert!(
        (report.collision_time / report.dt - 35.0).abs() < 5.0,
        "{report}"
    );
    assert!(
        (report.dt / report.rayleigh_time - 0.11).abs() < 0.02,
        "{report}"
    );
    s.dt = 5e-5;
    let err = s.check_time_step(0.15).unwrap_err().to_string();
    assert!(
        err.contains("exceeds the limit") && err.contains("Rayleigh"),
        "{err}"
    );
}

/// A blown-up state (non-finite, overlapping, escaped) stops the run with a diagnostic naming
/// the particle.
#[test]
fn blow_up_names_the_particle() {
    let mut s = sheared_bed();
    s.run(10, &mut NoForcing).unwrap();
    let victim = s.particles.index_of(100).unwrap();
    s.particles.velocity[victim].z = f64::NAN;
    let err = s.run(200, &mut NoForcing).unwrap_err().to_string();
    assert!(
        err.contains("particle id 100") && err.contains("non-finite"),
        "{err}"
    );

    // Pushed into a neighbour up to 60 % of their contact distance: the overlap guard, which
    // reads the list when it checks, stops the run at the next check.
    let mut s = sheared_bed();
    s.run(10, &mut NoForcing).unwrap();
    let i = s.particles.index_of(100).unwrap();
    let list = &s.neighbors;
    let j = (list.offsets[i] as usize..list.offsets[i + 1] as usize)
        .map(|k| list.entry(k).0)
        .find(|&j| s.particles.is_free(j))
        .expect("particle 100 has a free neighbour");
    let branch = s
        .domain
        .minimum_image(s.particles.position[i] - s.particles.position[j]);
    let contact = s.particles.radius[i] + s.particles.radius[j];
    s.particles.position[i] -= branch * (1.0 - 0.6 * contact / branch.length());
    let ids = [100, s.particles.id[j]];
    s.guards.check_interval = 1;
    let err = s.run(1, &mut NoForcing).unwrap_err().to_string();
    assert!(
        err.contains("overlaps a neighbour") && err.contains("limit 0.25"),
        "{err}"
    );
    assert!(
        ids.iter()
            .any(|id| err.contains(&format!("particle id {id} "))),
        "{err}"
    );

    let mut s = sheared_bed();
    s.run(10, &mut NoForcing).unwrap();
    let victim = s.particles.index_of(100).unwrap();
    s.particles.position[victim].z = -1.0;
    let err = s.run(200, &mut NoForcing).unwrap_err().to_string();
    assert!(
        err.contains("particle id 100") && err.contains("left the box"),
        "{err}"
    );
}

/// Recorded contacts (each pair once) add up to every particle's net contact force.
#[test]
fn recorded_contacts_add_up_to_particle_forces() {
    let mut s = sheared_bed();
    s.run(500, &mut NoForcing).unwrap();
    s.step(&mut NoForcing).unwrap();
    let mut sum = vec![Vec3::ZERO; s.particles.len()];
    let mut count = 0;
    for c in s.recorded_contacts() {
        sum[c.i] += c.force;
        sum[c.j] -= c.force;
        assert!(c.branch.length() < s.particles.radius[c.i] + s.particles.radius[c.j]);
        count += 1;
    }
    assert_eq!(count, s.neighbors.contact_count());
    for (i, f) in sum.iter().enumerate() {
        let scale = s.particles.force[i].length().max(1e-6);
        assert!(
            (*f - s.particles.force[i]).length() < 1e-9 * scale,
            "particle {i}: {f} vs {}",
            s.particles.force[i]
        );
    }
}
