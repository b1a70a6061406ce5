//! Records to columns: a stream of `Serialize` structs (the simulator's
//! samples, a component's diagnostics) becomes one numpy array per field,
//! named as serde names it, so new fields in the core show up in Python
//! without a list to keep in step.
//!
//! Nested structs are flattened with dots (`rls.prior_error`), arrays with
//! indices (`parameters[0]`), enums become their names (`"accepted"`,
//! `"rejected:not-finite"`), and `None` becomes NaN (or `""` for names). A
//! tuple at the top of a record merges the fields of its members.
//!
//! A run's streams carry their time stamps in a `time_s` column, on the
//! nanosecond grid of the MCAP log ([`log_time_s`]); one stream of several
//! axles becomes 2-D arrays of shape (samples, axles) ([`stack_into_py`]).

use std::collections::HashMap;
use std::mem::discriminant;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::Serialize;
use serde::ser::{self, Impossible};

use crate::convert::SerError;

/// One leaf value of a record.
#[derive(Debug, Clone)]
enum Leaf {
    F64(f64),
    Bool(bool),
    U8(u8),
    U32(u32),
    U64(u64),
    I64(i64),
    Str(String),
    Missing,
}

/// One column; `Missing(n)` has seen only `n` missing values so far.
#[derive(Debug, Clone)]
enum Column {
    F64(Vec<f64>),
    Bool(Vec<bool>),
    U8(Vec<u8>),
    U32(Vec<u32>),
    U64(Vec<u64>),
    I64(Vec<i64>),
    Str(Vec<String>),
    Missing(usize),
}

impl Column {
    fn len(&self) -> usize {
        match self {
            Self::F64(v) => v.len(),
            Self::Bool(v) => v.len(),
            Self::U8(v) => v.len(),
            Self::U32(v) => v.len(),
            Self::U64(v) => v.len(),
            Self::I64(v) => v.len(),
            Self::Str(v) => v.len(),
            Self::Missing(n) => *n,
        }
    }

    /// The column as floats (for a column that must hold a missing value,
    /// or a float after integers).
    fn to_f64(&self) -> Vec<f64> {
        match self {
            Self::F64(v) => v.clone(),
            Self::Bool(v) => v.iter().map(|&b| if b { 1.0 } else { 0.0 }).collect(),
            Self::U8(v) => v.iter().map(|&x| f64::from(x)).collect(),
            Self::U32(v) => v.iter().map(|&x| f64::from(x)).collect(),
            Self::U64(v) => v.iter().map(|&x| x as f64).collect(),
            Self::I64(v) => v.iter().map(|&x| x as f64).collect(),
            Self::Str(v) => vec![f64::NAN; v.len()],
            Self::Missing(n) => vec![f64::NAN; *n],
        }
    }

    fn push(&mut self, leaf: Leaf) {
        match (&mut *self, leaf) {
            (Self::F64(v), Leaf::F64(x)) => v.push(x),
            (Self::Bool(v), Leaf::Bool(x)) => v.push(x),
            (Self::U8(v), Leaf::U8(x)) => v.push(x),
            (Self::U32(v), Leaf::U32(x)) => v.push(x),
            (Self::U64(v), Leaf::U64(x)) => v.push(x),
            (Self::I64(v), Leaf::I64(x)) => v.push(x),
            (Self::Str(v), Leaf::Str(x)) => v.push(x),
            (Self::Str(v), Leaf::Missing) => v.push(String::new()),
            (Self::F64(v), Leaf::Missing) => v.push(f64::NAN),
            (Self::Missing(n), Leaf::Missing) => *n += 1,
            (Self::Missing(n), Leaf::Str(x)) => {
                let mut v = vec![String::new(); *n];
                v.push(x);
                *self = Self::Str(v);
            }
            (Self::Missing(0), leaf) => {
                *self = match leaf {
                    Leaf::F64(x) => Self::F64(vec![x]),
                    Leaf::Bool(x) => Self::Bool(vec![x]),
                    Leaf::U8(x) => Self::U8(vec![x]),
                    Leaf::U32(x) => Self::U32(vec![x]),
                    Leaf::U64(x) => Self::U64(vec![x]),
                    Leaf::I64(x) => Self::I64(vec![x]),
                    Leaf::Str(x) => Self::Str(vec![x]),
                    Leaf::Missing => Self::Missing(1),
                }
            }
            // Mixed types (a missing value in an integer column, a number
            // after names, …): fall back to floats.
            (_, leaf) => {
                let mut v = self.to_f64();
                v.push(match leaf {
                    Leaf::F64(x) => x,
                    Leaf::Bool(b) => f64::from(u8::from(b)),
                    Leaf::U8(x) => f64::from(x),
                    Leaf::U32(x) => f64::from(x),
                    Leaf::U64(x) => x as f64,
                    Leaf::I64(x) => x as f64,
                    Leaf::Str(_) | Leaf::Missing => f64::NAN,
                });
                *self = Self::F64(v);
            }
        }
    }

    /// The numpy dtype name of [`Column::into_py`]'s array.
    fn dtype(&self) -> &'static str {
        match self {
            Self::F64(_) | Self::Missing(_) => "float64",
            Self::Bool(_) => "bool",
            Self::U8(_) => "uint8",
            Self::U32(_) => "uint32",
            Self::U64(_) => "uint64",
            Self::I64(_) => "int64",
            Self::Str(_) => "str",
        }
    }

    fn into_py<'py>(self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(match self {
            Self::F64(v) => PyArray1::from_vec(py, v).into_any(),
            Self::Bool(v) => PyArray1::from_vec(py, v).into_any(),
            Self::U8(v) => PyArray1::from_vec(py, v).into_any(),
            Self::U32(v) => PyArray1::from_vec(py, v).into_any(),
            Self::U64(v) => PyArray1::from_vec(py, v).into_any(),
            Self::I64(v) => PyArray1::from_vec(py, v).into_any(),
            Self::Str(v) => {
                let numpy = py.import("numpy")?;
                numpy.call_method1("array", (v,))?
            }
            Self::Missing(n) => PyArray1::from_vec(py, vec![f64::NAN; n]).into_any(),
        })
    }
}

/// The simulated time `t` [s] as the MCAP log stores it: rounded to whole
/// nanoseconds (the CLI's `time_ns`), then back to seconds, `ns / 1e9`.
/// `read_mcap` computes the same quotient from the log time, so a log read
/// back gives the same bits as the run. Within 0.5 ns of `t` (and the
/// closest double to the decimal time: 0.3, not 3 × 0.1).
pub(crate) fn log_time_s(t: f64) -> f64 {
    let ns = if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    };
    ns as f64 / 1e9
}

/// Columns of a record stream, with the time stamps in `t`.
#[derive(Debug, Clone, Default)]
pub(crate) struct Columns {
    t: Vec<f64>,
    names: Vec<String>,
    columns: Vec<Column>,
    index: HashMap<String, usize>,
}

impl Columns {
    /// Empty columns.
    pub(crate) fn new() -> Self {
        Self::default()
    }

    /// Appends one record stamped `t`.
    pub(crate) fn push<T: Serialize + ?Sized>(&mut self, t: f64, row: &T) -> Result<(), SerError> {
        row.serialize(RowSerializer {
            columns: self,
            name: String::new(),
        })?;
        self.t.push(t);
        let rows = self.t.len();
        for column in &mut self.columns {
            while column.len() < rows {
                column.push(Leaf::Missing);
            }
        }
        Ok(())
    }

    fn put(&mut self, name: String, leaf: Leaf) {
        let rows = self.t.len();
        let i = match self.index.get(&name) {
            Some(&i) => i,
            None => {
                let i = self.columns.len();
                self.index.insert(name.clone(), i);
                self.names.push(name);
                self.columns.push(Column::Missing(rows));
                i
            }
        };
        self.columns[i].push(leaf);
    }

    /// Whether no record was pushed.
    pub(crate) fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// `{"time_s": array, field: array, ...}`, the times on the log's
    /// nanosecond grid ([`log_time_s`]).
    pub(crate) fn into_py<'py>(self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        let time: Vec<f64> = self.t.iter().map(|&t| log_time_s(t)).collect();
        dict.set_item("time_s", PyArray1::from_vec(py, time))?;
        for (name, column) in self.names.into_iter().zip(self.columns) {
            dict.set_item(name, column.into_py(py)?)?;
        }
        Ok(dict)
    }

    /// `{field: array, ...}`, without the time stamps.
    pub(crate) fn into_py_without_t<'py>(self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for (name, column) in self.names.into_iter().zip(self.columns) {
            dict.set_item(name, column.into_py(py)?)?;
        }
        Ok(dict)
    }

    /// Each field's numpy dtype name (`"float64"`, `"bool"`, `"uint8"`, …),
    /// in field order: what [`Columns::into_py`] gives the field.
    pub(crate) fn dtypes(&self) -> Vec<(String, &'static str)> {
        self.names
            .iter()
            .zip(&self.columns)
            .map(|(name, column)| (name.clone(), column.dtype()))
            .collect()
    }
}

/// The columns of one stream recorded for each axle (leading first), as
/// `{"time_s": array (samples,), field: array (samples, axles), ...}`:
/// row k holds every axle's k-th sample, column i is axle i + 1. The axles
/// must have been recorded at the same times; a field that one axle lacks
/// is NaN there, and a field whose type differs between axles becomes
/// floats.
///
/// # Errors
/// A message naming the axle whose times differ from the leading axle's
/// (a bug in the simulator), or a Python error.
pub(crate) fn stack_into_py<'py>(
    py: Python<'py>,
    axles: Vec<Columns>,
) -> std::result::Result<Bound<'py, PyDict>, StackError> {
    let rows = axles.first().map_or(0, |a| a.t.len());
    let t = axles.first().map(|a| a.t.clone()).unwrap_or_default();
    for (i, axle) in axles.iter().enumerate().skip(1) {
        if axle.t.len() != rows
            || axle
                .t
                .iter()
                .zip(&t)
                .any(|(a, b)| a.to_bits() != b.to_bits())
        {
            return Err(StackError::Times {
                axle: i + 1,
                samples: axle.t.len(),
                leading: rows,
            });
        }
    }
    let mut names: Vec<String> = Vec::new();
    for axle in &axles {
        for name in &axle.names {
            if !names.contains(name) {
                names.push(name.clone());
            }
        }
    }
    let mut axles = axles;
    let dict = PyDict::new(py);
    let time: Vec<f64> = t.iter().map(|&t| log_time_s(t)).collect();
    dict.set_item("time_s", PyArray1::from_vec(py, time))?;
    for name in names {
        let columns: Vec<Column> = axles
            .iter_mut()
            .map(|axle| match axle.index.get(&name) {
                Some(&i) => std::mem::replace(&mut axle.columns[i], Column::Missing(0)),
                None => Column::Missing(rows),
            })
            .collect();
        dict.set_item(name, stack(py, columns, rows)?)?;
    }
    Ok(dict)
}

/// Why per-axle columns cannot be stacked.
#[derive(Debug)]
pub(crate) enum StackError {
    /// Axle `axle` (1-based) has other time stamps than the leading axle.
    Times {
        axle: usize,
        samples: usize,
        leading: usize,
    },
    /// numpy refused an array.
    Python(PyErr),
}

impl From<PyErr> for StackError {
    fn from(e: PyErr) -> Self {
        Self::Python(e)
    }
}

impl std::fmt::Display for StackError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Times {
                axle,
                samples,
                leading,
            } => write!(
                f,
                "axle {axle} was recorded at other times than axle 1 ({samples} samples against {leading})"
            ),
            Self::Python(e) => write!(f, "{e}"),
        }
    }
}

/// One field of every axle (each `rows` long) as a (rows, axles) array.
fn stack<'py>(py: Python<'py>, columns: Vec<Column>, rows: usize) -> PyResult<Bound<'py, PyAny>> {
    let axles = columns.len();
    let same_kind = columns
        .windows(2)
        .all(|w| discriminant(&w[0]) == discriminant(&w[1]));
    let columns: Vec<Column> = if same_kind && !matches!(columns.first(), Some(Column::Missing(_)))
    {
        columns
    } else {
        columns.iter().map(|c| Column::F64(c.to_f64())).collect()
    };
    macro_rules! numeric {
        ($variant:ident) => {{
            let values: Vec<_> = columns
                .into_iter()
                .filter_map(|c| match c {
                    Column::$variant(v) => Some(v),
                    _ => None,
                })
                .collect();
            Array2::from_shape_fn((rows, axles), |(r, a)| values[a][r])
                .into_pyarray(py)
                .into_any()
        }};
    }
    Ok(match columns.first() {
        None | Some(Column::F64(_)) | Some(Column::Missing(_)) => numeric!(F64),
        Some(Column::Bool(_)) => numeric!(Bool),
        Some(Column::U8(_)) => numeric!(U8),
        Some(Column::U32(_)) => numeric!(U32),
        Some(Column::U64(_)) => numeric!(U64),
        Some(Column::I64(_)) => numeric!(I64),
        Some(Column::Str(_)) => {
            let values: Vec<Vec<String>> = columns
                .into_iter()
                .filter_map(|c| match c {
                    Column::Str(v) => Some(v),
                    _ => None,
                })
                .collect();
            let table: Vec<Vec<&str>> = (0..rows)
                .map(|r| values.iter().map(|v| v[r].as_str()).collect())
                .collect();
            let numpy = py.import("numpy")?;
            let kwargs = PyDict::new(py);
            kwargs.set_item("dtype", "str")?;
            numpy
                .call_method("array", (table,), Some(&kwargs))?
                .call_method1("reshape", ((rows, axles),))?
        }
    })
}

/// Writes the leaves of one record into [`Columns`] under `name`.
struct RowSerializer<'a> {
    columns: &'a mut Columns,
    name: String,
}

impl RowSerializer<'_> {
    fn leaf(self, leaf: Leaf) -> Result<(), SerError> {
        self.columns.put(self.name, leaf);
        Ok(())
    }
    fn child(&mut self, key: &str) -> RowSerializer<'_> {
        let name = if self.name.is_empty() {
            key.to_owned()
        } else {
            format!("{}.{key}", self.name)
        };
        RowSerializer {
            columns: self.columns,
            name,
        }
    }
}

/// A struct or a fixed array inside a record.
struct Compound<'a> {
    row: RowSerializer<'a>,
    index: usize,
}

impl<'a> ser::Serializer for RowSerializer<'a> {
    type Ok = ();
    type Error = SerError;
    type SerializeSeq = Compound<'a>;
    type SerializeTuple = Compound<'a>;
    type SerializeTupleStruct = Compound<'a>;
    type SerializeTupleVariant = Impossible<(), SerError>;
    type SerializeMap = Impossible<(), SerError>;
    type SerializeStruct = Compound<'a>;
    type SerializeStructVariant = Impossible<(), SerError>;

    fn serialize_bool(self, v: bool) -> Result<(), SerError> {
        self.leaf(Leaf::Bool(v))
    }
    fn serialize_i8(self, v: i8) -> Result<(), SerError> {
        self.leaf(Leaf::I64(i64::from(v)))
    }
    fn serialize_i16(self, v: i16) -> Result<(), SerError> {
        self.leaf(Leaf::I64(i64::from(v)))
    }
    fn serialize_i32(self, v: i32) -> Result<(), SerError> {
        self.leaf(Leaf::I64(i64::from(v)))
    }
    fn serialize_i64(self, v: i64) -> Result<(), SerError> {
        self.leaf(Leaf::I64(v))
    }
    fn serialize_u8(self, v: u8) -> Result<(), SerError> {
        self.leaf(Leaf::U8(v))
    }
    fn serialize_u16(self, v: u16) -> Result<(), SerError> {
        self.leaf(Leaf::U32(u32::from(v)))
    }
    fn serialize_u32(self, v: u32) -> Result<(), SerError> {
        self.leaf(Leaf::U32(v))
    }
    fn serialize_u64(self, v: u64) -> Result<(), SerError> {
        self.leaf(Leaf::U64(v))
    }
    fn serialize_f32(self, v: f32) -> Result<(), SerError> {
        self.leaf(Leaf::F64(f64::from(v)))
    }
    fn serialize_f64(self, v: f64) -> Result<(), SerError> {
        self.leaf(Leaf::F64(v))
    }
    fn serialize_char(self, v: char) -> Result<(), SerError> {
        self.leaf(Leaf::Str(v.to_string()))
    }
    fn serialize_str(self, v: &str) -> Result<(), SerError> {
        self.leaf(Leaf::Str(v.to_owned()))
    }
    fn serialize_bytes(self, _v: &[u8]) -> Result<(), SerError> {
        Err(ser::Error::custom("bytes have no column form"))
    }
    fn serialize_none(self) -> Result<(), SerError> {
        self.leaf(Leaf::Missing)
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), SerError> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), SerError> {
        self.leaf(Leaf::Missing)
    }
    fn serialize_unit_struct(self, _name: &'static str) -> Result<(), SerError> {
        self.leaf(Leaf::Missing)
    }
    fn serialize_unit_variant(
        self,
        _name: &'static str,
        _index: u32,
        variant: &'static str,
    ) -> Result<(), SerError> {
        self.leaf(Leaf::Str(variant.to_owned()))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        value: &T,
    ) -> Result<(), SerError> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        _index: u32,
        variant: &'static str,
        value: &T,
    ) -> Result<(), SerError> {
        let inner = value.serialize(NameSerializer)?;
        self.leaf(Leaf::Str(format!("{variant}:{inner}")))
    }
    fn serialize_seq(self, _len: Option<usize>) -> Result<Compound<'a>, SerError> {
        Ok(Compound {
            row: self,
            index: 0,
        })
    }
    fn serialize_tuple(self, _len: usize) -> Result<Compound<'a>, SerError> {
        Ok(Compound {
            row: self,
            index: 0,
        })
    }
    fn serialize_tuple_struct(
        self,
        _name: &'static str,
        _len: usize,
    ) -> Result<Compound<'a>, SerError> {
        Ok(Compound {
            row: self,
            index: 0,
        })
    }
    fn serialize_tuple_variant(
        self,
        _name: &'static str,
        _index: u32,
        _variant: &'static str,
        _len: usize,
    ) -> Result<Self::SerializeTupleVariant, SerError> {
        Err(ser::Error::custom("tuple variants have no column form"))
    }
    fn serialize_map(self, _len: Option<usize>) -> Result<Self::SerializeMap, SerError> {
        Err(ser::Error::custom("maps have no column form"))
    }
    fn serialize_struct(self, _name: &'static str, _len: usize) -> Result<Compound<'a>, SerError> {
        Ok(Compound {
            row: self,
            index: 0,
        })
    }
    fn serialize_struct_variant(
        self,
        _name: &'static str,
        _index: u32,
        _variant: &'static str,
        _len: usize,
    ) -> Result<Self::SerializeStructVariant, SerError> {
        Err(ser::Error::custom("struct variants have no column form"))
    }
}

impl Compound<'_> {
    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), SerError> {
        // A tuple at the top of a record merges its members' fields.
        let name = if self.row.name.is_empty() {
            String::new()
        } else {
            format!("{}[{}]", self.row.name, self.index)
        };
        self.index += 1;
        value.serialize(RowSerializer {
            columns: self.row.columns,
            name,
        })
    }
}

impl ser::SerializeSeq for Compound<'_> {
    type Ok = ();
    type Error = SerError;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), SerError> {
        self.element(value)
    }
    fn end(self) -> Result<(), SerError> {
        Ok(())
    }
}

impl ser::SerializeTuple for Compound<'_> {
    type Ok = ();
    type Error = SerError;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), SerError> {
        self.element(value)
    }
    fn end(self) -> Result<(), SerError> {
        Ok(())
    }
}

impl ser::SerializeTupleStruct for Compound<'_> {
    type Ok = ();
    type Error = SerError;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), SerError> {
        self.element(value)
    }
    fn end(self) -> Result<(), SerError> {
        Ok(())
    }
}

impl ser::SerializeStruct for Compound<'_> {
    type Ok = ();
    type Error = SerError;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), SerError> {
        value.serialize(self.row.child(key))
    }
    fn end(self) -> Result<(), SerError> {
        Ok(())
    }
}

/// The name of a leaf inside an enum variant (`not-finite`, `3`).
struct NameSerializer;

type NoName = Impossible<String, SerError>;

fn no_name<T>() -> Result<T, SerError> {
    Err(ser::Error::custom(
        "only names and numbers fit inside a variant column",
    ))
}

impl ser::Serializer for NameSerializer {
    type Ok = String;
    type Error = SerError;
    type SerializeSeq = NoName;
    type SerializeTuple = NoName;
    type SerializeTupleStruct = NoName;
    type SerializeTupleVariant = NoName;
    type SerializeMap = NoName;
    type SerializeStruct = NoName;
    type SerializeStructVariant = NoName;

    fn serialize_bool(self, v: bool) -> Result<String, SerError> {
        Ok(v.to_string())
    }
    fn serialize_i8(self, v: i8) -> Result<String, SerError> {
        Ok(v.to_string())
    }
    fn serialize_i16(self, v: i16) -> Result<String, SerError> {
        Ok(v.to_string())
    }
    fn serialize_i32(self, v: i32) -> Result<String, SerError> {
        Ok(v.to_string())
    }
    fn serialize_i64(self, v: i64) -> Result<String, SerError> {
        Ok(v.to_string())
    }
    fn serialize_u8(self, v: u8) -> Result<String, SerError> {
        Ok(v.to_string())
    }
    fn serialize_u16(self, v: u16) -> Result<String, SerError> {
        Ok(v.to_string())
    }
    fn serialize_u32(self, v: u32) -> Result<String, SerError> {
        Ok(v.to_string())
    }
    fn serialize_u64(self, v: u64) -> Result<String, SerError> {
        Ok(v.to_string())
    }
    fn serialize_f32(self, v: f32) -> Result<String, SerError> {
        Ok(v.to_string())
    }
    fn serialize_f64(self, v: f64) -> Result<String, SerError> {
        Ok(v.to_string())
    }
    fn serialize_char(self, v: char) -> Result<String, SerError> {
        Ok(v.to_string())
    }
    fn serialize_str(self, v: &str) -> Result<String, SerError> {
        Ok(v.to_owned())
    }
    fn serialize_bytes(self, _v: &[u8]) -> Result<String, SerError> {
        no_name()
    }
    fn serialize_none(self) -> Result<String, SerError> {
        Ok(String::new())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<String, SerError> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<String, SerError> {
        Ok(String::new())
    }
    fn serialize_unit_struct(self, name: &'static str) -> Result<String, SerError> {
        Ok(name.to_owned())
    }
    fn serialize_unit_variant(
        self,
        _name: &'static str,
        _index: u32,
        variant: &'static str,
    ) -> Result<String, SerError> {
        Ok(variant.to_owned())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        value: &T,
    ) -> Result<String, SerError> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        _index: u32,
        variant: &'static str,
        value: &T,
    ) -> Result<String, SerError> {
        Ok(format!("{variant}:{}", value.serialize(self)?))
    }
    fn serialize_seq(self, _len: Option<usize>) -> Result<NoName, SerError> {
        no_name()
    }
    fn serialize_tuple(self, _len: usize) -> Result<NoName, SerError> {
        no_name()
    }
    fn serialize_tuple_struct(self, _name: &'static str, _len: usize) -> Result<NoName, SerError> {
        no_name()
    }
    fn serialize_tuple_variant(
        self,
        _name: &'static str,
        _index: u32,
        _variant: &'static str,
        _len: usize,
    ) -> Result<NoName, SerError> {
        no_name()
    }
    fn serialize_map(self, _len: Option<usize>) -> Result<NoName, SerError> {
        no_name()
    }
    fn serialize_struct(self, _name: &'static str, _len: usize) -> Result<NoName, SerError> {
        no_name()
    }
    fn serialize_struct_variant(
        self,
        _name: &'static str,
        _index: u32,
        _variant: &'static str,
        _len: usize,
    ) -> Result<NoName, SerError> {
        no_name()
    }
}
