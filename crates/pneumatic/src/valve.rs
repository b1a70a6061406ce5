//! The three states of a wheel-slide-protection valve pair.

use core::fmt;

/// What the WSP valves of one cylinder do during a period (model §11).
///
/// A WSP valve unit has a holding valve (closes the supply from the
/// distributor or relay valve to the cylinder) and a vent (dump) valve
/// (opens the cylinder to atmosphere). De-energised, both let the cylinder
/// follow the brake demand: that is [`ValveState::Apply`], the fail-safe
/// state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum ValveState {
    /// The cylinder is connected to the demand pressure p_c:
    /// ṗ = (p_c − p)/τ_a. Both valves de-energised; the fail-safe state.
    #[default]
    Apply,
    /// The cylinder is shut off: ṗ = 0.
    Hold,
    /// The cylinder vents to atmosphere: ṗ = −p/τ_v.
    Vent,
}

impl ValveState {
    /// Every state.
    pub const ALL: [Self; 3] = [Self::Apply, Self::Hold, Self::Vent];

    /// The name used in configuration files and logs.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Apply => "apply",
            Self::Hold => "hold",
            Self::Vent => "vent",
        }
    }
}

impl fmt::Display for ValveState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
