//! `antislip plot`: the paper's figures 5–9 from logs (of the leading
//! axle), the slip and brake torque of every axle, and the reference-speed
//! estimate against the true speed, as PNG or SVG, with an embedded font
//! (DejaVu Sans) and no system font library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Once;

use antislip_adhesion::{AdhesionCurve, DoubleExponential};
use antislip_sim::{AxleStream, SPEED_ERROR_BAND_M_S, Scenario, Stream};
use anyhow::{Context, Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::cli::{PlotArgs, PlotFormat};
use crate::log::{META_SCENARIO, Topic};
use crate::logfile::{Decimation, LogFile, Table};

/// The font family every text uses.
pub(crate) const FONT: &str = "sans-serif";

static REGISTER_FONT: Once = Once::new();

pub(crate) fn register_font() {
    REGISTER_FONT.call_once(|| {
        // DejaVu Sans is a valid TrueType font: registration cannot fail.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

/// Colours of the series (Tableau 10).
pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

pub(crate) fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// The figures, in the paper's numbering.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Figure {
    /// Fig. 5: true vs estimated adhesion curves.
    AdhesionCurves,
    /// Fig. 6: estimated vs true optimal slip.
    OptimalSlip,
    /// Fig. 7: slip tracking, with zoomed panels.
    SlipTracking,
    /// Fig. 8: brake torque.
    BrakeTorque,
    /// Fig. 9: tracking error.
    TrackingError,
    /// Every axle's slip and brake torque (model §9), one series per axle.
    Axles,
    /// The reference-speed estimate v̂ against the true speed v (model §10).
    SpeedEstimate,
}

impl Figure {
    /// Every figure.
    pub const ALL: [Self; 7] = [
        Self::AdhesionCurves,
        Self::OptimalSlip,
        Self::SlipTracking,
        Self::BrakeTorque,
        Self::TrackingError,
        Self::Axles,
        Self::SpeedEstimate,
    ];

    /// The file stem.
    pub const fn file_stem(self) -> &'static str {
        match self {
            Self::AdhesionCurves => "fig5-adhesion-curves",
            Self::OptimalSlip => "fig6-optimal-slip",
            Self::SlipTracking => "fig7-slip-tracking",
            Self::BrakeTorque => "fig8-brake-torque",
            Self::TrackingError => "fig9-tracking-error",
            Self::Axles => "axles-slip-torque",
            Self::SpeedEstimate => "speed-estimate",
        }
    }
}

/// One axle's streams, as the figures need them.
pub struct AxleData {
    plant: Table,
    controller: Table,
    estimator: Table,
}

/// One log's data, as the figures need it.
pub struct RunData {
    /// Legend label: scenario name and controller.
    pub label: String,
    /// The scenario, rebuilt from the log's metadata (for the true curves).
    pub scenario: Option<Scenario>,
    /// The leading axle (`/axle1/…`): the paper's figures.
    lead: AxleData,
    /// The other axles, in order (`/axle2/…`, …).
    rest: Vec<AxleData>,
    /// The lead axle's v_s − v_s,ref (`error_m_s`) where both were logged.
    tracking: Table,
    vehicle: Table,
    track: Table,
}

/// Buckets over a log's time span when it is read for drawing: at least
/// one per pixel column of the widest figure (`plot` draws at most 2000
/// buckets per panel).
const BUCKETS: usize = 2000;

/// Half a second after the start and after each of the first surface
/// changes: the zoomed panels of Fig. 7, read at full resolution.
const ZOOM_S: f64 = 0.5;

/// The columns the figures read, per stream.
fn needed_columns() -> std::collections::BTreeMap<String, Vec<String>> {
    let list = |names: &[&str]| names.iter().map(|&n| n.to_owned()).collect::<Vec<_>>();
    [
        (
            AxleStream::Plant.name(),
            list(&[
                "slip_m_s",
                "true_optimal_slip_m_s",
                "applied_torque_n_m",
                "speed_m_s",
            ]),
        ),
        (
            AxleStream::Controller.name(),
            list(&["reference_m_s", "demand_torque_n_m"]),
        ),
        (
            AxleStream::Estimator.name(),
            list(&[
                "c1",
                "c2",
                "a",
                "b",
                "optimal_slip_m_s",
                "true_optimal_slip_m_s",
            ]),
        ),
        (
            Stream::Vehicle.name(),
            list(&["speed_m_s", "speed_estimate_m_s", "speed_error_m_s"]),
        ),
        (Stream::Track.name(), list(&["segment"])),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_owned(), v))
    .collect()
}

/// The lead axle's tracking error v_s − v_s,ref, derived while reading.
const TRACKING: &str = "/axle1/tracking";

impl RunData {
    /// Loads logs written by `antislip run`, streamed and decimated as they
    /// are read (two passes each: the time span and surface changes, then
    /// the samples): the memory does not grow with the logs' length. Only
    /// the samples with `from <= t <= to` \[s\] are kept; the zoomed windows
    /// of Fig. 7 (from the first log's surface changes) at full resolution.
    ///
    /// # Errors
    /// When a file is not such a log.
    pub fn load_all(paths: &[PathBuf], from: f64, to: f64) -> Result<Vec<Self>> {
        let logs = paths
            .iter()
            .map(|p| LogFile::open(p))
            .collect::<Result<Vec<_>>>()?;
        let spans = logs
            .iter()
            .map(|l| l.time_span(&Topic::Track.name(), "segment"))
            .collect::<Result<Vec<_>>>()?;
        // A window outside every log is refused (nothing to draw).
        let end = spans.iter().map(|s| s.1).fold(0.0_f64, f64::max);
        if (from.is_finite() || to.is_finite())
            && !spans.iter().any(|&(t0, t1, _)| t1 >= from && t0 <= to)
            && spans.iter().any(|s| s.0 <= s.1)
        {
            return Err(crate::safety::usage(format!(
                "no sample between {} s and {} s: the logs run from 0 to {} s",
                if from.is_finite() { from } else { 0.0 },
                to,
                crate::table::number(end)
            )));
        }
        let mut keep_all = Vec::new();
        if let Some((t0, _, changes)) = spans.first() {
            let first = t0.max(from);
            keep_all.push((first - 0.05 * ZOOM_S, first + 1.1 * ZOOM_S));
            for &c in changes.iter().filter(|&&c| c >= first).take(3) {
                keep_all.push((c - 0.1 * ZOOM_S, c + 1.1 * ZOOM_S));
            }
        }
        logs.iter()
            .zip(&spans)
            .map(|(log, &(t0, t1, _))| {
                let plan = Decimation {
                    t0: t0.max(from),
                    t1: t1.min(to),
                    buckets: BUCKETS,
                    keep_all: keep_all.clone(),
                    columns: needed_columns(),
                    differences: vec![(
                        TRACKING.to_owned(),
                        "/axle1/plant".to_owned(),
                        "slip_m_s".to_owned(),
                        "/axle1/controller".to_owned(),
                        "reference_m_s".to_owned(),
                    )],
                };
                Self::load_with(log, &plan)
            })
            .collect()
    }

    /// Loads a log written by `antislip run` (all of it, decimated).
    ///
    /// # Errors
    /// When the file is not such a log.
    pub fn load(path: &Path) -> Result<Self> {
        Self::load_all(&[path.to_path_buf()], f64::NEG_INFINITY, f64::INFINITY)?
            .pop()
            .ok_or_else(|| anyhow!("{}: no log", path.display()))
    }

    fn load_with(log: &LogFile, plan: &Decimation) -> Result<Self> {
        let path = log.path.as_path();
        let metadata = log.metadata()?;
        let scenario_meta = metadata.get(META_SCENARIO);
        let get = |key: &str| {
            scenario_meta
                .and_then(|m| m.get(key))
                .cloned()
                .unwrap_or_default()
        };
        let name = get("name");
        let name = if name.is_empty() {
            path.file_stem()
                .map_or_else(String::new, |s| s.to_string_lossy().into_owned())
        } else {
            name
        };
        let controller = match (get("controller"), get("discretisation")) {
            (c, d) if (c == "smc" || c == "stsmc") && !d.is_empty() => format!("{c}-{d}"),
            (c, _) => c,
        };
        let label = if controller.is_empty() {
            name
        } else {
            format!("{name} ({controller})")
        };
        let scenario = scenario_meta
            .and_then(|m| m.get("toml"))
            .and_then(|toml| Scenario::from_toml(toml, &path.display().to_string()).ok());
        let mut tables = log.decimated_tables(plan)?;
        if tables.contains_key("/plant") && !tables.contains_key("/axle1/plant") {
            bail!(
                "{}: a log of an older antislip (topics /plant, /controller, …, not \
                 /axle1/plant, …): run its scenario again",
                path.display()
            );
        }
        // The axles: as many as the highest `/axle{i}/…` topic says.
        let axles = tables
            .keys()
            .filter_map(|name| match Topic::parse(name) {
                Some(Topic::Axle { axle, .. }) => Some(axle + 1),
                _ => None,
            })
            .max()
            .unwrap_or(1);
        let tracking = tables.remove(TRACKING).unwrap_or_default();
        let mut take = |topic: Topic| {
            tables.remove(&topic.name()).ok_or_else(|| {
                anyhow!(
                    "{}: no {} messages: not an antislip log?",
                    path.display(),
                    topic.name()
                )
            })
        };
        let mut axle_data = |axle: usize| -> Result<AxleData> {
            let mut stream = |stream| take(Topic::Axle { axle, stream });
            Ok(AxleData {
                plant: stream(AxleStream::Plant)?,
                controller: stream(AxleStream::Controller)?,
                estimator: stream(AxleStream::Estimator)?,
            })
        };
        let lead = axle_data(0)?;
        let rest = (1..axles).map(axle_data).collect::<Result<Vec<_>>>()?;
        Ok(Self {
            label,
            scenario,
            lead,
            rest,
            tracking,
            vehicle: take(Topic::Vehicle)?,
            track: take(Topic::Track)?,
        })
    }

    /// Every axle, the leading one first.
    fn axles(&self) -> impl Iterator<Item = &AxleData> {
        std::iter::once(&self.lead).chain(&self.rest)
    }

    /// Surface segments the run went through: (index, start [s], end [s]).
    fn segments(&self) -> Vec<(usize, f64, f64)> {
        let mut out = Vec::new();
        let Ok(segment) = self.track.column("segment") else {
            return out;
        };
        let end = self.track.t.last().copied().unwrap_or(0.0);
        for (i, (&t, &s)) in self.track.t.iter().zip(segment).enumerate() {
            let s = s as usize;
            if i == 0 || out.last().is_some_and(|&(prev, _, _)| prev != s) {
                if let Some(last) = out.last_mut() {
                    last.2 = t;
                }
                out.push((s, t, end));
            }
        }
        out
    }

    /// Times [s] at which the surface changed.
    fn changes(&self) -> Vec<f64> {
        self.segments()
            .iter()
            .skip(1)
            .map(|&(_, start, _)| start)
            .collect()
    }
}

/// One line of a panel.
pub(crate) struct Series {
    label: Option<String>,
    pub(crate) points: Vec<(f64, f64)>,
    colour: RGBColor,
    /// Dash length and gap [px]; `None` for a solid line.
    dash: Option<(u32, u32)>,
    width: u32,
}

impl Series {
    pub(crate) fn new(
        label: impl Into<Option<String>>,
        points: Vec<(f64, f64)>,
        colour: RGBColor,
    ) -> Self {
        Self {
            label: label.into(),
            points,
            colour,
            dash: None,
            // Wider polylines are drawn with miter joins, which spike far
            // out of the chart where a chattering signal reverses.
            width: 1,
        }
    }

    pub(crate) fn dashed(mut self, dash: (u32, u32)) -> Self {
        self.dash = Some(dash);
        self
    }

    fn width(mut self, width: u32) -> Self {
        self.width = width;
        self
    }
}

fn xy(t: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    t.iter()
        .zip(y)
        .map(|(&a, &b)| (a, b))
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .collect()
}

/// Keeps the shape of a long series for drawing: per bucket of x, the
/// first, smallest and largest points, in x order.
fn decimate(points: &[(f64, f64)], x0: f64, x1: f64, buckets: usize) -> Vec<(f64, f64)> {
    let inside: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|p| p.0 >= x0 && p.0 <= x1)
        .collect();
    if inside.len() <= 3 * buckets {
        return inside;
    }
    let per = inside.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(3 * buckets);
    for chunk in inside.chunks(per) {
        let first = chunk[0];
        let (mut lo, mut hi) = (first, first);
        for &p in chunk {
            if p.1 < lo.1 {
                lo = p;
            }
            if p.1 > hi.1 {
                hi = p;
            }
        }
        let mut three = [first, lo, hi];
        three.sort_by(|a, b| a.0.total_cmp(&b.0));
        for p in three {
            if out.last() != Some(&p) {
                out.push(p);
            }
        }
    }
    out
}

pub(crate) fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(1.0) {
        let d = lo.abs().max(1.0) * 0.05;
        return (lo - d, hi + d);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

pub(crate) fn drawing_error(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

/// A panel's title, axis descriptions and optional fixed ranges.
pub(crate) struct Axes<'a> {
    pub(crate) title: &'a str,
    pub(crate) x_desc: &'a str,
    pub(crate) y_desc: &'a str,
    pub(crate) x: Option<(f64, f64)>,
    pub(crate) y: Option<(f64, f64)>,
}

/// Draws one panel: axes, labels, the series and their legend. `x` limits
/// the x range (the zoomed panels); y follows the data inside it.
pub(crate) fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    axes: &Axes<'_>,
    series: &[Series],
    legend: bool,
) -> Result<()> {
    panel_with_legend_at(
        area,
        axes,
        series,
        legend.then_some(SeriesLabelPosition::UpperRight),
    )
}

/// [`panel`] with the legend (if any) at `legend`.
pub(crate) fn panel_with_legend_at<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    axes: &Axes<'_>,
    series: &[Series],
    legend: Option<SeriesLabelPosition>,
) -> Result<()> {
    let &Axes {
        title,
        x_desc,
        y_desc,
        x,
        y,
    } = axes;
    let (w, h) = area.dim_in_pixel();
    let small = h < 300 || w < 500;
    let (x0, x1) = x.unwrap_or_else(|| {
        let lo = series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.0))
            .fold(f64::INFINITY, f64::min);
        let hi = series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.0))
            .fold(f64::NEG_INFINITY, f64::max);
        if lo.is_finite() && hi > lo {
            (lo, hi)
        } else {
            (0.0, 1.0)
        }
    });
    let buckets = (w as usize).clamp(100, 2000);
    let drawn: Vec<Vec<(f64, f64)>> = series
        .iter()
        .map(|s| decimate(&s.points, x0, x1, buckets))
        .collect();
    let lo = drawn
        .iter()
        .flatten()
        .map(|p| p.1)
        .fold(f64::INFINITY, f64::min);
    let hi = drawn
        .iter()
        .flatten()
        .map(|p| p.1)
        .fold(f64::NEG_INFINITY, f64::max);
    let (y0, y1) = y.unwrap_or_else(|| padded(lo, hi));

    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, if small { 16 } else { 22 }))
        .margin(8)
        .x_label_area_size(if small { 32 } else { 44 })
        .y_label_area_size(if small { 56 } else { 72 })
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(drawing_error)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, if small { 11 } else { 14 }))
        .axis_desc_style((FONT, if small { 12 } else { 15 }))
        .x_labels(if small { 5 } else { 10 })
        .y_labels(if small { 5 } else { 10 })
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(drawing_error)?;
    let mut any_label = false;
    for (s, points) in series.iter().zip(drawn) {
        let style = s.colour.stroke_width(s.width);
        // plotters does not clip lines to the chart: draw only the runs of
        // points inside the y range (the last one drawn carries the label).
        let mut runs = inside_runs(&points, y0, y1);
        let last = runs.pop().unwrap_or_default();
        for run in runs {
            match s.dash {
                None => chart.draw_series(LineSeries::new(run, style)),
                Some((len, gap)) => chart.draw_series(DashedLineSeries::new(run, len, gap, style)),
            }
            .map_err(drawing_error)?;
        }
        let anno = match s.dash {
            None => chart.draw_series(LineSeries::new(last, style)),
            Some((len, gap)) => chart.draw_series(DashedLineSeries::new(last, len, gap, style)),
        }
        .map_err(drawing_error)?;
        if let Some(label) = &s.label {
            any_label = true;
            let dash = s.dash;
            anno.label(label.clone()).legend(move |(x, y)| {
                let end = if dash.is_some() { x + 8 } else { x + 20 };
                PathElement::new(vec![(x, y), (end, y)], style)
            });
        }
    }
    if let Some(position) = legend.filter(|_| any_label) {
        chart
            .configure_series_labels()
            .label_font((FONT, if small { 11 } else { 14 }))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .position(position)
            .draw()
            .map_err(drawing_error)?;
    }
    Ok(())
}

/// The runs of consecutive points with y in [y0, y1].
fn inside_runs(points: &[(f64, f64)], y0: f64, y1: f64) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current = Vec::new();
    for &p in points {
        if p.1 >= y0 && p.1 <= y1 {
            current.push(p);
        } else if !current.is_empty() {
            runs.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        runs.push(current);
    }
    runs
}

/// A title suffix for the figures of the leading axle: " (axle 1)" when a
/// log has more than one axle, else nothing.
fn lead_only(runs: &[RunData]) -> &'static str {
    if runs.iter().any(|r| !r.rest.is_empty()) {
        " (axle 1)"
    } else {
        ""
    }
}

/// Dash patterns that tell overlaid logs apart.
const DASHES: [(u32, u32); 4] = [(10, 6), (3, 4), (16, 5), (6, 3)];

fn fig5<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, runs: &[RunData]) -> Result<()> {
    let mut series = Vec::new();
    let mut true_drawn: Vec<String> = Vec::new();
    let mut max_slip: f64 = 3.0;
    // μ axis: from just below 0 to above the highest peak, so that a wild
    // estimate does not squash the curves.
    let mut max_mu: f64 = 0.05;
    let mut curves = Vec::new();
    for (r, run) in runs.iter().enumerate() {
        let speed = run.lead.plant.column("speed_m_s")?;
        let (c1, c2, a, b) = (
            run.lead.estimator.column("c1")?,
            run.lead.estimator.column("c2")?,
            run.lead.estimator.column("a")?,
            run.lead.estimator.column("b")?,
        );
        let segments = run.segments();
        for (k, &(segment, start, end)) in segments.iter().enumerate() {
            let name = run
                .scenario
                .as_ref()
                .and_then(|s| s.track().surfaces.get(segment))
                .map_or_else(|| format!("segment {segment}"), |s| s.name.clone());
            // The true curve, at the vehicle speed at the end of the segment.
            let v_end = run
                .lead
                .plant
                .t
                .iter()
                .position(|&t| t >= end)
                .map_or_else(|| speed.last().copied().unwrap_or(0.0), |i| speed[i]);
            if let Some(model) = run
                .scenario
                .as_ref()
                .and_then(|s| s.track().surfaces.get(segment))
                .map(|s| s.model)
            {
                let peak = model.peak(v_end);
                max_slip = max_slip.max(2.5 * peak.slip_velocity);
                max_mu = max_mu.max(peak.mu);
                curves.push((r, k, name.clone(), Curve::True(model, v_end)));
            }
            // The estimate at the end of the segment: the last update in it.
            // (The last segment runs to the end of the log.)
            let last_segment = k + 1 == segments.len();
            let last = run
                .lead
                .estimator
                .t
                .iter()
                .rposition(|&t| t >= start && (t < end || last_segment));
            if let Some(i) = last
                && let Ok(c) = DoubleExponential::new(c1[i], c2[i], a[i], b[i])
            {
                let peak = c.peak();
                if peak.slip_velocity.is_finite() && peak.slip_velocity < 20.0 {
                    max_slip = max_slip.max(1.5 * peak.slip_velocity);
                }
                if peak.mu.is_finite() && peak.mu < 1.5 {
                    max_mu = max_mu.max(peak.mu);
                }
                curves.push((r, k, name, Curve::Estimated(c, run.lead.estimator.t[i])));
            }
        }
    }
    let max_slip = max_slip.min(20.0);
    let grid: Vec<f64> = (0..=400).map(|i| max_slip * f64::from(i) / 400.0).collect();
    for (r, k, name, curve) in curves {
        match curve {
            Curve::True(model, speed) => {
                if true_drawn.contains(&name) {
                    continue;
                }
                true_drawn.push(name.clone());
                let points = grid.iter().map(|&s| (s, model.mu(s, speed))).collect();
                series.push(Series::new(format!("true: {name}"), points, colour(k)).width(2));
            }
            Curve::Estimated(c, t) => {
                let points = grid.iter().map(|&s| (s, c.mu(s))).collect();
                let label = if runs.len() > 1 {
                    format!("estimated at {t:.2} s: {name} — {}", runs[r].label)
                } else {
                    format!("estimated at {t:.2} s: {name}")
                };
                series.push(
                    Series::new(label, points, colour(k))
                        .dashed(DASHES[r % DASHES.len()])
                        .width(2),
                );
            }
        }
    }
    panel(
        root,
        &Axes {
            title: &format!(
                "Fig. 5 — true and estimated adhesion curves (estimate at the end of each surface){}",
                lead_only(runs)
            ),
            x_desc: "slip velocity v_s [m/s]",
            y_desc: "adhesion coefficient μ [–]",
            x: Some((0.0, max_slip)),
            y: Some((-0.1 * 1.25 * max_mu, 1.25 * max_mu)),
        },
        &series,
        true,
    )
}

enum Curve {
    True(antislip_sim::SurfaceModel, f64),
    Estimated(DoubleExponential<f64>, f64),
}

fn fig6<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, runs: &[RunData]) -> Result<()> {
    let mut series = Vec::new();
    for (r, run) in runs.iter().enumerate() {
        let e = &run.lead.estimator;
        let label = |what: &str| {
            if runs.len() > 1 {
                format!("{what} — {}", run.label)
            } else {
                what.to_owned()
            }
        };
        series.push(Series::new(
            label("estimated v_s*,est"),
            xy(&e.t, e.column("optimal_slip_m_s")?),
            colour(r),
        ));
        let truth = Series::new(
            (r == 0).then(|| "true v_s*".to_owned()),
            xy(&e.t, e.column("true_optimal_slip_m_s")?),
            BLACK,
        );
        series.push(if r == 0 {
            truth
        } else {
            truth.dashed(DASHES[r % DASHES.len()])
        });
    }
    panel(
        root,
        &Axes {
            title: &format!(
                "Fig. 6 — estimated and true optimal slip velocity{}",
                lead_only(runs)
            ),
            x_desc: "time t [s]",
            y_desc: "optimal slip velocity [m/s]",
            x: None,
            y: None,
        },
        &series,
        true,
    )
}

fn slip_series(runs: &[RunData]) -> Result<Vec<Series>> {
    let mut series = Vec::new();
    for (r, run) in runs.iter().enumerate() {
        let label = |what: &str| {
            if runs.len() > 1 {
                format!("{what} — {}", run.label)
            } else {
                what.to_owned()
            }
        };
        series.push(Series::new(
            label("slip v_s"),
            xy(&run.lead.plant.t, run.lead.plant.column("slip_m_s")?),
            colour(r),
        ));
        series.push(
            Series::new(
                label("reference v_s,ref"),
                xy(
                    &run.lead.controller.t,
                    run.lead.controller.column("reference_m_s")?,
                ),
                colour(r + 5),
            )
            .dashed(DASHES[r % DASHES.len()]),
        );
        if r == 0 {
            series.push(
                Series::new(
                    "true optimum v_s*".to_owned(),
                    xy(
                        &run.lead.plant.t,
                        run.lead.plant.column("true_optimal_slip_m_s")?,
                    ),
                    BLACK,
                )
                .width(1),
            );
        }
    }
    Ok(series)
}

fn fig7<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, runs: &[RunData]) -> Result<()> {
    let series = slip_series(runs)?;
    let (top, bottom) = root.split_vertically(root.dim_in_pixel().1 * 11 / 20);
    panel(
        &top,
        &Axes {
            title: &format!("Fig. 7 — slip velocity tracking{}", lead_only(runs)),
            x_desc: "time t [s]",
            y_desc: "slip velocity [m/s]",
            x: None,
            y: None,
        },
        &series,
        true,
    )?;
    // Zoomed panels: after the start and after each surface change.
    // (After the first sample drawn: with `plot --from`, the window's start.)
    let end = runs
        .iter()
        .filter_map(|r| r.lead.plant.t.last().copied())
        .fold(0.0, f64::max);
    let first = runs
        .iter()
        .filter_map(|r| r.lead.plant.t.first().copied())
        .fold(end, f64::min);
    let mut windows = vec![first];
    windows.extend(runs.first().map(RunData::changes).unwrap_or_default());
    windows.truncate(4);
    let width = 0.5f64.min((end - first).max(1e-3));
    let panels = bottom.split_evenly((1, windows.len()));
    for (area, &start) in panels.iter().zip(&windows) {
        let x0 = (start - 0.05 * width).max(first);
        let x1 = (x0 + width).min(end.max(x0 + 1e-3));
        panel(
            area,
            &Axes {
                title: &format!("zoom {x0:.2}–{x1:.2} s"),
                x_desc: "t [s]",
                y_desc: "v_s [m/s]",
                x: Some((x0, x1)),
                y: None,
            },
            &series,
            false,
        )?;
    }
    Ok(())
}

fn fig8<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, runs: &[RunData]) -> Result<()> {
    let mut series = Vec::new();
    for (r, run) in runs.iter().enumerate() {
        let label = |what: &str| {
            if runs.len() > 1 {
                format!("{what} — {}", run.label)
            } else {
                what.to_owned()
            }
        };
        series.push(Series::new(
            label("applied torque T_b"),
            xy(
                &run.lead.plant.t,
                run.lead.plant.column("applied_torque_n_m")?,
            ),
            colour(r),
        ));
        series.push(
            Series::new(
                label("demanded torque"),
                xy(
                    &run.lead.controller.t,
                    run.lead.controller.column("demand_torque_n_m")?,
                ),
                colour(r + 5),
            )
            .dashed(DASHES[r % DASHES.len()])
            .width(1),
        );
    }
    panel(
        root,
        &Axes {
            title: &format!("Fig. 8 — brake torque{}", lead_only(runs)),
            x_desc: "time t [s]",
            y_desc: "torque [N·m]",
            x: None,
            y: None,
        },
        &series,
        true,
    )
}

fn fig9<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, runs: &[RunData]) -> Result<()> {
    let mut to_reference = Vec::new();
    let mut to_optimum = Vec::new();
    for (r, run) in runs.iter().enumerate() {
        let slip = run.lead.plant.column("slip_m_s")?;
        let label = if runs.len() > 1 {
            Some(run.label.clone())
        } else {
            None
        };
        to_reference.push(Series::new(
            label.clone(),
            xy(&run.tracking.t, run.tracking.column("error_m_s")?),
            colour(r),
        ));
        let optimum = run.lead.plant.column("true_optimal_slip_m_s")?;
        let points = run
            .lead
            .plant
            .t
            .iter()
            .zip(slip.iter().zip(optimum))
            .map(|(&t, (&s, &o))| (t, s - o))
            .collect();
        to_optimum.push(Series::new(label, points, colour(r)));
    }
    let (top, bottom) = root.split_vertically(root.dim_in_pixel().1 / 2);
    panel(
        &top,
        &Axes {
            title: &format!("Fig. 9 — tracking error v_s − v_s,ref{}", lead_only(runs)),
            x_desc: "time t [s]",
            y_desc: "error [m/s]",
            x: None,
            y: None,
        },
        &to_reference,
        true,
    )?;
    panel(
        &bottom,
        &Axes {
            title: "error to the true optimum v_s − v_s*",
            x_desc: "time t [s]",
            y_desc: "error [m/s]",
            x: None,
            y: None,
        },
        &to_optimum,
        true,
    )
}

/// The legend label of axle `i` (from 0) of run `r`.
fn axle_label(runs: &[RunData], r: usize, i: usize) -> String {
    if runs.len() > 1 {
        format!("axle {} — {}", i + 1, runs[r].label)
    } else {
        format!("axle {}", i + 1)
    }
}

/// One series per axle of every run: colour by axle, dash by run (the
/// first run solid).
fn per_axle(
    runs: &[RunData],
    field: &str,
    mut extra: impl FnMut(usize, &RunData) -> Result<Option<Series>>,
) -> Result<Vec<Series>> {
    let mut series = Vec::new();
    for (r, run) in runs.iter().enumerate() {
        for (i, axle) in run.axles().enumerate() {
            let s = Series::new(
                axle_label(runs, r, i),
                xy(&axle.plant.t, axle.plant.column(field)?),
                colour(i),
            );
            series.push(if r == 0 {
                s
            } else {
                s.dashed(DASHES[(r - 1) % DASHES.len()])
            });
        }
        if let Some(s) = extra(r, run)? {
            series.push(s);
        }
    }
    Ok(series)
}

fn axles_figure<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, runs: &[RunData]) -> Result<()> {
    let reference = |label: String, t: &[f64], y: &[f64], r: usize| {
        Series::new((r == 0).then_some(label), xy(t, y), RGBColor(90, 90, 90))
            .dashed(DASHES[r % DASHES.len()])
    };
    let slip = per_axle(runs, "slip_m_s", |r, run| {
        let plant = &run.lead.plant;
        let optimum = plant.column("true_optimal_slip_m_s")?;
        Ok(Some(reference(
            "true v_s* (axle 1)".into(),
            &plant.t,
            optimum,
            r,
        )))
    })?;
    let torque = per_axle(runs, "applied_torque_n_m", |r, run| {
        let controller = &run.lead.controller;
        let demand = controller.column("demand_torque_n_m")?;
        Ok(Some(reference(
            "demand (axle 1)".into(),
            &controller.t,
            demand,
            r,
        )))
    })?;
    let axles = runs.iter().map(|r| 1 + r.rest.len()).max().unwrap_or(1);
    let (top, bottom) = root.split_vertically(root.dim_in_pixel().1 / 2);
    panel(
        &top,
        &Axes {
            title: &format!("slip velocity of each axle ({axles} axle(s))"),
            x_desc: "time t [s]",
            y_desc: "slip velocity v_s [m/s]",
            x: None,
            y: None,
        },
        &slip,
        true,
    )?;
    panel(
        &bottom,
        &Axes {
            title: "applied brake torque of each axle",
            x_desc: "time t [s]",
            y_desc: "torque T_b [N·m]",
            x: None,
            y: None,
        },
        &torque,
        true,
    )
}

/// How the figures write an estimate's hat: the fonts plotters renders
/// with draw a combining circumflex (v̂) as a glyph of its own beside its
/// letter ("vˆ"), so the figures write `v_est` (and `v_s*,est`) instead.
pub const ESTIMATE_OF_V: &str = "v_est";

fn speed_figure<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, runs: &[RunData]) -> Result<()> {
    let mut speeds = Vec::new();
    let mut errors = Vec::new();
    let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
    for (r, run) in runs.iter().enumerate() {
        let v = &run.vehicle;
        let label = |what: &str| {
            if runs.len() > 1 {
                format!("{what} — {}", run.label)
            } else {
                what.to_owned()
            }
        };
        let truth = Series::new(label("true v"), xy(&v.t, v.column("speed_m_s")?), BLACK);
        speeds.push(if r == 0 {
            truth
        } else {
            truth.dashed(DASHES[(r - 1) % DASHES.len()])
        });
        speeds.push(Series::new(
            label(&format!("estimate {ESTIMATE_OF_V}")),
            xy(&v.t, v.column("speed_estimate_m_s")?),
            colour(r),
        ));
        errors.push(Series::new(
            (runs.len() > 1).then(|| run.label.clone()),
            xy(&v.t, v.column("speed_error_m_s")?),
            colour(r),
        ));
        if let (Some(&a), Some(&b)) = (v.t.first(), v.t.last()) {
            t0 = t0.min(a);
            t1 = t1.max(b);
        }
    }
    if t1 > t0 {
        for (k, sign) in [1.0, -1.0].into_iter().enumerate() {
            errors.push(
                Series::new(
                    (k == 0).then(|| "±1 km/h".to_owned()),
                    vec![
                        (t0, sign * SPEED_ERROR_BAND_M_S),
                        (t1, sign * SPEED_ERROR_BAND_M_S),
                    ],
                    RGBColor(150, 150, 150),
                )
                .dashed((6, 4)),
            );
        }
    }
    let (top, bottom) = root.split_vertically(root.dim_in_pixel().1 * 11 / 20);
    panel(
        &top,
        &Axes {
            title: "reference speed: the estimate v_est given to the anti-slip units (from /vehicle), and the true v",
            x_desc: "time t [s]",
            y_desc: "speed [m/s]",
            x: None,
            y: None,
        },
        &speeds,
        true,
    )?;
    panel(
        &bottom,
        &Axes {
            title: "speed error v_est − v",
            x_desc: "time t [s]",
            y_desc: "error [m/s]",
            x: None,
            y: None,
        },
        &errors,
        true,
    )
}

/// Draws `figure` of `runs` on `root`.
///
/// # Errors
/// When a log lacks a field the figure needs, or drawing fails.
pub fn draw<DB: DrawingBackend>(
    figure: Figure,
    root: &DrawingArea<DB, Shift>,
    runs: &[RunData],
) -> Result<()> {
    register_font();
    root.fill(&WHITE).map_err(drawing_error)?;
    let root = root.margin(6, 6, 6, 6);
    match figure {
        Figure::AdhesionCurves => fig5(&root, runs),
        Figure::OptimalSlip => fig6(&root, runs),
        Figure::SlipTracking => fig7(&root, runs),
        Figure::BrakeTorque => fig8(&root, runs),
        Figure::TrackingError => fig9(&root, runs),
        Figure::Axles => axles_figure(&root, runs),
        Figure::SpeedEstimate => speed_figure(&root, runs),
    }
}

/// Draws `figure` into the file `path`.
///
/// # Errors
/// As [`draw`], or when the file cannot be written.
pub fn render(
    figure: Figure,
    runs: &[RunData],
    path: &Path,
    format: PlotFormat,
    size: (u32, u32),
) -> Result<()> {
    let bytes = match format {
        PlotFormat::Png => {
            let mut rgb = vec![0_u8; 3 * size.0 as usize * size.1 as usize];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
                draw(figure, &root, runs)?;
                root.present().map_err(drawing_error)?;
            }
            png(&rgb, size)?
        }
        PlotFormat::Svg => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
                draw(figure, &root, runs)?;
                root.present().map_err(drawing_error)?;
            }
            text.into_bytes()
        }
    };
    write_figure(path, &bytes)
}

/// Encodes an RGB8 buffer of `size` (width, height) \[px\] as PNG.
///
/// # Errors
/// When the encoder fails.
pub(crate) fn png(rgb: &[u8], size: (u32, u32)) -> Result<Vec<u8>> {
    use image::ImageEncoder as _;
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(rgb, size.0, size.1, image::ColorType::Rgb8)
        .context("cannot encode the PNG")?;
    Ok(png)
}

/// Writes a drawn figure's bytes to `path` through a pending file (a hidden
/// file renamed onto `path` when complete): a figure is whole or absent,
/// also when the process is stopped by a signal or the disk fills.
///
/// # Errors
/// When the file cannot be created, written or renamed.
pub(crate) fn write_figure(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write as _;
    let file = crate::log::PendingFile::create(path)?;
    let mut writer = file.writer()?;
    writer
        .write_all(bytes)
        .with_context(|| format!("cannot write {}", path.display()))?;
    file.commit(writer)
}

/// `antislip plot`.
///
/// # Errors
/// When a log cannot be read or a figure written.
pub fn plot(args: &PlotArgs) -> Result<ExitCode> {
    if args.from.is_some() || args.to.is_some() {
        let (from, to) = (args.from.unwrap_or(0.0), args.to.unwrap_or(f64::INFINITY));
        if from >= to {
            return Err(crate::safety::usage(format!(
                "--from {from} is not before --to {to}: the window is empty"
            )));
        }
    }
    let (from, to) = (
        args.from.unwrap_or(f64::NEG_INFINITY),
        args.to.unwrap_or(f64::INFINITY),
    );
    let runs = RunData::load_all(&args.logs, from, to)?;
    if runs.iter().all(|r| r.lead.plant.is_empty()) {
        bail!("the logs hold no samples");
    }
    std::fs::create_dir_all(&args.output_dir)
        .with_context(|| format!("cannot create {}", args.output_dir.display()))?;
    for figure in Figure::ALL {
        let path: PathBuf = args.output_dir.join(format!(
            "{}.{}",
            figure.file_stem(),
            args.format.extension()
        ));
        render(figure, &runs, &path, args.format, (args.width, args.height))
            .with_context(|| format!("cannot draw {}", path.display()))?;
        crate::emit(&format!("{}\n", path.display()))?;
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_the_extremes() {
        let points: Vec<(f64, f64)> = (0..10_000)
            .map(|i| (f64::from(i), if i == 5_000 { 9.0 } else { 0.0 }))
            .collect();
        let d = decimate(&points, 0.0, 1e9, 100);
        assert!(d.len() <= 300);
        assert!(d.contains(&(5_000.0, 9.0)));
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));
    }

    #[test]
    fn runs_split_where_points_leave_the_range() {
        let points = [(0.0, 0.5), (1.0, 2.0), (2.0, 0.5), (3.0, 0.6), (4.0, -1.0)];
        let runs = inside_runs(&points, 0.0, 1.0);
        assert_eq!(runs, vec![vec![(0.0, 0.5)], vec![(2.0, 0.5), (3.0, 0.6)]]);
    }
}
