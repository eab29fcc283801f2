//! What a run will cost before anything is allocated: its particles, its memory and the
//! volume of its output, estimated from the scenario alone and refused beyond [`Limits`]
//! (a box a thousand diameters deep, bins a thousandth of a diameter wide, a snapshot every
//! step), naming the number and the limit.

use crate::setup::bed_builder;
use crate::RunError;
use segforce_samplers::FIELD_COUNT;
use segforce_scenario::{defaults, Scenario};

/// Memory per particle [bytes]: state, neighbour list with contact history, cells and the
/// checkpoint's buffer. The prepared benchmark bed takes 0.65 KiB per particle at 56,000
/// particles (BENCHMARKS.md, "Memory"); this leaves room for a run's own buffers.
pub const MEMORY_PER_PARTICLE: f64 = 1024.0;
/// Memory per recorded value [bytes]: the sample, its copy in the checkpoint payload, the
/// table column and its CSV and Parquet encodings while they are written.
pub const MEMORY_PER_VALUE: f64 = 64.0;
/// Output per recorded value [bytes]: 21 in CSV and 10 in Parquet, as written.
pub const OUTPUT_PER_VALUE: f64 = 32.0;
/// Output per particle of a snapshot [bytes]: 183 in the VTP files as written.
pub const OUTPUT_PER_SNAPSHOT_PARTICLE: f64 = 190.0;
/// Output per particle of the checkpoint [bytes]: 396 in a sheared bed (postcard).
pub const OUTPUT_PER_CHECKPOINT_PARTICLE: f64 = 512.0;

/// The most a run may take; `segforce run --max-particles/--max-memory/--max-output` set
/// them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    pub particles: f64,
    /// [bytes].
    pub memory: f64,
    /// [bytes].
    pub output: f64,
}

impl Limits {
    /// Ten million particles (days of this machine per simulated second), four fifths of
    /// the machine's memory (16 GiB where it cannot be read), 100 GiB of output.
    pub fn for_this_machine() -> Self {
        Limits {
            particles: 1e7,
            memory: 0.8 * physical_memory().unwrap_or(20.0 * GIB),
            output: 100.0 * GIB,
        }
    }

    /// Refuses `cost` where it passes a limit (or is not a number), naming both.
    pub fn check(&self, cost: &Cost) -> Result<(), RunError> {
        let over = |needs: String, limit: String, option: &str| {
            Err(RunError::Invalid(format!(
                "the run would need about {needs}, beyond the limit of {limit} \
                 (raise it with {option} if this is meant)"
            )))
        };
        if cost.particles.is_nan() || cost.particles > self.particles {
            return over(
                format!("{:.3e} particles", cost.particles),
                format!("{:.3e}", self.particles),
                "--max-particles",
            );
        }
        if cost.memory.is_nan() || cost.memory > self.memory {
            return over(
                format!("{:.1} GiB of memory", cost.memory / GIB),
                format!("{:.1} GiB", self.memory / GIB),
                "--max-memory GIB",
            );
        }
        if cost.output.is_nan() || cost.output > self.output {
            return over(
                format!("{:.1} GiB of output", cost.output / GIB),
                format!("{:.1} GiB", self.output / GIB),
                "--max-output GIB",
            );
        }
        Ok(())
    }
}

const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// A run's estimated size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cost {
    pub particles: f64,
    /// Peak memory [bytes].
    pub memory: f64,
    /// Files written [bytes].
    pub output: f64,
}

impl Cost {
    /// Of a bed of `particles` alone (the benchmark's).
    pub fn of_particles(particles: f64) -> Self {
        Cost {
            particles,
            memory: particles * MEMORY_PER_PARTICLE,
            output: 0.0,
        }
    }
}

/// The cost of running `scenario`, from its box, durations and sampling intervals.
pub fn cost(scenario: &Scenario) -> Cost {
    let particles = bed_builder(scenario).particle_estimate();
    let sheared = scenario.time.transient + scenario.time.max_averaging;
    let s = &scenario.sampling;
    let bins = defaults::sampling::PROFILE_SPAN * scenario.domain[2] / s.bin_width;
    // The intruder's seven columns; per snapshot each bin's fields, its height and time,
    // and the global series' six.
    let values = sheared / s.intruder_interval * 7.0
        + sheared / s.profile_interval * (bins * (FIELD_COUNT + 2) as f64 + 6.0);
    let snapshots = if s.snapshot_interval > 0.0 {
        (sheared / s.snapshot_interval).floor() + 1.0
    } else {
        0.0
    };
    Cost {
        particles,
        memory: particles * MEMORY_PER_PARTICLE + values * MEMORY_PER_VALUE,
        output: values * OUTPUT_PER_VALUE
            + particles
                * (snapshots * OUTPUT_PER_SNAPSHOT_PARTICLE + OUTPUT_PER_CHECKPOINT_PARTICLE),
    }
}

/// Physical memory [bytes] from /proc/meminfo (Linux); None elsewhere.
fn physical_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(text: &str) -> Scenario {
        segforce_scenario::parse(&format!("version = 1\n{text}")).unwrap()
    }

    /// The estimate follows what the builder makes: the study's default bed.
    #[test]
    fn the_particle_estimate_is_within_a_few_per_cent_of_the_built_bed() {
        let s = scenario("[domain]\nlength = 15\nwidth = 10\ndepth = 20\n");
        let built = bed_builder(&s).build().unwrap();
        let n = built.particles.len() as f64;
        let estimate = cost(&s).particles;
        assert!(
            (estimate - n).abs() < 0.05 * n,
            "estimate {estimate}, built {n}"
        );
    }

    #[test]
    fn a_deep_box_and_fine_sampling_are_refused_with_the_number() {
        let limits = Limits {
            particles: 1e7,
            memory: 16.0 * GIB,
            output: 100.0 * GIB,
        };
        let deep = scenario("[domain]\ndepth = 50000\n[sampling]\nbin_width = 10\n");
        let e = limits.check(&cost(&deep)).unwrap_err().to_string();
        assert!(
            e.contains("particles") && e.contains("--max-particles"),
            "{e}"
        );
        let fine = scenario(
            "[time]\naveraging = 100\n[sampling]\nprofile_interval = 1e-5\nbin_width = 0.01\n",
        );
        let e = limits.check(&cost(&fine)).unwrap_err().to_string();
        assert!(e.contains("GiB of memory"), "{e}");
        let snapshots = scenario("[sampling]\nsnapshot_interval = 1e-5\n");
        let e = limits.check(&cost(&snapshots)).unwrap_err().to_string();
        assert!(e.contains("GiB of output"), "{e}");
        assert!(limits.check(&cost(&scenario(""))).is_ok());
    }
}
