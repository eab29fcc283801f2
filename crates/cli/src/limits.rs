//! `--max-particles`, `--max-memory` and `--max-output`: the limits a run's estimated cost is
//! checked against before anything is allocated (segforce_run::budget).

use clap::Args;
use segforce_run::Limits;

const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

#[derive(Args, Clone, Copy, Debug)]
pub struct LimitArgs {
    /// Refuse a bed of more particles (walls included) [default: 1e7].
    #[arg(long, value_name = "N", value_parser = positive)]
    max_particles: Option<f64>,
    /// Refuse a run whose estimated peak memory passes this [GiB; default: 80 % of this
    /// machine's memory].
    #[arg(long, value_name = "GIB", value_parser = positive)]
    max_memory: Option<f64>,
    /// Refuse a run whose tables, snapshots and checkpoint would pass this [GiB; default: 100].
    #[arg(long, value_name = "GIB", value_parser = positive)]
    max_output: Option<f64>,
}

impl LimitArgs {
    pub fn limits(&self) -> Limits {
        let base = Limits::for_this_machine();
        Limits {
            particles: self.max_particles.unwrap_or(base.particles),
            memory: self.max_memory.map_or(base.memory, |g| g * GIB),
            output: self.max_output.map_or(base.output, |g| g * GIB),
        }
    }
}

fn positive(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
        Ok(v) => Err(format!("{v}: must be positive and finite")),
        Err(e) => Err(format!("{text}: {e}")),
    }
}
