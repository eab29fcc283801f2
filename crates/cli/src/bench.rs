//! `segforce bench`: particle-steps per second and peak memory on the study's sheared bed.

use anyhow::{bail, Context, Result};
use clap::Args;
use segforce_flows::bench::{prepared_tile, BenchBed, TILE};
use segforce_run::Cost;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args)]
pub struct BenchArgs {
    /// Number of particles wanted (walls included); the bed is made of whole
    /// 15 d × 10 d × 40 d tiles (about 7,000 particles each).
    #[arg(long, default_value_t = 7000)]
    particles: usize,
    /// Steps timed (at least one).
    #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = crate::thread_count)]
    threads: Option<usize>,
    /// Steps that prepare the tile (pour and compaction under the lid at P₀, then shear)
    /// before timing; not timed. The pour of the 40 d tile needs about 40 % of 100,000.
    #[arg(long, default_value_t = 100_000)]
    prepare_steps: u64,
    /// Untimed steps on the final bed before the timed ones.
    #[arg(long, default_value_t = 200)]
    warmup_steps: u64,
    /// Seed of the bed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Reuse (or create) the prepared tile in this checkpoint file.
    #[arg(long)]
    tile_cache: Option<PathBuf>,
    /// Also write the same problem for LIGGGHTS 3.8 (`bench.data`, `in.bench`) in this folder.
    /// With --run: instead of timing, write the run's state at its checkpoint, its forcing
    /// and the steps left to its end (`segforce.data`, `in.segforce`, and `export.json`
    /// naming the start, the intruders' atoms and the lid's type), with particle dumps at
    /// the run's snapshot interval and the tethers' forces at its intruder interval, so that
    /// both codes step the same state side by side (validation/liggghts/); --steps,
    /// --warmup-steps and --json do not apply.
    #[arg(long)]
    export_liggghts: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// The contact kernel's instruction set: baseline, avx2 or avx512 [default: the widest
    /// this CPU runs, or the environment's SEGFORCE_KERNEL]. Every kernel gives bitwise
    /// the same results; this compares their speed.
    #[arg(long, value_parser = kernel_name)]
    kernel: Option<segforce_engine::Kernel>,
    /// Instead of the bench bed: from the checkpoint of this run (stopped part-way with
    /// `segforce run --stop-at-step`), time --steps of the bare engine step and then of the
    /// run's own loop (samplers, profiles, tether, lid, checkpoints), on the same state and
    /// threads. The run directory is only read.
    #[arg(long, value_name = "RUN_DIR", conflicts_with_all = ["particles", "tile_cache", "prepare_steps", "seed"])]
    run: Option<PathBuf>,
    #[command(flatten)]
    limits: crate::limits::LimitArgs,
}

/// The files `--export-liggghts` writes.
const LIGGGHTS_DATA: &str = "bench.data";
const LIGGGHTS_SCRIPT: &str = "in.bench";
/// The files `--run --export-liggghts` writes.
const RUN_DATA: &str = "segforce.data";
const RUN_SCRIPT: &str = "in.segforce";
const RUN_MANIFEST: &str = "export.json";

/// What `export.json` says of itself.
const MANIFEST_MARK: &[u8] = br#""segforce": "liggghts export""#;

/// Refuses an export folder holding one of `names` that segforce did not write (each of
/// ours begins with "segforce" or "# segforce", or is a JSON object holding
/// [`MANIFEST_MARK`]), before any work.
fn check_export_folder(dir: &std::path::Path, names: &[&str]) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!("--export-liggghts: {} is not a folder", dir.display());
    }
    for name in names {
        let path = dir.join(name);
        let ours = |old: &[u8]| {
            old.starts_with(b"segforce")
                || old.starts_with(b"# segforce")
                || (old.starts_with(b"{")
                    && old.windows(MANIFEST_MARK.len()).any(|w| w == MANIFEST_MARK))
        };
        let foreign = match std::fs::read(&path) {
            Ok(old) => !ours(&old),
            Err(e) => e.kind() != std::io::ErrorKind::NotFound,
        };
        if foreign {
            bail!(
                "--export-liggghts: {} exists and was not written by segforce: choose another folder",
                path.display()
            );
        }
    }
    Ok(())
}

/// `--kernel NAME`: one of the kernels (whether this CPU runs it is checked before work).
fn kernel_name(text: &str) -> Result<segforce_engine::Kernel, String> {
    segforce_engine::Kernel::from_name(text)
        .ok_or_else(|| format!("'{text}' is not a kernel: baseline, avx2 or avx512"))
}

pub fn run(args: BenchArgs) -> Result<()> {
    if let Some(kernel) = args.kernel {
        segforce_engine::select_kernel(kernel).map_err(anyhow::Error::msg)?;
    }
    if let (Some(run), Some(dir)) = (&args.run, &args.export_liggghts) {
        return export_run(&args, run, dir);
    }
    if let Some(dir) = &args.run {
        let threads = crate::worker_threads(args.threads);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        return pool.install(|| production(&args, dir, threads));
    }
    if let Some(dir) = &args.export_liggghts {
        check_export_folder(dir, &[LIGGGHTS_DATA, LIGGGHTS_SCRIPT])?;
    }
    // Before the tile is prepared: a bed beyond the limits is refused at once.
    args.limits
        .limits()
        .check(&Cost::of_particles(args.particles as f64))
        .context("--particles")?;
    let threads = crate::worker_threads(args.threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    pool.install(|| bench(&args, threads))
}

fn tile(args: &BenchArgs) -> Result<BenchBed> {
    if let Some(path) = &args.tile_cache {
        if path.exists() {
            // Only a tile of this segforce is reused; anything else there (a run's
            // checkpoint, a file of the user's, a tile of another version) is left alone.
            return BenchBed::read_cache(path).with_context(|| {
                format!(
                    "--tile-cache {} exists and is not a benchmark tile of this segforce: \
                     remove it to prepare the tile again, or choose another path",
                    path.display()
                )
            });
        }
    }
    let bed = prepared_tile(args.prepare_steps, args.seed)?;
    if let Some(path) = &args.tile_cache {
        bed.write_cache(path)?;
    }
    Ok(bed)
}

fn bench(args: &BenchArgs, threads: usize) -> Result<()> {
    let tile = tile(args)?;
    let per_tile = tile.system.particles.len();
    let tiles = ((args.particles as f64 / per_tile as f64).round() as usize).max(1);
    // Keep the tiled bed as square as the 3:2 tile allows.
    let tiles_y = (1..=tiles)
        .rev()
        .find(|&ty| tiles.is_multiple_of(ty) && ty * ty <= tiles)
        .unwrap_or(1);
    let tiles_x = tiles / tiles_y;
    let mut bed = tile.tiled(tiles_x, tiles_y)?;
    if let Some(dir) = &args.export_liggghts {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let (data, script) = bed
            .liggghts_input(args.warmup_steps + args.steps, LIGGGHTS_DATA)
            .map_err(|why| anyhow::anyhow!("--export-liggghts: {why}"))?;
        for (name, text) in [(LIGGGHTS_DATA, data), (LIGGGHTS_SCRIPT, script)] {
            segforce_samplers::write_atomically(&dir.join(name), text.as_bytes())?;
        }
    }
    bed.system.run(args.warmup_steps, &mut bed.forcing)?;
    let bed_ke = |s: &segforce_engine::System| -> f64 {
        let p = &s.particles;
        (0..p.len())
            .filter(|&i| p.is_free(i))
            .map(|i| 0.5 * p.mass[i] * p.velocity[i].length_squared())
            .sum()
    };
    let ke_start = bed_ke(&bed.system);
    let builds_before = bed.system.neighbors.builds;
    let start = Instant::now();
    bed.system.run(args.steps, &mut bed.forcing)?;
    let seconds = start.elapsed().as_secs_f64();
    let ke_end = bed_ke(&bed.system);
    let n = bed.system.particles.len();
    let rate = (n as u64 * args.steps) as f64 / seconds;
    let rebuilds = bed.system.neighbors.builds - builds_before;
    let contacts = 2.0 * bed.system.neighbors.contact_count() as f64 / n as f64;
    let peak = peak_memory_bytes();
    let l = bed.system.domain.hi - bed.system.domain.lo;
    let d = segforce_flows::bench::DIAMETER;
    if args.json {
        let value = serde_json::json!({
            "particles": n, "steps": args.steps, "threads": threads, "seconds": seconds,
            "kernel": segforce_engine::selected_kernel().name(),
            "particle_steps_per_second": rate, "neighbor_rebuilds": rebuilds,
            "contacts_per_particle": contacts, "peak_memory_bytes": peak,
            "box_in_bed_diameters": [l.x / d, l.y / d, l.z / d],
            "bed_translational_kinetic_energy": [ke_start, ke_end],
        });
        println!("{value}");
    } else {
        println!(
            "bed: {n} particles ({tiles_x} × {tiles_y} tiles of {:?} d), {threads} thread(s), \
             the {} contact kernel",
            TILE,
            segforce_engine::selected_kernel()
        );
        println!(
            "{} steps in {seconds:.3} s: {rate:.4e} particle-steps/s",
            args.steps
        );
        println!(
            "neighbour rebuilds: {rebuilds} ({:.0} steps each)",
            args.steps as f64 / rebuilds.max(1) as f64
        );
        println!("contacts per particle: {contacts:.2}");
        println!("bed translational kinetic energy: {ke_start:.4} J → {ke_end:.4} J");
        match peak {
            Some(bytes) => println!("peak memory: {:.1} MiB", bytes as f64 / (1024.0 * 1024.0)),
            None => println!("peak memory: unknown on this system"),
        }
    }
    Ok(())
}

/// `--run RUN_DIR --export-liggghts DIR`: the run's state for LIGGGHTS, nothing timed.
fn export_run(args: &BenchArgs, run: &std::path::Path, dir: &std::path::Path) -> Result<()> {
    check_export_folder(dir, &[RUN_DATA, RUN_SCRIPT, RUN_MANIFEST])?;
    let (data, script, exported) =
        segforce_run::liggghts::export(run, &args.limits.limits(), RUN_DATA, RUN_SCRIPT)
            .with_context(|| format!("bench --run {} --export-liggghts", run.display()))?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let manifest = serde_json::json!({ "segforce": "liggghts export", "export": exported });
    for (name, text) in [
        (RUN_DATA, data),
        (RUN_SCRIPT, script),
        (
            RUN_MANIFEST,
            serde_json::to_string_pretty(&manifest)? + "\n",
        ),
    ] {
        segforce_samplers::write_atomically(&dir.join(name), text.as_bytes())?;
    }
    println!(
        "wrote {} ({} steps from t = {} s): run it with `liggghts -in {RUN_SCRIPT}` there",
        dir.display(),
        exported.steps,
        exported.start_time
    );
    Ok(())
}

/// `--run RUN_DIR`: the run's loop against the engine's step, back to back.
fn production(args: &BenchArgs, dir: &std::path::Path, threads: usize) -> Result<()> {
    let t =
        segforce_run::time_production(dir, &args.limits.limits(), args.warmup_steps, args.steps)
            .with_context(|| format!("bench --run {}", dir.display()))?;
    let ratio = t.production / t.engine;
    if args.json {
        let value = serde_json::json!({
            "particles": t.particles, "from_step": t.from_step, "steps": t.steps,
            "threads": threads, "kernel": segforce_engine::selected_kernel().name(),
            "engine_particle_steps_per_second": t.engine,
            "production_particle_steps_per_second": t.production, "production_over_engine": ratio,
            "engine_rebuilds": t.rebuilds,
        });
        println!("{value}");
    } else {
        println!(
            "run {}: {} particles from step {}, {threads} thread(s), {} steps each",
            dir.display(),
            t.particles,
            t.from_step,
            t.steps
        );
        println!(
            "engine step alone: {:.4e} particle-steps/s, {} neighbour-list builds",
            t.engine, t.rebuilds
        );
        println!("the run's loop:    {:.4e} particle-steps/s", t.production);
        println!("run loop / engine: {ratio:.3}");
    }
    Ok(())
}

/// Peak resident set size of this process (Linux `VmHWM`).
fn peak_memory_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}
