//! The ideal adhesion-limited stop of model §7.1 for the car, the yardstick
//! of a run's stopping-distance extension.

use crate::cleaning::RailCleaning;
use crate::scenario::Scenario;
use crate::track::{SurfaceCursor, TrackCursor, dry_rail};
use crate::vehicle::{AxleContact, Grade, MAX_AXLES, Vehicle};

/// The ideal brake of model §7.1 for the car: the same car with the same
/// demand on the same track (resistances, gradient, load transfer, the
/// inertia of its turning wheels), whose every axle gives at every instant
/// what its demand asks of the rail, or the full adhesion peak μ*_i·N_i of
/// the surface under it when the rail gives less:
/// F_i = clamp(F_demand,i, −μ*_i·N_i, μ*_i·N_i), axle by axle at its own
/// offset and load. Where the rail gives more than the demand an ideal
/// brake does not brake harder than it was asked (before this rule the
/// ideal stop on a dry → low → dry rail came out 199 m, every axle at the
/// dry peak of 2.8 m/s², against a car asked for 1.2 m/s²). While it
/// coasts its wheels turn with it (before, it coasted without them: 8 %
/// lighter than the car, so after 30 s down a 3 % grade it braked from a
/// higher speed and the real car stopped 2 % shorter than the ideal one).
///
/// Its clock counts control periods (t = k·h): accumulating `t += h` drifts
/// (after 2000 periods of 1 ms it read just under 2 s, so a surface change
/// at 2 s reached it one period late and the stopping distance came out
/// 0.12 m short on paper scenario A).
pub(crate) struct IdealBrake {
    position: f64,
    speed: f64,
    /// Its deceleration of the previous period [m/s²] (load transfer).
    deceleration: f64,
    periods: u64,
    cursor: TrackCursor,
    axle_cursors: [SurfaceCursor; MAX_AXLES],
    stopped_at: Option<f64>,
    /// The friction work its own axles left on the rail (the cleaning
    /// effect, model §9), apart from the real car's.
    cleaning: RailCleaning,
}

impl IdealBrake {
    /// The ideal car of `scenario` at its initial state.
    pub(crate) fn new(scenario: &Scenario) -> Self {
        let init = scenario.settings.initial;
        Self {
            position: init.position_m,
            speed: init.speed_m_s,
            deceleration: 0.0,
            periods: 0,
            cursor: scenario.track.cursor(),
            axle_cursors: [SurfaceCursor::default(); MAX_AXLES],
            stopped_at: None,
            cleaning: RailCleaning::new(scenario.settings.cleaning, init.position_m - 1000.0),
        }
    }

    /// Its stopping distance [m], once it has stopped.
    pub(crate) fn stopped_at(&self) -> Option<f64> {
        self.stopped_at
    }

    /// Advances the ideal brake by one control period `h` [s], exactly for a
    /// deceleration held over the period (evaluated at its start): with
    /// d = (Σ F_i + f + W + M·g·sin θ)/M,
    /// x += v·h − d·h²/2 and v −= d·h,
    /// and the stop at the stop speed placed inside the period where v
    /// reaches it. On a track whose surfaces change at whole periods and
    /// without resistance this is the exact piecewise-constant-deceleration
    /// stop.
    ///
    /// F_i = clamp(F_demand,i, ±μ*_i·N_i), F_demand,i = (T_i − J_i·d/r_i)/r_i:
    /// axle i's demand torque T_i (the run's, the car's nominal model, at the
    /// ideal car's speed; 0 before the demand starts) less what its own
    /// wheel takes to decelerate with the car, d the previous period's
    /// deceleration (the lag the load transfer has too; the fixed point
    /// d = (Σ F_i(d) + …)/M contracts by Σ J_i/(M·r_i²) ≈ 0.08 a period).
    /// For a deceleration demand a on level track that is the axle's share
    /// of M·a − f − W when d = a; coasting it is −J_i·d/r_i²; the `maximum`
    /// demand asks the torque limit, above every peak.
    pub(crate) fn advance(&mut self, scenario: &Scenario, h: f64, stop_speed: f64) {
        if self.stopped_at.is_some() {
            return;
        }
        let v: &Vehicle = &scenario.vehicle;
        let time = self.periods as f64 * h;
        let state = scenario.track.state(
            &mut self.cursor,
            time,
            self.position,
            v.params.length_m,
            v.weight(),
        );
        let offsets = v.params.axles.iter().map(|a| a.offset_m);
        let middle = v.params.axles.last().map_or(0.0, |a| a.offset_m) / 2.0;
        let grade = Grade::from_rise_over_run(scenario.track.grade_at(self.position - middle));
        let cleaning_on = scenario.settings.cleaning.is_on();
        let mut deposits = [(0.0, 0.0); MAX_AXLES];
        let mut adhesion = 0.0;
        for (i, offset) in offsets.enumerate() {
            let x = self.position - offset;
            let (_, surface) = scenario
                .track
                .surface_at(&mut self.axle_cursors[i], time, x);
            let contact = if cleaning_on {
                AxleContact {
                    surface,
                    gain: self.cleaning.gain_for(i, x),
                    cap: Some(dry_rail()),
                }
            } else {
                AxleContact::plain(surface)
            };
            let peak = contact.peak(self.speed);
            let normal = v.normal_load(i, grade, self.deceleration);
            let limit = peak.mu * normal;
            // What a wheel that turns with the car asks of the rail: the
            // axle's demand torque (0 before the demand starts) less what
            // the wheel itself takes to decelerate with the car,
            // J_i·ω̇_i = F_i·r_i − T_i with ω̇_i = −d/r_i. Coasting, that
            // is −J_i·d/r_i²: the rail spins the wheel up or down with the
            // car. The rail gives it up to the peak either way.
            let r = v.radius(i);
            let torque = scenario.car.demand_torque(
                i,
                scenario.brake_demand(time),
                self.speed,
                state.curve_resistance,
            );
            let asked = (torque - v.inertia(i) * self.deceleration / r) / r;
            let force = asked.clamp(-limit, limit);
            adhesion += force;
            if cleaning_on && force > 0.0 {
                // Its friction work on the rail: F·v_s·h, at the peak's slip
                // or, where it gives the demand, at the creep slip that
                // gives it.
                let slip = if asked >= limit {
                    peak.slip_velocity
                } else {
                    creep_slip(&contact, force / normal, peak.slip_velocity, self.speed)
                };
                deposits[i] = (x, force * slip * h);
            }
        }
        for (i, &(x, energy)) in deposits.iter().enumerate().take(v.axles()) {
            self.cleaning.deposit(x, i, energy);
        }
        let force = adhesion
            + v.resistance.force(self.speed)
            + state.curve_resistance
            + v.weight() * grade.sin;
        let deceleration = force / v.mass();
        self.deceleration = deceleration;
        let next = self.speed - deceleration * h;
        if next <= stop_speed && deceleration > 0.0 {
            let tau = ((self.speed - stop_speed) / deceleration).clamp(0.0, h);
            self.position += self.speed * tau - 0.5 * deceleration * tau * tau;
            self.speed = stop_speed;
            self.stopped_at = Some(self.position - scenario.settings.initial.position_m);
        } else {
            self.position += self.speed * h - 0.5 * deceleration * h * h;
            self.speed = next;
        }
        self.periods += 1;
    }
}

/// The slip velocity [m/s] in [0, `peak_slip`] at which `contact` gives
/// μ = `mu` at vehicle speed `speed` [m/s] (bisection on the rising branch;
/// 0 for μ ≤ 0).
fn creep_slip(contact: &AxleContact, mu: f64, peak_slip: f64, speed: f64) -> f64 {
    if mu <= 0.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, peak_slip);
    for _ in 0..48 {
        let mid = 0.5 * (lo + hi);
        if contact.mu(mid, speed) < mu {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The most control periods the ideal car is given to stop after the
/// scenario's duration (10⁷: 10⁴ s at 1 ms).
pub(crate) const IDEAL_GUARD_PERIODS: u64 = 10_000_000;

/// The stopping distance \[m\] of the ideal adhesion-limited brake of
/// `scenario`'s car on its track (model §7.1), the yardstick of a run's
/// [`Metrics::stopping_distance_extension`](crate::Metrics): what a run
/// reports as `ideal_stopping_distance_m`, computed on its own. `None` when
/// the ideal car does not reach the stop speed within the scenario's
/// duration plus 10⁷ control periods (a car the rail cannot hold on a
/// downhill).
///
/// ```
/// let s = antislip_sim::Scenario::from_toml(
///     "[initial]\nspeed_m_s = 20.0\n[[track.surface]]\nstart_s = 0.0\npreset = \"wet\"\n\
///      [resistance]\nconstant_n = 0.0\nlinear_n_per_m_s = 0.0\nquadratic_n_per_m2_s2 = 0.0",
///     "<doc>",
/// )?;
/// // Maximum demand on a wet rail: v² = 2·μ*·g·x to the 0.1 m/s stop.
/// let d = 0.0830 * 9.81;
/// let x = antislip_sim::ideal_stopping_distance(&s).expect("stops");
/// assert!((x - (20.0_f64.powi(2) - 0.1_f64.powi(2)) / (2.0 * d)).abs() < 0.5);
/// # Ok::<(), antislip_sim::ScenarioError>(())
/// ```
pub fn ideal_stopping_distance(scenario: &Scenario) -> Option<f64> {
    let raw = &scenario.settings;
    let h = raw.controller.period;
    let periods = (raw.simulation.duration_s / h).round() as u64 + IDEAL_GUARD_PERIODS;
    let mut ideal = IdealBrake::new(scenario);
    for _ in 0..periods {
        ideal.advance(scenario, h, raw.simulation.stop_speed_m_s);
        if ideal.stopped_at.is_some() {
            break;
        }
    }
    ideal.stopped_at
}
