//! Per-group summaries of a sweep's table: run, failure and lock counts,
//! and quantiles (min, p5, median, p95, max) of chosen metrics.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use antislip_sweep::{Cell, ColumnRole, RunColumn};
use anyhow::{Result, bail};
use serde::Serialize;

use crate::results::Table;
use crate::table;

/// The metric whose positive value counts a run as locked: wheel-lock
/// time while the vehicle is above the controller's cut-out speed \[s\].
pub const LOCK_METRIC: &str = "wheel_lock_time_above_cut_out_s";

/// The metrics summarised when none are named.
pub const DEFAULT_METRICS: [&str; 3] = ["adhesion_utilisation", LOCK_METRIC, "max_slip_m_s"];

/// The quantiles of one metric in one group, over its ok runs with a
/// finite value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Quantiles {
    /// The metric (column) name.
    pub metric: String,
    /// How many values they are over.
    pub count: usize,
    /// Smallest value.
    pub min: Option<f64>,
    /// 5th percentile.
    pub p5: Option<f64>,
    /// Median.
    pub median: Option<f64>,
    /// 95th percentile.
    pub p95: Option<f64>,
    /// Largest value.
    pub max: Option<f64>,
    /// The values themselves, ascending (for the distribution figure; not
    /// in the JSON).
    #[serde(skip)]
    pub values: Vec<f64>,
}

/// One group's summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Group {
    /// The group's values of the `--by` columns, in their order.
    pub key: Vec<(String, String)>,
    /// Runs in the group.
    pub runs: usize,
    /// Runs whose status is not `ok`.
    pub failed: usize,
    /// Ok runs with a wheel lock above the cut-out
    /// (`wheel_lock_time_above_cut_out_s` > 0).
    pub locked: usize,
    /// The indices of the locked runs (the first 20), to re-run with
    /// `--only`.
    pub locked_indices: Vec<i64>,
    /// The quantiles of each chosen metric.
    pub quantiles: Vec<Quantiles>,
}

/// The `q`-quantile of sorted `values` by linear interpolation between
/// order statistics (Hyndman and Fan's type 7, numpy's default):
/// h = (n − 1)·q, x⌊h⌋ + (h − ⌊h⌋)·(x⌊h⌋+1 − x⌊h⌋).
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let h = (n - 1) as f64 * q.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// Summarises `table` per group of the `by` columns (one group without),
/// for `metrics` (the defaults when empty).
///
/// # Errors
/// When a `by` or metric column is not in the table, or a metric is not
/// numeric.
pub fn summarise(table: &Table, by: &[String], metrics: &[String]) -> Result<Vec<Group>> {
    let metrics: Vec<String> = if metrics.is_empty() {
        DEFAULT_METRICS.iter().map(|m| (*m).to_owned()).collect()
    } else {
        metrics.to_vec()
    };
    let find = |name: &str, what: &str| -> Result<usize> {
        table.column(name).ok_or_else(|| {
            let mut names: Vec<&str> = table
                .columns
                .iter()
                .filter(|c| match what {
                    "metric" => c.role == ColumnRole::Metric,
                    _ => c.role != ColumnRole::Metric,
                })
                .map(|c| c.name.as_str())
                .collect();
            names.truncate(40);
            anyhow::anyhow!(
                "no column `{name}` to use as a {what}: the table has {}",
                names.join(", ")
            )
        })
    };
    let by_columns = by
        .iter()
        .map(|b| find(b, "group key"))
        .collect::<Result<Vec<_>>>()?;
    let metric_columns = metrics
        .iter()
        .map(|m| {
            let j = find(m, "metric")?;
            if !matches!(
                table.columns[j].kind,
                antislip_sweep::ColumnType::Int | antislip_sweep::ColumnType::Float
            ) {
                bail!(
                    "column `{m}` is {}, not a number",
                    table.columns[j].kind.name()
                );
            }
            Ok(j)
        })
        .collect::<Result<Vec<_>>>()?;
    let status = table.column(RunColumn::Status.name());
    let lock = table.column(LOCK_METRIC);
    let index = table.column(RunColumn::Index.name());
    // Groups in the order of their key values (numbers by value).
    let mut groups: BTreeMap<Vec<SortKey>, Vec<usize>> = BTreeMap::new();
    for (r, row) in table.rows.iter().enumerate() {
        let key = by_columns.iter().map(|&j| SortKey::of(&row[j])).collect();
        groups.entry(key).or_default().push(r);
    }
    let mut out = Vec::new();
    for (key, rows) in groups {
        let ok = |r: usize| {
            status.is_none_or(|s| matches!(&table.rows[r][s], Some(Cell::Text(t)) if t == "ok"))
        };
        let ok_rows: Vec<usize> = rows.iter().copied().filter(|&r| ok(r)).collect();
        let locked: Vec<usize> = ok_rows
            .iter()
            .copied()
            .filter(|&r| {
                lock.and_then(|l| table.rows[r][l].as_ref().and_then(Cell::as_f64))
                    .is_some_and(|t| t > 0.0)
            })
            .collect();
        let quantiles = metrics
            .iter()
            .zip(&metric_columns)
            .map(|(m, &j)| {
                let mut values: Vec<f64> = ok_rows
                    .iter()
                    .filter_map(|&r| table.rows[r][j].as_ref().and_then(Cell::as_f64))
                    .filter(|x| x.is_finite())
                    .collect();
                values.sort_by(f64::total_cmp);
                Quantiles {
                    metric: m.clone(),
                    count: values.len(),
                    min: values.first().copied(),
                    p5: quantile(&values, 0.05),
                    median: quantile(&values, 0.5),
                    p95: quantile(&values, 0.95),
                    max: values.last().copied(),
                    values,
                }
            })
            .collect();
        out.push(Group {
            key: by
                .iter()
                .zip(&key)
                .map(|(b, k)| (b.clone(), k.to_string()))
                .collect(),
            runs: rows.len(),
            failed: rows.len() - ok_rows.len(),
            locked: locked.len(),
            locked_indices: locked
                .iter()
                .filter_map(|&r| match index.and_then(|i| table.rows[r][i].as_ref()) {
                    Some(Cell::Int(i)) => Some(*i),
                    _ => None,
                })
                .take(20)
                .collect(),
            quantiles,
        });
    }
    Ok(out)
}

/// A group key cell that sorts numbers by value and nulls first.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
enum SortKey {
    Null,
    Number(NumberKey),
    Text(String),
}

/// A float ordered by `total_cmp`.
#[derive(Debug, Clone, Copy)]
struct NumberKey(f64);

impl PartialEq for NumberKey {
    fn eq(&self, other: &Self) -> bool {
        self.0.total_cmp(&other.0).is_eq()
    }
}

impl Eq for NumberKey {}

impl PartialOrd for NumberKey {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for NumberKey {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

impl SortKey {
    fn of(cell: &Option<Cell>) -> Self {
        match cell {
            None => Self::Null,
            Some(Cell::Int(i)) => Self::Number(NumberKey(*i as f64)),
            Some(Cell::Float(x)) => Self::Number(NumberKey(*x)),
            Some(c) => Self::Text(c.to_string()),
        }
    }
}

impl std::fmt::Display for SortKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Null => f.write_str("–"),
            Self::Number(n) => f.write_str(&table::number(n.0)),
            Self::Text(t) => f.write_str(t),
        }
    }
}

/// The human form: a table of counts per group, then one of quantiles.
pub fn render(groups: &[Group], by: &[String]) -> String {
    let opt = |x: Option<f64>| x.map_or_else(|| "–".to_owned(), table::number);
    let mut counts = vec![by.to_vec()];
    counts[0].extend(["runs", "failed", "locked", "locked (first indices)"].map(String::from));
    let mut quantiles = vec![by.to_vec()];
    quantiles[0].extend(["metric", "n", "min", "p5", "median", "p95", "max"].map(String::from));
    for g in groups {
        let key: Vec<String> = g.key.iter().map(|(_, v)| v.clone()).collect();
        let mut row = key.clone();
        let indices: Vec<String> = g.locked_indices.iter().map(ToString::to_string).collect();
        row.extend([
            g.runs.to_string(),
            g.failed.to_string(),
            g.locked.to_string(),
            if indices.is_empty() {
                "–".into()
            } else {
                indices.join(" ")
            },
        ]);
        counts.push(row);
        for q in &g.quantiles {
            let mut row = key.clone();
            row.extend([
                q.metric.clone(),
                q.count.to_string(),
                opt(q.min),
                opt(q.p5),
                opt(q.median),
                opt(q.p95),
                opt(q.max),
            ]);
            quantiles.push(row);
        }
    }
    let mut out = table::render(&counts);
    let _ = writeln!(out);
    out.push_str(&table::render(&quantiles));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use antislip_sweep::{Column, ColumnType};

    #[test]
    fn quantiles_interpolate_as_numpy_does() {
        let x: Vec<f64> = (1..=10).map(f64::from).collect();
        // numpy.quantile(range(1, 11), [0, .05, .5, .95, 1]).
        assert_eq!(quantile(&x, 0.0), Some(1.0));
        assert!((quantile(&x, 0.05).unwrap() - 1.45).abs() < 1e-12);
        assert_eq!(quantile(&x, 0.5), Some(5.5));
        assert!((quantile(&x, 0.95).unwrap() - 9.55).abs() < 1e-12);
        assert_eq!(quantile(&x, 1.0), Some(10.0));
        assert_eq!(quantile(&[3.0], 0.05), Some(3.0));
        assert_eq!(quantile(&[], 0.5), None);
    }

    fn column(name: &str, kind: ColumnType, role: ColumnRole) -> Column {
        Column {
            name: name.into(),
            kind,
            role,
            nullable: true,
        }
    }

    #[test]
    fn groups_count_failures_and_locks_and_skip_failed_rows_in_quantiles() {
        let mut t = Table::new(vec![
            column("index", ColumnType::Int, ColumnRole::Run),
            column("law", ColumnType::Text, ColumnRole::Parameter),
            column("status", ColumnType::Text, ColumnRole::Run),
            column(LOCK_METRIC, ColumnType::Float, ColumnRole::Metric),
            column(
                "adhesion_utilisation",
                ColumnType::Float,
                ColumnRole::Metric,
            ),
        ]);
        let rows = [
            (0, "b", "ok", 0.0, 0.9),
            (1, "a", "ok", 0.2, 0.5),
            (2, "b", "ok", 0.0, 0.7),
            (3, "a", "boom", 0.0, 0.0),
            (4, "b", "ok", 0.01, 0.8),
        ];
        for (i, law, status, lock, u) in rows {
            let failed = status != "ok";
            t.rows.push(vec![
                Some(Cell::Int(i)),
                Some(Cell::Text(law.into())),
                Some(Cell::Text(status.into())),
                (!failed).then_some(Cell::Float(lock)),
                (!failed).then_some(Cell::Float(u)),
            ]);
        }
        let g = summarise(&t, &["law".into()], &["adhesion_utilisation".into()]).unwrap();
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].key, [("law".to_owned(), "a".to_owned())]);
        assert_eq!((g[0].runs, g[0].failed, g[0].locked), (2, 1, 1));
        assert_eq!(g[0].locked_indices, [1]);
        assert_eq!(g[0].quantiles[0].count, 1);
        assert_eq!(g[0].quantiles[0].median, Some(0.5));
        assert_eq!((g[1].runs, g[1].failed, g[1].locked), (3, 0, 1));
        assert_eq!(g[1].quantiles[0].min, Some(0.7));
        assert_eq!(g[1].quantiles[0].median, Some(0.8));
        assert_eq!(g[1].quantiles[0].max, Some(0.9));
        let text = render(&g, &["law".into()]);
        assert!(text.contains("adhesion_utilisation"), "{text}");
        let e = summarise(&t, &["nope".into()], &[]).unwrap_err();
        assert!(format!("{e}").contains("law"), "{e}");
        let e = summarise(&t, &[], &["law".into()]).unwrap_err();
        assert!(format!("{e}").contains("not a number"), "{e}");
    }
}
