//! The samples of a run: the runner keeps those it has not yet appended to the raw tables of
//! the run directory, whose lengths its checkpoints record; tests and tools write a whole
//! recorder at once.

use segforce_samplers::{
    field_names, GlobalSample, IntruderSample, PointFields, Profile, Vec3, FIELD_COUNT,
};
use serde::{Deserialize, Serialize};

use crate::run_dir::{RunDir, SampleCounts, GLOBAL, INTRUDER, PROFILES_RAW};
use crate::table::{Column, Table};
use crate::AnalysisError;

/// Samples not yet in the run's tables, and what the tables hold already. Serializable, so
/// that the runner can put it in its checkpoint payload and a restarted run continues the
/// same tables.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Recorder {
    pub intruder: Vec<IntruderSample>,
    pub profiles: Vec<Profile>,
    pub global: Vec<GlobalSample>,
    /// What [`Recorder::append`] has written to the CSV tables so far.
    pub on_disk: OnDisk,
}

/// Rows and bytes of the raw CSV tables that [`Recorder::append`] wrote.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OnDisk {
    pub counts: SampleCounts,
    /// Bytes of `intruder.csv`, `global.csv` and `profiles_raw.csv`.
    pub bytes: [u64; 3],
}

/// The raw tables, in the order of [`OnDisk::bytes`].
const RAW_TABLES: [&str; 3] = [INTRUDER, GLOBAL, PROFILES_RAW];

impl Recorder {
    /// Writes (or rewrites) the recorder's samples, all of them, as the run's `intruder`,
    /// `global` and `profiles_raw` CSV and Parquet tables, each file atomically: for tests
    /// and tools that hold a whole run in memory (the runner appends instead).
    pub fn write_raw(&self, run: &RunDir) -> Result<(), AnalysisError> {
        intruder_table(&self.intruder).write_both(run.root(), INTRUDER)?;
        global_table(&self.global).write_both(run.root(), GLOBAL)?;
        profile_table(&self.profiles, 0).write_both(run.root(), PROFILES_RAW)
    }

    /// How many samples of each kind are recorded, in the tables and pending.
    pub fn counts(&self) -> SampleCounts {
        let on_disk = self.on_disk.counts;
        SampleCounts {
            intruder: on_disk.intruder + self.intruder.len(),
            profiles: on_disk.profiles + self.profiles.len(),
            global: on_disk.global + self.global.len(),
        }
    }

    /// Bytes of memory the pending samples hold, near enough: the runner appends them once
    /// this passes a bound, so that what it keeps does not grow with its wall time.
    pub fn pending_bytes(&self) -> usize {
        let profile = |p: &Profile| {
            std::mem::size_of::<Profile>()
                + p.z.len() * (std::mem::size_of::<f64>() + std::mem::size_of::<PointFields>())
        };
        self.intruder.len() * std::mem::size_of::<IntruderSample>()
            + self.global.len() * std::mem::size_of::<GlobalSample>()
            + self.profiles.iter().map(profile).sum::<usize>()
    }

    /// Appends the pending samples to the run's CSV tables (the first call creates them,
    /// with their headers), flushed to disk, and forgets them: a run keeps in memory only
    /// what it sampled since it last appended (at each checkpoint, and whenever the pending
    /// samples pass a bound).
    pub fn append(&mut self, run: &RunDir) -> Result<(), AnalysisError> {
        let tables = [
            intruder_table(&self.intruder),
            global_table(&self.global),
            profile_table(&self.profiles, self.on_disk.counts.profiles),
        ];
        for (k, table) in tables.iter().enumerate() {
            self.on_disk.bytes[k] =
                table.append_csv(&run.csv_path(RAW_TABLES[k]), self.on_disk.bytes[k])?;
        }
        self.on_disk.counts = self.counts();
        self.intruder.clear();
        self.profiles.clear();
        self.global.clear();
        Ok(())
    }

    /// Refuses a run whose CSV tables are shorter than this recorder says they are (cut or
    /// removed since its checkpoint); changes nothing.
    pub fn check_tables(&self, run: &RunDir) -> Result<(), AnalysisError> {
        for (k, stem) in RAW_TABLES.iter().enumerate() {
            let path = run.csv_path(stem);
            let recorded = self.on_disk.bytes[k];
            let found = std::fs::metadata(&path).map_or(0, |m| m.len());
            if found < recorded {
                return Err(AnalysisError::table(
                    &path,
                    format!(
                        "holds {found} bytes where the checkpoint recorded {recorded}: the \
                         table was cut short or removed; restore it, or start a new run"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Cuts the run's CSV tables back to the lengths this recorder says they had: rows
    /// appended after the checkpoint it came from, by a run stopped before its next one, are
    /// appended again, the same. Checks them first ([`Recorder::check_tables`]).
    pub fn reopen(&self, run: &RunDir) -> Result<(), AnalysisError> {
        self.check_tables(run)?;
        for (k, stem) in RAW_TABLES.iter().enumerate() {
            let path = run.csv_path(stem);
            if self.on_disk.bytes[k] > 0 {
                std::fs::OpenOptions::new()
                    .write(true)
                    .open(&path)
                    .and_then(|f| f.set_len(self.on_disk.bytes[k]))
                    .map_err(|e| AnalysisError::io(&path, e))?;
            }
        }
        Ok(())
    }

    /// Writes the Parquet twin of each raw CSV table, read back in chunks.
    pub fn write_parquet(run: &RunDir) -> Result<(), AnalysisError> {
        for stem in RAW_TABLES {
            Table::csv_to_parquet(
                &run.csv_path(stem),
                &run.root().join(format!("{stem}.parquet")),
            )?;
        }
        Ok(())
    }

    /// Reads the raw tables back from the CSV files of `run`.
    pub fn read_raw(run: &RunDir) -> Result<Recorder, AnalysisError> {
        let mut recorder = Recorder::default();
        each_intruder_sample(run, |s| {
            recorder.intruder.push(s);
            Ok(())
        })?;
        each_profile(run, |p| {
            recorder.profiles.push(p);
            Ok(())
        })?;
        each_global_sample(run, |g| {
            recorder.global.push(g);
            Ok(())
        })?;
        Ok(recorder)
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
            Column::integer("step", samples.iter().map(|s| s.step as i64).collect()),
            column("z", "m", |s| s.z),
            column("spring_force", "N", |s| s.spring_force),
            column("contact_force_x", "N", |s| s.contact_force.x),
            column("contact_force_y", "N", |s| s.contact_force.y),
            column("contact_force_z", "N", |s| s.contact_force.z),
            column("segregation_force", "N", |s| s.segregation_force),
        ],
    }
}

/// Streams the intruder table's samples, in order, to `each`; returns how many there are.
pub fn each_intruder_sample(
    run: &RunDir,
    mut each: impl FnMut(IntruderSample) -> Result<(), AnalysisError>,
) -> Result<usize, AnalysisError> {
    let path = run.csv_path(INTRUDER);
    let mut row = 0;
    Table::for_each_row(
        &path,
        &[
            "intruder",
            "time",
            "step",
            "z",
            "spring_force",
            "contact_force_x",
            "contact_force_y",
            "contact_force_z",
            "segregation_force",
        ],
        |v| {
            row += 1;
            if !(v[0].fract() == 0.0 && (0.0..=f64::from(u32::MAX)).contains(&v[0])) {
                return Err(AnalysisError::table(
                    &path,
                    format!("row {row}: intruder = {} is not an intruder's number", v[0]),
                ));
            }
            each(IntruderSample {
                intruder: v[0] as u32,
                time: v[1],
                step: v[2] as u64,
                z: v[3],
                spring_force: v[4],
                contact_force: Vec3::new(v[5], v[6], v[7]),
                segregation_force: v[8],
            })
        },
    )
}

fn global_table(samples: &[GlobalSample]) -> Table {
    let column = |name: &str, unit: &str, f: fn(&GlobalSample) -> f64| {
        Column::float(name, unit, samples.iter().map(f).collect())
    };
    Table {
        columns: vec![
            column("time", "s", |s| s.time),
            Column::integer("step", samples.iter().map(|s| s.step as i64).collect()),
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

/// Streams the global table's samples, in order, to `each`; returns how many there are.
pub fn each_global_sample(
    run: &RunDir,
    mut each: impl FnMut(GlobalSample) -> Result<(), AnalysisError>,
) -> Result<usize, AnalysisError> {
    Table::for_each_row(
        &run.csv_path(GLOBAL),
        &[
            "time",
            "step",
            "kinetic_energy",
            "contacts",
            "bottom_wall_pressure",
            "top_wall_height",
            "top_wall_pressure",
        ],
        |v| {
            each(GlobalSample {
                time: v[0],
                step: v[1] as u64,
                kinetic_energy: v[2],
                contacts: v[3] as u64,
                bottom_wall_pressure: v[4],
                top_wall_height: v[5],
                top_wall_pressure: v[6],
            })
        },
    )
}

/// Long format: one row per snapshot and height, the snapshots numbered from `first`.
fn profile_table(profiles: &[Profile], first: usize) -> Table {
    let rows = || {
        profiles
            .iter()
            .enumerate()
            .flat_map(move |(s, p)| (0..p.z.len()).map(move |k| (first + s, p, k)))
    };
    let mut columns = vec![
        Column::integer("snapshot", rows().map(|(s, _, _)| s as i64).collect()),
        Column::float("time", "s", rows().map(|(_, p, _)| p.time).collect()),
        Column::integer("step", rows().map(|(_, p, _)| p.step as i64).collect()),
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

/// Streams the raw profile table's snapshots, in order and one at a time, to `each`;
/// returns how many there are.
pub fn each_profile(
    run: &RunDir,
    mut each: impl FnMut(Profile) -> Result<(), AnalysisError>,
) -> Result<usize, AnalysisError> {
    let names = field_names();
    let mut columns = vec!["snapshot", "time", "step", "z"];
    columns.extend(names.iter().map(|(name, _)| name.as_str()));
    let mut current: Option<(f64, Profile)> = None;
    let mut snapshots = 0;
    Table::for_each_row(&run.csv_path(PROFILES_RAW), &columns, |v| {
        if current
            .as_ref()
            .is_some_and(|(snapshot, _)| *snapshot != v[0])
        {
            let (_, done) = current.take().expect("checked above");
            each(done)?;
        }
        let (_, profile) = current.get_or_insert_with(|| {
            snapshots += 1;
            (
                v[0],
                Profile {
                    time: v[1],
                    step: v[2] as u64,
                    ..Default::default()
                },
            )
        });
        let values: [f64; FIELD_COUNT] = std::array::from_fn(|f| v[4 + f]);
        profile.z.push(v[3]);
        profile.points.push(PointFields::from_values(&values));
        Ok(())
    })?;
    if let Some((_, last)) = current {
        each(last)?;
    }
    Ok(snapshots)
}
