//! What each case cost: every `campaign case` appends one line to `scenarios/CASE.cost`,
//! `cpu_seconds wall_seconds`, for the stretch of the run it ran (a case resumed across
//! sessions or Slurm tasks has several), so that a study reports the core-hours it took.

use std::io::Write;
use std::path::Path;

use crate::{Campaign, CampaignError, Case};

/// Appends one stretch of a case's run to its cost file.
pub fn record_cost(path: &Path, cpu_seconds: f64, wall_seconds: f64) -> Result<(), CampaignError> {
    let io = |source| CampaignError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(io)?;
    // One write of one line: appends from cases running side by side do not interleave.
    file.write_all(format!("{cpu_seconds:.3} {wall_seconds:.3}\n").as_bytes())
        .map_err(io)
}

/// The CPU time [s] a case's runs have taken, from its cost file; 0 without one.
pub fn cpu_seconds(path: &Path) -> Result<f64, CampaignError> {
    let text = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0.0),
        Err(source) => {
            return Err(CampaignError::Io {
                path: path.to_path_buf(),
                source,
            })
        }
    };
    text.lines()
        .enumerate()
        .map(|(k, line)| {
            line.split_whitespace()
                .next()
                .and_then(|cpu| cpu.parse::<f64>().ok())
                .filter(|cpu| cpu.is_finite() && *cpu >= 0.0)
                .ok_or_else(|| CampaignError::File {
                    path: path.to_path_buf(),
                    reason: format!("line {}: not `cpu_seconds wall_seconds`", k + 1),
                })
        })
        .sum()
}

/// The core-hours of every case of `campaign` in `dir` so far.
pub fn core_hours(campaign: &Campaign, dir: &Path) -> Result<f64, CampaignError> {
    let mut seconds = 0.0;
    for case in &campaign.cases {
        seconds += cpu_seconds(&case.file(dir, "cost"))?;
    }
    Ok(seconds / 3600.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stretches_add_up_and_a_bad_line_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("case.cost");
        assert_eq!(cpu_seconds(&path).unwrap(), 0.0);
        record_cost(&path, 10.5, 6.0).unwrap();
        record_cost(&path, 4.5, 3.0).unwrap();
        assert_eq!(cpu_seconds(&path).unwrap(), 15.0);
        std::fs::write(&path, "10 6\nten 6\n").unwrap();
        let error = cpu_seconds(&path).unwrap_err().to_string();
        assert!(error.contains("line 2"), "{error}");
    }
}

/// Particle-steps a second of one core of this 2-core machine, the whole run included
/// (building the bed, sampling, analysis): the default run with 3 intruders took 55 s on two
/// threads for 9.3e8. For a rough length of a campaign.
pub const PARTICLE_STEPS_PER_CORE_SECOND: f64 = 8.5e6;

/// A case's size, as `campaign plan` estimates it.
#[derive(Clone, Copy, Debug)]
pub struct CaseEstimate {
    /// Particles, walls included.
    pub particles: f64,
    /// Simulated time from settling to the end of averaging [s].
    pub simulated_time: f64,
    pub particle_steps: f64,
}

impl Case {
    /// The case's particles, simulated time and particle-steps.
    pub fn estimate(&self) -> Result<CaseEstimate, CampaignError> {
        let scenario = segforce_scenario::parse_generated(&self.scenario).map_err(|e| {
            CampaignError::Case {
                case: self.name.clone(),
                reason: e.to_string(),
            }
        })?;
        let particles = segforce_run::cost(&scenario).particles;
        let time = &scenario.time;
        let simulated_time = time.settling + time.shear_ramp + time.transient + time.averaging;
        Ok(CaseEstimate {
            particles,
            simulated_time,
            particle_steps: particles * simulated_time / time.time_step,
        })
    }
}
