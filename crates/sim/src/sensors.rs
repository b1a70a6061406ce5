//! Sensors (noise, tacho quantisation, delay, faults) and the brake
//! actuator.

use std::collections::VecDeque;

use antislip_adhesion::Real;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;

use crate::faults::{DropoutMode, Faults};
use crate::vehicle::{MAX_AXLES, VehicleState};

/// Sensor settings. All default to an ideal sensor.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Standard deviation of the Gaussian noise on the vehicle speed [m/s].
    pub speed_noise_m_s: f64,
    /// Standard deviation of the Gaussian noise on each wheel speed [rad/s].
    pub wheel_speed_noise_rad_s: f64,
    /// Tacho pulses per wheel revolution; 0 = no quantisation. Real wheel
    /// speed sensors have 60–300 (docs/references.md).
    pub pulses_per_revolution: u32,
    /// Resolution of the timer that stamps tacho edges \[s\] (1 µs).
    pub timer_resolution_s: f64,
    /// Averaging window of the tacho speed \[s\]: edges in the last window
    /// give ω = (edges − 1)·2π/(ppr·span) (period measurement).
    pub tacho_window_s: f64,
    /// Transport delay of every measurement \[s\], rounded to the plant step.
    pub delay_s: f64,
    /// Standard deviation of the noise added to the ideal μ sample [–]
    /// (estimator measurement side "ideal").
    pub ideal_mu_noise: f64,
    /// Standard deviation of the noise added to the ideal v_s sample [m/s].
    pub ideal_slip_noise_m_s: f64,
    /// Whether the car has a longitudinal accelerometer (for the
    /// reference-speed estimator). It reads v̇ + g·sin θ + bias + noise.
    pub accelerometer: bool,
    /// Standard deviation of its noise [m/s²]. Default 0.02 m/s²: a choice
    /// (a MEMS accelerometer behind a 1 ms anti-alias filter).
    pub accelerometer_noise_m_s2: f64,
    /// Its constant bias [m/s²] (0).
    pub accelerometer_bias_m_s2: f64,
    /// Whether the car has a ground-speed sensor (radar, GNSS).
    pub ground_speed: bool,
    /// Standard deviation of its noise [m/s]. Default 0.05 m/s: the
    /// cross-correlated radars' ≈ 0.47 km/h peak error (docs/references.md) taken
    /// as about 3σ.
    pub ground_speed_noise_m_s: f64,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            speed_noise_m_s: 0.0,
            wheel_speed_noise_rad_s: 0.0,
            pulses_per_revolution: 0,
            timer_resolution_s: 1e-6,
            tacho_window_s: 0.016,
            delay_s: 0.0,
            ideal_mu_noise: 0.0,
            ideal_slip_noise_m_s: 0.0,
            accelerometer: false,
            accelerometer_noise_m_s2: 0.02,
            accelerometer_bias_m_s2: 0.0,
            ground_speed: false,
            ground_speed_noise_m_s: 0.05,
        }
    }
}

/// One reading of every sensor.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measured {
    /// Measured vehicle speed [m/s] (the paper's "measured v", the ideal
    /// speed source).
    pub speed: f64,
    /// Each axle's tacho ω̃_i [rad/s] (the first n are used).
    pub wheel_speeds: [f64; MAX_AXLES],
    /// The accelerometer reading [m/s²], on a car that has one.
    pub acceleration: Option<f64>,
    /// The ground-speed reading [m/s], on a car that has the sensor, while
    /// it works.
    pub ground_speed: Option<f64>,
}

/// The true state the sensors see at one plant step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Seen {
    state: VehicleState,
    /// v̇ over the step [m/s²].
    acceleration: f64,
    /// sin θ under the car [–].
    grade_sin: f64,
}

/// One axle's tacho: its wheel angle and edge times.
#[derive(Debug, Clone, Default)]
struct Tacho {
    /// Wheel angle [rad] integrated since the start.
    angle: f64,
    edges_seen: u64,
    /// Edge times [s], newest last.
    edges: VecDeque<f64>,
    /// The last reading before a "hold" dropout [rad/s].
    last_reading: f64,
}

/// The sensor model: it sees every plant step (for the tacho edges and the
/// delay line) and answers readings when asked.
#[derive(Debug, Clone)]
pub struct Sensors {
    config: SensorConfig,
    rng: Pcg64Mcg,
    speed_noise: Option<Normal<f64>>,
    wheel_noise: Option<Normal<f64>>,
    accelerometer_noise: Option<Normal<f64>>,
    ground_speed_noise: Option<Normal<f64>>,
    axles: usize,
    gravity: f64,
    /// True states of the last `delay` plant steps, newest last.
    history: VecDeque<(f64, Seen)>,
    delay_steps: usize,
    tachos: Vec<Tacho>,
    /// The last accelerometer reading, for a stuck accelerometer.
    last_acceleration: Option<f64>,
}

impl Sensors {
    /// A sensor model of `axles` tachos for plant step `dt` \[s\] and gravity
    /// `gravity` [m/s²], seeded with `seed`. The config is validated by the
    /// scenario.
    pub fn new(config: SensorConfig, axles: usize, gravity: f64, dt: f64, seed: u64) -> Self {
        let normal = |std: f64| (std > 0.0).then(|| Normal::new(0.0, std).ok()).flatten();
        let delay_steps = (config.delay_s / dt).round() as usize;
        Self {
            config,
            rng: Pcg64Mcg::seed_from_u64(seed),
            speed_noise: normal(config.speed_noise_m_s),
            wheel_noise: normal(config.wheel_speed_noise_rad_s),
            accelerometer_noise: normal(config.accelerometer_noise_m_s2),
            ground_speed_noise: normal(config.ground_speed_noise_m_s),
            axles,
            gravity,
            history: VecDeque::with_capacity(delay_steps + 1),
            delay_steps,
            tachos: vec![Tacho::default(); axles],
            last_acceleration: None,
        }
    }

    /// Feeds the true state after a plant step ending at time `t` \[s\] of
    /// length `dt` \[s\], with the step's acceleration v̇ [m/s²] and sin θ of
    /// the track under the car.
    pub fn observe(
        &mut self,
        t: f64,
        dt: f64,
        state: &VehicleState,
        acceleration: f64,
        grade_sin: f64,
    ) {
        self.history.push_back((
            t,
            Seen {
                state: *state,
                acceleration,
                grade_sin,
            },
        ));
        while self.history.len() > self.delay_steps + 1 {
            self.history.pop_front();
        }
        let ppr = self.config.pulses_per_revolution;
        if ppr == 0 {
            return;
        }
        let pitch = 2.0 * core::f64::consts::PI / f64::from(ppr);
        let tick = self.config.timer_resolution_s;
        let horizon = t - self.config.tacho_window_s - self.config.delay_s - 1.0;
        for (tacho, &omega) in self.tachos.iter_mut().zip(&state.wheel_speeds) {
            tacho.angle += omega * dt;
            let count = (tacho.angle / pitch) as u64;
            while tacho.edges_seen < count {
                tacho.edges_seen += 1;
                // Interpolate the edge time inside the step, then stamp it
                // with the timer's resolution.
                let behind = (tacho.angle - tacho.edges_seen as f64 * pitch) / omega.max(1e-9);
                let exact = t - behind.clamp(0.0, dt);
                let stamped = if tick > 0.0 {
                    (exact / tick).floor() * tick
                } else {
                    exact
                };
                tacho.edges.push_back(stamped);
            }
            while tacho.edges.len() > 2 && tacho.edges.front().is_some_and(|&e| e < horizon) {
                tacho.edges.pop_front();
            }
        }
    }

    fn delayed(&self) -> Seen {
        self.history.front().map(|&(_, s)| s).unwrap_or_default()
    }

    /// The true (delayed) state the sensors see now.
    pub fn delayed_truth(&self) -> VehicleState {
        self.delayed().state
    }

    /// A reading at time `t` \[s\]: delayed, quantised, noisy and faulty as
    /// configured. The random stream is drawn in a fixed order whatever the
    /// faults (vehicle speed, each axle's wheel speed, accelerometer, ground
    /// speed), so a fault changes only what it touches.
    pub fn read(&mut self, t: f64, faults: &Faults) -> Measured {
        let seen = self.delayed();
        let truth = seen.state;
        let seen_at = t - self.config.delay_s;
        let mut out = Measured {
            speed: truth.speed,
            ..Measured::default()
        };
        if let Some(n) = self.speed_noise {
            out.speed += n.sample(&mut self.rng);
        }
        for i in 0..self.axles {
            let mut omega = if self.config.pulses_per_revolution > 0 {
                self.tacho_speed(i, seen_at)
            } else {
                truth.wheel_speeds[i]
            };
            if let Some(n) = self.wheel_noise {
                omega += n.sample(&mut self.rng);
            }
            let reading = omega.max(0.0);
            let tacho = &mut self.tachos[i];
            out.wheel_speeds[i] = match faults.tacho(i, t) {
                None => {
                    tacho.last_reading = reading;
                    reading
                }
                Some(DropoutMode::Zero) => 0.0,
                Some(DropoutMode::Hold) => tacho.last_reading,
            };
        }
        if self.config.accelerometer {
            let mut a = seen.acceleration
                + self.gravity * seen.grade_sin
                + self.config.accelerometer_bias_m_s2
                + faults.accelerometer_bias(t);
            if let Some(n) = self.accelerometer_noise {
                a += n.sample(&mut self.rng);
            }
            let reading = match (faults.accelerometer_stuck(t), self.last_acceleration) {
                (true, Some(held)) => held,
                _ => a,
            };
            self.last_acceleration = Some(reading);
            out.acceleration = Some(reading);
        }
        if self.config.ground_speed {
            let mut v = truth.speed;
            if let Some(n) = self.ground_speed_noise {
                v += n.sample(&mut self.rng);
            }
            out.ground_speed = (!faults.ground_speed_out(t)).then_some(v.max(0.0));
        }
        out
    }

    /// Period measurement of axle `i` from the edges up to time `t`: the
    /// pulses between the first edge inside the window and the last edge,
    /// over the time between them; bounded by one pitch over the time since
    /// the last edge (a wheel slowing down or locked).
    fn tacho_speed(&self, i: usize, t: f64) -> f64 {
        let pitch = 2.0 * core::f64::consts::PI / f64::from(self.config.pulses_per_revolution);
        let edges = &self.tachos[i].edges;
        // Edges are in time order: those up to `t` form a prefix.
        let n = edges.partition_point(|&e| e <= t);
        if n < 2 {
            return 0.0;
        }
        let last = edges[n - 1];
        let window_start = t - self.config.tacho_window_s;
        let first = edges.partition_point(|&e| e < window_start).min(n - 2);
        let span = last - edges[first];
        let pulses = (n - 1 - first) as f64;
        let mut omega = if span > 0.0 {
            pulses * pitch / span
        } else {
            0.0
        };
        let since = t - last;
        if since > 0.0 && pitch / since < omega {
            omega = pitch / since;
        }
        omega
    }

    /// A Gaussian draw of standard deviation `std` from the same seeded
    /// stream (the ideal measurement's noise); 0 without noise.
    pub fn gaussian(&mut self, std: f64) -> f64 {
        gaussian(&mut self.rng, std)
    }
}

/// One draw of N(0, std²) from `rng`; 0 (and nothing drawn) unless
/// `std` > 0.
pub(crate) fn gaussian(rng: &mut Pcg64Mcg, std: f64) -> f64 {
    match Normal::new(0.0, std) {
        Ok(n) if std > 0.0 => n.sample(rng),
        _ => 0.0,
    }
}

/// The brake actuator between commanded and applied torque: a first-order
/// lag and a rate limit, integrated exactly per plant step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorConfig {
    /// Time constant of the first-order lag \[s\]; 0 = none. Car ABS models
    /// use 0.01–0.02 s; pneumatic brake cylinders are far slower
    /// (EN 14531: 1 s rise), wheel-slide dump valves faster (docs/references.md).
    pub time_constant_s: f64,
    /// Largest rate of change of the applied torque [N·m/s]; 0 = unlimited.
    pub rate_limit_n_m_per_s: f64,
}

impl Default for ActuatorConfig {
    fn default() -> Self {
        Self {
            time_constant_s: 0.0,
            rate_limit_n_m_per_s: 0.0,
        }
    }
}

/// The actuator state: the applied torque [N·m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    config: ActuatorConfig,
    applied: f64,
}

impl Actuator {
    /// An actuator at rest with applied torque `initial` [N·m].
    pub fn new(config: ActuatorConfig, initial: f64) -> Self {
        Self {
            config,
            applied: initial,
        }
    }

    /// The applied torque [N·m].
    pub fn applied(&self) -> f64 {
        self.applied
    }

    /// Advances by `dt` \[s\] towards `command` [N·m]; returns the applied torque.
    pub fn update(&mut self, command: f64, dt: f64) -> f64 {
        let tau = self.config.time_constant_s;
        let target = if tau > 0.0 {
            self.applied + (command - self.applied) * (1.0 - Real::exp(-dt / tau))
        } else {
            command
        };
        let rate = self.config.rate_limit_n_m_per_s;
        let step = target - self.applied;
        self.applied += if rate > 0.0 {
            step.clamp(-rate * dt, rate * dt)
        } else {
            step
        };
        self.applied
    }
}
