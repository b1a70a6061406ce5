//! The HTML report of `antislip suite --html`: one self-contained file
//! (figures as inline SVG drawn by plotters, no external resource) that a
//! reviewer opens offline. Per test: the criteria table, the per-axle slip,
//! brake-cylinder pressure (torque with ideal actuation) and speed of the
//! test's worst row, re-run with its plant stream kept, and every
//! criterion's values over the seeds; every row with the command that
//! re-runs it; the software version and the programme's text. A small
//! inline script counts, once the page has loaded, the marks each figure
//! drew with a non-zero size and writes the count into the page (the
//! headless-browser test of `scripts/test-report.sh` reads it back).

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use antislip_sim::{Actuation, PlantSample, Recorder, Row, VehicleSample};
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use rayon::prelude::*;

use crate::cli::SuiteArgs;
use crate::log::PendingFile;
use crate::plot::{self, Axes, Series};
use crate::suite::{
    SuiteOutcome, TestOutcome, limit_text, rerun_command, shell_word, short, value_text,
};

/// Width of every figure [px].
const WIDTH: u32 = 960;

/// One axle's traces.
#[derive(Debug, Default, Clone)]
struct AxleTrace {
    t: Vec<f64>,
    slip: Vec<f64>,
    pressure_bar: Vec<f64>,
    torque_kn_m: Vec<f64>,
    optimum: Vec<f64>,
}

/// What the report draws of a run: kept every control period.
#[derive(Debug, Default)]
struct Traces {
    axles: Vec<AxleTrace>,
    t: Vec<f64>,
    speed: Vec<f64>,
    estimate: Vec<f64>,
}

impl Recorder for Traces {
    fn start(&mut self, axles: usize) {
        self.axles = vec![AxleTrace::default(); axles];
    }

    fn vehicle(&mut self, t: f64, s: &VehicleSample) {
        self.t.push(t);
        self.speed.push(s.speed_m_s);
        self.estimate.push(s.speed_estimate_m_s);
    }

    fn plant(&mut self, t: f64, axle: usize, s: &PlantSample) {
        if let Some(a) = self.axles.get_mut(axle) {
            a.t.push(t);
            a.slip.push(s.slip_m_s);
            a.pressure_bar.push(s.cylinder_pressure_pa / 1e5);
            a.torque_kn_m.push(s.applied_torque_n_m / 1e3);
            a.optimum.push(s.true_optimal_slip_m_s);
        }
    }
}

/// A test's worst row, re-run.
struct Worst {
    row: Row,
    traces: Traces,
    /// Whether the re-run gave the same metrics, bit for bit.
    reproduced: bool,
    pneumatic: bool,
}

fn rerun_worst(t: &TestOutcome<'_>) -> Option<Worst> {
    let index = t.verdict.worst_index?;
    let original = t.rows.iter().find(|r| r.index == index)?;
    let variant = t.test.sweep.variant(index).ok()?;
    let pneumatic = variant
        .scenario
        .as_ref()
        .is_ok_and(|s| matches!(s.actuation(), Actuation::Pneumatic(_)));
    let mut traces = Traces::default();
    let row = variant.run_with(&mut traces);
    let same = |a: &Row, b: &Row| {
        a.metrics.len() == b.metrics.len()
            && a.metrics.iter().zip(&b.metrics).all(|(x, y)| {
                x.0 == y.0
                    && match (&x.1, &y.1) {
                        (
                            Some(antislip_sim::Cell::Float(p)),
                            Some(antislip_sim::Cell::Float(q)),
                        ) => p.to_bits() == q.to_bits(),
                        (p, q) => p == q,
                    }
            })
    };
    let reproduced = same(&row, original) && row.error == original.error;
    Some(Worst {
        row,
        traces,
        reproduced,
        pneumatic,
    })
}

fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

fn svg(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>,
) -> Result<String> {
    plot::register_font();
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        root.fill(&WHITE).map_err(plot::drawing_error)?;
        draw(&root.margin(4, 4, 4, 4))?;
        root.present().map_err(plot::drawing_error)?;
    }
    Ok(out)
}

fn xy(t: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    t.iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(&a, &b)| (a, b))
        .collect()
}

/// The worst row's traces: slip, pressure (or torque), speed. Returns the
/// SVG and the number of series drawn.
fn traces_figure(w: &Worst) -> Result<(String, usize)> {
    let tr = &w.traces;
    let mut slip: Vec<Series> = tr
        .axles
        .iter()
        .enumerate()
        .map(|(i, a)| {
            Series::new(
                format!("axle {}", i + 1),
                xy(&a.t, &a.slip),
                plot::colour(i),
            )
        })
        .collect();
    if let Some(a) = tr.axles.first() {
        slip.push(
            Series::new(
                "true optimum v_s* (axle 1)".to_owned(),
                xy(&a.t, &a.optimum),
                RGBColor(90, 90, 90),
            )
            .dashed((6, 4)),
        );
    }
    let brake: Vec<Series> = tr
        .axles
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let y = if w.pneumatic {
                &a.pressure_bar
            } else {
                &a.torque_kn_m
            };
            Series::new(format!("axle {}", i + 1), xy(&a.t, y), plot::colour(i))
        })
        .collect();
    let speed = vec![
        Series::new("true v".to_owned(), xy(&tr.t, &tr.speed), BLACK),
        Series::new(
            format!("{} given to the units", plot::ESTIMATE_OF_V),
            xy(&tr.t, &tr.estimate),
            plot::colour(3),
        )
        .dashed((6, 4)),
    ];
    // The solid series of three or more points: the check's data marks.
    let count = slip
        .iter()
        .chain(&brake)
        .chain(&speed)
        .filter(|s| s.is_solid() && s.points.len() >= 3)
        .count();
    let text = svg((WIDTH, 900), |root| {
        let panels = root.split_evenly((3, 1));
        plot::panel(
            &panels[0],
            &Axes {
                title: "slip velocity of each axle",
                x_desc: "time t [s]",
                y_desc: "v_s [m/s]",
                x: None,
                y: None,
            },
            &slip,
            true,
        )?;
        plot::panel(
            &panels[1],
            &Axes {
                title: if w.pneumatic {
                    "brake-cylinder pressure of each axle (gauge)"
                } else {
                    "applied brake torque of each axle (ideal actuation: no cylinder)"
                },
                x_desc: "time t [s]",
                y_desc: if w.pneumatic {
                    "p [bar]"
                } else {
                    "T_b [kN·m]"
                },
                x: None,
                y: None,
            },
            &brake,
            true,
        )?;
        plot::panel(
            &panels[2],
            &Axes {
                title: "vehicle speed and the reference speed given to the anti-slip units",
                x_desc: "time t [s]",
                y_desc: "speed [m/s]",
                x: None,
                y: None,
            },
            &speed,
            true,
        )
    })?;
    Ok((text, count))
}

/// Every criterion's value per row, the limit dashed, the worst row ringed.
/// Returns the SVG and the number of dots drawn.
fn distribution_figure(t: &TestOutcome<'_>) -> Result<(String, usize)> {
    let n = t.verdict.criteria.len().max(1);
    let columns = n.min(3);
    let rows = n.div_ceil(columns);
    let height = 260 * rows as u32;
    // Dots and worst-row rings: the check's data marks.
    let mut dots = 0;
    for v in &t.verdict.criteria {
        dots += v.values.iter().filter(|s| s.value.is_some()).count();
        dots += usize::from(v.worst_value().is_some_and(|w| w.value.is_some()));
    }
    let text = svg((WIDTH, height), |root| {
        let areas = root.split_evenly((rows, columns));
        for (area, v) in areas.iter().zip(&t.verdict.criteria) {
            let c = &v.criterion;
            let scale = if c.metric.ends_with("stopping_distance_extension") {
                100.0
            } else {
                1.0
            };
            let points: Vec<(f64, f64)> = v
                .values
                .iter()
                .filter_map(|s| s.value.map(|x| (s.index as f64, scale * x)))
                .collect();
            let limit = scale * c.bound.limit();
            let lo = points.iter().map(|p| p.1).fold(limit, f64::min);
            let hi = points.iter().map(|p| p.1).fold(limit, f64::max);
            let (y0, y1) = plot::padded(lo, hi);
            let last = v.values.iter().map(|s| s.index).max().unwrap_or(0) as f64;
            let (x0, x1) = (-0.5, last + 0.5);
            let title = format!(
                "{} [{}] {}",
                c.name,
                if scale == 100.0 { "%" } else { unit(&c.metric) },
                if v.passed { "pass" } else { "FAIL" }
            );
            let mut chart = ChartBuilder::on(area)
                .caption(title, (plot::FONT, 15))
                .margin(6)
                .x_label_area_size(30)
                .y_label_area_size(58)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(plot::drawing_error)?;
            chart
                .configure_mesh()
                .x_desc("row")
                .x_labels(6)
                .y_labels(5)
                .label_style((plot::FONT, 11))
                .axis_desc_style((plot::FONT, 12))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(plot::drawing_error)?;
            let red = RGBColor(214, 39, 40);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(x0, limit), (x1, limit)],
                    6,
                    4,
                    red.stroke_width(1),
                ))
                .map_err(plot::drawing_error)?
                .label(format!("limit {}", limit_text(c)))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], red));
            let blue = plot::colour(0);
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 4, blue.filled())))
                .map_err(plot::drawing_error)?;
            if let Some(w) = v.worst_value()
                && let Some(x) = w.value
            {
                chart
                    .draw_series(std::iter::once(Circle::new(
                        (w.index as f64, scale * x),
                        8,
                        red.stroke_width(2),
                    )))
                    .map_err(plot::drawing_error)?
                    .label(format!("worst: row {}", w.index))
                    .legend(move |(x, y)| Circle::new((x + 8, y), 5, red.stroke_width(2)));
            }
            chart
                .configure_series_labels()
                .label_font((plot::FONT, 11))
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(180, 180, 180))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(plot::drawing_error)?;
        }
        Ok(())
    })?;
    Ok((text, dots))
}

/// The unit a metric's name ends with.
fn unit(metric: &str) -> &'static str {
    let m = metric.rsplit('.').next().unwrap_or(metric);
    if m.ends_with("_normal_litres") {
        "NL"
    } else if m.ends_with("_m_s") {
        "m/s"
    } else if m.ends_with("_s") {
        "s"
    } else if m.ends_with("_m") {
        "m"
    } else if m.ends_with("trips") || m.ends_with("switchings") {
        "count"
    } else {
        "–"
    }
}

const STYLE: &str = "
body { font-family: 'DejaVu Sans', Verdana, sans-serif; margin: 1.5em auto; max-width: 1000px; color: #222; line-height: 1.4; }
h1 { font-size: 1.5em; } h2 { font-size: 1.25em; margin-top: 2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
.pass { color: #1a7f1a; font-weight: bold; } .fail { color: #c01818; font-weight: bold; }
.placeholder { color: #8a5a00; }
figure { margin: 1em 0; } figure svg { max-width: 100%; height: auto; display: block; }
figcaption { font-size: 0.9em; color: #444; }
dl.criteria { font-size: 0.85em; color: #444; } dl.criteria dt { font-weight: bold; float: left; clear: left; margin-right: 0.5em; } dl.criteria dd { margin-left: 0; }
pre { background: #f7f7f7; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
code { font-size: 0.9em; }
#render-check { font-size: 0.85em; color: #555; }
";

/// Counts, per figure, the data marks drawn with a non-zero size — lines
/// of three or more points (axes, ticks, grid lines and dashes have two)
/// and dots — and writes the counts into the page: `data-drawn` on each
/// figure, and `data-figures` / `data-rendered` on `#render-check` (a
/// figure counts as rendered when its SVG has a non-zero size and at least
/// `data-marks` drawn data marks: the solid series and dots it was drawn
/// with).
const CHECK: &str = "
(function () {
  var figures = document.querySelectorAll('figure.plot');
  var rendered = 0;
  for (var i = 0; i < figures.length; i++) {
    var f = figures[i];
    var svg = f.querySelector('svg');
    var drawn = 0;
    if (svg) {
      var marks = svg.querySelectorAll('polyline, circle');
      for (var j = 0; j < marks.length; j++) {
        var m = marks[j];
        if (m.tagName === 'polyline' && !(m.points && m.points.numberOfItems >= 3)) { continue; }
        var b = m.getBBox();
        if (b.width > 0 || b.height > 0) { drawn++; }
      }
      var r = svg.getBoundingClientRect();
      if (r.width > 0 && r.height > 0 && drawn >= Number(f.getAttribute('data-marks'))) { rendered++; }
    }
    f.setAttribute('data-drawn', String(drawn));
  }
  var c = document.getElementById('render-check');
  c.setAttribute('data-figures', String(figures.length));
  c.setAttribute('data-rendered', String(rendered));
  c.textContent = rendered + ' of ' + figures.length + ' figures rendered in this browser.';
})();
";

fn generating_command(args: &SuiteArgs) -> String {
    let mut words = vec![
        "antislip".to_owned(),
        "suite".to_owned(),
        shell_word(&args.programme.display().to_string()),
    ];
    if let Some(n) = args.seeds {
        words.push(format!("--seeds {n}"));
    }
    for (k, v) in &args.set {
        words.push(format!("--set {}", shell_word(&format!("{k}={v}"))));
    }
    for t in &args.tests {
        words.push(format!("--test {}", shell_word(t)));
    }
    if let Some(h) = &args.html {
        words.push(format!("--html {}", shell_word(&h.display().to_string())));
    }
    words.join(" ")
}

fn result_span(passed: bool) -> &'static str {
    if passed {
        "<span class=\"pass\">pass</span>"
    } else {
        "<span class=\"fail\">FAIL</span>"
    }
}

fn basis_html(c: &antislip_sim::suite::Criterion) -> String {
    if c.basis.is_placeholder() {
        "<span class=\"placeholder\">placeholder: not the standard's figure, to be set from the standard</span>".to_owned()
    } else {
        esc(&c.basis.to_string())
    }
}

/// Renders the report as HTML text.
///
/// # Errors
/// When a figure cannot be drawn.
pub fn html(outcome: &SuiteOutcome<'_>, args: &SuiteArgs) -> Result<String> {
    let worst: Vec<Option<Worst>> = outcome.tests.par_iter().map(rerun_worst).collect();
    let p = outcome.programme;
    let mut h = String::new();
    let title = if p.name().is_empty() {
        p.file().to_owned()
    } else {
        p.name().to_owned()
    };
    let verdict = if outcome.passed() { "PASSED" } else { "FAILED" };
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{} — {verdict}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
        esc(&title)
    );
    let _ = writeln!(
        h,
        "<h1>WSP type-test programme <code>{}</code>: <span class=\"{}\">{verdict}</span></h1>",
        esc(&title),
        if outcome.passed() { "pass" } else { "fail" }
    );
    if !p.description().is_empty() {
        let _ = writeln!(h, "<p>{}</p>", esc(p.description()));
    }
    let runs: usize = outcome.tests.iter().map(|t| t.rows.len()).sum();
    let _ = writeln!(h, "<table class=\"meta\">");
    for (k, v) in [
        (
            "software",
            format!("antislip {}", env!("CARGO_PKG_VERSION")),
        ),
        ("programme file", p.file().to_owned()),
        ("programme seed", p.seed().to_string()),
        ("seeds per test", p.seeds().to_string()),
        (
            "changes (--set)",
            if args.set.is_empty() {
                "none".to_owned()
            } else {
                args.set
                    .iter()
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            },
        ),
        (
            "runs",
            format!(
                "{runs} in {} s on {} thread(s)",
                short((outcome.wall_s * 10.0).round() / 10.0),
                outcome.jobs
            ),
        ),
        ("this report", generating_command(args)),
    ] {
        let _ = writeln!(
            h,
            "<tr><th>{}</th><td><code>{}</code></td></tr>",
            esc(k),
            esc(&v)
        );
    }
    let _ = writeln!(h, "</table>");
    let _ = writeln!(
        h,
        "<p id=\"render-check\" data-figures=\"0\" data-rendered=\"0\">The figure check runs when the page has loaded.</p>"
    );

    // Summary.
    let _ = writeln!(h, "<h2 id=\"summary\">Summary</h2>");
    let _ = writeln!(
        h,
        "<p>Each criterion is judged on the worst seed of its test (the largest value for a maximum, the smallest for a minimum; a run without a value fails). A limit marked <span class=\"placeholder\">placeholder</span> is not the standard's figure: the standard's limits are not in any source this project has, so they are parameters of the programme file to be set from the standard.</p>"
    );
    let _ = writeln!(
        h,
        "<table><tr><th>test</th><th>criterion</th><th>limit</th><th>worst (row)</th><th>median</th><th>min – max</th><th>result</th></tr>"
    );
    for t in &outcome.tests {
        for v in &t.verdict.criteria {
            let c = &v.criterion;
            let s = v.spread();
            let w = v.worst_value();
            let _ = writeln!(
                h,
                "<tr><td><a href=\"#test-{name}\">{name}</a></td><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td>{}</td></tr>",
                esc(&c.name),
                esc(&limit_text(c)),
                esc(&w.map_or_else(
                    || "–".into(),
                    |w| format!("{} ({})", value_text(&c.metric, w.value), w.index)
                )),
                esc(&s.map_or_else(|| "–".into(), |s| value_text(&c.metric, Some(s.median)))),
                esc(&s.map_or_else(
                    || "–".into(),
                    |s| format!(
                        "{} – {}",
                        value_text(&c.metric, Some(s.min)),
                        value_text(&c.metric, Some(s.max))
                    )
                )),
                result_span(v.passed),
                name = esc(&t.test.name),
            );
        }
    }
    let _ = writeln!(h, "</table>");

    for (t, worst) in outcome.tests.iter().zip(&worst) {
        let name = esc(&t.test.name);
        let _ = writeln!(
            h,
            "<section id=\"test-{name}\">\n<h2>{name}: {}</h2>",
            result_span(t.verdict.passed)
        );
        if !t.test.description.is_empty() {
            let _ = writeln!(h, "<p>{}</p>", esc(&t.test.description));
        }
        let _ = writeln!(
            h,
            "<p>{} row(s): scenario <code>{}</code>, seeds derived from the programme's seed (the sweep engine's replication seeds).</p>",
            t.rows.len(),
            esc(t.test.scenario_path.as_deref().unwrap_or("inline"))
        );
        let _ = writeln!(
            h,
            "<table><tr><th>criterion</th><th>limit</th><th>basis of the limit</th><th>worst</th><th>mean ± std</th><th>failed rows</th><th>result</th></tr>"
        );
        for v in &t.verdict.criteria {
            let c = &v.criterion;
            let failed: Vec<String> = v.failures().map(|f| f.index.to_string()).collect();
            let s = v.spread();
            let worst = v.worst_value().map_or_else(
                || "–".into(),
                |w| {
                    format!(
                        "{}<br><small>row {}, seed {}</small>",
                        esc(&w.value.map_or_else(
                            || w.missing.clone().unwrap_or_default(),
                            |x| value_text(&c.metric, Some(x))
                        )),
                        w.index,
                        w.seed
                    )
                },
            );
            let _ = writeln!(
                h,
                "<tr><td>{}<br><small><code>{}</code></small></td><td class=\"num\">{}</td><td>{}</td><td class=\"num\">{worst}</td><td class=\"num\">{}</td><td>{}</td><td>{}</td></tr>",
                esc(&c.name),
                esc(&c.metric),
                esc(&limit_text(c)),
                basis_html(c),
                esc(&s.map_or_else(
                    || "–".into(),
                    |s| format!(
                        "{} ± {}",
                        value_text(&c.metric, Some(s.mean)),
                        value_text(&c.metric, Some(s.std)).trim_start_matches('+')
                    )
                )),
                if failed.is_empty() {
                    "none".to_owned()
                } else {
                    esc(&failed.join(", "))
                },
                result_span(v.passed),
            );
        }
        for (name, reason) in &t.test.skipped {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td colspan=\"6\">skipped in this test: {}</td></tr>",
                esc(name),
                esc(reason)
            );
        }
        let _ = writeln!(h, "</table>");
        let described: Vec<_> = t
            .verdict
            .criteria
            .iter()
            .filter(|v| !v.criterion.description.is_empty())
            .collect();
        if !described.is_empty() {
            let _ = writeln!(h, "<dl class=\"criteria\">");
            for v in described {
                let _ = writeln!(
                    h,
                    "<dt>{}</dt><dd>{}</dd>",
                    esc(&v.criterion.name),
                    esc(&v.criterion.description)
                );
            }
            let _ = writeln!(h, "</dl>");
        }
        match worst {
            Some(w) => {
                let (svg, count) = traces_figure(w)?;
                let cmd = rerun_command(args, &t.test.name, w.row.index);
                let _ = writeln!(
                    h,
                    "<figure class=\"plot\" data-figure=\"traces\" data-marks=\"{count}\">\n{svg}\n<figcaption>The worst row, {} (replication {}, seed {}), re-run with its streams kept{}: every axle's slip, {}, and the speeds. Re-run it with its MCAP log: <code>{}</code></figcaption>\n</figure>",
                    w.row.index,
                    w.row.replication,
                    w.row.seed,
                    if w.reproduced {
                        " (its metrics equal the row's bit for bit)"
                    } else {
                        " (WARNING: its metrics differ from the row's)"
                    },
                    if w.pneumatic {
                        "its brake-cylinder pressure"
                    } else {
                        "its applied brake torque (ideal actuation)"
                    },
                    esc(&cmd),
                );
            }
            None => {
                let _ = writeln!(h, "<p>No row to draw.</p>");
            }
        }
        let (svg, dots) = distribution_figure(t)?;
        let _ = writeln!(
            h,
            "<figure class=\"plot\" data-figure=\"distribution\" data-marks=\"{dots}\">\n{svg}\n<figcaption>Every criterion's value per row (dots), its limit (dashed) and the worst row (ringed). Extension in per cent.</figcaption>\n</figure>"
        );
        // Every row.
        let _ = writeln!(
            h,
            "<details><summary>Every row ({}) and the command that re-runs it</summary>\n<table><tr><th>row</th><th>replication</th><th>seed</th>",
            t.rows.len()
        );
        let params: Vec<String> = t
            .rows
            .first()
            .map(|r| r.values.iter().map(|(k, _)| k.clone()).collect())
            .unwrap_or_default();
        for k in &params {
            let _ = write!(h, "<th><code>{}</code></th>", esc(k));
        }
        for v in &t.verdict.criteria {
            let _ = write!(h, "<th>{}</th>", esc(&v.criterion.name));
        }
        let _ = writeln!(h, "<th>status</th><th>re-run</th></tr>");
        for (r, row) in t.rows.iter().enumerate() {
            let _ = write!(
                h,
                "<tr><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td>",
                row.index, row.replication, row.seed
            );
            for (_, v) in &row.values {
                let _ = write!(h, "<td class=\"num\">{}</td>", esc(&v.to_string()));
            }
            for v in &t.verdict.criteria {
                let s = &v.values[r];
                let class = if s.passes(v.criterion.bound) {
                    ""
                } else {
                    " fail"
                };
                let _ = write!(
                    h,
                    "<td class=\"num{class}\">{}</td>",
                    esc(&value_text(&v.criterion.metric, s.value))
                );
            }
            let _ = writeln!(
                h,
                "<td>{}</td><td><code>{}</code></td></tr>",
                esc(row.status()),
                esc(&rerun_command(args, &t.test.name, row.index))
            );
        }
        let _ = writeln!(h, "</table></details>");
        let _ = writeln!(
            h,
            "<details><summary>The test's scenario (the programme's and the test's changes applied; each row's seed and values on top)</summary><pre>{}</pre></details>",
            esc(&t.test.sweep.base().toml_text())
        );
        let _ = writeln!(h, "</section>");
    }

    let _ = writeln!(
        h,
        "<h2 id=\"programme\">Reproduce</h2>\n<p>This report: <code>{}</code> (antislip {}). Every row is a function of the programme file, the changes above and its index alone: the command beside it re-runs it bit for bit and writes its MCAP log, which <code>antislip plot</code> draws. The programme file, <code>{}</code>:</p>",
        esc(&generating_command(args)),
        env!("CARGO_PKG_VERSION"),
        esc(p.file())
    );
    let _ = writeln!(
        h,
        "<pre>{}</pre>",
        esc(p.text().unwrap_or("(not read from a file)"))
    );
    let _ = writeln!(h, "<script>{CHECK}</script>\n</body>\n</html>");
    Ok(h)
}

/// Writes the report to `path` atomically (complete or absent).
///
/// # Errors
/// When a figure cannot be drawn or the file written.
pub fn write(path: &Path, outcome: &SuiteOutcome<'_>, args: &SuiteArgs) -> Result<()> {
    let text = html(outcome, args)?;
    let pending = PendingFile::create(path)?;
    let mut w = pending.writer()?;
    w.write_all(text.as_bytes())?;
    pending.commit(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_text_is_escaped() {
        assert_eq!(esc("a<b & \"c\"'"), "a&lt;b &amp; &quot;c&quot;&#39;");
    }

    #[test]
    fn units_come_from_the_names() {
        assert_eq!(unit("vented_air_normal_litres"), "NL");
        assert_eq!(unit("axle2.wheel_lock_time_above_cut_out_s"), "s");
        assert_eq!(unit("max_slip_m_s"), "m/s");
        assert_eq!(unit("stopping_distance_m"), "m");
        assert_eq!(unit("watchdog_trips"), "count");
        assert_eq!(unit("adhesion_utilisation"), "–");
    }
}
