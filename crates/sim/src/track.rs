//! The track: rail-surface segments and curves, each starting at a time or
//! a position (model §7), and the curve resistance of model §2.2.

use antislip_adhesion::{
    AdhesionCurve, DoubleExponential, Peak, Polach, Preset, Real, SlidingFloor, numeric_peak,
};

/// A rail-surface adhesion model, as the true rail of the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SurfaceModel {
    /// The double-exponential curve (4).
    DoubleExponential(DoubleExponential<f64>),
    /// The Polach model, speed-dependent (model §3.2); its own ratio A of
    /// sliding to maximum friction gives it a sliding floor.
    Polach(Polach<f64>),
    /// A double-exponential curve with a sliding floor: beyond the peak it
    /// falls towards A·μ* instead of 0 ([`SlidingFloor`]), so a locked wheel
    /// keeps a realistic sliding friction.
    SlidingFloor(SlidingFloor<f64, DoubleExponential<f64>>),
}

impl SurfaceModel {
    /// μ at slip velocity `slip` [m/s] and vehicle speed `speed` [m/s].
    ///
    /// The plant evaluates this four times per axle per RK4 step (most of
    /// its time): a double-exponential curve's two exponentials are taken
    /// together in two lanes ([`DoubleExponential::mu_lanes_packed`], the
    /// bits of [`AdhesionCurve::mu`]), inside the sliding floor's own
    /// formula ([`SlidingFloor::mu_with`]; a test compares the two).
    pub fn mu(&self, slip: f64, speed: f64) -> f64 {
        match self {
            Self::DoubleExponential(c) => c.mu_lanes_packed::<2, 1>([slip])[0],
            Self::Polach(p) => p.at_speed(speed).mu(slip),
            Self::SlidingFloor(c) => c.mu_with(slip, |v| c.curve().mu_lanes_packed::<2, 1>([v])[0]),
        }
    }

    /// The peak at vehicle speed `speed` [m/s]: closed form or numeric.
    pub fn peak(&self, speed: f64) -> Peak<f64> {
        match self {
            Self::DoubleExponential(c) => c.peak(),
            Self::Polach(p) => p.at_speed(speed).peak(),
            Self::SlidingFloor(c) => c.peak(),
        }
    }
}

/// Where something on the track starts: at a simulated time or at a
/// position along the track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Start {
    /// At time t \[s\].
    Time(f64),
    /// At position x \[m\].
    Position(f64),
}

impl Start {
    /// Whether the start has been reached at time `t` \[s\] and position `x` \[m\].
    pub fn reached(&self, t: f64, x: f64) -> bool {
        match *self {
            Start::Time(s) => t >= s,
            Start::Position(s) => x >= s,
        }
    }

    /// The distance into the segment: elapsed time [s] or distance [m].
    fn progress(&self, t: f64, x: f64) -> f64 {
        match *self {
            Start::Time(s) => t - s,
            Start::Position(s) => x - s,
        }
    }
}

/// A smooth change from the previous surface: the new curve is blended in
/// with weight 1 − e^(−Δ/τ), Δ the time \[s\] (or distance \[m\], for a segment
/// that starts at a position) since the segment began.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// τ: time constant \[s\] for time-started segments, length constant \[m\]
    /// for position-started segments.
    pub constant: f64,
}

/// A rail-surface segment.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceSegment {
    /// Where the segment begins; it lasts until the next one begins.
    pub start: Start,
    /// The adhesion model of the segment.
    pub model: SurfaceModel,
    /// The surface's name in logs ("dry", "polach-wet", "custom").
    pub name: String,
    /// Optional smooth transition from the previous surface.
    pub transition: Option<Transition>,
}

/// A curve of the track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurveSegment {
    /// Where the train's head enters the curve.
    pub start: Start,
    /// R \[m\]: curve radius, > 0.
    pub radius_m: f64,
    /// l_r \[m\]: arc length of the curve, > 0.
    pub length_m: f64,
}

/// The specific curve resistance coefficient of model §2.2 [N per kN of
/// weight]: 600/R (British and common Chinese practice).
pub const CURVE_RESISTANCE_COEFFICIENT: f64 = 600.0;

/// Curve resistance W \[N\] (model §2.2, correcting the paper's (10)):
/// w = 600/R when the curve is at least as long as the train,
/// w = (600/R)·(l_r/l_t) when it is shorter; W = w·m·g/1000.
pub fn curve_resistance(radius_m: f64, length_m: f64, train_length_m: f64, weight_n: f64) -> f64 {
    let w = CURVE_RESISTANCE_COEFFICIENT / radius_m;
    let w = if length_m >= train_length_m {
        w
    } else {
        w * length_m / train_length_m
    };
    w * weight_n / 1000.0
}

/// The surface under the wheel now: one model, or a blend of two while a
/// transition runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    /// The surface being left (weight 1 − `weight`), during a transition.
    pub previous: Option<SurfaceModel>,
    /// The current segment's surface.
    pub current: SurfaceModel,
    /// Weight of `current` in [0, 1].
    pub weight: f64,
}

impl Surface {
    /// μ(v_s) [–] at slip `slip` [m/s] and vehicle speed `speed` [m/s].
    pub fn mu(&self, slip: f64, speed: f64) -> f64 {
        let now = self.current.mu(slip, speed);
        match self.previous {
            Some(prev) if self.weight < 1.0 => {
                self.weight * now + (1.0 - self.weight) * prev.mu(slip, speed)
            }
            _ => now,
        }
    }

    /// The true peak [m/s, –] at vehicle speed `speed` [m/s].
    pub fn peak(&self, speed: f64) -> Peak<f64> {
        match self.previous {
            Some(_) if self.weight < 1.0 => {
                let frozen = FrozenSurface {
                    surface: self,
                    speed,
                };
                numeric_peak(&frozen, 0.0, 10.0)
            }
            _ => self.current.peak(speed),
        }
    }
}

struct FrozenSurface<'a> {
    surface: &'a Surface,
    speed: f64,
}

impl AdhesionCurve<f64> for FrozenSurface<'_> {
    fn mu(&self, slip: f64) -> f64 {
        self.surface.mu(slip, self.speed)
    }
    fn slope(&self, slip: f64) -> f64 {
        let h = 1e-6;
        (self.mu(slip + h) - self.mu(slip - h)) / (2.0 * h)
    }
}

/// A stretch of constant gradient, from a position to the next stretch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradientSegment {
    /// Where it begins [m].
    pub start_m: f64,
    /// Rise over run (tan θ) [–], positive uphill.
    pub grade: f64,
}

/// The validated track: surface segments in order (the first starts at
/// time 0), curves, and gradients by position.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Surface segments, in the order they begin.
    pub surfaces: Vec<SurfaceSegment>,
    /// Curves, in the order they begin.
    pub curves: Vec<CurveSegment>,
    /// Gradients, in the order they begin; level before the first.
    pub gradients: Vec<GradientSegment>,
}

/// What the track looks like to the train at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackState {
    /// Index of the current surface segment.
    pub segment: usize,
    /// The surface under the wheel.
    pub surface: Surface,
    /// Radius \[m\] of the curve the train is in, or `None` on straight track.
    pub curve_radius: Option<f64>,
    /// W \[N\]: curve resistance now.
    pub curve_resistance: f64,
}

/// Which surface segment one point of the train (an axle) has reached.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SurfaceCursor {
    segment: usize,
}

/// The run-time tracker of which segment and curve the train is on. Curves
/// that start at a time are entered at the position the train has then.
#[derive(Debug, Clone)]
pub struct TrackCursor {
    surfaces: SurfaceCursor,
    /// Where the head entered each curve [m], once it has.
    curve_entries: Vec<Option<f64>>,
    /// The curve that acts now (the one entered last, until the tail leaves it).
    acting: Option<usize>,
    /// What the run should tell its user about the track (curves whose arcs
    /// overlap in position).
    warnings: Vec<String>,
}

impl TrackCursor {
    /// Warnings found while running: a curve entered while the head was still
    /// on the previous curve's arc (geometrically impossible; the new curve
    /// ends the old one, as always).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }
}

impl Track {
    /// The gradient [–] (rise over run, positive uphill) at position `x` \[m\]:
    /// that of the last stretch begun at or before `x`, level before any.
    pub fn grade_at(&self, x: f64) -> f64 {
        let n = self.gradients.partition_point(|g| g.start_m <= x);
        n.checked_sub(1).map_or(0.0, |i| self.gradients[i].grade)
    }

    /// The surface segment that applies at time `t` \[s\] and position `x`
    /// \[m\] on its own (for an axle at its own position), without the
    /// curve bookkeeping of [`Track::state`].
    pub fn surface_at(&self, cursor: &mut SurfaceCursor, t: f64, x: f64) -> (usize, Surface) {
        while cursor.segment + 1 < self.surfaces.len()
            && self.surfaces[cursor.segment + 1].start.reached(t, x)
        {
            cursor.segment += 1;
        }
        (cursor.segment, self.blend(cursor.segment, t, x))
    }

    /// The surface of segment `i` at `t`, `x`, blended with the previous
    /// one while its transition runs.
    fn blend(&self, i: usize, t: f64, x: f64) -> Surface {
        let seg = &self.surfaces[i];
        match seg.transition {
            Some(tr) if i > 0 => {
                let progress = seg.start.progress(t, x).max(0.0);
                let weight = 1.0 - Real::exp(-progress / tr.constant);
                Surface {
                    previous: Some(self.surfaces[i - 1].model),
                    current: seg.model,
                    weight,
                }
            }
            _ => Surface {
                previous: None,
                current: seg.model,
                weight: 1.0,
            },
        }
    }

    /// A tracker at the start of the track.
    pub fn cursor(&self) -> TrackCursor {
        TrackCursor {
            surfaces: SurfaceCursor::default(),
            curve_entries: vec![None; self.curves.len()],
            acting: None,
            warnings: Vec::new(),
        }
    }

    /// The track state at time `t` \[s\] and position `x` \[m\], given the
    /// train length `train_length_m` \[m\] and weight `weight_n` \[N\].
    ///
    /// Curves, one rule for every way of starting them: a curve acts from
    /// the moment the train's head enters it until its tail has left it
    /// (l_r + l_t later), or until the head enters another curve, which ends
    /// it: at most one curve acts at a time, so its resistance W (model §2.2)
    /// and the logged radius always belong to the same curve. (Adding the
    /// resistances of two curves would count the train twice: each W assumes
    /// the whole train, or the part l_r/l_t of it, is on its own curve.) A
    /// curve entered while the head is still on the previous curve's arc is
    /// geometrically impossible; the run says so in a warning
    /// (`TrackCursor::warnings`).
    pub fn state(
        &self,
        cursor: &mut TrackCursor,
        t: f64,
        x: f64,
        train_length_m: f64,
        weight_n: f64,
    ) -> TrackState {
        let (_, surface) = self.surface_at(&mut cursor.surfaces, t, x);
        for (i, curve) in self.curves.iter().enumerate() {
            if cursor.curve_entries[i].is_some() || !curve.start.reached(t, x) {
                continue;
            }
            let entry = match curve.start {
                Start::Position(p) => p,
                Start::Time(_) => x,
            };
            if let Some(j) = cursor.acting {
                let (previous, entered) = (&self.curves[j], cursor.curve_entries[j].unwrap_or(x));
                if entry < entered + previous.length_m {
                    cursor.warnings.push(format!(
                        "track.curve[{i}] (R = {} m) was entered at x = {entry:.2} m, while the head was still on the arc of track.curve[{j}] (R = {} m, entered at x = {entered:.2} m, {} m long, so ending at x = {:.2} m): the curves overlap in position; track.curve[{i}] ends track.curve[{j}]",
                        curve.radius_m,
                        previous.radius_m,
                        previous.length_m,
                        entered + previous.length_m
                    ));
                }
            }
            cursor.curve_entries[i] = Some(entry);
            cursor.acting = Some(i);
        }
        let mut curve_radius = None;
        let mut resistance = 0.0;
        if let Some(i) = cursor.acting {
            let curve = &self.curves[i];
            let on = x - cursor.curve_entries[i].unwrap_or(x);
            if (0.0..curve.length_m + train_length_m).contains(&on) {
                curve_radius = Some(curve.radius_m);
                resistance =
                    curve_resistance(curve.radius_m, curve.length_m, train_length_m, weight_n);
            } else if on >= curve.length_m + train_length_m {
                cursor.acting = None;
            }
        }
        TrackState {
            segment: cursor.surfaces.segment,
            surface,
            curve_radius,
            curve_resistance: resistance,
        }
    }
}

/// The dry rail, the curve the cleaning effect may not lift μ above.
pub(crate) fn dry_rail() -> Surface {
    Surface {
        previous: None,
        current: SurfaceModel::DoubleExponential(Preset::Dry.curve()),
        weight: 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn surface_mu_is_the_curves_mu_bit_for_bit() {
        // The plant's μ (both exponentials in two lanes, the sliding floor
        // around them) against the adhesion crate's scalar μ: random
        // curves, floors and slips (both signs, past the peak, far into
        // e^x's underflow), and ±0, NaN, ±∞.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut unit = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let odd = [
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e-300,
            1e4,
        ];
        let mut compared = 0;
        for _ in 0..300 {
            let a = 0.01 + 10.0 * unit();
            let b = a * (1.01 + 40.0 * unit());
            let c1 = 0.02 + unit();
            let c2 = c1 * (a / b * 1.001 + (2.0 - a / b) * unit());
            let Ok(curve) = DoubleExponential::new(c1, c2, a, b) else {
                continue;
            };
            let Ok(floor) = SlidingFloor::new(curve, unit()) else {
                continue;
            };
            for k in 0..400 {
                let slip = if k % 40 == 0 {
                    odd[k / 40 % odd.len()]
                } else {
                    (unit() - 0.3) * [0.1, 2.0, 30.0, 900.0][k % 4]
                };
                for (model, reference) in [
                    (SurfaceModel::DoubleExponential(curve), curve.mu(slip)),
                    (SurfaceModel::SlidingFloor(floor), floor.mu(slip)),
                ] {
                    let mu = model.mu(slip, 10.0);
                    assert!(
                        mu.to_bits() == reference.to_bits() || (mu.is_nan() && reference.is_nan()),
                        "{model:?} at {slip}: {mu} vs {reference}"
                    );
                    compared += 1;
                }
            }
        }
        assert!(compared > 100_000, "{compared}");
    }

    #[test]
    fn curve_resistance_follows_spec_2_2() {
        // R = 800 m, a long curve: w = 0.75 N/kN, W = 0.75·m·g/1000.
        let weight = 8000.0 * 9.81;
        let w = curve_resistance(800.0, 300.0, 136.0, weight);
        assert!((w - 0.75 * weight / 1000.0).abs() < 1e-12);
        assert!((w - 58.86).abs() < 1e-9);
        // A curve half the train length: half the resistance.
        let half = curve_resistance(800.0, 68.0, 136.0, weight);
        assert!((half - w / 2.0).abs() < 1e-12);
    }
}
