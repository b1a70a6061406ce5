//! Tacho plausibility: the low-reading and frozen-reading rules of
//! [`crate::TachoCheckConfig`], shared by both estimators.

use num_traits::Float;

use crate::config::MAX_AXLES;
use crate::io::AxleFlags;

/// The rules in periods, derived once from the configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TachoLimits<T> {
    /// [m/s]: a reading this far below the estimate is low.
    pub low_m_s: T,
    /// A tacho is flagged after this many consecutive low periods (≥ 1).
    pub low_periods: u32,
    /// A reading equal to its previous one this many times in a row is
    /// frozen (≥ 1).
    pub frozen_periods: u32,
    /// [m/s]: how far a reference must move during a freeze.
    pub frozen_change_m_s: T,
    /// h/(τ + h) [–], τ = frozen time / 4: the step of the low-pass on the
    /// other axles' fastest reading (its noise would otherwise seem to move
    /// it).
    pub others_alpha: T,
}

/// The number of references a frozen reading is compared with: the other
/// axles, the ground speed.
const REFERENCES: usize = 2;

/// One axle's history.
#[derive(Debug, Clone, Copy, PartialEq)]
struct AxleMonitor<T> {
    /// The last usable reading [m/s].
    last: Option<T>,
    /// How many consecutive periods the reading equalled the previous one.
    frozen_periods: u32,
    /// Each reference [m/s] when the current freeze began (or when it
    /// became available during it).
    anchors: [Option<T>; REFERENCES],
    /// A reference has moved by the bound during the current freeze (kept
    /// until the reading changes: the evidence does not go away).
    moved: bool,
    /// The fastest of the other axles' readings that moved, low-passed
    /// [m/s]; `None` when none moved (and the low-pass restarts).
    others: Option<T>,
    /// How many consecutive periods the reading was low.
    low_periods: u32,
}

impl<T> AxleMonitor<T> {
    const fn new() -> Self {
        Self {
            last: None,
            frozen_periods: 0,
            anchors: [None, None],
            moved: false,
            others: None,
            low_periods: 0,
        }
    }
}

/// Every axle's history, and the failure flags of the last period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TachoMonitor<T> {
    axles: [AxleMonitor<T>; MAX_AXLES],
    failed: [AxleFlags; MAX_AXLES],
}

impl<T: Float> TachoMonitor<T> {
    pub(crate) const fn new() -> Self {
        Self {
            axles: [AxleMonitor::new(); MAX_AXLES],
            failed: [AxleFlags::empty(); MAX_AXLES],
        }
    }

    /// Applies both rules to this period's usable readings (`None`: no
    /// reading) of the first `n` axles, and returns each axle's failure
    /// flags ([`AxleFlags::TACHO_LOW`], [`AxleFlags::TACHO_FROZEN`]).
    /// `estimate` is the previous v̂ (`None` before the first one), for the
    /// low rule. It is no reference for the frozen rule: it moves towards the
    /// readings, so it would flag a constant reading it converges to.
    pub(crate) fn check(
        &mut self,
        limits: &TachoLimits<T>,
        readings: &[Option<T>; MAX_AXLES],
        n: usize,
        ground: Option<T>,
        estimate: Option<T>,
    ) -> [AxleFlags; MAX_AXLES] {
        // The freeze counters first: the other-axle reference leaves out
        // axles that are frozen themselves.
        for (monitor, reading) in self.axles.iter_mut().zip(readings).take(n) {
            match *reading {
                Some(y) => {
                    if monitor.last == Some(y) {
                        monitor.frozen_periods = monitor.frozen_periods.saturating_add(1);
                    } else {
                        monitor.frozen_periods = 0;
                        monitor.moved = false;
                    }
                    monitor.last = Some(y);
                }
                None => *monitor = AxleMonitor::new(),
            }
        }
        let mut flags = [AxleFlags::empty(); MAX_AXLES];
        for i in 0..n {
            let Some(y) = readings[i] else {
                continue;
            };
            // The other axles whose reading moved this period (a frozen one is
            // no evidence of motion) and whose tacho has not failed.
            let others = (0..n)
                .filter(|&j| {
                    j != i
                        && !self.failed[j].intersects(AxleFlags::FAILED)
                        && self.axles[j].frozen_periods == 0
                })
                .filter_map(|j| readings[j])
                .fold(None, |best: Option<T>, v| {
                    Some(best.map_or(v, |b| b.max(v)))
                });
            let monitor = &mut self.axles[i];
            monitor.others = others.map(|r| {
                monitor
                    .others
                    .map_or(r, |s| s + limits.others_alpha * (r - s))
            });
            let references = [monitor.others, ground];
            for (anchor, reference) in monitor.anchors.iter_mut().zip(references) {
                match reference {
                    None => *anchor = None,
                    Some(r) => match *anchor {
                        Some(a) if monitor.frozen_periods > 0 => {
                            monitor.moved |= (r - a).abs() >= limits.frozen_change_m_s;
                        }
                        _ => *anchor = Some(r),
                    },
                }
            }
            let frozen = monitor.frozen_periods >= limits.frozen_periods && monitor.moved;
            // Low while another axle is not: when every axle reads low, the
            // estimate is the suspect.
            let low_at = |v: T, y: T| y < v - limits.low_m_s;
            let low = estimate.is_some_and(|v| {
                low_at(v, y) && (0..n).any(|j| j != i && readings[j].is_some_and(|r| !low_at(v, r)))
            });
            monitor.low_periods = if low {
                monitor.low_periods.saturating_add(1)
            } else {
                0
            };
            flags[i].set(AxleFlags::TACHO_FROZEN, frozen);
            flags[i].set(
                AxleFlags::TACHO_LOW,
                monitor.low_periods >= limits.low_periods,
            );
        }
        self.failed = flags;
        flags
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: TachoLimits<f64> = TachoLimits {
        low_m_s: 3.0,
        low_periods: 10,
        frozen_periods: 5,
        frozen_change_m_s: 0.5,
        others_alpha: 1.0,
    };

    fn readings(values: &[f64]) -> [Option<f64>; MAX_AXLES] {
        let mut r = [None; MAX_AXLES];
        for (slot, &v) in r.iter_mut().zip(values) {
            *slot = Some(v);
        }
        r
    }

    #[test]
    fn a_reading_held_while_the_others_fall_is_flagged_and_cleared() {
        let mut m = TachoMonitor::new();
        let mut first_flag = None;
        for k in 0..100 {
            let v = 20.0 - 0.1 * f64::from(k);
            let held = if k < 80 { 20.0 } else { v };
            let flags = m.check(&LIMITS, &readings(&[v, held, v]), 3, None, None);
            assert!(!flags[0].intersects(AxleFlags::FAILED));
            if flags[1].contains(AxleFlags::TACHO_FROZEN) && first_flag.is_none() {
                first_flag = Some(k);
            }
            if k >= 80 {
                assert!(flags[1].is_empty(), "cleared once it moves, {k}");
            }
        }
        // frozen from k = 1 (5 periods at k = 5), others moved 0.5 m/s at k = 5
        assert_eq!(first_flag, Some(5));
    }

    /// The estimate converging to a constant reading does not flag it.
    #[test]
    fn an_estimate_moving_to_a_constant_reading_does_not_flag_it() {
        let mut m = TachoMonitor::new();
        for k in 0..100 {
            let estimate = 10.0 + 0.1 * f64::from(k).min(50.0);
            let flags = m.check(&LIMITS, &readings(&[15.0]), 1, None, Some(estimate));
            assert!(flags[0].is_empty(), "{k}");
        }
    }

    #[test]
    fn a_held_reading_at_a_constant_speed_is_not_flagged() {
        let mut m = TachoMonitor::new();
        for _ in 0..100 {
            let flags = m.check(&LIMITS, &readings(&[20.0, 20.0]), 2, Some(20.0), Some(20.0));
            assert!(flags.iter().all(|f| f.is_empty()));
        }
    }

    #[test]
    fn two_held_readings_do_not_hide_each_other() {
        let mut m = TachoMonitor::new();
        let mut flags = [AxleFlags::empty(); MAX_AXLES];
        for k in 0..50 {
            let v = 20.0 - 0.2 * f64::from(k);
            flags = m.check(&LIMITS, &readings(&[v, 20.0, 19.0, v]), 4, None, None);
        }
        assert!(flags[1].contains(AxleFlags::TACHO_FROZEN));
        assert!(flags[2].contains(AxleFlags::TACHO_FROZEN));
        assert!(flags[0].is_empty() && flags[3].is_empty());
    }

    #[test]
    fn the_ground_speed_reveals_a_single_held_tacho() {
        for ground in [true, false] {
            let mut m = TachoMonitor::new();
            let mut flags = [AxleFlags::empty(); MAX_AXLES];
            for k in 0..20 {
                let v = 20.0 - 0.2 * f64::from(k);
                flags = m.check(&LIMITS, &readings(&[20.0]), 1, ground.then_some(v), Some(v));
            }
            // without the ground speed nothing tells (the estimate does not)
            assert_eq!(flags[0].contains(AxleFlags::TACHO_FROZEN), ground);
        }
    }

    #[test]
    fn a_low_reading_is_flagged_after_its_time_and_cleared_at_once() {
        let mut m = TachoMonitor::new();
        for k in 0..30 {
            let y = if k < 20 {
                0.0
            } else {
                20.0 + 1e-3 * f64::from(k)
            };
            let other = 20.0 - 1e-3 * f64::from(k);
            let flags = m.check(&LIMITS, &readings(&[y, other]), 2, None, Some(20.0));
            let expected = (9..20).contains(&k);
            assert_eq!(flags[0].contains(AxleFlags::TACHO_LOW), expected, "{k}");
            assert!(flags[1].is_empty());
        }
    }

    /// When every axle reads low the estimate is the suspect: none is
    /// flagged.
    #[test]
    fn every_axle_low_flags_none() {
        let mut m = TachoMonitor::new();
        for k in 0..30 {
            let y = 10.0 - 1e-3 * f64::from(k);
            let flags = m.check(&LIMITS, &readings(&[y, y - 0.5]), 2, None, Some(20.0));
            assert!(flags.iter().all(|f| f.is_empty()), "{k}");
        }
    }

    #[test]
    fn a_missing_reading_resets_its_history() {
        let mut m = TachoMonitor::new();
        let mut flags = [AxleFlags::empty(); MAX_AXLES];
        for _ in 0..20 {
            flags = m.check(&LIMITS, &readings(&[1.0, 20.0]), 2, None, Some(20.0));
        }
        assert!(flags[0].contains(AxleFlags::TACHO_LOW));
        let mut missing = readings(&[1.0, 20.0]);
        missing[0] = None;
        let flags = m.check(&LIMITS, &missing, 2, None, Some(20.0));
        assert!(flags[0].is_empty());
        let flags = m.check(&LIMITS, &readings(&[1.0, 20.0]), 2, None, Some(20.0));
        assert!(flags[0].is_empty());
    }
}
