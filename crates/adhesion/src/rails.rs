use crate::{ParameterError, Polach, PolachParams, Real};

/// Rails calibrated to published adhesion measurements, as Polach
/// parameter sets ([`PolachParams`]): speed-dependent (the Polach creepage
/// grows with w/V, so a peak falls with the vehicle speed) and with a
/// sliding floor μ0·A. The paper's Table 1 curves stay in [`crate::Preset`];
/// these are for comparing strategies on measured rails.
///
/// Every number below was read as cited in reviews, not in the primary
/// measurement (second-hand): Lewis et al. 2018 (Proc IMechE F 232(1)),
/// Trummer et al. 2017 (Tribol. Int. 109), Ishizaka, Lewis & Lewis 2017
/// (Wear 378–379). How each set was fitted is this project's work:
///
/// - unless said otherwise a set is the Open Rails mapping
///   [`PolachParams::from_mu0`] with μ0 chosen so that the peak at
///   **50 km/h** (a mid speed of a metro stop from 80 km/h; a choice) is the
///   cited value; the peak then changes by a few per cent between 10 and
///   100 km/h;
/// - the contact stiffness is [`crate::DEFAULT_STIFFNESS`] (the paper's
///   8000 kg wheelset).
///
/// | rail | cited | fitted peak (10 / 50 / 100 km/h) |
/// |---|---|---|
/// | `dry` | ≈ 0.30 | 0.330 / 0.300 / 0.281 |
/// | `wet` | ≈ 0.20 low speed → 0.10–0.16 at 100 km/h | 0.229 / 0.162 / 0.138 (0.200 at 20 km/h) |
/// | `damp` | wet-level peak, ≈ 0.06 at 60–90 % creep | 0.223 / 0.166 / 0.141 (0.200 at 20 km/h) |
/// | `leaves-dry` | ≈ 0.06 | 0.063 / 0.060 / 0.058 |
/// | `leaves-wet` | 0.03–0.04 | 0.036 / 0.035 / 0.034 |
/// | `extreme` | ≈ 0.02 | 0.021 / 0.020 / 0.020 |
/// | `uk-medium-low` | 0.10–0.15 (class) | 0.134 / 0.125 / 0.119 |
/// | `uk-low` | 0.05–0.10 (class) | 0.079 / 0.075 / 0.072 |
/// | `uk-exceptionally-low` | 0.02–0.05 (class) | 0.036 / 0.035 / 0.034 |
///
/// The UK research classes are the programme's low and extremely-low
/// adhesion bands, labelled as such: a class is a band, its rail the
/// band's centre at 50 km/h.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
#[non_exhaustive]
pub enum MeasuredRail {
    /// Dry rail, peak ≈ 0.30: the UK network average ≈ 0.3 (range
    /// 0.04–0.55; BR 1973, cited in Lewis et al. 2018). μ0 = 0.358 (Open
    /// Rails mapping): 0.300 at 50 km/h.
    Dry,
    /// Wet rail with a peak falling with speed: 0.25 at low speed
    /// (locomotive) and 0.10–0.16 at 100 km/h on a full-scale roller rig
    /// (Zhang et al. 2002, Wear 253; both cited in the reviews above).
    /// Fitted with Polach's wet reduction factors kA = 0.3, kS = 0.1 and
    /// A = 0.4 to 0.200 at 20 km/h and as low as possible at 100 km/h:
    /// μ0 = 0.3465, B = 5.7 s/m give 0.138 at 100 km/h — inside the
    /// measured 0.10–0.16, above the ≈ 0.12 of the issue: the Polach form
    /// does not fall further with a physical optimum (B → 10 s/m reaches
    /// only 0.125 with an optimum at 0.09 m/s).
    Wet,
    /// Damp rail (a full-scale tram-wheel rig with 25 µL/s of water,
    /// Buckley-Johnstone et al. 2020, Tribol. Int. 141, cited in the
    /// reviews): a peak near the wet level, collapsing to ≈ 0.06 at 60–90 %
    /// creep. Fitted at 20 km/h (a tram rig's speed, a choice): μ0 = 0.30,
    /// A = 0.2, B = 2.2 s/m, kA = 0.3, kS = 0.1: peak 0.200, μ = 0.060 at
    /// 60 % and 90 % creep.
    Damp,
    /// Leaves, dry: field mean 0.06 (locomotive; cited in the reviews).
    /// μ0 = 0.0654.
    LeavesDry,
    /// Leaves, wet: field mean 0.04, 0.03–0.04 (cited in the reviews); the
    /// middle 0.035. μ0 = 0.0374.
    LeavesWet,
    /// Extreme: as low as 0.02 (BR 1973, cited in the reviews). μ0 = 0.021.
    Extreme,
    /// UK research class "medium low", 0.10–0.15 (Vasić et al., cited in
    /// Ishizaka 2017); the band's centre 0.125. μ0 = 0.1416.
    UkMediumLow,
    /// UK research class "low", 0.05–0.10 (Vasić et al., cited in Ishizaka
    /// 2017): the programme's low-adhesion band; centre 0.075. μ0 = 0.0826.
    UkLow,
    /// UK research class "exceptionally low", 0.02–0.05 (Vasić et al.,
    /// cited in Ishizaka 2017): the programme's extremely-low band; centre
    /// 0.035. μ0 = 0.0374.
    UkExceptionallyLow,
}

impl MeasuredRail {
    /// Every calibrated rail, in declaration order.
    pub const ALL: [MeasuredRail; 9] = [
        MeasuredRail::Dry,
        MeasuredRail::Wet,
        MeasuredRail::Damp,
        MeasuredRail::LeavesDry,
        MeasuredRail::LeavesWet,
        MeasuredRail::Extreme,
        MeasuredRail::UkMediumLow,
        MeasuredRail::UkLow,
        MeasuredRail::UkExceptionallyLow,
    ];

    /// The name scenario files use (`polach = "measured-wet"` …): the
    /// variant in kebab case after `measured-`.
    pub const fn name(self) -> &'static str {
        match self {
            MeasuredRail::Dry => "measured-dry",
            MeasuredRail::Wet => "measured-wet",
            MeasuredRail::Damp => "measured-damp",
            MeasuredRail::LeavesDry => "measured-leaves-dry",
            MeasuredRail::LeavesWet => "measured-leaves-wet",
            MeasuredRail::Extreme => "measured-extreme",
            MeasuredRail::UkMediumLow => "uk-medium-low",
            MeasuredRail::UkLow => "uk-low",
            MeasuredRail::UkExceptionallyLow => "uk-exceptionally-low",
        }
    }

    /// The rail called `name`, or `None`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.name() == name)
    }

    /// The cited adhesion level [–] the rail is fitted to, and the vehicle
    /// speed [m/s] at which its peak equals it.
    pub const fn target(self) -> (f64, f64) {
        const KMH_20: f64 = 20.0 / 3.6;
        const KMH_50: f64 = 50.0 / 3.6;
        match self {
            MeasuredRail::Dry => (0.30, KMH_50),
            MeasuredRail::Wet | MeasuredRail::Damp => (0.20, KMH_20),
            MeasuredRail::LeavesDry => (0.06, KMH_50),
            MeasuredRail::LeavesWet | MeasuredRail::UkExceptionallyLow => (0.035, KMH_50),
            MeasuredRail::Extreme => (0.02, KMH_50),
            MeasuredRail::UkMediumLow => (0.125, KMH_50),
            MeasuredRail::UkLow => (0.075, KMH_50),
        }
    }

    /// The Polach parameters.
    pub fn params(self) -> PolachParams {
        let fitted = |mu0, ratio_infinite, decay| PolachParams {
            mu0,
            ratio_infinite,
            decay,
            k_adhesion: 0.3,
            k_slip: 0.1,
            ..PolachParams::WET
        };
        match self {
            MeasuredRail::Dry => PolachParams::from_mu0(0.358),
            MeasuredRail::Wet => fitted(0.3465, 0.4, 5.7),
            MeasuredRail::Damp => fitted(0.30, 0.2, 2.2),
            MeasuredRail::LeavesDry => PolachParams::from_mu0(0.0654),
            MeasuredRail::LeavesWet | MeasuredRail::UkExceptionallyLow => {
                PolachParams::from_mu0(0.0374)
            }
            MeasuredRail::Extreme => PolachParams::from_mu0(0.021),
            MeasuredRail::UkMediumLow => PolachParams::from_mu0(0.1416),
            MeasuredRail::UkLow => PolachParams::from_mu0(0.0826),
        }
    }

    /// The validated model in precision `T`.
    ///
    /// # Errors
    /// Never for these sets (tested); the `Result` is [`Polach::new`]'s.
    pub fn model<T: Real>(self) -> Result<Polach<T>, ParameterError> {
        Polach::new(self.params())
    }
}

impl core::fmt::Display for MeasuredRail {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}
