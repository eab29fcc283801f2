//! A stopped run's state, forcing and remaining steps for LIGGGHTS 3.8
//! (`segforce bench --run RUN_DIR --export-liggghts DIR`), so that both codes step the same
//! state to the run's end and their profiles, lid and F_seg can be compared.

use crate::phase::forcing;
use crate::production::resume_scratch;
use crate::{Limits, RunError};
use segforce_flows::liggghts::{body_type, input, Outputs, Problem};
use serde::Serialize;
use std::path::Path;

/// One tethered intruder as LIGGGHTS sees it.
#[derive(Clone, Debug, Serialize)]
pub struct ExportedIntruder {
    /// Its number in segforce's intruder table.
    pub intruder: usize,
    /// Its atom id in the data file.
    pub atom_id: usize,
    /// [kg].
    pub mass: f64,
    /// Spring stiffness k [N/m].
    pub stiffness: f64,
    /// Anchor height z₀ [m].
    pub anchor: f64,
}

/// What the two codes share, for whoever compares them: the start, the steps, the frame.
#[derive(Clone, Debug, Serialize)]
pub struct Exported {
    /// The run's time and step at the checkpoint, where both start [s].
    pub start_time: f64,
    pub start_step: u64,
    /// Steps to the run's end.
    pub steps: u64,
    /// Δt [s].
    pub time_step: f64,
    /// Height of the bottom wall's plane, where the profiles' z starts [m].
    pub z_bottom: f64,
    /// Flow depth h held through the window [m].
    pub depth: f64,
    /// Box corners [m].
    pub box_lo: [f64; 3],
    pub box_hi: [f64; 3],
    /// Mean bed diameter d [m].
    pub diameter: f64,
    /// Gravity [m/s²].
    pub gravity: [f64; 3],
    pub intruders: Vec<ExportedIntruder>,
    /// LIGGGHTS types of the lid held at P₀ (ZControl), whose mean height `series.txt` holds
    /// after the tethers' forces.
    pub controlled_lid_types: Vec<usize>,
    pub data_file: String,
    pub script_file: String,
}

/// The files [`write_export`] writes: the data file, the script, the manifest.
pub const EXPORT_FILES: [&str; 3] = ["segforce.data", "in.segforce", "export.json"];

/// What `export.json` says of itself.
const MANIFEST_MARK: &[u8] = br#""segforce": "liggghts export""#;

/// Refuses a folder holding one of `names` that segforce did not write (each of ours
/// begins with "segforce" or "# segforce", or is a JSON object holding the manifest's
/// mark), before any work.
pub fn check_export_folder(dir: &Path, names: &[&str]) -> Result<(), RunError> {
    if dir.exists() && !dir.is_dir() {
        return Err(RunError::Invalid(format!(
            "{} is not a folder",
            dir.display()
        )));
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
            return Err(RunError::Invalid(format!(
                "{} exists and was not written by segforce: choose another folder",
                path.display()
            )));
        }
    }
    Ok(())
}

/// Writes [`EXPORT_FILES`] for the run in `run` at its checkpoint into `dir` (created if
/// need be; refused where it holds such a file segforce did not write). The run is only
/// read.
pub fn write_export(run: &Path, limits: &Limits, dir: &Path) -> Result<Exported, RunError> {
    check_export_folder(dir, &EXPORT_FILES)?;
    let [data_file, script_file, manifest_file] = EXPORT_FILES;
    let (data, script, exported) = export(run, limits, data_file, script_file)?;
    std::fs::create_dir_all(dir).map_err(crate::io(dir))?;
    let manifest = Manifest {
        segforce: "liggghts export",
        export: &exported,
    };
    let manifest = serde_json::to_string_pretty(&manifest).expect("the manifest serializes") + "\n";
    for (name, text) in [
        (data_file, data),
        (script_file, script),
        (manifest_file, manifest),
    ] {
        segforce_samplers::write_atomically(&dir.join(name), text.as_bytes())?;
    }
    Ok(exported)
}

#[derive(Serialize)]
struct Manifest<'a> {
    segforce: &'static str,
    export: &'a Exported,
}

/// The data file, the script and the manifest of the run in `dir` at its checkpoint, from a
/// scratch copy (`dir` is only read). LIGGGHTS dumps its particles at the run's snapshot
/// interval and writes its series at the run's intruder interval.
fn export(
    dir: &Path,
    limits: &Limits,
    data_file: &str,
    script_file: &str,
) -> Result<(String, String, Exported), RunError> {
    let (_scratch, (scenario, _run_dir, system, state, _lock)) =
        resume_scratch(dir, limits, "export")?;
    let flow = forcing(&scenario, &state, &system);
    let steps = state.end_step.saturating_sub(system.step);
    if steps == 0 {
        return Err(RunError::Invalid(format!(
            "the checkpoint in {} is at the run's end: export a run stopped before it",
            dir.display()
        )));
    }
    let (data, script) = input(&Problem {
        system: &system,
        forcing: &flow,
        steps,
        data_file,
        // The dumps at the run's snapshot interval, the series at its intruder interval.
        outputs: Some(Outputs {
            dump_every: state.snapshot_every,
            series_every: state.intruder_every,
        }),
    })
    .map_err(|why| RunError::Invalid(format!("{}: {why}", dir.display())))?;
    let p = &system.particles;
    let mut intruders = Vec::new();
    for k in 0..state.intruder_ids.len() {
        let (Some(tether), Some(i)) = (
            state.tether(&scenario, k),
            p.index_of(state.intruder_ids[k]),
        ) else {
            continue;
        };
        intruders.push(ExportedIntruder {
            intruder: k,
            atom_id: i + 1,
            mass: p.mass[i],
            stiffness: tether.stiffness,
            anchor: tether.anchor,
        });
    }
    let controlled_lid_types = (0..system.bodies.len())
        .filter(|&b| system.bodies[b].z_control.is_some())
        .filter(|&b| p.body.contains(&(b as u32)))
        .map(body_type)
        .collect();
    let exported = Exported {
        start_time: system.time(),
        start_step: system.step,
        steps,
        time_step: system.dt,
        z_bottom: state.z_bottom,
        depth: state.depth,
        box_lo: system.domain.lo.to_array(),
        box_hi: system.domain.hi.to_array(),
        diameter: scenario.bed.diameter,
        gravity: system.gravity.to_array(),
        intruders,
        controlled_lid_types,
        data_file: data_file.into(),
        script_file: script_file.into(),
    };
    Ok((data, script, exported))
}
