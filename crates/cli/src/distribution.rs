//! The distribution figure of a sweep's summary (`summarise --plot`): one
//! panel per metric, the empirical cumulative distribution function of
//! each group's values, as PNG or SVG (by the file's extension), written
//! atomically.

use std::path::Path;

use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::plot::{Axes, Series, colour, drawing_error, panel_with_legend_at, register_font};
use crate::summary::Group;

/// The points of the empirical CDF of `sorted` (ascending) values as a
/// staircase: F(x) = #{xᵢ ≤ x}/n, rising by 1/n at each value, from
/// (x₁, 0) to (xₙ, 1).
///
/// ```
/// use antislip_cli::distribution::ecdf_points;
/// assert_eq!(
///     ecdf_points(&[1.0, 2.0]),
///     vec![(1.0, 0.0), (1.0, 0.5), (2.0, 0.5), (2.0, 1.0)]
/// );
/// ```
pub fn ecdf_points(sorted: &[f64]) -> Vec<(f64, f64)> {
    let n = sorted.len() as f64;
    let mut points = Vec::with_capacity(2 * sorted.len());
    for (i, &x) in sorted.iter().enumerate() {
        points.push((x, i as f64 / n));
        points.push((x, (i + 1) as f64 / n));
    }
    points
}

/// The legend label of a group: its `--by` values (`law=smc, track=ice`),
/// or "all runs" without `--by`.
fn label(group: &Group) -> String {
    if group.key.is_empty() {
        return "all runs".to_owned();
    }
    group
        .key
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Draws one panel per metric of `groups` on `root`, stacked: each group's
/// ECDF (`n` in the legend counts its finite values).
///
/// # Errors
/// When drawing fails.
pub fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, groups: &[Group]) -> Result<()> {
    register_font();
    root.fill(&WHITE).map_err(drawing_error)?;
    let root = root.margin(6, 6, 6, 6);
    let metrics = groups.first().map_or(0, |g| g.quantiles.len());
    let panels = root.split_evenly((metrics.max(1), 1));
    for (m, area) in panels.iter().enumerate().take(metrics) {
        let name = groups[0].quantiles[m].metric.as_str();
        let series: Vec<Series> = groups
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let q = &g.quantiles[m];
                Series::new(
                    format!("{} (n = {})", label(g), q.count),
                    ecdf_points(&q.values),
                    colour(i),
                )
            })
            .collect();
        let title = format!("{name}: distribution over the runs");
        // A CDF rises to the right: its upper left corner is empty.
        panel_with_legend_at(
            area,
            &Axes {
                title: &title,
                x_desc: name,
                y_desc: "fraction of runs ≤ x",
                x: None,
                y: Some((0.0, 1.02)),
            },
            &series,
            Some(SeriesLabelPosition::UpperLeft),
        )?;
    }
    Ok(())
}

/// Draws the figure into `path` (`.png` or `.svg`), `size` \[px\] per panel
/// (width, height): the file is complete or absent.
///
/// # Errors
/// An unknown extension, a failed drawing or a file that cannot be written.
pub fn write(groups: &[Group], path: &Path, size: (u32, u32)) -> Result<()> {
    let panels = groups.first().map_or(1, |g| g.quantiles.len().max(1));
    let size = (size.0, size.1 * u32::try_from(panels).unwrap_or(1));
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let bytes = match extension.as_deref() {
        Some("svg") => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
                draw(&root, groups)?;
                root.present().map_err(drawing_error)?;
            }
            text.into_bytes()
        }
        Some("png") => {
            let mut rgb = vec![0_u8; 3 * size.0 as usize * size.1 as usize];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
                draw(&root, groups)?;
                root.present().map_err(drawing_error)?;
            }
            crate::plot::png(&rgb, size)?
        }
        _ => bail!(
            "cannot plot to {}: give a file ending in .png or .svg",
            path.display()
        ),
    };
    crate::plot::write_figure(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::summary::Quantiles;

    fn group(law: &str, values: Vec<f64>) -> Group {
        Group {
            key: vec![("law".into(), law.into())],
            runs: values.len(),
            failed: 0,
            locked: 0,
            locked_indices: vec![],
            quantiles: vec![Quantiles {
                metric: "adhesion_utilisation".into(),
                count: values.len(),
                min: values.first().copied(),
                p5: None,
                median: None,
                p95: None,
                max: values.last().copied(),
                values,
            }],
        }
    }

    #[test]
    fn the_ecdf_rises_by_one_over_n_to_one() {
        let x = [0.1, 0.2, 0.2, 0.9];
        let p = ecdf_points(&x);
        assert_eq!(p.len(), 8);
        assert_eq!(p.first(), Some(&(0.1, 0.0)));
        assert_eq!(p.last(), Some(&(0.9, 1.0)));
        // F(0.2) = 3/4: the second 0.2 ends its step at 0.75.
        assert_eq!(p[5], (0.2, 0.75));
        assert!(p.windows(2).all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1));
        assert!(ecdf_points(&[]).is_empty());
    }

    #[test]
    fn svg_and_png_are_written_and_other_extensions_refused() {
        let dir = tempfile::tempdir().unwrap();
        let groups = [
            group("stsmc", vec![0.8, 0.9, 0.95]),
            group("smc", vec![0.7, 0.85]),
        ];
        let svg = dir.path().join("u.svg");
        write(&groups, &svg, (600, 300)).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.starts_with("<svg") && text.contains("law=smc (n = 2)"));
        let png = dir.path().join("u.png");
        write(&groups, &png, (600, 300)).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let bad = dir.path().join("u.pdf");
        let e = write(&groups, &bad, (600, 300)).unwrap_err();
        assert!(format!("{e}").contains(".png or .svg"), "{e}");
        assert!(!bad.exists());
        // nothing but the two figures in the directory (no temporary file)
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }
}
