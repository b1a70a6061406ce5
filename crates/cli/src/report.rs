//! The HTML report of `antislip suite --html`: one self-contained file
//! (figures as inline SVG drawn by plotters, no external resource) that a
//! reviewer opens offline. Its header names what is under test, from each
//! test's resolved scenario (law and discretisation, estimator and
//! searcher, actuation, speed estimator, car), the seeds and the software
//! (crate version and `git describe` of the build, "unknown" without one).
//! The summary has one chart per criterion over every test (a row per
//! test, a dot per seed, the limit drawn, the worst case ringed and named
//! by test and seed). Per test: the criteria table and the worst row
//! re-run through a decimating recorder ([`Envelope`]: memory independent
//! of the run's length), drawn per axle as a min–max band per pixel column
//! with its mean line — slip (locks above the cut-out shaded), brake
//! pressure or torque, valve states and vented air when valves are fitted,
//! and the speeds; every row with the command that re-runs it; the
//! programme's text. While it works it prints a line per re-run and figure
//! on stderr. A small inline script measures, once the page has loaded,
//! what each figure drew and writes it into the page (the headless-browser
//! test of `scripts/test-report.sh` reads it back).

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use antislip_sim::{
    Actuation, ControllerSample, PlantSample, PneumaticActuation, Recorder, VehicleSample,
};
use antislip_sweep::Row;
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use rayon::prelude::*;

use crate::cli::SuiteArgs;
use crate::envelope::Envelope;
use crate::log::PendingFile;
use crate::outcome::{
    SuiteOutcome, TestOutcome, limit_text, rerun_command, shell_word, short, suite_command_words,
    value_text,
};
use crate::plot;

/// Width of every figure [px].
const WIDTH: u32 = 960;

/// Buckets per signal of the worst row's traces: between this many and
/// twice as many, whatever the run's length ([`Envelope`]); the plot area
/// is about 850 px wide, so each bucket is at most about two pixel columns.
const COLUMNS: usize = 500;

/// One axle's traces, decimated as they are recorded.
#[derive(Debug, Clone)]
struct AxleTrace {
    slip: Envelope,
    pressure_bar: Envelope,
    torque_kn_m: Envelope,
    optimum: Envelope,
    /// 1 while the wheel is locked with the car above the cut-out speed.
    locked: Envelope,
    /// 1 while the valve vents, 0.5 while it holds, 0 while it applies.
    valve: Envelope,
    /// The air vented so far \[NL\].
    vented_nl: Envelope,
    vented_so_far: f64,
    last_valve: u8,
    last_pressure_pa: Option<f64>,
}

impl AxleTrace {
    fn valve_state(&self) -> &Envelope {
        &self.valve
    }

    fn vented(&self) -> &Envelope {
        &self.vented_nl
    }

    fn new() -> Self {
        let e = || Envelope::new(COLUMNS);
        Self {
            slip: e(),
            pressure_bar: e(),
            torque_kn_m: e(),
            optimum: e(),
            locked: e(),
            valve: e(),
            vented_nl: e(),
            vented_so_far: 0.0,
            last_valve: 0,
            last_pressure_pa: None,
        }
    }
}

/// What the report draws of a run: every signal as an [`Envelope`], so the
/// memory does not grow with the run's length.
#[derive(Debug)]
struct Traces {
    axles: Vec<AxleTrace>,
    speed: Envelope,
    estimate: Envelope,
    /// Speed above which a lock counts \[m/s\].
    cut_out_m_s: f64,
    /// The cylinder behind each valve (pneumatic actuation).
    valves: Option<PneumaticActuation>,
}

impl Traces {
    fn new(cut_out_m_s: f64, valves: Option<PneumaticActuation>) -> Self {
        Self {
            axles: Vec::new(),
            speed: Envelope::new(COLUMNS),
            estimate: Envelope::new(COLUMNS),
            cut_out_m_s,
            valves,
        }
    }

    /// The intervals \[s\] in which some axle was locked above the cut-out
    /// speed (to the resolution of the buckets).
    fn lock_intervals(&self) -> Vec<(f64, f64)> {
        let mut spans: Vec<(f64, f64)> = self
            .axles
            .iter()
            .flat_map(|a| a.locked.buckets().filter(|b| b.max > 0.5))
            .map(|b| (b.t_first, b.t_last))
            .collect();
        spans.sort_by(|a, b| a.0.total_cmp(&b.0));
        let gap = self
            .speed
            .span()
            .map_or(0.0, |(a, b)| (b - a) / COLUMNS as f64);
        let mut out: Vec<(f64, f64)> = Vec::new();
        for (a, b) in spans {
            match out.last_mut() {
                Some(last) if a <= last.1 + gap => last.1 = last.1.max(b),
                _ => out.push((a, b)),
            }
        }
        out
    }
}

impl Recorder for Traces {
    fn start(&mut self, axles: usize) {
        self.axles = vec![AxleTrace::new(); axles];
    }

    fn vehicle(&mut self, t: f64, s: &VehicleSample) {
        self.speed.push(t, s.speed_m_s);
        self.estimate.push(t, s.speed_estimate_m_s);
    }

    fn plant(&mut self, t: f64, axle: usize, s: &PlantSample) {
        let cut_out = self.cut_out_m_s;
        let valves = self.valves;
        if let Some(a) = self.axles.get_mut(axle) {
            a.slip.push(t, s.slip_m_s);
            a.pressure_bar.push(t, s.cylinder_pressure_pa / 1e5);
            a.torque_kn_m.push(t, s.applied_torque_n_m / 1e3);
            a.optimum.push(t, s.true_optimal_slip_m_s);
            a.locked.push(
                t,
                f64::from(u8::from(s.wheel_locked && s.speed_m_s > cut_out)),
            );
            if let Some(v) = valves {
                let c = v.modulator.cylinder;
                // The air let out while the valve vented (model §11).
                if let Some(p) = a.last_pressure_pa
                    && a.last_valve == 2
                {
                    a.vented_so_far += c.vented_air_nl(p, s.cylinder_pressure_pa);
                }
                a.last_pressure_pa = Some(s.cylinder_pressure_pa);
                a.vented_nl.push(t, a.vented_so_far);
            }
        }
    }

    fn controller(&mut self, t: f64, axle: usize, s: &ControllerSample) {
        if let Some(a) = self.axles.get_mut(axle) {
            a.last_valve = s.valve;
            if self.valves.is_some() {
                a.valve.push(t, f64::from(s.valve) / 2.0);
            }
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
    let scenario = variant.scenario.as_ref().ok();
    let valves = scenario.and_then(|s| match s.actuation() {
        Actuation::Pneumatic(p) => Some(*p),
        Actuation::Ideal => None,
    });
    let pneumatic = valves.is_some();
    let cut_out = scenario.map_or(0.0, |s| s.controller().low_speed.cut_out_speed);
    progress(&format!(
        "re-running the worst row of {} (row {index}) for its figures",
        t.test.name
    ));
    let mut traces = Traces::new(cut_out, valves);
    let row = variant.run_with(&mut traces);
    let same = |a: &Row, b: &Row| {
        a.metrics.len() == b.metrics.len()
            && a.metrics.iter().zip(&b.metrics).all(|(x, y)| {
                x.0 == y.0
                    && match (&x.1, &y.1) {
                        (
                            Some(antislip_sweep::Cell::Float(p)),
                            Some(antislip_sweep::Cell::Float(q)),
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

/// A line on stderr saying what the report is doing (after the progress
/// bar of the runs has gone).
fn progress(what: &str) {
    let _ = writeln!(std::io::stderr(), "report: {what}");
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

/// The plot areas of a figure's panels, in the SVG's pixels: x0 y0 x1 y1.
type Panels = Vec<(i32, i32, i32, i32)>;

fn svg(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>, &mut Panels) -> Result<()>,
) -> Result<(String, Panels)> {
    plot::register_font();
    let mut out = String::new();
    let mut panels = Vec::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        root.fill(&WHITE).map_err(plot::drawing_error)?;
        draw(&root.margin(4, 4, 4, 4), &mut panels)?;
        root.present().map_err(plot::drawing_error)?;
    }
    Ok((out, panels))
}

fn panels_attr(panels: &Panels) -> String {
    panels
        .iter()
        .map(|(a, b, c, d)| format!("{a} {b} {c} {d}"))
        .collect::<Vec<_>>()
        .join(";")
}

/// One signal of an envelope panel.
struct Trace<'a> {
    label: String,
    colour: RGBColor,
    envelope: &'a Envelope,
    /// Drawn as its mean line only (no band).
    line_only: bool,
    dashed: bool,
}

/// A panel of signals, each drawn as its min/max band per bucket (light)
/// with its mean line over it, so a chattering signal is a band around
/// its mean, not a solid block; `shade` marks intervals \[s\] (the locks).
/// Returns the number of mean lines of three or more points drawn.
#[allow(clippy::too_many_arguments)]
fn envelope_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_desc: &str,
    traces: &[Trace<'_>],
    shade: &[(f64, f64)],
    shade_label: &str,
    y_fixed: Option<(f64, f64)>,
    panels: &mut Panels,
) -> Result<usize> {
    let span = traces
        .iter()
        .filter_map(|t| t.envelope.span())
        .fold(None, |acc: Option<(f64, f64)>, (a, b)| {
            Some(acc.map_or((a, b), |(x, y)| (x.min(a), y.max(b))))
        })
        .filter(|(a, b)| b > a)
        .unwrap_or((0.0, 1.0));
    let (lo, hi) = traces
        .iter()
        .filter_map(|t| t.envelope.range())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (x, y)| {
            (a.min(x), b.max(y))
        });
    let (y0, y1) = y_fixed.unwrap_or_else(|| {
        let (a, b) = plot::padded(lo, hi);
        // Room above the data for the legend.
        (a, b + 0.18 * (b - a))
    });
    let mut chart = ChartBuilder::on(area)
        .caption(title, (plot::FONT, 15))
        .margin(6)
        .x_label_area_size(32)
        .y_label_area_size(60)
        .build_cartesian_2d(span.0..span.1, y0..y1)
        .map_err(plot::drawing_error)?;
    chart
        .configure_mesh()
        .x_desc("time t [s]")
        .y_desc(y_desc)
        .x_labels(10)
        .y_labels(6)
        .label_style((plot::FONT, 11))
        .axis_desc_style((plot::FONT, 12))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(plot::drawing_error)?;
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    panels.push((xr.start, yr.start, xr.end, yr.end));
    let red = RGBColor(214, 39, 40);
    for (k, &(a, b)) in shade.iter().enumerate() {
        // At least a pixel wide: a short lock stays visible.
        let min_w = (span.1 - span.0) / 800.0;
        let b = b.max(a + min_w);
        let anno = chart
            .draw_series(std::iter::once(Rectangle::new(
                [(a, y0), (b, y1)],
                red.mix(0.18).filled(),
            )))
            .map_err(plot::drawing_error)?;
        if k == 0 {
            anno.label(shade_label.to_owned()).legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 16, y + 5)], red.mix(0.3).filled())
            });
        }
    }
    let mut lines = 0;
    for t in traces {
        let c = t.colour;
        if !t.line_only && !t.envelope.is_exact() {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    t.envelope.band(),
                    c.mix(0.22).filled(),
                )))
                .map_err(plot::drawing_error)?;
        }
        let mean = t.envelope.means();
        if mean.len() >= 3 && !t.dashed {
            lines += 1;
        }
        let style = c.stroke_width(1);
        let anno = if t.dashed {
            chart.draw_series(DashedLineSeries::new(mean, 6, 4, style))
        } else {
            chart.draw_series(LineSeries::new(mean, style))
        }
        .map_err(plot::drawing_error)?;
        anno.label(t.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style));
    }
    chart
        .configure_series_labels()
        .label_font((plot::FONT, 11))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(plot::drawing_error)?;
    Ok(lines)
}

/// One trace per axle of the envelope `f` picks.
fn per_axle(tr: &Traces, f: fn(&AxleTrace) -> &Envelope) -> Vec<Trace<'_>> {
    tr.axles
        .iter()
        .enumerate()
        .map(|(i, a)| Trace {
            label: format!("axle {}", i + 1),
            colour: plot::colour(i),
            envelope: f(a),
            line_only: false,
            dashed: false,
        })
        .collect()
}

/// The worst row's traces: slip (locks above the cut-out shaded), brake
/// pressure or torque, valve states and vented air (with valves), speed.
/// Returns the SVG, its panels and the number of data lines drawn.
fn traces_figure(w: &Worst) -> Result<(String, Panels, usize)> {
    let tr = &w.traces;
    let axle = |i: usize| format!("axle {}", i + 1);
    let mut slip: Vec<Trace<'_>> = tr
        .axles
        .iter()
        .enumerate()
        .map(|(i, a)| Trace {
            label: axle(i),
            colour: plot::colour(i),
            envelope: &a.slip,
            line_only: false,
            dashed: false,
        })
        .collect();
    if let Some(a) = tr.axles.first() {
        slip.push(Trace {
            label: "true optimum v_s* (axle 1)".to_owned(),
            colour: RGBColor(90, 90, 90),
            envelope: &a.optimum,
            line_only: true,
            dashed: true,
        });
    }
    let brake: Vec<Trace<'_>> = tr
        .axles
        .iter()
        .enumerate()
        .map(|(i, a)| Trace {
            label: axle(i),
            colour: plot::colour(i),
            envelope: if w.pneumatic {
                &a.pressure_bar
            } else {
                &a.torque_kn_m
            },
            line_only: false,
            dashed: false,
        })
        .collect();
    let valves = per_axle(tr, AxleTrace::valve_state);
    let vented = per_axle(tr, AxleTrace::vented);
    let speed = vec![
        Trace {
            label: "true v".to_owned(),
            colour: BLACK,
            envelope: &tr.speed,
            line_only: true,
            dashed: false,
        },
        Trace {
            label: format!("{} given to the units", plot::ESTIMATE_OF_V),
            colour: plot::colour(3),
            envelope: &tr.estimate,
            line_only: true,
            dashed: true,
        },
    ];
    let locks = tr.lock_intervals();
    let lock_label = format!("locked above the cut-out ({} m/s)", short(tr.cut_out_m_s));
    let count = if w.pneumatic { 5 } else { 3 };
    let mut lines = 0;
    let (text, panels) = svg((WIDTH, 300 * count), |root, panels| {
        let areas = root.split_evenly((count as usize, 1));
        lines += envelope_panel(
            &areas[0],
            &format!(
                "slip velocity of each axle (band: min–max per pixel column, line: mean){}",
                if locks.is_empty() {
                    "; no lock above the cut-out"
                } else {
                    "; red: a wheel locked above the cut-out"
                }
            ),
            "v_s [m/s]",
            &slip,
            &locks,
            &lock_label,
            None,
            panels,
        )?;
        lines += envelope_panel(
            &areas[1],
            if w.pneumatic {
                "brake-cylinder pressure of each axle (gauge; band: min–max, line: mean)"
            } else {
                "applied brake torque of each axle (ideal actuation; band: min–max, line: mean)"
            },
            if w.pneumatic {
                "p [bar]"
            } else {
                "T_b [kN·m]"
            },
            &brake,
            &[],
            "",
            None,
            panels,
        )?;
        let mut next = 2;
        if w.pneumatic {
            lines += envelope_panel(
                &areas[2],
                "WSP valve state of each axle: 0 apply, 0.5 hold, 1 vent (line: mean = share of time venting + half the share holding)",
                "valve state [–]",
                &valves,
                &[],
                "",
                Some((-0.05, 1.3)),
                panels,
            )?;
            lines += envelope_panel(
                &areas[3],
                "air vented by each axle's WSP valve so far",
                "vented air [NL]",
                &vented,
                &[],
                "",
                None,
                panels,
            )?;
            next = 4;
        }
        lines += envelope_panel(
            &areas[next],
            "vehicle speed and the reference speed given to the anti-slip units",
            "speed [m/s]",
            &speed,
            &[],
            "",
            None,
            panels,
        )?;
        Ok(())
    })?;
    Ok((text, panels, lines))
}

/// One criterion over every test: a row per test (its name on the axis),
/// a dot per seed, the limit drawn, the worst ringed and named by test and
/// seed. Returns the SVG, its panel and the number of dots drawn.
fn criterion_figure(
    name: &str,
    outcome: &SuiteOutcome<'_>,
) -> Result<Option<(String, Panels, usize, String)>> {
    // (test name, verdict) of the tests that judge this criterion.
    let judged: Vec<(&str, &antislip_sweep::suite::CriterionVerdict)> = outcome
        .tests
        .iter()
        .filter_map(|t| {
            t.verdict
                .criteria
                .iter()
                .find(|v| v.criterion.name == name)
                .map(|v| (t.test.name.as_str(), v))
        })
        .collect();
    let Some(&(_, first)) = judged.first() else {
        return Ok(None);
    };
    let c = &first.criterion;
    let scale = if c.metric.ends_with("stopping_distance_extension") {
        100.0
    } else {
        1.0
    };
    let unit_text = if scale == 100.0 { "%" } else { unit(&c.metric) };
    let limit = scale * c.bound.limit();
    // Every dot: (value, row of the chart).
    let mut points = Vec::new();
    let mut worst: Option<(f64, usize, String)> = None;
    for (k, (test, v)) in judged.iter().enumerate() {
        let y = (judged.len() - 1 - k) as f64;
        for s in &v.values {
            if let Some(x) = s.value {
                points.push((scale * x, y));
            }
        }
        if let Some(w) = v.worst_value()
            && let Some(x) = w.value
        {
            // The worst over the tests: the one farthest on the failing side.
            let key = match c.bound {
                antislip_sweep::suite::Bound::AtMost(_) => x,
                antislip_sweep::suite::Bound::AtLeast(_) => -x,
            };
            if worst.as_ref().is_none_or(|(k0, _, _)| key > *k0) {
                worst = Some((
                    key,
                    k,
                    format!(
                        "{test}, seed {} ({})",
                        w.seed,
                        value_text(&c.metric, Some(x))
                    ),
                ));
            }
        }
    }
    let worst_text = worst
        .as_ref()
        .map_or_else(|| "no value".to_owned(), |w| w.2.clone());
    let worst_point = worst.as_ref().and_then(|(_, k, _)| {
        let (_, v) = judged[*k];
        v.worst_value()
            .and_then(|w| w.value)
            .map(|x| (scale * x, (judged.len() - 1 - k) as f64))
    });
    let lo = points.iter().map(|p| p.0).fold(limit, f64::min);
    let hi = points.iter().map(|p| p.0).fold(limit, f64::max);
    let (x0, x1) = plot::padded(lo, hi);
    // Room for the dots' radius at both ends.
    let pad = 0.04 * (x1 - x0);
    let (x0, x1) = (x0 - pad, x1 + pad);
    let rows = judged.len();
    let names: Vec<String> = judged.iter().map(|(t, _)| (*t).to_owned()).collect();
    let longest = names.iter().map(|n| n.chars().count()).max().unwrap_or(4);
    let label_area = (longest as u32 * 7 + 16).clamp(60, 320);
    let height = 90 + 34 * rows as u32;
    let passed = judged.iter().all(|(_, v)| v.passed);
    let title = format!(
        "{name} [{unit_text}]: {} — worst: {worst_text}; limit {}",
        if passed { "pass" } else { "FAIL" },
        limit_text(c)
    );
    let dots = points.len() + usize::from(worst_point.is_some());
    let (text, panels) = svg((WIDTH, height), |root, panels| {
        let mut chart = ChartBuilder::on(root)
            .caption(&title, (plot::FONT, 14))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(label_area)
            .build_cartesian_2d(x0..x1, -0.6..(rows as f64 - 0.4))
            .map_err(plot::drawing_error)?;
        let names = names.clone();
        chart
            .configure_mesh()
            .x_desc(format!(
                "{} [{unit_text}] (dots: one per seed; red dashed: the limit; ringed: the worst)",
                c.metric
            ))
            .x_labels(8)
            .y_labels(rows + 1)
            .y_label_formatter(&move |y: &f64| {
                let k = y.round();
                if (y - k).abs() > 1e-6 || k < 0.0 {
                    return String::new();
                }
                names
                    .get(rows.wrapping_sub(1).wrapping_sub(k as usize))
                    .cloned()
                    .unwrap_or_default()
            })
            .disable_y_mesh()
            .label_style((plot::FONT, 11))
            .axis_desc_style((plot::FONT, 11))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(plot::drawing_error)?;
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        panels.push((xr.start, yr.start, xr.end, yr.end));
        let red = RGBColor(214, 39, 40);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(limit, -0.6), (limit, rows as f64 - 0.4)],
                6,
                4,
                red.stroke_width(2),
            ))
            .map_err(plot::drawing_error)?;
        let blue = plot::colour(0);
        chart
            .draw_series(
                points
                    .iter()
                    .map(|&p| Circle::new(p, 4, blue.mix(0.7).filled())),
            )
            .map_err(plot::drawing_error)?;
        if let Some(p) = worst_point {
            chart
                .draw_series(std::iter::once(Circle::new(p, 8, red.stroke_width(2))))
                .map_err(plot::drawing_error)?;
        }
        Ok(())
    })?;
    Ok(Some((text, panels, dots, worst_text)))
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

/// The software: the crate's version and, when the build saw a git
/// checkout, `git describe` of it; else "unknown".
pub fn software_version() -> String {
    format!(
        "antislip {} (git {})",
        env!("CARGO_PKG_VERSION"),
        option_env!("ANTISLIP_GIT_DESCRIBE")
            .filter(|d| !d.is_empty())
            .unwrap_or("unknown")
    )
}

/// How many seeds per test and which scenario seeds the rows ran with.
fn seeds_text(outcome: &SuiteOutcome<'_>) -> String {
    let mut seeds: Vec<u64> = outcome
        .tests
        .iter()
        .flat_map(|t| t.rows.iter().map(|r| r.seed))
        .collect();
    seeds.sort_unstable();
    seeds.dedup();
    let shown: Vec<String> = seeds.iter().take(12).map(u64::to_string).collect();
    format!(
        "{} per test (the programme's seeds = {}); scenario seeds {}{}",
        outcome.programme.seeds(),
        outcome.programme.seeds(),
        shown.join(", "),
        if seeds.len() > 12 {
            format!(", … ({} in all)", seeds.len())
        } else {
            String::new()
        }
    )
}

/// The text at `path` of a resolved scenario document, "–" when absent.
fn doc_text(doc: &toml::Table, path: &[&str]) -> Option<String> {
    let mut v: &toml::Value = doc.get(path[0])?;
    for k in &path[1..] {
        v = v.get(*k)?;
    }
    Some(match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    })
}

/// What a scenario puts under test, from its resolved settings: (law,
/// estimator, actuation, speed estimator, car).
fn under_test(s: &antislip_sim::Scenario) -> [String; 5] {
    let doc: toml::Table = s
        .resolved_toml()
        .ok()
        .and_then(|t| toml::from_str::<toml::Table>(&t).ok())
        .unwrap_or_default();
    let get = |p: &[&str]| doc_text(&doc, p).unwrap_or_else(|| "–".to_owned());
    let kind = get(&["controller", "kind"]);
    let law = if kind == "smc" || kind == "stsmc" {
        format!(
            "{kind}, {} discretisation",
            get(&["controller", "discretisation"])
        )
    } else {
        kind
    };
    let estimator = format!(
        "RLS ({} variant), optimum searcher {}",
        get(&["estimator", "rls", "variant"]),
        get(&["estimator", "searcher", "kind"])
    );
    let actuation = match s.actuation() {
        Actuation::Ideal => "ideal (no valves)".to_owned(),
        Actuation::Pneumatic(p) => format!(
            "pneumatic: WSP valves per {}",
            match p.valves_per {
                antislip_sim::ValvesPer::Axle => "axle",
                antislip_sim::ValvesPer::Bogie => "bogie",
            }
        ),
    };
    let speed = doc_text(&doc, &["speed_estimator", "kind"])
        .unwrap_or_else(|| "none: the units get the measured vehicle speed".to_owned());
    let axles = doc
        .get("vehicle")
        .and_then(|v| v.get("axles"))
        .and_then(toml::Value::as_array)
        .map_or(1, Vec::len);
    let mass = doc_text(&doc, &["vehicle", "mass_kg"])
        .and_then(|m| m.parse::<f64>().ok())
        .map_or_else(
            || "mass –".to_owned(),
            |m| format!("{} t", short(m / 1000.0)),
        );
    let car = format!(
        "{}{axles} axle(s), {mass}",
        doc_text(&doc, &["vehicle", "preset"]).map_or_else(String::new, |p| format!("{p}: "))
    );
    [law, estimator, actuation, speed, car]
}

/// The header table of what each test puts under test.
fn under_test_html(outcome: &SuiteOutcome<'_>) -> String {
    let mut h = String::new();
    let _ = writeln!(
        h,
        "<h2 id=\"under-test\">Under test</h2>\n<table class=\"under-test\"><tr><th>test</th><th>law</th><th>estimator</th><th>actuation</th><th>speed estimator</th><th>car</th></tr>"
    );
    for t in &outcome.tests {
        let fields = under_test(t.test.sweep.base());
        let _ = write!(h, "<tr><td>{}</td>", esc(&t.test.name));
        for (k, f) in ["law", "estimator", "actuation", "speed-estimator", "car"]
            .iter()
            .zip(&fields)
        {
            let _ = write!(h, "<td data-field=\"{k}\">{}</td>", esc(f));
        }
        let _ = writeln!(h, "</tr>");
    }
    let _ = writeln!(
        h,
        "</table>\n<p>From each test's scenario with every default filled in (its rows may change some of these through their values: see each test's rows).</p>"
    );
    h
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
/// with). It also measures, per data line, the share of its panel's plot
/// area (`data-panels`: x0 y0 x1 y1 per panel) it covers, summed over the
/// pixel columns of the vertical extent it sweeps in each: a line that
/// chatters from the bottom to the top of its panel covers nearly all of
/// it. A figure with a line covering more than half its panel is
/// saturated (`data-saturated`: how many such lines; the translucent
/// min–max bands are not lines and are not counted); a dot whose centre
/// lies outside every panel is clipped (`data-clipped`). `#render-check`
/// gets the totals.
const CHECK: &str = "
(function () {
  var figures = document.querySelectorAll('figure.plot');
  var rendered = 0, saturated = 0, clipped = 0, worst = 0;
  function panelsOf(f) {
    var text = f.getAttribute('data-panels') || '';
    return text.split(';').filter(function (s) { return s.length > 0; }).map(function (s) {
      var v = s.split(' ').map(Number);
      return { x0: v[0], y0: v[1], x1: v[2], y1: v[3] };
    });
  }
  function inside(p, x, y) { return x >= p.x0 - 0.5 && x <= p.x1 + 0.5 && y >= p.y0 - 0.5 && y <= p.y1 + 0.5; }
  function coverage(m, p) {
    var n = m.points.numberOfItems, lo = {}, hi = {};
    var prev = m.points.getItem(0);
    for (var k = 1; k < n; k++) {
      var q = m.points.getItem(k);
      var a = Math.floor(Math.min(prev.x, q.x)), b = Math.floor(Math.max(prev.x, q.x));
      var ylo = Math.max(Math.min(prev.y, q.y), p.y0), yhi = Math.min(Math.max(prev.y, q.y), p.y1);
      for (var c = Math.max(a, Math.floor(p.x0)); c <= Math.min(b, Math.floor(p.x1)); c++) {
        if (!(c in lo) || ylo < lo[c]) { lo[c] = ylo; }
        if (!(c in hi) || yhi > hi[c]) { hi[c] = yhi; }
      }
      prev = q;
    }
    var sum = 0;
    for (var c in lo) { sum += Math.max(0, hi[c] - lo[c]); }
    return sum / Math.max(1, (p.x1 - p.x0) * (p.y1 - p.y0));
  }
  for (var i = 0; i < figures.length; i++) {
    var f = figures[i];
    var svg = f.querySelector('svg');
    var panels = panelsOf(f);
    var drawn = 0, sat = 0, clip = 0, most = 0;
    if (svg) {
      var marks = svg.querySelectorAll('polyline, circle');
      for (var j = 0; j < marks.length; j++) {
        var m = marks[j];
        if (m.tagName === 'polyline' && !(m.points && m.points.numberOfItems >= 3)) { continue; }
        var b = m.getBBox();
        if (b.width > 0 || b.height > 0) { drawn++; }
        var cx = b.x + b.width / 2, cy = b.y + b.height / 2;
        var p = null;
        for (var k = 0; k < panels.length; k++) { if (inside(panels[k], cx, cy)) { p = panels[k]; } }
        if (m.tagName === 'circle') {
          if (panels.length > 0 && p === null) { clip++; }
        } else if (p !== null) {
          var share = coverage(m, p);
          most = Math.max(most, share);
          if (share > 0.5) { sat++; }
        }
      }
      var r = svg.getBoundingClientRect();
      if (r.width > 0 && r.height > 0 && drawn >= Number(f.getAttribute('data-marks'))) { rendered++; }
    }
    f.setAttribute('data-drawn', String(drawn));
    f.setAttribute('data-saturated', String(sat));
    f.setAttribute('data-clipped', String(clip));
    f.setAttribute('data-coverage', most.toFixed(3));
    saturated += sat; clipped += clip; worst = Math.max(worst, most);
  }
  var c = document.getElementById('render-check');
  c.setAttribute('data-figures', String(figures.length));
  c.setAttribute('data-rendered', String(rendered));
  c.setAttribute('data-saturated', String(saturated));
  c.setAttribute('data-clipped', String(clipped));
  c.setAttribute('data-coverage', worst.toFixed(3));
  c.textContent = rendered + ' of ' + figures.length + ' figures rendered in this browser; ' + saturated + ' saturated line(s), ' + clipped + ' clipped dot(s); the densest line covers ' + Math.round(100 * worst) + ' % of its panel.';
})();
";

fn generating_command(args: &SuiteArgs) -> String {
    let mut words = suite_command_words(args);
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

fn basis_html(c: &antislip_sweep::suite::Criterion) -> String {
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
        ("software", software_version()),
        ("programme file", p.file().to_owned()),
        ("programme seed", p.seed().to_string()),
        ("seeds", seeds_text(outcome)),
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
    h.push_str(&under_test_html(outcome));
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
    // One chart per criterion over every test.
    let mut names: Vec<&str> = Vec::new();
    for t in &outcome.tests {
        for v in &t.verdict.criteria {
            if !names.contains(&v.criterion.name.as_str()) {
                names.push(&v.criterion.name);
            }
        }
    }
    for name in names {
        progress(&format!("drawing the chart of {name}"));
        if let Some((svg, panels, dots, worst)) = criterion_figure(name, outcome)? {
            let _ = writeln!(
                h,
                "<figure class=\"plot\" data-figure=\"criterion\" data-marks=\"{dots}\" data-panels=\"{}\">\n{svg}\n<figcaption>{}: every test's value per seed (dots), the limit (red dashed) and the worst case, {} (ringed); the unit is in the axis title.</figcaption>\n</figure>",
                panels_attr(&panels),
                esc(name),
                esc(&worst)
            );
        }
    }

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
                progress(&format!("drawing the figure of {}", t.test.name));
                let (svg, panels, count) = traces_figure(w)?;
                let cmd = rerun_command(args, &t.test.name, w.row.index);
                let _ = writeln!(
                    h,
                    "<figure class=\"plot\" data-figure=\"traces\" data-marks=\"{count}\" data-panels=\"{}\">\n{svg}\n<figcaption>The worst row, {} (replication {}, seed {}), re-run with its streams kept{}: every axle's slip, {}, {}and the speeds. Each signal is drawn as its range (band: the smallest to the largest value in each pixel column) and its mean (line); shaded red: a wheel locked above the cut-out speed. Re-run it with its MCAP log: <code>{}</code></figcaption>\n</figure>",
                    panels_attr(&panels),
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
                    if w.pneumatic {
                        "the WSP valves' states, the air they vented, "
                    } else {
                        ""
                    },
                    esc(&cmd),
                );
            }
            None => {
                let _ = writeln!(h, "<p>No row to draw.</p>");
            }
        }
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
