//! Series of whole-system quantities.

use segforce_engine::System;
use serde::{Deserialize, Serialize};

use crate::{xy_area, SamplerError};

/// Which rigid bodies are the walls.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Walls {
    /// Index of the bottom wall in `System::bodies`.
    pub bottom: usize,
    /// Index of the top wall (the lid), absent in free-surface flows.
    pub top: Option<usize>,
}

/// One sample of the global series.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GlobalSample {
    /// Simulated time [s].
    pub time: f64,
    /// The step of the sample: an exact key to join tables on.
    pub step: u64,
    /// Translational plus rotational kinetic energy of the free particles [J].
    pub kinetic_energy: f64,
    /// Number of touching pairs of the last force evaluation.
    pub contacts: u64,
    /// Normal stress on the bottom wall, `−F_z / (L_x L_y)` [Pa] (the bed pushes it down).
    pub bottom_wall_pressure: f64,
    /// Mean height of the top wall's particle centres [m]; NaN without a top wall.
    pub top_wall_height: f64,
    /// Normal stress on the top wall, `F_z / (L_x L_y)` [Pa] (the bed pushes it up); NaN
    /// without a top wall. Equals `P_0` on average when the lid holds the overburden.
    pub top_wall_pressure: f64,
}

/// Samples the global series.
pub fn sample_global(system: &System, walls: &Walls) -> Result<GlobalSample, SamplerError> {
    let body = |index: usize| {
        system.bodies.get(index).ok_or(SamplerError::UnknownWall {
            index,
            count: system.bodies.len(),
        })
    };
    let area = xy_area(system);
    let bottom = body(walls.bottom)?;
    let (top_wall_height, top_wall_pressure) = match walls.top {
        Some(top) => {
            let lid = body(top)?;
            let p = &system.particles;
            let (sum, n) = (0..p.len())
                .filter(|&i| p.body[i] as usize == top)
                .fold((0.0, 0usize), |(s, n), i| (s + p.position[i].z, n + 1));
            (sum / n as f64, lid.force.z / area)
        }
        None => (f64::NAN, f64::NAN),
    };
    Ok(GlobalSample {
        time: system.time(),
        step: system.step,
        kinetic_energy: system.kinetic_energy(),
        contacts: system.recorded_contacts().count() as u64,
        bottom_wall_pressure: -bottom.force.z / area,
        top_wall_height,
        top_wall_pressure,
    })
}
