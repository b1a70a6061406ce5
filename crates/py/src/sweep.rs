//! Sweeps (model §12): the simulator's one implementation of the sweep file
//! (`antislip_sweep::Sweep`), and batches of its runs that execute in Rust
//! without the GIL, on any thread, process or cluster worker.
//!
//! A batch is a list of variant indices. In the process that made it, it
//! holds the sweep and builds each variant when it runs (nothing is
//! copied). Pickled (for a process pool or a Dask worker), it carries the
//! variants themselves — each one's values, seed and scenario as TOML text,
//! or the reason it has none — so a worker runs exactly what the client's
//! engine derived from (seed, index), without the sweep file or the base
//! scenario on its disk.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use antislip_sim::Scenario;
use antislip_sweep::{Cell, Column, ColumnRole, ColumnType, Sweep, SweepError, Variant};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::convert::to_toml_table;
use crate::error::{Error, Reduce, Result, ScenarioDetails, guard};
use crate::sim::PyScenario;

impl From<SweepError> for Error {
    fn from(e: SweepError) -> Self {
        Self::Scenario(Box::new(ScenarioDetails {
            display: e.to_string(),
            line: e.location.map(|(line, _)| line),
            column: e.location.map(|(_, column)| column),
            file: e.file,
            path: e.key,
            message: e.message,
            via: None,
        }))
    }
}

/// A validated sweep (the native half of `antislip.Sweep`).
#[pyclass(module = "antislip._native", name = "_Sweep", frozen)]
pub(crate) struct PySweep(Arc<Sweep>);

impl PySweep {
    fn check_index(&self, index: u64) -> Result<()> {
        // `variant` says it with the sweep's file and the valid range.
        self.0.variant(index).map(|_| ()).map_err(Error::from)
    }
}

/// A cell as a plain Python value (int, float, bool, str).
fn cell_to_py<'py>(py: Python<'py>, cell: &Cell) -> PyResult<Bound<'py, PyAny>> {
    Ok(match cell {
        Cell::Int(i) => i.into_pyobject(py)?.into_any(),
        Cell::Float(x) => x.into_pyobject(py)?.into_any(),
        Cell::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Cell::Text(s) => s.into_pyobject(py)?.into_any(),
    })
}

/// A plain Python value back as a cell (the inverse of [`cell_to_py`]).
fn cell_from_py(value: &Bound<'_, PyAny>) -> Result<Cell> {
    if let Ok(b) = value.cast::<PyBool>() {
        Ok(Cell::Bool(b.is_true()))
    } else if value.is_instance_of::<PyInt>() {
        Ok(Cell::Int(value.extract()?))
    } else if value.is_instance_of::<PyFloat>() {
        Ok(Cell::Float(value.extract()?))
    } else if value.is_instance_of::<PyString>() {
        Ok(Cell::Text(value.extract()?))
    } else {
        Err(Error::Internal(format!(
            "a sweep batch holds a value that is no cell: {}",
            value.repr()?
        )))
    }
}

fn kind_from_name(name: &str) -> Result<ColumnType> {
    [
        ColumnType::Int,
        ColumnType::Float,
        ColumnType::Bool,
        ColumnType::Text,
    ]
    .into_iter()
    .find(|k| k.name() == name)
    .ok_or_else(|| Error::Internal(format!("unknown column type `{name}` in a sweep batch")))
}

fn role_name(role: ColumnRole) -> &'static str {
    match role {
        ColumnRole::Run => "run",
        ColumnRole::Parameter => "parameter",
        ColumnRole::Metric => "metric",
    }
}

fn role_from_name(name: &str) -> Result<ColumnRole> {
    match name {
        "run" => Ok(ColumnRole::Run),
        "parameter" => Ok(ColumnRole::Parameter),
        "metric" => Ok(ColumnRole::Metric),
        _ => Err(Error::Internal(format!(
            "unknown column role `{name}` in a sweep batch"
        ))),
    }
}

#[pymethods]
impl PySweep {
    /// Reads and validates the sweep file at ``path`` (its ``base`` path is
    /// relative to the file's folder).
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> Result<Self> {
        py.detach(|| guard(|| Ok(Self(Arc::new(Sweep::from_file(&path)?)))))
    }

    /// Parses and validates sweep TOML text; ``file`` names it in errors,
    /// ``base_dir`` is the folder a ``base`` path is relative to.
    #[staticmethod]
    #[pyo3(signature = (text, file = "<string>", base_dir = None))]
    fn from_toml(
        py: Python<'_>,
        text: &str,
        file: &str,
        base_dir: Option<PathBuf>,
    ) -> Result<Self> {
        let dir = base_dir.unwrap_or_else(|| PathBuf::from("."));
        py.detach(|| guard(|| Ok(Self(Arc::new(Sweep::from_toml(text, file, &dir)?)))))
    }

    /// Validates a dict shaped as a sweep file.
    #[staticmethod]
    #[pyo3(signature = (data, file = "<dict>", base_dir = None))]
    fn from_dict(
        py: Python<'_>,
        data: &Bound<'_, PyDict>,
        file: &str,
        base_dir: Option<PathBuf>,
    ) -> Result<Self> {
        let document = to_toml_table(data, "")?;
        let dir = base_dir.unwrap_or_else(|| PathBuf::from("."));
        py.detach(|| {
            guard(|| {
                Ok(Self(Arc::new(Sweep::from_document(
                    document,
                    file,
                    Path::new(&dir),
                )?)))
            })
        })
    }

    fn __len__(&self) -> usize {
        usize::try_from(self.0.len()).unwrap_or(usize::MAX)
    }

    #[getter]
    fn file(&self) -> &str {
        self.0.file()
    }

    #[getter]
    fn name(&self) -> &str {
        self.0.name()
    }

    #[getter]
    fn description(&self) -> &str {
        self.0.description()
    }

    #[getter]
    fn seed(&self) -> u64 {
        self.0.seed()
    }

    #[getter]
    fn replications(&self) -> u64 {
        self.0.replications()
    }

    #[getter]
    fn grid_len(&self) -> u64 {
        self.0.grid_len()
    }

    #[getter]
    fn base(&self) -> PyScenario {
        PyScenario(self.0.base().clone())
    }

    #[getter]
    fn streams(&self) -> Vec<&'static str> {
        self.0.streams().iter().map(|s| s.name()).collect()
    }

    /// ``[(name, type, role, nullable), ...]``: the table's columns in order;
    /// type is ``"int"``, ``"float"``, ``"bool"`` or ``"text"``, role
    /// ``"run"``, ``"parameter"`` or ``"metric"``.
    #[getter]
    fn columns(&self) -> Vec<(String, &'static str, &'static str, bool)> {
        column_specs(self.0.columns())
    }

    /// ``(index, replication, values, seed, scenario, error)`` of the run at
    /// ``index``: ``values`` maps each parameter column to its value,
    /// ``scenario`` is the Scenario to run (``None`` when these values make
    /// none, and ``error`` says why).
    fn variant<'py>(&self, py: Python<'py>, index: u64) -> Result<Bound<'py, PyTuple>> {
        let v = guard(|| Ok(self.0.variant(index)?))?;
        let values = PyDict::new(py);
        for (name, cell) in &v.values {
            values.set_item(name, cell_to_py(py, cell)?)?;
        }
        let (scenario, error) = match v.scenario {
            Ok(s) => (Some(PyScenario(s)), None),
            Err(e) => (None, Some(e)),
        };
        Ok((v.index, v.replication, values, v.seed, scenario, error).into_pyobject(py)?)
    }

    /// A batch of the runs at ``indices`` (each in 0..len), to run here
    /// or to send to a worker.
    fn batch(&self, indices: Vec<u64>) -> Result<PySweepBatch> {
        for &i in &indices {
            self.check_index(i)?;
        }
        Ok(PySweepBatch {
            columns: self.0.columns().to_vec().into(),
            work: Work::Lazy {
                sweep: Arc::clone(&self.0),
                indices,
            },
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Sweep(file={:?}, runs={}, grid={}, replications={})",
            self.0.file(),
            self.0.len(),
            self.0.grid_len(),
            self.0.replications()
        )
    }
}

fn column_specs(columns: &[Column]) -> Vec<(String, &'static str, &'static str, bool)> {
    columns
        .iter()
        .map(|c| (c.name.clone(), c.kind.name(), role_name(c.role), c.nullable))
        .collect()
}

/// What a batch runs.
enum Work {
    /// In the process that holds the sweep: the indices (the variants are
    /// built when the batch runs, in parallel with other batches).
    Lazy {
        sweep: Arc<Sweep>,
        indices: Vec<u64>,
    },
    /// Unpickled on a worker: the variants as the client's sweep built them.
    Variants(Vec<Variant>),
}

/// Some runs of a sweep: :meth:`run` executes them in Rust without the GIL
/// and returns their rows as columns. Picklable: it then carries its
/// variants (values, seed, scenario), so a worker needs neither the sweep
/// file nor its base scenario.
#[pyclass(module = "antislip._native", name = "_SweepBatch", frozen)]
pub(crate) struct PySweepBatch {
    columns: Arc<[Column]>,
    work: Work,
}

/// One column's values while rows are added.
enum Builder {
    Int(Vec<i64>),
    Float(Vec<f64>),
    Bool(Vec<bool>),
    Text(Vec<Option<String>>),
}

struct Table {
    builders: Vec<Builder>,
    nulls: Vec<Vec<bool>>,
}

impl Table {
    fn new(columns: &[Column], rows: usize) -> Self {
        let builders = columns
            .iter()
            .map(|c| match c.kind {
                ColumnType::Int => Builder::Int(Vec::with_capacity(rows)),
                ColumnType::Float => Builder::Float(Vec::with_capacity(rows)),
                ColumnType::Bool => Builder::Bool(Vec::with_capacity(rows)),
                ColumnType::Text => Builder::Text(Vec::with_capacity(rows)),
            })
            .collect();
        Self {
            builders,
            nulls: vec![Vec::with_capacity(rows); columns.len()],
        }
    }

    fn push(&mut self, columns: &[Column], cells: Vec<Option<Cell>>) -> Result<()> {
        for (((column, builder), nulls), cell) in columns
            .iter()
            .zip(&mut self.builders)
            .zip(&mut self.nulls)
            .zip(cells)
        {
            nulls.push(cell.is_none());
            match (builder, cell) {
                (Builder::Int(v), Some(Cell::Int(x))) => v.push(x),
                (Builder::Int(v), None) => v.push(0),
                (Builder::Float(v), Some(Cell::Float(x))) => v.push(x),
                (Builder::Float(v), None) => v.push(0.0),
                (Builder::Bool(v), Some(Cell::Bool(x))) => v.push(x),
                (Builder::Bool(v), None) => v.push(false),
                (Builder::Text(v), Some(Cell::Text(x))) => v.push(Some(x)),
                (Builder::Text(v), None) => v.push(None),
                (_, Some(cell)) => {
                    return Err(Error::Internal(format!(
                        "column `{}` is {} but a row holds {cell:?}",
                        column.name,
                        column.kind.name()
                    )));
                }
            }
        }
        Ok(())
    }

    /// `({name: numpy array or list of str/None}, {name: bool mask of nulls})`;
    /// the masks only for columns that hold a null.
    fn into_py<'py>(self, py: Python<'py>, columns: &[Column]) -> Result<Bound<'py, PyTuple>> {
        let values = PyDict::new(py);
        let masks = PyDict::new(py);
        for ((column, builder), nulls) in columns.iter().zip(self.builders).zip(self.nulls) {
            let array = match builder {
                Builder::Int(v) => PyArray1::from_vec(py, v).into_any(),
                Builder::Float(v) => PyArray1::from_vec(py, v).into_any(),
                Builder::Bool(v) => PyArray1::from_vec(py, v).into_any(),
                Builder::Text(v) => PyList::new(py, v)?.into_any(),
            };
            values.set_item(&column.name, array)?;
            if nulls.iter().any(|&n| n) {
                masks.set_item(&column.name, PyArray1::from_vec(py, nulls))?;
            }
        }
        Ok((values, masks).into_pyobject(py)?)
    }
}

impl PySweepBatch {
    fn indices(&self) -> Vec<u64> {
        match &self.work {
            Work::Lazy { indices, .. } => indices.clone(),
            Work::Variants(v) => v.iter().map(|v| v.index).collect(),
        }
    }

    /// The variants, built from the sweep when the batch is lazy.
    fn variants(&self) -> Result<Vec<Variant>> {
        match &self.work {
            Work::Lazy { sweep, indices } => indices
                .iter()
                .map(|&i| Ok(sweep.variant(i)?))
                .collect::<Result<_>>(),
            Work::Variants(v) => Ok(v.clone()),
        }
    }

    fn run_rows(&self) -> Result<Table> {
        let n = self.indices().len();
        let mut table = Table::new(&self.columns, n);
        let mut add =
            |variant: &Variant| table.push(&self.columns, variant.run().cells(&self.columns));
        match &self.work {
            Work::Lazy { sweep, indices } => {
                for &i in indices {
                    add(&sweep.variant(i)?)?;
                }
            }
            Work::Variants(variants) => {
                for v in variants {
                    add(v)?;
                }
            }
        }
        Ok(table)
    }
}

/// What a pickled variant carries: `(index, replication, [(column, value)],
/// seed, (scenario TOML, file) or None, error or None)`.
type VariantParts = (
    u64,
    u64,
    Vec<(String, Py<PyAny>)>,
    u64,
    Option<(String, String)>,
    Option<String>,
);

type ColumnParts = (String, String, String, bool);

#[pymethods]
impl PySweepBatch {
    /// The variant indices it runs, in order.
    #[getter]
    #[pyo3(name = "indices")]
    fn py_indices(&self) -> Vec<u64> {
        self.indices()
    }

    fn __len__(&self) -> usize {
        self.indices().len()
    }

    /// Runs every variant (without the GIL) and returns the rows as
    /// columns: ``({column: values}, {column: null mask})``. Values are
    /// numpy arrays (int64, float64, bool) or, for text, lists of
    /// ``str``/``None``; a mask (True where the cell is null) is there only
    /// for a column that holds a null. A variant that fails is a row whose
    /// ``status`` says why.
    fn run<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyTuple>> {
        let table = py.detach(|| guard(|| self.run_rows()))?;
        table.into_py(py, &self.columns)
    }

    /// Rebuilds a pickled batch (the inverse of ``__reduce__``).
    #[staticmethod]
    fn _from_parts(
        py: Python<'_>,
        columns: Vec<ColumnParts>,
        variants: Vec<VariantParts>,
    ) -> Result<Self> {
        let columns = columns
            .into_iter()
            .map(|(name, kind, role, nullable)| {
                Ok(Column {
                    name,
                    kind: kind_from_name(&kind)?,
                    role: role_from_name(&role)?,
                    nullable,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let variants = variants
            .into_iter()
            .map(|(index, replication, values, seed, scenario, error)| {
                let values = values
                    .into_iter()
                    .map(|(name, value)| Ok((name, cell_from_py(value.bind(py))?)))
                    .collect::<Result<Vec<_>>>()?;
                let scenario = match (scenario, error) {
                    (Some((text, file)), None) => {
                        Ok(guard(|| Ok(Scenario::from_toml(&text, &file)?))?)
                    }
                    (None, Some(error)) => Err(error),
                    _ => {
                        return Err(Error::Internal(
                            "a pickled sweep variant needs a scenario or an error".into(),
                        ));
                    }
                };
                Ok(Variant {
                    index,
                    replication,
                    values,
                    seed,
                    scenario,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            columns: columns.into(),
            work: Work::Variants(variants),
        })
    }

    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> Reduce<'py, (Vec<ColumnParts>, Vec<VariantParts>)> {
        let py = slf.py();
        let me = slf.get();
        let variants = py.detach(|| guard(|| me.variants()))?;
        let columns = column_specs(&me.columns)
            .into_iter()
            .map(|(n, k, r, nullable)| (n, k.to_owned(), r.to_owned(), nullable))
            .collect();
        let parts = variants
            .into_iter()
            .map(|v| {
                let values = v
                    .values
                    .iter()
                    .map(|(name, cell)| Ok((name.clone(), cell_to_py(py, cell)?.unbind())))
                    .collect::<PyResult<Vec<_>>>()?;
                let (scenario, error) = match v.scenario {
                    Ok(s) => (Some((s.toml_text(), s.file().to_owned())), None),
                    Err(e) => (None, Some(e)),
                };
                Ok((v.index, v.replication, values, v.seed, scenario, error))
            })
            .collect::<PyResult<Vec<_>>>()?;
        Ok((slf.get_type().getattr("_from_parts")?, (columns, parts)))
    }

    fn __repr__(&self) -> String {
        let indices = self.indices();
        match (indices.first(), indices.last()) {
            (Some(first), Some(last)) => {
                format!("SweepBatch({} runs, {first}..={last})", indices.len())
            }
            _ => "SweepBatch(0 runs)".into(),
        }
    }
}
