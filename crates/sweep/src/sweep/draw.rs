//! Random variables of a sweep: their distributions and the per-variable
//! random stream of each replication.

use rand::{RngExt as _, SeedableRng};
use rand_distr::{Distribution as _, Normal};
use rand_pcg::Pcg64Mcg;

use super::Cell;

/// The distribution of one random variable (`[random]` in a sweep file).
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Uniform on [low, high) (`distribution = "uniform"`, `low`, `high`;
    /// low < high, both finite).
    Uniform {
        /// Lower bound, in the key's unit.
        low: f64,
        /// Upper bound (excluded), in the key's unit.
        high: f64,
    },
    /// Gaussian (`distribution = "normal"`, `mean`, `std`; std ≥ 0). A draw
    /// outside the key's valid range gives a failed row, not an error of
    /// the sweep.
    Normal {
        /// Mean, in the key's unit.
        mean: f64,
        /// Standard deviation, in the key's unit.
        std: f64,
    },
    /// Log-uniform on [low, high] (`distribution = "log-uniform"`, `low`,
    /// `high`; 0 < low < high): ln x uniform on [ln low, ln high).
    LogUniform {
        /// Lower bound (> 0), in the key's unit.
        low: f64,
        /// Upper bound, in the key's unit.
        high: f64,
    },
    /// One of `values`, each equally likely (`distribution = "choice"`,
    /// `values = [...]`, all of one type).
    Choice {
        /// The values, as the file gives them.
        values: Vec<Cell>,
    },
}

impl Distribution {
    /// One draw from `rng`.
    pub(crate) fn draw(&self, rng: &mut Pcg64Mcg) -> Cell {
        match self {
            Self::Uniform { low, high } => {
                let u: f64 = rng.random();
                Cell::Float(clamp(low + (high - low) * u, *low, *high))
            }
            Self::Normal { mean, std } => Cell::Float(match Normal::new(*mean, *std) {
                Ok(normal) => normal.sample(rng),
                // Validated when the sweep was read: std is finite and >= 0.
                Err(_) => *mean,
            }),
            Self::LogUniform { low, high } => {
                let u: f64 = rng.random();
                let x = low * libm::exp(u * libm::log(high / low));
                Cell::Float(clamp(x, *low, *high))
            }
            Self::Choice { values } => {
                let i = rng.random_range(0..values.len().max(1));
                values.get(i).cloned().unwrap_or(Cell::Int(0))
            }
        }
    }

    /// Checks the parameters; the message names the bad one and its range.
    pub(crate) fn validate(&self) -> Result<(), String> {
        let finite = |name: &str, x: f64| {
            if x.is_finite() {
                Ok(())
            } else {
                Err(format!("`{name}` = {x} must be a finite number"))
            }
        };
        match self {
            Self::Uniform { low, high } => {
                finite("low", *low)?;
                finite("high", *high)?;
                if low < high {
                    Ok(())
                } else {
                    Err(format!("`low` = {low} must be < `high` = {high}"))
                }
            }
            Self::Normal { mean, std } => {
                finite("mean", *mean)?;
                finite("std", *std)?;
                if *std >= 0.0 {
                    Ok(())
                } else {
                    Err(format!("`std` = {std} must be >= 0"))
                }
            }
            Self::LogUniform { low, high } => {
                finite("low", *low)?;
                finite("high", *high)?;
                if 0.0 < *low && low < high {
                    Ok(())
                } else {
                    Err(format!(
                        "`low` = {low} and `high` = {high} must satisfy 0 < low < high"
                    ))
                }
            }
            Self::Choice { values } => {
                if values.is_empty() {
                    Err("`values` is empty: give at least one value".into())
                } else {
                    Ok(())
                }
            }
        }
    }
}

fn clamp(x: f64, low: f64, high: f64) -> f64 {
    x.max(low).min(high)
}

/// SplitMix64's finaliser: a bijection of u64 that mixes every bit.
pub(crate) fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// FNV-1a of `text`: a stable 64-bit hash of a key (std's hasher is not
/// promised to stay the same across Rust releases).
pub(crate) fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The random stream of variable `key` in replication `replication` of a
/// sweep with seed `seed`: a function of these three only.
pub(crate) fn stream(seed: u64, replication: u64, key: &str) -> Pcg64Mcg {
    Pcg64Mcg::seed_from_u64(mix(mix(mix(seed) ^ replication) ^ fnv1a(key)))
}

/// The scenario seed of replication `replication` (below 2⁶³, so it fits
/// a signed 64-bit column and a TOML integer).
pub(crate) fn replication_seed(seed: u64, replication: u64) -> u64 {
    mix(mix(mix(seed) ^ replication) ^ fnv1a("seed")) >> 1
}
