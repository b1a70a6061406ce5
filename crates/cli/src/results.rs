//! A sweep's results as a table: typed columns, Parquet (written
//! atomically, read back for `--resume` and `summarise`) and CSV.

use std::collections::HashMap;
use std::fs;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

use antislip_sweep::{Cell, Column, ColumnRole, ColumnType, Row, RunColumn};
use anyhow::{Context, Result, bail};
use arrow_array::builder::{BooleanBuilder, Float64Builder, Int64Builder, StringBuilder};
use arrow_array::{
    Array, ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray,
};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::Compression;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

use crate::log::PendingFile;

/// The key of the Parquet metadata entry that holds the sweep file's text.
pub const META_SWEEP: &str = "antislip.sweep";
/// The key of the entry that holds the antislip version.
pub const META_VERSION: &str = "antislip.version";
/// The key of the entry that holds the base scenario as the sweep resolves
/// it (its file with the sweep's `[set]`, as TOML).
pub const META_BASE: &str = "antislip.base";
/// The key of the entry that holds the digest of the fully resolved sweep
/// (its text, the resolved base scenario, the antislip version): 16 hex
/// digits of FNV-1a 64. `--resume` refuses a table whose digest differs.
pub const META_DIGEST: &str = "antislip.digest";
/// The key of the entry that says whether the table is complete: `true`
/// when it has every run of its sweep, `false` for a checkpoint or the
/// rows of an interrupted sweep.
pub const META_COMPLETE: &str = "antislip.complete";
/// The key of the entry that holds the runs of the whole sweep (the rows
/// of the complete table).
pub const META_RUNS: &str = "antislip.runs";

/// FNV-1a, 64 bits, of `parts` with a 0 byte after each: a stable digest
/// (the same on every platform and release), not a cryptographic one.
pub fn digest(parts: &[&str]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for &b in p.as_bytes().iter().chain(&[0u8]) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

/// A warning for a table whose metadata says it is partial (`None` for a
/// complete one, or one without the entry).
pub fn partial_warning(
    path: &Path,
    metadata: &HashMap<String, String>,
    rows: usize,
) -> Option<String> {
    if metadata.get(META_COMPLETE).map(String::as_str) != Some("false") {
        return None;
    }
    let runs = metadata
        .get(META_RUNS)
        .map_or_else(|| "?".to_owned(), Clone::clone);
    Some(format!(
        "{} is a partial table: {rows} of {runs} runs (a checkpoint, or an interrupted sweep): finish it with antislip sweep --resume",
        path.display()
    ))
}

/// Rows of typed cells under named, typed columns.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// The columns.
    pub columns: Vec<Column>,
    /// The rows, each with one cell per column (`None`: null).
    pub rows: Vec<Vec<Option<Cell>>>,
}

impl Table {
    /// An empty table with `columns`.
    pub fn new(columns: Vec<Column>) -> Self {
        Self {
            columns,
            rows: Vec::new(),
        }
    }

    /// Adds a sweep row.
    pub fn push(&mut self, row: &Row) {
        self.rows.push(row.cells(&self.columns));
    }

    /// The position of the column called `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c.name == name)
    }

    /// The `index` of every row.
    pub fn indices(&self) -> Vec<u64> {
        let Some(i) = self.column(RunColumn::Index.name()) else {
            return Vec::new();
        };
        self.rows
            .iter()
            .filter_map(|r| match &r[i] {
                Some(Cell::Int(n)) => u64::try_from(*n).ok(),
                _ => None,
            })
            .collect()
    }

    /// Sorts the rows by `index`.
    pub fn sort_by_index(&mut self) {
        if let Some(i) = self.column(RunColumn::Index.name()) {
            self.rows.sort_by_key(|r| match &r[i] {
                Some(Cell::Int(n)) => *n,
                _ => i64::MAX,
            });
        }
    }

    /// The table as one Arrow record batch.
    ///
    /// # Errors
    /// When a cell's type is not its column's (a bug).
    pub fn to_batch(&self) -> Result<RecordBatch> {
        let fields: Vec<Field> = self
            .columns
            .iter()
            .map(|c| Field::new(&c.name, data_type(c.kind), c.nullable))
            .collect();
        let mut arrays: Vec<ArrayRef> = Vec::with_capacity(self.columns.len());
        for (j, c) in self.columns.iter().enumerate() {
            let cells = self.rows.iter().map(|r| r[j].as_ref());
            let mismatch = |cell: &Cell| {
                anyhow::anyhow!(
                    "column `{}` is {} but holds {cell:?}",
                    c.name,
                    c.kind.name()
                )
            };
            let array: ArrayRef = match c.kind {
                ColumnType::Int => {
                    let mut b = Int64Builder::with_capacity(self.rows.len());
                    for cell in cells {
                        match cell {
                            None => b.append_null(),
                            Some(Cell::Int(v)) => b.append_value(*v),
                            Some(other) => return Err(mismatch(other)),
                        }
                    }
                    Arc::new(b.finish())
                }
                ColumnType::Float => {
                    let mut b = Float64Builder::with_capacity(self.rows.len());
                    for cell in cells {
                        match cell {
                            None => b.append_null(),
                            Some(Cell::Float(v)) => b.append_value(*v),
                            Some(other) => return Err(mismatch(other)),
                        }
                    }
                    Arc::new(b.finish())
                }
                ColumnType::Bool => {
                    let mut b = BooleanBuilder::with_capacity(self.rows.len());
                    for cell in cells {
                        match cell {
                            None => b.append_null(),
                            Some(Cell::Bool(v)) => b.append_value(*v),
                            Some(other) => return Err(mismatch(other)),
                        }
                    }
                    Arc::new(b.finish())
                }
                ColumnType::Text => {
                    let mut b = StringBuilder::new();
                    for cell in cells {
                        match cell {
                            None => b.append_null(),
                            Some(Cell::Text(v)) => b.append_value(v),
                            Some(other) => return Err(mismatch(other)),
                        }
                    }
                    Arc::new(b.finish())
                }
            };
            arrays.push(array);
        }
        Ok(RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)?)
    }

    /// Writes the table as Parquet to `out` (Snappy, one row group),
    /// with `metadata` as key-value entries.
    ///
    /// # Errors
    /// When encoding or writing fails.
    pub fn write_parquet<W: Write + Send>(&self, out: W, metadata: &[(&str, String)]) -> Result<W> {
        let batch = self.to_batch()?;
        let props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_key_value_metadata(Some(
                metadata
                    .iter()
                    .map(|(k, v)| KeyValue::new((*k).to_owned(), v.clone()))
                    .collect(),
            ))
            .build();
        let mut writer = ArrowWriter::try_new(out, batch.schema(), Some(props))?;
        writer.write(&batch)?;
        Ok(writer.into_inner()?)
    }

    /// Writes the table as Parquet to `path` atomically: a temporary file
    /// in the same directory, renamed onto `path` once complete, so `path`
    /// holds a whole table or what it held before.
    ///
    /// # Errors
    /// When the directory is missing or the file cannot be written.
    pub fn save_parquet(&self, path: &Path, metadata: &[(&str, String)]) -> Result<()> {
        let pending = PendingFile::create(path)?;
        let writer = self
            .write_parquet(pending.writer()?, metadata)
            .with_context(|| format!("cannot write {}", path.display()))?;
        pending.commit(writer)
    }

    /// Writes the table as CSV (a header row; nulls empty; floats in their
    /// shortest round-trip form) to `path`, atomically.
    ///
    /// # Errors
    /// When the file cannot be written.
    pub fn save_csv(&self, path: &Path) -> Result<()> {
        self.save_csv_noting(path, None)
    }

    /// [`Table::save_csv`], with `note` (when given) as a first line
    /// `# note` before the header: how a partial table says so (pandas
    /// reads it with `comment="#"`).
    ///
    /// # Errors
    /// When the file cannot be written.
    pub fn save_csv_noting(&self, path: &Path, note: Option<&str>) -> Result<()> {
        let pending = PendingFile::create(path)?;
        let mut out = pending.writer()?;
        if let Some(note) = note {
            writeln!(out, "# {}", note.replace('\n', " "))
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        let mut csv = csv::Writer::from_writer(out);
        csv.write_record(self.columns.iter().map(|c| c.name.as_str()))?;
        for row in &self.rows {
            csv.write_record(
                row.iter()
                    .map(|c| c.as_ref().map_or_else(String::new, ToString::to_string)),
            )?;
        }
        let writer = csv
            .into_inner()
            .map_err(|e| anyhow::anyhow!("cannot write {}: {}", path.display(), e.error()))?;
        pending.commit(writer)
    }

    /// Reads a Parquet file written by [`Table::save_parquet`] (or any with
    /// INT64, DOUBLE, BOOLEAN and UTF-8 columns), with its key-value
    /// metadata.
    ///
    /// # Errors
    /// When the file cannot be read or has a column of another type.
    pub fn load_parquet(path: &Path) -> Result<(Self, HashMap<String, String>)> {
        let file =
            fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
        let builder = ParquetRecordBatchReaderBuilder::try_new(file)
            .with_context(|| format!("{} is not a Parquet file", path.display()))?;
        let metadata: HashMap<String, String> = builder
            .metadata()
            .file_metadata()
            .key_value_metadata()
            .map(|kv| {
                kv.iter()
                    .filter_map(|e| e.value.clone().map(|v| (e.key.clone(), v)))
                    .collect()
            })
            .unwrap_or_default();
        let schema = builder.schema().clone();
        let mut columns = Vec::new();
        for f in schema.fields() {
            let kind = match f.data_type() {
                DataType::Int64 => ColumnType::Int,
                DataType::Float64 => ColumnType::Float,
                DataType::Boolean => ColumnType::Bool,
                DataType::Utf8 => ColumnType::Text,
                other => bail!(
                    "{}: column `{}` is {other}: a sweep table has int64, float64, boolean and utf8 columns",
                    path.display(),
                    f.name()
                ),
            };
            columns.push(Column {
                name: f.name().clone(),
                kind,
                role: role_of(f.name()),
                nullable: f.is_nullable(),
            });
        }
        let mut table = Table::new(columns);
        let reader = builder
            .build()
            .with_context(|| format!("cannot read {}", path.display()))?;
        for batch in reader {
            let batch = batch.with_context(|| format!("cannot read {}", path.display()))?;
            let start = table.rows.len();
            table
                .rows
                .extend((0..batch.num_rows()).map(|_| vec![None; batch.num_columns()]));
            for (j, array) in batch.columns().iter().enumerate() {
                let any = array.as_any();
                for i in 0..batch.num_rows() {
                    if array.is_null(i) {
                        continue;
                    }
                    let cell = if let Some(a) = any.downcast_ref::<Int64Array>() {
                        Cell::Int(a.value(i))
                    } else if let Some(a) = any.downcast_ref::<Float64Array>() {
                        Cell::Float(a.value(i))
                    } else if let Some(a) = any.downcast_ref::<BooleanArray>() {
                        Cell::Bool(a.value(i))
                    } else if let Some(a) = any.downcast_ref::<StringArray>() {
                        Cell::Text(a.value(i).to_owned())
                    } else {
                        bail!("{}: column {j} has an unexpected layout", path.display());
                    };
                    table.rows[start + i][j] = Some(cell);
                }
            }
        }
        Ok((table, metadata))
    }
}

fn data_type(kind: ColumnType) -> DataType {
    match kind {
        ColumnType::Int => DataType::Int64,
        ColumnType::Float => DataType::Float64,
        ColumnType::Bool => DataType::Boolean,
        ColumnType::Text => DataType::Utf8,
    }
}

/// A column's role from its name alone (a table read back from a file).
fn role_of(name: &str) -> ColumnRole {
    if RunColumn::from_name(name).is_some() {
        ColumnRole::Run
    } else if antislip_sweep::sweep::is_metric_name(name) {
        ColumnRole::Metric
    } else {
        ColumnRole::Parameter
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn column(name: &str, kind: ColumnType) -> Column {
        Column {
            name: name.into(),
            kind,
            role: role_of(name),
            nullable: true,
        }
    }

    #[test]
    fn a_table_round_trips_through_parquet_with_its_types_and_nulls() {
        let mut t = Table::new(vec![
            column("index", ColumnType::Int),
            column("x", ColumnType::Float),
            column("ok", ColumnType::Bool),
            column("status", ColumnType::Text),
        ]);
        t.rows.push(vec![
            Some(Cell::Int(0)),
            Some(Cell::Float(0.1 + 0.2)),
            Some(Cell::Bool(true)),
            Some(Cell::Text("ok".into())),
        ]);
        t.rows.push(vec![Some(Cell::Int(1)), None, None, None]);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        t.save_parquet(&path, &[("k", "v".into())]).unwrap();
        let (back, meta) = Table::load_parquet(&path).unwrap();
        assert_eq!(back.rows, t.rows);
        assert_eq!(
            back.columns.iter().map(|c| c.kind).collect::<Vec<_>>(),
            t.columns.iter().map(|c| c.kind).collect::<Vec<_>>()
        );
        assert_eq!(meta.get("k").map(String::as_str), Some("v"));
        // Nothing else in the directory: the temporary file was renamed.
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
        t.save_csv(&dir.path().join("t.csv")).unwrap();
        let csv = fs::read_to_string(dir.path().join("t.csv")).unwrap();
        assert_eq!(
            csv,
            "index,x,ok,status\n0,0.30000000000000004,true,ok\n1,,,\n"
        );
    }

    #[test]
    fn a_cell_of_the_wrong_type_is_an_error_not_a_file() {
        let mut t = Table::new(vec![column("x", ColumnType::Float)]);
        t.rows.push(vec![Some(Cell::Text("no".into()))]);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        assert!(t.save_parquet(&path, &[]).is_err());
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
