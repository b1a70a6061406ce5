//! Plain-text tables and number formatting for the human output.

use serde_json::Value;

/// A number as a person reads it: integers plainly, others with six
/// significant digits, very small or large ones in exponent form.
pub fn number(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".to_owned();
    }
    if x.fract() == 0.0 && x.abs() < 1e12 {
        return format!("{x:.0}");
    }
    let magnitude = x.abs();
    if (1e-3..1e6).contains(&magnitude) {
        // Six significant digits, trailing zeros dropped.
        let digits = 5 - magnitude.log10().floor() as i32;
        let s = format!("{x:.*}", digits.clamp(0, 9) as usize);
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s
        };
        return s;
    }
    format!("{x:.5e}")
}

/// A JSON value as one cell.
pub fn cell(value: &Value) -> String {
    match value {
        Value::Null => "–".to_owned(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n.as_f64().map_or_else(|| n.to_string(), number),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Flattens a JSON object into `(path, value)` rows: nested objects as
/// `a.b`, arrays as `a[i]`.
pub fn flatten(value: &Value) -> Vec<(String, Value)> {
    fn walk(prefix: &str, value: &Value, out: &mut Vec<(String, Value)>) {
        match value {
            Value::Object(fields) => {
                for (k, v) in fields {
                    let path = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&path, v, out);
                }
            }
            Value::Array(items) => {
                if items.is_empty() {
                    out.push((prefix.to_owned(), Value::String("(none)".into())));
                }
                for (i, v) in items.iter().enumerate() {
                    walk(&format!("{prefix}[{i}]"), v, out);
                }
            }
            other => out.push((prefix.to_owned(), other.clone())),
        }
    }
    let mut out = Vec::new();
    walk("", value, &mut out);
    out
}

/// Flattens a run's metrics (the JSON object of `Metrics`) as
/// [`flatten`] does, except the `axles` array: each axle's entries are
/// named `axle{i}.KEY` with the axles numbered from 1, as the log's topics
/// (`/axle1/…`) and the sweep table's columns are.
pub fn flatten_metrics(metrics: &Value) -> Vec<(String, Value)> {
    let mut car = metrics.clone();
    let axles = car
        .as_object_mut()
        .and_then(|m| m.remove("axles"))
        .and_then(|a| a.as_array().cloned())
        .unwrap_or_default();
    let mut out = flatten(&car);
    for (i, axle) in axles.iter().enumerate() {
        out.extend(flatten(axle).into_iter().map(|(k, v)| (axle_key(i, &k), v)));
    }
    out
}

/// The user-facing name of per-axle value `key` of axle `index` (0-based
/// in the code): `axle{index + 1}.{key}`.
pub fn axle_key(index: usize, key: &str) -> String {
    format!("axle{}.{key}", index + 1)
}

/// Renders rows of cells as aligned columns; the first row is the header,
/// underlined. Columns whose cells are all numbers are right-aligned.
pub fn render(rows: &[Vec<String>]) -> String {
    let columns = rows.iter().map(Vec::len).max().unwrap_or(0);
    let mut widths = vec![0; columns];
    let mut numeric = vec![true; columns];
    for (r, row) in rows.iter().enumerate() {
        for (i, c) in row.iter().enumerate() {
            widths[i] = widths[i].max(c.chars().count());
            if r > 0 && !(c.is_empty() || c == "–" || c.parse::<f64>().is_ok()) {
                numeric[i] = false;
            }
        }
    }
    let mut out = String::new();
    for (r, row) in rows.iter().enumerate() {
        let mut line = String::new();
        for (i, width) in widths.iter().enumerate() {
            let c = row.get(i).map_or("", String::as_str);
            let pad = " ".repeat(width - c.chars().count());
            if i > 0 {
                line.push_str("  ");
            }
            if numeric[i] && rows.len() > 1 {
                line.push_str(&pad);
                line.push_str(c);
            } else {
                line.push_str(c);
                line.push_str(&pad);
            }
        }
        out.push_str(line.trim_end());
        out.push('\n');
        if r == 0 && rows.len() > 1 {
            let total = widths.iter().sum::<usize>() + 2 * columns.saturating_sub(1);
            out.push_str(&"─".repeat(total));
            out.push('\n');
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn numbers_read_well() {
        assert_eq!(number(0.0), "0");
        assert_eq!(number(12.0), "12");
        assert_eq!(number(1.2099), "1.2099");
        assert_eq!(number(0.286_234_567), "0.286235");
        assert_eq!(number(1234.56789), "1234.57");
        assert_eq!(number(8.0239e-5), "8.02390e-5");
        assert_eq!(number(f64::NAN), "NaN");
    }

    #[test]
    fn flatten_names_nested_paths() {
        let rows = flatten(&json!({"a": 1, "b": {"c": null}, "d": [{"e": 2}], "f": []}));
        let keys: Vec<_> = rows.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["a", "b.c", "d[0].e", "f"]);
    }

    #[test]
    fn tables_align() {
        let t = render(&[
            vec!["name".into(), "value".into()],
            vec!["x".into(), "1".into()],
            vec!["longer".into(), "22".into()],
        ]);
        assert_eq!(
            t,
            "name    value\n─────────────\nx           1\nlonger     22\n"
        );
        let t = render(&[
            vec!["a".into(), "b".into()],
            vec!["xyz".into(), "text".into()],
        ]);
        assert_eq!(t, "a    b\n─────────\nxyz  text\n");
    }
}
