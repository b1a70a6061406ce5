//! Adhesion recovery along the car, the "cleaning effect" (model §9): axles
//! that slide dissipate friction work on the rail, which raises the
//! adhesion the following axles find there.
//!
//! This is this project's modelling assumption after Allotta, Meli,
//! Ridolfi and Rindi (Tribology International, 2014), whose equations are
//! not at hand: each sliding axle dissipates F_a·v_s [W], i.e.
//! q = F_a·v_s/v [J/m] of friction work per metre of rail; q(p) is kept on
//! a grid along the track, and an axle at p sees
//! μ(v_s) = μ_surface(p)(v_s)·(1 + g_max·(1 − e^(−q(p)/q₀))), never above the
//! dry rail's curve. g_max = 0 (the default) turns it off.
//!
//! q(p) an axle sees is the work the *other* axles left at p: those ahead
//! of it, the only ones that have passed p. Its own work does not clean
//! the rail under itself (before this rule, with the work kept per 0.5 m
//! cell, the leading axle read back the work it was depositing in its
//! current cell and reached the full gain 1 + g_max on a rail no axle had
//! passed).

use antislip_adhesion::Real;
use serde::{Deserialize, Serialize};

use crate::vehicle::MAX_AXLES;

/// Settings of the cleaning effect (`[cleaning]`). Both numbers are
/// assumptions to be fitted to measurements (none are at hand here).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CleaningConfig {
    /// g_max [–], ≥ 0: the largest relative rise of the adhesion on a rail
    /// that sliding axles have worked; 0 = off (the default).
    pub gain_max: f64,
    /// q₀ [J/m], > 0: the friction work per metre of rail that gives
    /// 1 − 1/e of the largest rise. Default 1000 J/m: a 4 kN creep force at
    /// 5 m/s of slip and 20 m/s (a sliding axle on a low-adhesion rail)
    /// deposits 1000 J per metre. A choice.
    pub work_scale_j_per_m: f64,
    /// Length of a cell of the grid along the track \[m\], > 0. Default
    /// 0.5 m: longer than an axle travels in a control period at 150 m/s
    /// (0.15 m at 1 ms), short against the axle spacing.
    pub cell_m: f64,
}

impl Default for CleaningConfig {
    fn default() -> Self {
        Self {
            gain_max: 0.0,
            work_scale_j_per_m: 1000.0,
            cell_m: 0.5,
        }
    }
}

impl CleaningConfig {
    /// Whether the effect is on.
    pub fn is_on(&self) -> bool {
        self.gain_max > 0.0
    }

    /// Checks the settings; the error is the field and what to change.
    ///
    /// # Errors
    /// The field and its range.
    pub fn validate(&self) -> Result<(), (String, String)> {
        if !(self.gain_max.is_finite() && self.gain_max >= 0.0) {
            return Err((
                "gain_max".into(),
                format!("{} is out of range: it must be >= 0", self.gain_max),
            ));
        }
        for (key, value) in [
            ("work_scale_j_per_m", self.work_scale_j_per_m),
            ("cell_m", self.cell_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err((
                    key.into(),
                    format!("{value} is out of range: it must be > 0"),
                ));
            }
        }
        Ok(())
    }
}

/// The friction work deposited on the rail, per cell of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct RailCleaning {
    config: CleaningConfig,
    /// Position of the first cell's start [m].
    origin: f64,
    /// q per cell [J/m], by the axle that left it.
    work: Vec<[f64; MAX_AXLES]>,
}

impl RailCleaning {
    /// An unworked rail from `origin` \[m\] on.
    pub fn new(config: CleaningConfig, origin: f64) -> Self {
        Self {
            config,
            origin,
            work: Vec::new(),
        }
    }

    fn cell(&self, position: f64) -> Option<usize> {
        let c = ((position - self.origin) / self.config.cell_m).floor();
        (c >= 0.0 && c.is_finite()).then_some(c as usize)
    }

    /// q(p) [J/m] at `position` \[m\]: the work every axle left there.
    pub fn work_at(&self, position: f64) -> f64 {
        self.work_by_others(position, MAX_AXLES)
    }

    /// q(p) [J/m] at `position` \[m\] left by the axles other than `axle`
    /// (counting from 0; `MAX_AXLES` or more: every axle).
    pub fn work_by_others(&self, position: f64, axle: usize) -> f64 {
        self.cell(position)
            .and_then(|c| self.work.get(c))
            .map_or(0.0, |by_axle| {
                by_axle
                    .iter()
                    .enumerate()
                    .filter(|&(k, _)| k != axle)
                    .map(|(_, q)| q)
                    .sum()
            })
    }

    /// 1 + g_max·(1 − e^(−q/q₀)) [–] for the work q [J/m].
    fn gain(&self, q: f64) -> f64 {
        if !self.config.is_on() {
            return 1.0;
        }
        1.0 + self.config.gain_max * (1.0 - Real::exp(-q / self.config.work_scale_j_per_m))
    }

    /// 1 + g_max·(1 − e^(−q(p)/q₀)) [–] at `position` \[m\] with the work of
    /// every axle (what a following train would find).
    pub fn gain_at(&self, position: f64) -> f64 {
        self.gain(self.work_at(position))
    }

    /// The gain [–] axle `axle` sees at `position` \[m\]: of the work the
    /// other axles left there, not its own.
    pub fn gain_for(&self, axle: usize, position: f64) -> f64 {
        self.gain(self.work_by_others(position, axle))
    }

    /// Axle `axle` (counting from 0, below `MAX_AXLES`) at `position` \[m\]
    /// dissipated `energy_j` \[J\] of friction work (F_a·|v_s|·h over a
    /// control period h): spread over its cell, that is energy/cell [J/m],
    /// which over the periods the axle needs to cross the cell adds up to
    /// F_a·|v_s|/v.
    pub fn deposit(&mut self, position: f64, axle: usize, energy_j: f64) {
        if !self.config.is_on() || energy_j.is_nan() || energy_j <= 0.0 || axle >= MAX_AXLES {
            return;
        }
        let Some(c) = self.cell(position) else { return };
        if c >= self.work.len() {
            self.work.resize(c + 1, [0.0; MAX_AXLES]);
        }
        self.work[c][axle] += energy_j / self.config.cell_m;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_work_per_metre_of_a_steady_sliding_axle_is_force_times_slip_over_speed() {
        let config = CleaningConfig {
            gain_max: 0.5,
            ..CleaningConfig::default()
        };
        let mut rail = RailCleaning::new(config, 0.0);
        // F = 4 kN at v_s = 5 m/s, v = 20 m/s, h = 1 ms over 10 m.
        let (force, slip, speed, h) = (4000.0, 5.0, 20.0, 1e-3);
        let mut x = 0.0;
        while x < 10.0 {
            rail.deposit(x, 0, force * slip * h);
            x += speed * h;
        }
        for p in [1.2, 4.7, 8.9] {
            let q = rail.work_at(p);
            assert!((q - force * slip / speed).abs() < 0.03 * q, "{p}: {q}");
        }
        // q = q₀ gives 1 − 1/e of g_max.
        let g = rail.gain_at(5.0);
        assert!(
            (g - (1.0 + 0.5 * (1.0 - Real::exp(-1.0_f64)))).abs() < 0.02,
            "{g}"
        );
        assert_eq!(rail.gain_at(50.0), 1.0);
        assert_eq!(rail.gain_at(-1.0), 1.0);
        // The axles behind see it; the axle that left it does not.
        assert_eq!(rail.gain_for(1, 5.0), g);
        assert_eq!(rail.gain_for(0, 5.0), 1.0);
        // A second axle's work adds to the first's for a third.
        rail.deposit(5.0, 1, 1000.0 * 0.5);
        let q = rail.work_at(5.0);
        assert!((rail.work_by_others(5.0, 2) - q).abs() < 1e-12);
        assert!((rail.work_by_others(5.0, 1) - (q - 1000.0)).abs() < 1e-9);
        assert!(rail.gain_for(2, 5.0) > g);
    }

    #[test]
    fn off_by_default() {
        let mut rail = RailCleaning::new(CleaningConfig::default(), 0.0);
        rail.deposit(1.0, 0, 1e6);
        assert_eq!(rail.gain_at(1.0), 1.0);
        assert!(CleaningConfig::default().validate().is_ok());
        let bad = CleaningConfig {
            cell_m: 0.0,
            ..CleaningConfig::default()
        };
        assert_eq!(bad.validate().unwrap_err().0, "cell_m");
    }
}
