//! What a handle holds: the Rust unit, its last output and whether a panic
//! poisoned it. No allocation here: a handle is one block, boxed by
//! `*_new` or placed in the caller's memory by `*_init`.

use antislip_car::{CarOutput, CarUnit};
use antislip_wsp::{AntiSlipUnit, Scalar, UnitOutput};

use crate::error::{AntislipStatus, Error};
use crate::types::{
    AntislipAxleConfig, AntislipAxleInput, AntislipAxleOutput, AntislipCarConfig, AntislipCarInput,
    AntislipCarOutput,
};

/// A car unit with its last output.
#[derive(Debug, Clone)]
pub(crate) struct CarHandle<T: Scalar> {
    unit: CarUnit<T>,
    last: Option<CarOutput<T>>,
    poisoned: bool,
}

/// The error of a configuration `CarUnit::new` or `AntiSlipUnit::new`
/// refused.
fn refused(error: impl core::fmt::Display) -> Error {
    Error::new(AntislipStatus::InvalidConfig).with(format_args!("{error}"))
}

impl<T: Scalar + Send> CarHandle<T> {
    pub(crate) fn from_rust(config: antislip_car::CarConfig<T>) -> Result<Self, Error> {
        Ok(Self {
            unit: CarUnit::new(config).map_err(refused)?,
            last: None,
            poisoned: false,
        })
    }

    pub(crate) fn new(config: &AntislipCarConfig<T>) -> Result<Self, Error> {
        Self::from_rust(config.rust()?)
    }

    pub(crate) fn update(
        &mut self,
        input: &AntislipCarInput<T>,
    ) -> Result<AntislipCarOutput<T>, Error> {
        if self.poisoned {
            return Err(Error::new(AntislipStatus::Poisoned));
        }
        let input = input.rust()?;
        // Stays set if the update panics (host: caught by the guard).
        self.poisoned = true;
        let out = self.unit.update(&input);
        self.poisoned = false;
        self.last = Some(out);
        Ok(AntislipCarOutput::from_rust(&out))
    }

    pub(crate) fn reset(&mut self) {
        self.unit.reset();
        self.last = None;
        self.poisoned = false;
    }

    fn last(&self) -> Result<&CarOutput<T>, Error> {
        if self.poisoned {
            return Err(Error::new(AntislipStatus::Poisoned));
        }
        self.last
            .as_ref()
            .ok_or_else(|| Error::new(AntislipStatus::NotUpdated))
    }

    pub(crate) fn output(&self) -> Result<AntislipCarOutput<T>, Error> {
        self.last().map(AntislipCarOutput::from_rust)
    }

    pub(crate) fn axle_output(&self, axle: u32) -> Result<AntislipAxleOutput<T>, Error> {
        let n = self.unit.config().axle_count;
        let last = self.last()?;
        match usize::try_from(axle) {
            Ok(i) if i < n => Ok(AntislipAxleOutput::from_rust(&last.units[i])),
            _ => Err(
                Error::new(AntislipStatus::InvalidArgument).with(format_args!(
                    "axle = {axle}: must be below the car's axle_count {n}"
                )),
            ),
        }
    }

    pub(crate) fn axle_count(&self) -> u32 {
        u32::try_from(self.unit.config().axle_count).unwrap_or(0)
    }

    pub(crate) fn period_s(&self) -> T {
        self.unit.config().period_s()
    }
}

/// One axle's anti-slip unit with its last output.
#[derive(Debug, Clone)]
pub(crate) struct AxleHandle<T: Scalar> {
    unit: AntiSlipUnit<T>,
    last: Option<UnitOutput<T>>,
    poisoned: bool,
}

impl<T: Scalar> AxleHandle<T> {
    pub(crate) fn from_rust(config: antislip_wsp::UnitConfig<T>) -> Result<Self, Error> {
        Ok(Self {
            unit: AntiSlipUnit::new(config).map_err(refused)?,
            last: None,
            poisoned: false,
        })
    }

    pub(crate) fn new(config: &AntislipAxleConfig<T>) -> Result<Self, Error> {
        Self::from_rust(config.rust()?)
    }

    pub(crate) fn update(
        &mut self,
        input: &AntislipAxleInput<T>,
    ) -> Result<AntislipAxleOutput<T>, Error> {
        if self.poisoned {
            return Err(Error::new(AntislipStatus::Poisoned));
        }
        self.poisoned = true;
        let out = self.unit.update(&input.rust());
        self.poisoned = false;
        self.last = Some(out);
        Ok(AntislipAxleOutput::from_rust(&out))
    }

    pub(crate) fn reset(&mut self) {
        self.unit.reset();
        self.last = None;
        self.poisoned = false;
    }

    pub(crate) fn output(&self) -> Result<AntislipAxleOutput<T>, Error> {
        if self.poisoned {
            return Err(Error::new(AntislipStatus::Poisoned));
        }
        self.last
            .as_ref()
            .map(AntislipAxleOutput::from_rust)
            .ok_or_else(|| Error::new(AntislipStatus::NotUpdated))
    }
}
