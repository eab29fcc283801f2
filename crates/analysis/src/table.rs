//! Column tables with units, written as CSV and as Parquet under the same column names
//! (`z`, `shear_rate`), and read back from CSV. The units are in the CSV's twin
//! `NAME.units.csv` (`column,unit`) and in the Parquet file's key-value metadata under
//! `units` (a JSON object column → unit).
//!
//! The Parquet files hold required DOUBLE, INT64 and UTF-8 columns, compressed with zstd; one
//! row group for a table written whole, row groups of 1 MiB of values for one converted from
//! its CSV. Their key-value metadata say what they are, so that a file moved out of its
//! folder still does: `units`, `segforce_version`, `git_revision` (where the build knew it)
//! and, for a file in a run directory, the run's `scenario` (its resolved TOML) and `seed`.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use parquet::basic::{Compression, LogicalType, Repetition, Type as PhysicalType, ZstdLevel};
use parquet::column::writer::ColumnWriter;
use parquet::data_type::ByteArray;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;
use segforce_samplers::write_atomically;

use crate::AnalysisError;

/// The values of one column.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    Float(Vec<f64>),
    Integer(Vec<i64>),
    /// A label (a flow's type): UTF-8 strings in Parquet.
    Text(Vec<String>),
}

impl Values {
    fn len(&self) -> usize {
        match self {
            Values::Float(v) => v.len(),
            Values::Integer(v) => v.len(),
            Values::Text(v) => v.len(),
        }
    }
}

/// One named column with its unit (`"1"` for dimensionless, `""` for a count or index).
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    pub name: String,
    pub unit: String,
    pub values: Values,
}

impl Column {
    pub fn float(name: impl Into<String>, unit: impl Into<String>, values: Vec<f64>) -> Self {
        Column {
            name: name.into(),
            unit: unit.into(),
            values: Values::Float(values),
        }
    }

    pub fn integer(name: impl Into<String>, values: Vec<i64>) -> Self {
        Column {
            name: name.into(),
            unit: String::new(),
            values: Values::Integer(values),
        }
    }

    pub fn text(name: impl Into<String>, values: Vec<String>) -> Self {
        Column {
            name: name.into(),
            unit: String::new(),
            values: Values::Text(values),
        }
    }
}

/// Columns of equal length.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    pub columns: Vec<Column>,
}

impl Table {
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.values.len())
    }

    /// The float values of column `name` (an integer column is converted; a text column
    /// has none).
    pub fn floats(&self, name: &str) -> Option<Vec<f64>> {
        self.columns
            .iter()
            .find(|c| c.name == name)
            .and_then(|c| match &c.values {
                Values::Float(v) => Some(v.clone()),
                Values::Integer(v) => Some(v.iter().map(|&x| x as f64).collect()),
                Values::Text(_) => None,
            })
    }

    /// The labels of the text column `name`.
    pub fn texts(&self, name: &str) -> Option<&[String]> {
        self.columns
            .iter()
            .find(|c| c.name == name)
            .and_then(|c| match &c.values {
                Values::Text(v) => Some(v.as_slice()),
                _ => None,
            })
    }

    /// Like [`Table::floats`], an error naming the file and column when it is missing.
    pub fn require(&self, name: &str, path: &Path) -> Result<Vec<f64>, AnalysisError> {
        self.floats(name)
            .ok_or_else(|| AnalysisError::table(path, format!("no column '{name}'")))
    }

    fn check(&self) {
        let rows = self.rows();
        assert!(
            self.columns.iter().all(|c| c.values.len() == rows),
            "columns of unequal length"
        );
    }

    /// Writes `NAME.units.csv` beside the CSV at `path` (atomically): each column and its
    /// unit (`1` dimensionless, empty for a count, an index or a label).
    fn write_units(&self, path: &Path) -> Result<(), AnalysisError> {
        let mut text = String::from("column,unit\n");
        for c in &self.columns {
            text.push_str(&format!("{},{}\n", c.name, c.unit));
        }
        Ok(write_atomically(&units_path(path), text.as_bytes())?)
    }

    /// Writes the table as CSV (atomically). Floats are written in the shortest form that
    /// reads back to the same bits.
    pub fn write_csv(&self, path: &Path) -> Result<(), AnalysisError> {
        self.check();
        let mut writer = csv::Writer::from_writer(Vec::new());
        let fail = |e: csv::Error| AnalysisError::table(path, e.to_string());
        writer
            .write_record(self.columns.iter().map(|c| &c.name))
            .map_err(fail)?;
        for row in 0..self.rows() {
            writer.write_record(self.row_cells(row)).map_err(fail)?;
        }
        let bytes = writer
            .into_inner()
            .map_err(|e| AnalysisError::table(path, e.to_string()))?;
        self.write_units(path)?;
        Ok(write_atomically(path, &bytes)?)
    }

    /// Appends the rows to the CSV at `path`, which holds `at` bytes written before (0: the
    /// file is created, or emptied, and begins with the header), flushed to disk; returns its
    /// new length. The rows are written as [`Table::write_csv`] writes them.
    pub fn append_csv(&self, path: &Path, at: u64) -> Result<u64, AnalysisError> {
        use std::io::Write;
        self.check();
        let io = |e| AnalysisError::io(path, e);
        let file = if at == 0 {
            std::fs::File::create(path)
        } else {
            std::fs::OpenOptions::new().append(true).open(path)
        }
        .map_err(io)?;
        let fail = |e: csv::Error| AnalysisError::table(path, e.to_string());
        let mut writer = csv::Writer::from_writer(std::io::BufWriter::new(&file));
        if at == 0 {
            self.write_units(path)?;
            writer
                .write_record(self.columns.iter().map(|c| &c.name))
                .map_err(fail)?;
        }
        for row in 0..self.rows() {
            writer.write_record(self.row_cells(row)).map_err(fail)?;
        }
        writer
            .into_inner()
            .map_err(|e| AnalysisError::table(path, e.to_string()))?
            .flush()
            .map_err(io)?;
        file.sync_data().map_err(io)?;
        Ok(file.metadata().map_err(io)?.len())
    }

    /// Row `row`'s cells as CSV writes them: floats in the shortest form that reads back to
    /// the same bits.
    fn row_cells(&self, row: usize) -> impl Iterator<Item = String> + '_ {
        self.columns.iter().map(move |c| match &c.values {
            Values::Float(v) => format!("{:e}", v[row]),
            Values::Integer(v) => v[row].to_string(),
            Values::Text(v) => v[row].clone(),
        })
    }

    /// Writes the Parquet twin of the CSV at `csv` (atomically), read in chunks of
    /// [`PARQUET_ROW_GROUP_VALUES`] values, one row group each: unitless columns are integers.
    pub fn csv_to_parquet(csv: &Path, parquet: &Path) -> Result<(), AnalysisError> {
        let mut reader =
            csv::Reader::from_path(csv).map_err(|e| AnalysisError::table(csv, e.to_string()))?;
        let names: Vec<String> = reader
            .headers()
            .map_err(|e| AnalysisError::table(csv, e.to_string()))?
            .iter()
            .map(str::to_string)
            .collect();
        let headers = with_units(csv, names)?;
        drop(reader);
        let names: Vec<&str> = headers.iter().map(|(name, _)| name.as_str()).collect();
        let empty = || Table {
            columns: headers
                .iter()
                .map(|(name, unit)| Column {
                    name: name.clone(),
                    unit: unit.clone(),
                    values: if unit.is_empty() {
                        Values::Integer(Vec::new())
                    } else {
                        Values::Float(Vec::new())
                    },
                })
                .collect(),
        };
        let mut writer = ParquetWriter::new(parquet, &empty())?;
        let group_rows = (PARQUET_ROW_GROUP_VALUES / headers.len().max(1)).max(1);
        let mut chunk = empty();
        Table::for_each_row(csv, &names, |values| {
            for (column, &value) in chunk.columns.iter_mut().zip(values) {
                match &mut column.values {
                    Values::Float(v) => v.push(value),
                    Values::Integer(v) => v.push(value as i64),
                    Values::Text(_) => unreachable!("a converted table has numbers only"),
                }
            }
            if chunk.rows() == group_rows {
                writer.write_group(&chunk)?;
                chunk = empty();
            }
            Ok(())
        })?;
        if chunk.rows() > 0 || writer.groups == 0 {
            writer.write_group(&chunk)?;
        }
        writer.finish()
    }

    /// Reads a CSV written by [`Table::write_csv`]; columns whose every cell is an integer
    /// and that have no unit read back as integers.
    pub fn read_csv(path: &Path) -> Result<Table, AnalysisError> {
        let text = std::fs::read(path).map_err(|e| AnalysisError::io(path, e))?;
        // Every row written ends in a newline: a file that does not was cut short.
        if !text.ends_with(b"\n") {
            let line = text.iter().filter(|&&b| b == b'\n').count() + 1;
            return Err(AnalysisError::table(
                path,
                format!("line {line} ends without a newline: the file was cut short"),
            ));
        }
        let mut reader = csv::Reader::from_reader(text.as_slice());
        let fail = |e: csv::Error| AnalysisError::table(path, e.to_string());
        let names: Vec<String> = reader
            .headers()
            .map_err(fail)?
            .iter()
            .map(str::to_string)
            .collect();
        let headers = with_units(path, names)?;
        let mut cells: Vec<Vec<String>> = vec![Vec::new(); headers.len()];
        // The file's line of each row, for errors (the reader skips blank lines).
        let mut lines: Vec<u64> = Vec::new();
        for record in reader.records() {
            let record = record.map_err(fail)?;
            lines.push(record.position().map_or(0, |p| p.line()));
            for (column, cell) in cells.iter_mut().zip(record.iter()) {
                column.push(cell.to_string());
            }
        }
        let columns = headers
            .into_iter()
            .zip(cells)
            .map(|((name, unit), cells)| {
                let integers: Option<Vec<i64>> = unit
                    .is_empty()
                    .then(|| cells.iter().map(|c| c.parse().ok()).collect())
                    .flatten();
                let is_text = unit.is_empty()
                    && integers.is_none()
                    && cells.iter().any(|c| c.parse::<f64>().is_err());
                let values = match integers {
                    Some(v) => Values::Integer(v),
                    None if is_text => Values::Text(cells),
                    None => Values::Float(
                        cells
                            .iter()
                            .enumerate()
                            .map(|(row, c)| {
                                c.parse().map_err(|_| {
                                    AnalysisError::table(
                                        path,
                                        format!(
                                            "line {}, column '{name}': '{c}' is not a number",
                                            lines[row]
                                        ),
                                    )
                                })
                            })
                            .collect::<Result<_, _>>()?,
                    ),
                };
                Ok(Column { name, unit, values })
            })
            .collect::<Result<_, AnalysisError>>()?;
        Ok(Table { columns })
    }

    /// Reads the CSV at `path` row by row, checked as [`Table::read_csv`] checks it (every
    /// row ends in a newline, every cell asked for is a number, errors name the file's line),
    /// and hands `row` the values of the columns `names`, in that order: a table of any
    /// length is read in the memory of one row. Returns the number of rows.
    pub fn for_each_row(
        path: &Path,
        names: &[&str],
        mut row: impl FnMut(&[f64]) -> Result<(), AnalysisError>,
    ) -> Result<usize, AnalysisError> {
        use std::io::{Read, Seek, SeekFrom};
        let open = || std::fs::File::open(path).map_err(|e| AnalysisError::io(path, e));
        let mut file = open()?;
        let length = file
            .seek(SeekFrom::End(0))
            .map_err(|e| AnalysisError::io(path, e))?;
        let mut last = [0u8];
        if length > 0 {
            file.seek(SeekFrom::End(-1))
                .and_then(|_| file.read_exact(&mut last))
                .map_err(|e| AnalysisError::io(path, e))?;
        }
        if last[0] != b'\n' {
            let mut lines = 1;
            for byte in std::io::BufReader::new(open()?).bytes() {
                lines += usize::from(byte.map_err(|e| AnalysisError::io(path, e))? == b'\n');
            }
            return Err(AnalysisError::table(
                path,
                format!("line {lines} ends without a newline: the file was cut short"),
            ));
        }
        let mut reader = csv::Reader::from_reader(std::io::BufReader::new(open()?));
        let fail = |e: csv::Error| AnalysisError::table(path, e.to_string());
        let headers: Vec<String> = reader
            .headers()
            .map_err(fail)?
            .iter()
            .map(str::to_string)
            .collect();
        let columns = names
            .iter()
            .map(|&name| {
                headers
                    .iter()
                    .position(|h| h == name)
                    .ok_or_else(|| AnalysisError::table(path, format!("no column '{name}'")))
            })
            .collect::<Result<Vec<usize>, _>>()?;
        let mut record = csv::StringRecord::new();
        let mut values = vec![0.0; names.len()];
        let mut rows = 0;
        while reader.read_record(&mut record).map_err(fail)? {
            let line = record.position().map_or(0, |p| p.line());
            for ((value, &column), name) in values.iter_mut().zip(&columns).zip(names) {
                let cell = &record[column];
                *value = cell.parse().map_err(|_| {
                    AnalysisError::table(
                        path,
                        format!("line {line}, column '{name}': '{cell}' is not a number"),
                    )
                })?;
            }
            row(&values)?;
            rows += 1;
        }
        Ok(rows)
    }

    /// Writes the table as Parquet (atomically), units in the key-value metadata `units`.
    pub fn write_parquet(&self, path: &Path) -> Result<(), AnalysisError> {
        let mut writer = ParquetWriter::new(path, self)?;
        writer.write_group(self)?;
        writer.finish()
    }

    /// Writes `STEM.csv` and `STEM.parquet` in `dir`.
    pub fn write_both(&self, dir: &Path, stem: &str) -> Result<(), AnalysisError> {
        self.write_csv(&dir.join(format!("{stem}.csv")))?;
        self.write_parquet(&dir.join(format!("{stem}.parquet")))
    }
}

/// The run a Parquet file at `path` belongs to, where its folder is a run directory: the
/// resolved scenario's text and its seed.
fn run_metadata(path: &Path) -> Vec<KeyValue> {
    let scenario = path
        .parent()
        .map(|dir| dir.join(crate::run_dir::SCENARIO_FILE))
        .and_then(|file| std::fs::read_to_string(file).ok());
    let Some(scenario) = scenario else {
        return Vec::new();
    };
    let seed = toml::from_str::<toml::Table>(&scenario)
        .ok()
        .and_then(|t| t.get("seed").map(ToString::to_string));
    let mut metadata = vec![KeyValue::new("scenario".to_string(), scenario)];
    if let Some(seed) = seed {
        metadata.push(KeyValue::new("seed".to_string(), seed));
    }
    metadata
}

/// The table's Arrow schema, encoded as pyarrow and polars read it from a Parquet file's
/// metadata: the columns' types, each with its unit as the field's metadata `unit`, and the
/// file's `metadata` again as the schema's (where pyarrow looks for it once there is one).
fn arrow_schema(like: &Table, metadata: &[KeyValue]) -> String {
    use arrow_schema::{DataType, Field, Schema};
    let fields: Vec<Field> = like
        .columns
        .iter()
        .map(|c| {
            let data_type = match c.values {
                Values::Float(_) => DataType::Float64,
                Values::Integer(_) => DataType::Int64,
                Values::Text(_) => DataType::Utf8,
            };
            let unit = std::collections::HashMap::from([("unit".to_string(), c.unit.clone())]);
            Field::new(&c.name, data_type, false).with_metadata(unit)
        })
        .collect();
    let metadata: std::collections::HashMap<String, String> = metadata
        .iter()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect();
    parquet::arrow::encode_arrow_schema(&Schema::new_with_metadata(fields, metadata))
}

/// `NAME.units.csv`, the units of the CSV at `path` (`NAME.csv`).
pub fn units_path(path: &Path) -> std::path::PathBuf {
    path.with_extension("units.csv")
}

/// The columns `names` of the CSV at `path` with their units from its `NAME.units.csv`
/// (none where it lacks one, or has no such file).
fn with_units(path: &Path, names: Vec<String>) -> Result<Vec<(String, String)>, AnalysisError> {
    let units_file = units_path(path);
    let units: BTreeMap<String, String> = match std::fs::read_to_string(&units_file) {
        Ok(text) => text
            .lines()
            .skip(1)
            .filter_map(|l| l.split_once(','))
            .map(|(c, u)| (c.to_string(), u.to_string()))
            .collect(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => BTreeMap::new(),
        Err(e) => return Err(AnalysisError::io(&units_file, e)),
    };
    Ok(names
        .into_iter()
        .map(|name| {
            let unit = units.get(&name).cloned().unwrap_or_default();
            (name, unit)
        })
        .collect())
}

/// Values (8 bytes each) per row group of a Parquet file written from a CSV: 1 MiB a group,
/// whatever the table's width, which is what converting a table holds in memory.
pub const PARQUET_ROW_GROUP_VALUES: usize = 1 << 17;

/// A Parquet file written one row group at a time into memory-light chunks, then renamed
/// into place: the columns of the table it was made for, their units in the key-value
/// metadata `units`.
struct ParquetWriter {
    path: std::path::PathBuf,
    temporary: std::path::PathBuf,
    /// None once finished.
    writer: Option<SerializedFileWriter<std::fs::File>>,
    groups: usize,
}

impl Drop for ParquetWriter {
    /// A file not finished (an error on the way) leaves no temporary behind.
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = std::fs::remove_file(&self.temporary);
        }
    }
}

impl ParquetWriter {
    fn new(path: &Path, like: &Table) -> Result<Self, AnalysisError> {
        let fail = |source| AnalysisError::Parquet {
            path: path.display().to_string(),
            source,
        };
        let fields = like
            .columns
            .iter()
            .map(|c| {
                let (physical, logical) = match c.values {
                    Values::Float(_) => (PhysicalType::DOUBLE, None),
                    Values::Integer(_) => (PhysicalType::INT64, None),
                    Values::Text(_) => (PhysicalType::BYTE_ARRAY, Some(LogicalType::String)),
                };
                Type::primitive_type_builder(&c.name, physical)
                    .with_repetition(Repetition::REQUIRED)
                    .with_logical_type(logical)
                    .build()
                    .map(Arc::new)
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(fail)?;
        let schema = Type::group_type_builder("schema")
            .with_fields(fields)
            .build()
            .map_err(fail)?;
        let units: BTreeMap<&str, &str> = like
            .columns
            .iter()
            .map(|c| (c.name.as_str(), c.unit.as_str()))
            .collect();
        let units = serde_json::to_string(&units).expect("a map of strings serializes");
        let mut metadata = vec![
            KeyValue::new("units".to_string(), units),
            KeyValue::new(
                "segforce_version".to_string(),
                env!("CARGO_PKG_VERSION").to_string(),
            ),
        ];
        if let Some(revision) = option_env!("SEGFORCE_GIT_REVISION") {
            metadata.push(KeyValue::new(
                "git_revision".to_string(),
                revision.to_string(),
            ));
        }
        metadata.extend(run_metadata(path));
        let arrow = arrow_schema(like, &metadata);
        metadata.push(KeyValue::new(
            parquet::arrow::ARROW_SCHEMA_META_KEY.to_string(),
            arrow,
        ));
        let properties = WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::default()))
            .set_key_value_metadata(Some(metadata))
            .build();
        let name = path
            .file_name()
            .map_or_else(Default::default, |n| n.to_string_lossy().into_owned());
        let temporary = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
        let file =
            std::fs::File::create(&temporary).map_err(|e| AnalysisError::io(&temporary, e))?;
        let writer = SerializedFileWriter::new(file, Arc::new(schema), Arc::new(properties))
            .map_err(fail)?;
        Ok(ParquetWriter {
            path: path.to_path_buf(),
            temporary,
            writer: Some(writer),
            groups: 0,
        })
    }

    fn write_group(&mut self, table: &Table) -> Result<(), AnalysisError> {
        table.check();
        let path = self.path.display().to_string();
        let fail = |source| AnalysisError::Parquet {
            path: path.clone(),
            source,
        };
        let writer = self.writer.as_mut().expect("not finished");
        let mut group = writer.next_row_group().map_err(fail)?;
        let mut columns = table.columns.iter();
        while let Some(mut column) = group.next_column().map_err(fail)? {
            let values = &columns.next().expect("one writer per column").values;
            match (column.untyped(), values) {
                (ColumnWriter::DoubleColumnWriter(w), Values::Float(v)) => {
                    w.write_batch(v, None, None).map_err(fail)?;
                }
                (ColumnWriter::Int64ColumnWriter(w), Values::Integer(v)) => {
                    w.write_batch(v, None, None).map_err(fail)?;
                }
                (ColumnWriter::ByteArrayColumnWriter(w), Values::Text(v)) => {
                    let v: Vec<ByteArray> = v.iter().map(|t| ByteArray::from(t.as_str())).collect();
                    w.write_batch(&v, None, None).map_err(fail)?;
                }
                _ => unreachable!("the schema follows the columns' types"),
            }
            column.close().map_err(fail)?;
        }
        group.close().map_err(fail)?;
        self.groups += 1;
        Ok(())
    }

    fn finish(mut self) -> Result<(), AnalysisError> {
        let fail = |source| AnalysisError::Parquet {
            path: self.path.display().to_string(),
            source,
        };
        let writer = self.writer.take().expect("not finished");
        let file = writer.into_inner().map_err(fail)?;
        file.sync_all()
            .map_err(|e| AnalysisError::io(&self.temporary, e))?;
        std::fs::rename(&self.temporary, &self.path).map_err(|e| AnalysisError::io(&self.path, e))
    }
}
