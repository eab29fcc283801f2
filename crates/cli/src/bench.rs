//! `segforce bench`: particle-steps per second and peak memory on the study's sheared bed.

use anyhow::{Context, Result};
use clap::Args;
use segforce_flows::bench::{prepared_tile, BenchBed, TILE};
use segforce_run::Cost;
use std::path::PathBuf;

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
        segforce_run::liggghts::check_export_folder(dir, &[LIGGGHTS_DATA, LIGGGHTS_SCRIPT])
            .context("--export-liggghts")?;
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
    let (tiles_x, tiles_y) = BenchBed::tiles_for(args.particles, tile.system.particles.len());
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
    let t = bed.time(args.warmup_steps, args.steps)?;
    let kernel = segforce_engine::selected_kernel();
    if args.json {
        let mut value = serde_json::to_value(&t)?;
        value["threads"] = threads.into();
        value["kernel"] = kernel.name().into();
        println!("{value}");
        return Ok(());
    }
    let [ke_start, ke_end] = t.bed_translational_kinetic_energy;
    println!(
        "bed: {} particles ({tiles_x} × {tiles_y} tiles of {TILE:?} d), {threads} thread(s), \
         the {kernel} contact kernel",
        t.particles
    );
    println!(
        "{} steps in {:.3} s: {:.4e} particle-steps/s",
        t.steps, t.seconds, t.particle_steps_per_second
    );
    println!(
        "neighbour rebuilds: {} ({:.0} steps each)",
        t.neighbor_rebuilds,
        t.steps as f64 / t.neighbor_rebuilds.max(1) as f64
    );
    println!("contacts per particle: {:.2}", t.contacts_per_particle);
    println!("bed translational kinetic energy: {ke_start:.4} J → {ke_end:.4} J");
    match t.peak_memory_bytes {
        Some(bytes) => println!("peak memory: {:.1} MiB", bytes as f64 / (1024.0 * 1024.0)),
        None => println!("peak memory: unknown on this system"),
    }
    Ok(())
}

/// `--run RUN_DIR --export-liggghts DIR`: the run's state for LIGGGHTS, nothing timed.
fn export_run(args: &BenchArgs, run: &std::path::Path, dir: &std::path::Path) -> Result<()> {
    let exported = segforce_run::liggghts::write_export(run, &args.limits.limits(), dir)
        .with_context(|| format!("bench --run {} --export-liggghts", run.display()))?;
    println!(
        "wrote {} ({} steps from t = {} s): run it with `liggghts -in {}` there",
        dir.display(),
        exported.steps,
        exported.start_time,
        exported.script_file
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
