//! The samples of a run, kept in memory by the runner (and in its checkpoints) and written
//! as the raw tables of the run directory.

use segforce_samplers::{
    field_names, GlobalSample, IntruderSample, PointFields, Profile, Vec3, FIELD_COUNT,
};
use serde::{Deserialize, Serialize};

use crate::run_dir::{RunDir, SampleCounts, GLOBAL, INTRUDER, PROFILES_RAW};
use crate::table::{Column, Table};
use crate::AnalysisError;

/// Every sample of a run so far. Serializable, so that the runner can put it in its
/// checkpoint payload and a restarted run continues the same tables.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Recorder {
    pub intruder: Vec<IntruderSample>,
    pub profiles: Vec<Profile>,
    pub global: Vec<GlobalSample>,
}

impl Recorder {
    /// Writes (or rewrites) `intruder`, `global` and `profiles_raw` as CSV and Parquet,
    /// each file atomically: a flush at any time leaves complete tables.
    pub fn write_raw(&self, run: &RunDir) -> Result<(), AnalysisError> {
        intruder_table(&self.intruder).write_both(run.root(), INTRUDER)?;
        global_table(&self.global).write_both(run.root(), GLOBAL)?;
        profile_table(&self.profiles).write_both(run.root(), PROFILES_RAW)
    }

    /// How many samples of each kind are recorded.
    pub fn counts(&self) -> SampleCounts {
        SampleCounts {
            intruder: self.intruder.len(),
            profiles: self.profiles.len(),
            global: self.global.len(),
        }
    }

    /// Reads the raw tables back from the CSV files of `run`.
    pub fn read_raw(run: &RunDir) -> Result<Recorder, AnalysisError> {
        Ok(Recorder {
            intruder: read_intruder(run)?,
            profiles: read_profiles(run)?,
            global: read_global(run)?,
        })
    }
}

fn intruder_table(samples: &[IntruderSample]) -> Table {
    let column = |name: &str, unit: &str, f: fn(&IntruderSample) -> f64| {
        Column::float(name, unit, samples.iter().map(f).collect())
    };
    Table {
        columns: vec![
            Column::integer(
                "intruder",
                samples.iter().map(|s| i64::from(s.intruder)).collect(),
            ),
            column("time", "s", |s| s.time),
            column("z", "m", |s| s.z),
            column("spring_force", "N", |s| s.spring_force),
            column("contact_force_x", "N", |s| s.contact_force.x),
            column("contact_force_y", "N", |s| s.contact_force.y),
            column("contact_force_z", "N", |s| s.contact_force.z),
            column("segregation_force", "N", |s| s.segregation_force),
        ],
    }
}

fn read_intruder(run: &RunDir) -> Result<Vec<IntruderSample>, AnalysisError> {
    let path = run.csv_path(INTRUDER);
    let table = Table::read_csv(&path)?;
    let c = |name| table.require(name, &path);
    let (intruder, time, z, spring, fx, fy, fz, segregation) = (
        c("intruder")?,
        c("time")?,
        c("z")?,
        c("spring_force")?,
        c("contact_force_x")?,
        c("contact_force_y")?,
        c("contact_force_z")?,
        c("segregation_force")?,
    );
    if let Some(k) = (0..table.rows()).find(|&k| {
        !(intruder[k].fract() == 0.0 && (0.0..=f64::from(u32::MAX)).contains(&intruder[k]))
    }) {
        return Err(AnalysisError::table(
            &path,
            format!(
                "row {}: intruder = {} is not an intruder's number",
                k + 1,
                intruder[k]
            ),
        ));
    }
    Ok((0..table.rows())
        .map(|k| IntruderSample {
            intruder: intruder[k] as u32,
            time: time[k],
            z: z[k],
            spring_force: spring[k],
            contact_force: Vec3::new(fx[k], fy[k], fz[k]),
            segregation_force: segregation[k],
        })
        .collect())
}

fn global_table(samples: &[GlobalSample]) -> Table {
    let column = |name: &str, unit: &str, f: fn(&GlobalSample) -> f64| {
        Column::float(name, unit, samples.iter().map(f).collect())
    };
    Table {
        columns: vec![
            column("time", "s", |s| s.time),
            column("kinetic_energy", "J", |s| s.kinetic_energy),
            Column::integer(
                "contacts",
                samples.iter().map(|s| s.contacts as i64).collect(),
            ),
            column("bottom_wall_pressure", "Pa", |s| s.bottom_wall_pressure),
            column("top_wall_height", "m", |s| s.top_wall_height),
            column("top_wall_pressure", "Pa", |s| s.top_wall_pressure),
        ],
    }
}

fn read_global(run: &RunDir) -> Result<Vec<GlobalSample>, AnalysisError> {
    let path = run.csv_path(GLOBAL);
    let table = Table::read_csv(&path)?;
    let c = |name| table.require(name, &path);
    let (time, energy, contacts, bottom, height, top) = (
        c("time")?,
        c("kinetic_energy")?,
        c("contacts")?,
        c("bottom_wall_pressure")?,
        c("top_wall_height")?,
        c("top_wall_pressure")?,
    );
    Ok((0..table.rows())
        .map(|k| GlobalSample {
            time: time[k],
            kinetic_energy: energy[k],
            contacts: contacts[k] as u64,
            bottom_wall_pressure: bottom[k],
            top_wall_height: height[k],
            top_wall_pressure: top[k],
        })
        .collect())
}

/// Long format: one row per snapshot and height.
fn profile_table(profiles: &[Profile]) -> Table {
    let rows = || {
        profiles
            .iter()
            .enumerate()
            .flat_map(|(s, p)| (0..p.z.len()).map(move |k| (s, p, k)))
    };
    let mut columns = vec![
        Column::integer("snapshot", rows().map(|(s, _, _)| s as i64).collect()),
        Column::float("time", "s", rows().map(|(_, p, _)| p.time).collect()),
        Column::float("z", "m", rows().map(|(_, p, k)| p.z[k]).collect()),
    ];
    let values: Vec<[f64; FIELD_COUNT]> = rows().map(|(_, p, k)| p.points[k].to_values()).collect();
    for (f, (name, unit)) in field_names().into_iter().enumerate() {
        columns.push(Column::float(
            name,
            unit,
            values.iter().map(|v| v[f]).collect(),
        ));
    }
    Table { columns }
}

fn read_profiles(run: &RunDir) -> Result<Vec<Profile>, AnalysisError> {
    let path = run.csv_path(PROFILES_RAW);
    let table = Table::read_csv(&path)?;
    let snapshot = table.require("snapshot", &path)?;
    let time = table.require("time", &path)?;
    let z = table.require("z", &path)?;
    let fields = field_names()
        .iter()
        .map(|(name, _)| table.require(name, &path))
        .collect::<Result<Vec<_>, _>>()?;
    let mut profiles: Vec<Profile> = Vec::new();
    for row in 0..table.rows() {
        if row == 0 || snapshot[row] != snapshot[row - 1] {
            profiles.push(Profile {
                time: time[row],
                ..Default::default()
            });
        }
        let profile = profiles.last_mut().expect("pushed above");
        let values: [f64; FIELD_COUNT] = std::array::from_fn(|f| fields[f][row]);
        profile.z.push(z[row]);
        profile.points.push(PointFields::from_values(&values));
    }
    Ok(profiles)
}
