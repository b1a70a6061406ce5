//! One run's row: typed cells, the columns of a sweep, and every scalar
//! metric flattened (the car's, then `axle1.…`, `axle2.…`).

use std::fmt;

use antislip_sim::{AxleMetrics, Metrics, StopReason};

/// One typed value of a row.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A signed 64-bit integer (TOML integers, counts, seeds, the index).
    Int(i64),
    /// A 64-bit float (in the unit its column's name carries).
    Float(f64),
    /// A boolean.
    Bool(bool),
    /// Text (TOML strings; a table or array value as inline TOML).
    Text(String),
}

impl Cell {
    /// The type of the column that holds it.
    pub fn column_type(&self) -> ColumnType {
        match self {
            Self::Int(_) => ColumnType::Int,
            Self::Float(_) => ColumnType::Float,
            Self::Bool(_) => ColumnType::Bool,
            Self::Text(_) => ColumnType::Text,
        }
    }

    /// The value as a float, for integers and floats (summaries).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Self::Int(i) => Some(*i as f64),
            Self::Float(x) => Some(*x),
            _ => None,
        }
    }

    /// The cell as a TOML value (what an override sets).
    pub(crate) fn to_toml(&self) -> toml::Value {
        match self {
            Self::Int(i) => toml::Value::Integer(*i),
            Self::Float(x) => toml::Value::Float(*x),
            Self::Bool(b) => toml::Value::Boolean(*b),
            Self::Text(s) => toml::Value::String(s.clone()),
        }
    }
}

impl fmt::Display for Cell {
    /// Integers and floats as Rust prints them (shortest round-trip form),
    /// text as it is.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Int(i) => write!(f, "{i}"),
            Self::Float(x) => write!(f, "{x:?}"),
            Self::Bool(b) => write!(f, "{b}"),
            Self::Text(s) => f.write_str(s),
        }
    }
}

/// The type of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ColumnType {
    /// Signed 64-bit integers (Parquet INT64).
    Int,
    /// 64-bit floats (Parquet DOUBLE).
    Float,
    /// Booleans.
    Bool,
    /// UTF-8 text.
    Text,
}

impl ColumnType {
    /// "int", "float", "bool", "text".
    pub fn name(self) -> &'static str {
        match self {
            Self::Int => "int",
            Self::Float => "float",
            Self::Bool => "bool",
            Self::Text => "text",
        }
    }
}

/// What a column holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ColumnRole {
    /// A [`RunColumn`] (`index`, `replication`, `seed`, `status`,
    /// `stop_reason`, `final_time_s`): every sweep has them.
    Run,
    /// A value the sweep sets (an axis, a named axis or a random variable).
    Parameter,
    /// A scalar metric of the run (null in a failed row).
    Metric,
}

/// A run column: one every sweep's table has, whatever it varies (the one
/// list of them: the sweep's columns, the names a sweep may not take, a
/// table read back from a file, the CLI's and Python's tables).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RunColumn {
    /// `index`: the variant's index in the sweep (0-based).
    Index,
    /// `replication`: the variant's replication (0-based).
    Replication,
    /// `seed`: the scenario seed of the run.
    Seed,
    /// `status`: `"ok"` or why the variant failed.
    Status,
    /// `stop_reason`: why the run ended (null in a failed row).
    StopReason,
    /// `final_time_s`: simulated time at the end \[s\] (null in a failed
    /// row).
    FinalTime,
}

impl RunColumn {
    /// Every run column, in table order; the parameter columns go between
    /// `replication` and `seed` (see [`RunColumn::before_parameters`]).
    pub const ALL: [Self; 6] = [
        Self::Index,
        Self::Replication,
        Self::Seed,
        Self::Status,
        Self::StopReason,
        Self::FinalTime,
    ];

    /// Its name.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Index => "index",
            Self::Replication => "replication",
            Self::Seed => "seed",
            Self::Status => "status",
            Self::StopReason => "stop_reason",
            Self::FinalTime => "final_time_s",
        }
    }

    /// The run column called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }

    /// Whether a table puts it before the parameter columns (`index`,
    /// `replication`); the others come after them.
    pub const fn before_parameters(self) -> bool {
        matches!(self, Self::Index | Self::Replication)
    }

    /// Its column in a sweep's table.
    pub fn column(self) -> Column {
        let (kind, nullable) = match self {
            Self::Index | Self::Replication | Self::Seed => (ColumnType::Int, false),
            Self::Status => (ColumnType::Text, false),
            Self::StopReason => (ColumnType::Text, true),
            Self::FinalTime => (ColumnType::Float, true),
        };
        Column {
            name: self.name().to_owned(),
            kind,
            role: ColumnRole::Run,
            nullable,
        }
    }
}

/// One column of a sweep's table.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Column {
    /// Its name: `index`, an axis key (`controller.kind`), a named axis
    /// (`law`), a metric (`adhesion_utilisation`, `axle1.max_slip_m_s`).
    pub name: String,
    /// Its type.
    pub kind: ColumnType,
    /// What it holds.
    pub role: ColumnRole,
    /// Whether it may hold nulls (metrics, `stop_reason`, `final_time_s`).
    pub nullable: bool,
}

/// The outcome of one variant: one row of the sweep's table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The variant's index in the sweep (0-based).
    pub index: u64,
    /// Its replication (0-based): index / grid size.
    pub replication: u64,
    /// The values the sweep set, one per parameter column, in column order.
    pub values: Vec<(String, Cell)>,
    /// The scenario seed of the run.
    pub seed: u64,
    /// `None` when the run went through; else why the variant failed (its
    /// scenario was invalid for these values, or the run panicked).
    pub error: Option<String>,
    /// Why the run ended (`None` in a failed row).
    pub stop_reason: Option<StopReason>,
    /// Simulated time at the end \[s\] (`None` in a failed row).
    pub final_time_s: Option<f64>,
    /// Every scalar metric, in column order (`None`: the metric has no
    /// value, such as the stopping distance of a run that did not stop;
    /// every one is `None` in a failed row).
    pub metrics: Vec<(String, Option<Cell>)>,
}

impl Row {
    /// Whether the run went through.
    pub fn is_ok(&self) -> bool {
        self.error.is_none()
    }

    /// The status column: `"ok"` or the error message.
    pub fn status(&self) -> &str {
        self.error.as_deref().unwrap_or("ok")
    }

    /// The row's cell in the column named `name` (`None`: null, or no such
    /// column).
    pub fn cell(&self, name: &str) -> Option<Cell> {
        match RunColumn::from_name(name) {
            Some(column) => self.run_cell(column),
            None => self
                .values
                .iter()
                .find(|(k, _)| k == name)
                .map(|(_, v)| v.clone())
                .or_else(|| {
                    self.metrics
                        .iter()
                        .find(|(k, _)| k == name)
                        .and_then(|(_, v)| v.clone())
                }),
        }
    }

    /// The row's cell in a run column (`None`: null).
    pub fn run_cell(&self, column: RunColumn) -> Option<Cell> {
        match column {
            RunColumn::Index => Some(Cell::Int(to_i64(self.index))),
            RunColumn::Replication => Some(Cell::Int(to_i64(self.replication))),
            RunColumn::Seed => Some(Cell::Int(to_i64(self.seed))),
            RunColumn::Status => Some(Cell::Text(self.status().to_owned())),
            RunColumn::StopReason => self
                .stop_reason
                .map(|s| Cell::Text(stop_reason_name(s).into())),
            RunColumn::FinalTime => self.final_time_s.map(Cell::Float),
        }
    }

    /// The row's cells in the order of `columns` (a sweep's
    /// [`super::Sweep::columns`]).
    pub fn cells(&self, columns: &[Column]) -> Vec<Option<Cell>> {
        columns.iter().map(|c| self.cell(&c.name)).collect()
    }
}

/// The stop reason as the table spells it (its serde name:
/// `"standstill"`, `"time-limit"`).
pub fn stop_reason_name(reason: StopReason) -> &'static str {
    reason.name()
}

pub(crate) fn to_i64(x: u64) -> i64 {
    i64::try_from(x).unwrap_or(i64::MAX)
}

/// A metric's value: a float, an optional float or a count.
enum Scalar {
    F(f64),
    O(Option<f64>),
    N(u64),
}

impl Scalar {
    fn cell(&self) -> Option<Cell> {
        match self {
            Self::F(x) => Some(Cell::Float(*x)),
            Self::O(x) => x.map(Cell::Float),
            Self::N(n) => Some(Cell::Int(to_i64(*n))),
        }
    }

    fn column_type(&self) -> ColumnType {
        match self {
            Self::N(_) => ColumnType::Int,
            _ => ColumnType::Float,
        }
    }
}

/// `[(name, Scalar::KIND(m.field)), …]` of the listed fields: each
/// column's name is its field's name (`stringify!`), which is also its
/// serde name in `antislip run --json`, so the names are written once, in
/// the struct.
macro_rules! scalars {
    ($m:ident; $($kind:ident $field:ident),* $(,)?) => {
        [$((stringify!($field), Scalar::$kind($m.$field))),*]
    };
}

/// The car's scalar metrics, in the order of [`Metrics`]'s fields. Left
/// out: the per-segment lists `convergence` and `fit_error` (their length
/// follows the track) and `axles` (flattened by [`axle_scalars`]).
fn car_scalars(m: &Metrics) -> [(&'static str, Scalar); 32] {
    scalars!(
        m;
        F duration_s,
        F rms_error_to_optimum_m_s,
        F max_error_to_optimum_m_s,
        F tracking_rms_error_to_optimum_m_s,
        F tracking_rms_error_to_reference_m_s,
        O tracking_start_s,
        F rms_error_to_reference_m_s,
        F max_error_to_reference_m_s,
        F rms_optimum_estimate_error_m_s,
        F rms_peak_estimate_error,
        F torque_total_variation_per_s,
        F torque_total_variation_n_m,
        N torque_increment_sign_changes,
        F adhesion_utilisation,
        O stopping_distance_m,
        O stopping_time_s,
        O ideal_stopping_distance_m,
        O stopping_distance_extension,
        F wheel_lock_time_s,
        F wheel_lock_time_above_cut_out_s,
        F max_slip_m_s,
        N controller_fallbacks,
        N rejected_samples,
        F distance_m,
        F final_speed_m_s,
        F speed_estimate_rms_error_m_s,
        F speed_estimate_max_error_m_s,
        F speed_estimate_off_by_1kmh_s,
        N valve_switchings,
        F vented_air_normal_litres,
        N watchdog_trips,
        F valve_switchings_per_axle_per_s,
    )
}

/// One axle's scalar metrics, in the order of [`AxleMetrics`]'s fields.
fn axle_scalars(a: &AxleMetrics) -> [(&'static str, Scalar); 13] {
    scalars!(
        a;
        F adhesion_utilisation,
        F wheel_lock_time_s,
        F wheel_lock_time_above_cut_out_s,
        F max_slip_m_s,
        F torque_total_variation_per_s,
        F rms_error_to_optimum_m_s,
        F tracking_rms_error_to_optimum_m_s,
        F rms_optimum_estimate_error_m_s,
        N controller_fallbacks,
        N valve_switchings,
        F vented_air_normal_litres,
        N watchdog_trips,
        F valve_switchings_per_s,
    )
}

/// The metric columns of a sweep whose variants have at most `axles` axles.
pub(crate) fn metric_columns(axles: usize) -> Vec<Column> {
    let column = |name: String, s: &Scalar| Column {
        name,
        kind: s.column_type(),
        role: ColumnRole::Metric,
        nullable: true,
    };
    let mut columns: Vec<Column> = car_scalars(&Metrics::default())
        .iter()
        .map(|(k, s)| column((*k).to_owned(), s))
        .collect();
    for i in 1..=axles {
        columns.extend(
            axle_scalars(&AxleMetrics::default())
                .iter()
                .map(|(k, s)| column(format!("axle{i}.{k}"), s)),
        );
    }
    columns
}

/// The metric cells of a run, named as [`metric_columns`] names them, for
/// every axle the run has.
pub(crate) fn metric_cells(m: &Metrics) -> Vec<(String, Option<Cell>)> {
    let mut cells: Vec<(String, Option<Cell>)> = car_scalars(m)
        .iter()
        .map(|(k, s)| ((*k).to_owned(), s.cell()))
        .collect();
    for (i, a) in m.axles.iter().enumerate() {
        cells.extend(
            axle_scalars(a)
                .iter()
                .map(|(k, s)| (format!("axle{}.{k}", i + 1), s.cell())),
        );
    }
    cells
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every field serde writes is a column, or one of the three that are
    /// left out on purpose: a metric added to `Metrics` must be added here.
    #[test]
    fn every_scalar_metric_is_a_column() {
        let m = Metrics {
            tracking_start_s: Some(1.0),
            stopping_distance_m: Some(1.0),
            stopping_time_s: Some(1.0),
            ideal_stopping_distance_m: Some(1.0),
            stopping_distance_extension: Some(1.0),
            // the switching rates are left out of the summary at 0 (ideal
            // actuation): set them so they are serialised
            valve_switchings_per_axle_per_s: 1.0,
            axles: vec![AxleMetrics {
                valve_switchings_per_s: 1.0,
                ..AxleMetrics::default()
            }],
            ..Metrics::default()
        };
        let table = toml::Table::try_from(&m).expect("metrics serialise");
        let columns: Vec<String> = metric_columns(1).into_iter().map(|c| c.name).collect();
        for key in table.keys() {
            if ["convergence", "fit_error", "axles"].contains(&key.as_str()) {
                continue;
            }
            assert!(columns.contains(key), "metric `{key}` has no column");
        }
        let axle = toml::Table::try_from(&m.axles[0]).expect("axle metrics");
        for key in axle.keys() {
            assert!(
                columns.contains(&format!("axle1.{key}")),
                "axle metric `{key}` has no column"
            );
        }
        assert_eq!(columns.len(), table.len() - 3 + axle.len());
    }
}
