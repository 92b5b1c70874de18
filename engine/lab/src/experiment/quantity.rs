//! The names of what an experiment measures, as types: the metrics a point keeps in
//! `results.json` ([`Metric`]), what a figure can plot of a point ([`Quantity`], one or one per
//! channel: [`Plotted`]) and what a time-series figure draws ([`SeriesKind`]). A declaration's
//! figure names are parsed into these when it loads, with errors that list the allowed names; the
//! metrics are written and read through them, so a name exists in one place.

use std::fmt;
use std::str::FromStr;

use crate::calibration::Group;

/// A channel of the triaxial accelerometer (and the axis of the sensitivity matrix's column).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Channel {
    /// x.
    X,
    /// y.
    Y,
    /// z.
    Z,
}

impl Channel {
    /// x, y, z: the channels in the sensor's order.
    pub const ALL: [Channel; 3] = [Channel::X, Channel::Y, Channel::Z];

    /// The channel's name in metrics and motions: `x`, `y` or `z`.
    pub fn name(self) -> &'static str {
        match self {
            Channel::X => "x",
            Channel::Y => "y",
            Channel::Z => "z",
        }
    }

    /// Its index in the sensor's order (x 0, y 1, z 2).
    pub fn index(self) -> usize {
        match self {
            Channel::X => 0,
            Channel::Y => 1,
            Channel::Z => 2,
        }
    }

    /// The channel named `name` (`x`, `y` or `z`), as a motion's `axis` names a translation.
    pub fn of_name(name: &str) -> Option<Channel> {
        Channel::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// A scalar metric of one point, as `results.json` keeps it: the name carries the unit (`_m`,
/// `_rad`, `_v_per_m_s2`, `_m_s2`) or says it is a fraction (`_ratio`, `_relative`). What each
/// is: `point_metrics` (the report module).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Metric {
    /// `peak_error_max_m`: the worst slider's peak following error (m).
    PeakErrorMax,
    /// `rms_error_max_m`: the worst slider's RMS following error (m).
    RmsErrorMax,
    /// `peak_error_mean_m`: the six sliders' mean peak following error (m).
    PeakErrorMean,
    /// `rms_error_mean_m`: the six sliders' mean RMS following error (m).
    RmsErrorMean,
    /// `harmonic_distortion_ratio`: eq. 30, from the interferometer.
    HarmonicDistortion,
    /// `transverse_ratio`: eq. 29, the accelerometer's channels decoupled.
    Transverse,
    /// `raw_transverse_ratio`: each channel over its own diagonal.
    RawTransverse,
    /// `sensitivity_v_per_m_s2`: ISO 16063-11 method 3 on the main channel.
    Sensitivity,
    /// `sensitivity_phase_rad`: its phase.
    SensitivityPhase,
    /// `sensitivity_expanded_uncertainty_v_per_m_s2`: the budget's U (k = 2).
    SensitivityExpandedUncertainty,
    /// `sensitivity_phase_expanded_uncertainty_rad`: the phase's U (k = 2).
    SensitivityPhaseExpandedUncertainty,
    /// `type_a_expanded_uncertainty_v_per_m_s2`: the repeats' type A part.
    TypeAExpandedUncertainty,
    /// `type_a_phase_expanded_uncertainty_rad`: the phase's type A part.
    TypeAPhaseExpandedUncertainty,
    /// `corrected_sensitivity_v_per_m_s2`: the sensitivity with the budget's corrections.
    CorrectedSensitivity,
    /// `corrected_phase_rad`: its phase.
    CorrectedPhase,
    /// `mc_sensitivity_u_v_per_m_s2`: the Monte Carlo standard uncertainty.
    McSensitivityU,
    /// `mc_sensitivity_low_v_per_m_s2`: the low end of the Monte Carlo 95 % interval.
    McSensitivityLow,
    /// `mc_sensitivity_high_v_per_m_s2`: its high end.
    McSensitivityHigh,
    /// `mc_phase_u_rad`: the phase's Monte Carlo standard uncertainty.
    McPhaseU,
    /// `mc_phase_low_rad`: the low end of the phase's 95 % interval.
    McPhaseLow,
    /// `mc_phase_high_rad`: its high end.
    McPhaseHigh,
    /// `budget_<g>_relative`: a budget group's relative standard uncertainty.
    BudgetRelative(Group),
    /// `budget_<g>_phase_rad`: its phase's.
    BudgetPhase(Group),
    /// `correction_relative`: the corrected sensitivity over the raw one, less 1.
    Correction,
    /// `tilt_model_error_rad_per_m`: the tilt model's error per metre of motion.
    TiltModelError,
    /// `noise_ratio`: the fit's residual over the fundamental (RMS).
    Noise,
    /// `acceleration_amplitude_m_s2`: the main axis's acceleration amplitude.
    AccelerationAmplitude,
    /// `true_sensitivity_v_per_m_s2`: the configured sensor's.
    TrueSensitivity,
    /// `true_phase_rad`: the configured sensor's phase.
    TruePhase,
    /// `column_<c>_re_v_per_m_s2`: channel c's term of the excitation's matrix column, real part.
    ColumnRe(Channel),
    /// `column_<c>_im_v_per_m_s2`: its imaginary part.
    ColumnIm(Channel),
    /// `column_<c>_expanded_uncertainty_v_per_m_s2`: its U (k = 2).
    ColumnExpandedUncertainty(Channel),
    /// `true_column_<c>_re_v_per_m_s2`: the configured sensor's term, real part.
    TrueColumnRe(Channel),
    /// `true_column_<c>_im_v_per_m_s2`: its imaginary part.
    TrueColumnIm(Channel),
}

/// The metric names of earlier results schemas and the names they have now.
pub const RENAMED_METRICS: [(&str, &str); 2] = [
    ("harmonic_distortion", "harmonic_distortion_ratio"),
    ("transverse_ratio_raw", "raw_transverse_ratio"),
];

impl Metric {
    /// Every metric, in the order of [`Metric::templates`], each group and channel in its own
    /// order.
    pub fn all() -> Vec<Metric> {
        use Metric::*;
        let mut all = vec![
            PeakErrorMax,
            RmsErrorMax,
            PeakErrorMean,
            RmsErrorMean,
            HarmonicDistortion,
            Transverse,
            RawTransverse,
            Sensitivity,
            SensitivityPhase,
            SensitivityExpandedUncertainty,
            SensitivityPhaseExpandedUncertainty,
            TypeAExpandedUncertainty,
            TypeAPhaseExpandedUncertainty,
            CorrectedSensitivity,
            CorrectedPhase,
            McSensitivityU,
            McSensitivityLow,
            McSensitivityHigh,
            McPhaseU,
            McPhaseLow,
            McPhaseHigh,
        ];
        for per_group in [BudgetRelative, BudgetPhase] {
            all.extend(Group::ALL.map(per_group));
        }
        all.extend([
            Correction,
            TiltModelError,
            Noise,
            AccelerationAmplitude,
            TrueSensitivity,
            TruePhase,
        ]);
        for per_channel in [
            ColumnRe,
            ColumnIm,
            ColumnExpandedUncertainty,
            TrueColumnRe,
            TrueColumnIm,
        ] {
            all.extend(Channel::ALL.map(per_channel));
        }
        all
    }

    /// The metrics' names with `<g>` for a budget group's name and `<c>` for a channel, in the
    /// order a message lists them.
    pub fn templates() -> Vec<&'static str> {
        let mut t: Vec<&'static str> = Metric::all().into_iter().map(Metric::template).collect();
        t.dedup();
        t
    }

    /// The name with `<g>` or `<c>` where the group's or the channel's name goes.
    pub fn template(self) -> &'static str {
        use Metric::*;
        match self {
            PeakErrorMax => "peak_error_max_m",
            RmsErrorMax => "rms_error_max_m",
            PeakErrorMean => "peak_error_mean_m",
            RmsErrorMean => "rms_error_mean_m",
            HarmonicDistortion => "harmonic_distortion_ratio",
            Transverse => "transverse_ratio",
            RawTransverse => "raw_transverse_ratio",
            Sensitivity => "sensitivity_v_per_m_s2",
            SensitivityPhase => "sensitivity_phase_rad",
            SensitivityExpandedUncertainty => "sensitivity_expanded_uncertainty_v_per_m_s2",
            SensitivityPhaseExpandedUncertainty => "sensitivity_phase_expanded_uncertainty_rad",
            TypeAExpandedUncertainty => "type_a_expanded_uncertainty_v_per_m_s2",
            TypeAPhaseExpandedUncertainty => "type_a_phase_expanded_uncertainty_rad",
            CorrectedSensitivity => "corrected_sensitivity_v_per_m_s2",
            CorrectedPhase => "corrected_phase_rad",
            McSensitivityU => "mc_sensitivity_u_v_per_m_s2",
            McSensitivityLow => "mc_sensitivity_low_v_per_m_s2",
            McSensitivityHigh => "mc_sensitivity_high_v_per_m_s2",
            McPhaseU => "mc_phase_u_rad",
            McPhaseLow => "mc_phase_low_rad",
            McPhaseHigh => "mc_phase_high_rad",
            BudgetRelative(_) => "budget_<g>_relative",
            BudgetPhase(_) => "budget_<g>_phase_rad",
            Correction => "correction_relative",
            TiltModelError => "tilt_model_error_rad_per_m",
            Noise => "noise_ratio",
            AccelerationAmplitude => "acceleration_amplitude_m_s2",
            TrueSensitivity => "true_sensitivity_v_per_m_s2",
            TruePhase => "true_phase_rad",
            ColumnRe(_) => "column_<c>_re_v_per_m_s2",
            ColumnIm(_) => "column_<c>_im_v_per_m_s2",
            ColumnExpandedUncertainty(_) => "column_<c>_expanded_uncertainty_v_per_m_s2",
            TrueColumnRe(_) => "true_column_<c>_re_v_per_m_s2",
            TrueColumnIm(_) => "true_column_<c>_im_v_per_m_s2",
        }
    }

    /// The name `results.json` keeps it under, e.g. `budget_air_relative`.
    pub fn key(self) -> String {
        use Metric::*;
        let t = self.template();
        match self {
            BudgetRelative(g) | BudgetPhase(g) => t.replace("<g>", g.name()),
            ColumnRe(c)
            | ColumnIm(c)
            | ColumnExpandedUncertainty(c)
            | TrueColumnRe(c)
            | TrueColumnIm(c) => t.replace("<c>", c.name()),
            _ => t.to_string(),
        }
    }

    /// Its value at point `p`, if the point has it.
    pub fn of(self, p: &super::PointResult) -> Option<f64> {
        p.metrics.get(&self.key()).copied()
    }
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.key())
    }
}

impl FromStr for Metric {
    type Err = QuantityError;

    fn from_str(s: &str) -> Result<Metric, QuantityError> {
        match s.parse::<Quantity>()? {
            Quantity::Metric(m) => Ok(m),
            _ => Err(QuantityError::of(s)),
        }
    }
}

/// Which statistic of a slider's following error.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Statistic {
    /// The peak over the window.
    Peak,
    /// The RMS over the window (eq. 28).
    Rms,
}

/// Which of a cross-axis term's figures ([`Quantity::CrossAxis`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CrossAxis {
    /// `cross_axis_<c>_ratio`: |S_cj| / |S_jj| as measured, j the excited axis.
    Measured,
    /// `true_cross_axis_<c>_ratio`: the configured sensor's.
    True,
    /// `cross_axis_<c>_expanded_uncertainty_ratio`: the measured term's U (k = 2) over |S_jj|.
    ExpandedUncertainty,
}

/// What a figure can plot of a point: a metric, a slider's own figure, a ratio of two metrics or
/// a cross-axis term of the sensitivity matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// A metric as `results.json` keeps it.
    Metric(Metric),
    /// `peak_error_<i>_m` or `rms_error_<i>_m` (i = 1..6): one slider's, from the point's
    /// sliders.
    Slider {
        /// The slider's index, 0..6 (slider i + 1).
        index: usize,
        /// Peak or RMS.
        statistic: Statistic,
    },
    /// `sensitivity_deviation_relative`: the corrected sensitivity over the configured sensor's,
    /// less 1 (the calibration's error, ppm in figures).
    SensitivityDeviation,
    /// `sensitivity_expanded_uncertainty_relative`: the expanded uncertainty (k = 2) over the
    /// corrected sensitivity.
    RelativeExpandedUncertainty,
    /// `cross_axis_<c>_ratio` and its kin: channel c's sensitivity to the excited axis over the
    /// excited axis's own (a datasheet's cross-axis sensitivity ratio), from the column each
    /// excitation gives. The excited axis is the point's `motion.axis`, so an experiment plotting
    /// these sweeps it.
    CrossAxis {
        /// The channel c.
        channel: Channel,
        /// Measured, the configured sensor's, or the measured term's uncertainty.
        which: CrossAxis,
    },
}

/// The names of the quantities other than the metrics, for messages.
const OTHER_QUANTITIES: &str = "a slider's peak_error_<i>_m or rms_error_<i>_m (i = 1..6), \
     sensitivity_deviation_relative, sensitivity_expanded_uncertainty_relative, or a cross-axis \
     term cross_axis_<c>_ratio, true_cross_axis_<c>_ratio or \
     cross_axis_<c>_expanded_uncertainty_ratio";

impl Quantity {
    /// Whether it is a cross-axis term, relative to the point's excited axis.
    pub fn is_cross_axis(self) -> bool {
        matches!(self, Quantity::CrossAxis { .. })
    }

    /// The name a declaration writes, e.g. `rms_error_1_m`.
    pub fn key(self) -> String {
        match self {
            Quantity::Metric(m) => m.key(),
            Quantity::Slider { index, statistic } => {
                let s = match statistic {
                    Statistic::Peak => "peak",
                    Statistic::Rms => "rms",
                };
                format!("{s}_error_{}_m", index + 1)
            }
            Quantity::SensitivityDeviation => "sensitivity_deviation_relative".into(),
            Quantity::RelativeExpandedUncertainty => {
                "sensitivity_expanded_uncertainty_relative".into()
            }
            Quantity::CrossAxis { channel, which } => {
                let c = channel.name();
                match which {
                    CrossAxis::Measured => format!("cross_axis_{c}_ratio"),
                    CrossAxis::True => format!("true_cross_axis_{c}_ratio"),
                    CrossAxis::ExpandedUncertainty => {
                        format!("cross_axis_{c}_expanded_uncertainty_ratio")
                    }
                }
            }
        }
    }

    /// Every quantity that is not a metric.
    fn others() -> Vec<Quantity> {
        let mut all = Vec::new();
        for statistic in [Statistic::Peak, Statistic::Rms] {
            all.extend((0..6).map(|index| Quantity::Slider { index, statistic }));
        }
        all.extend([
            Quantity::SensitivityDeviation,
            Quantity::RelativeExpandedUncertainty,
        ]);
        for which in [
            CrossAxis::Measured,
            CrossAxis::True,
            CrossAxis::ExpandedUncertainty,
        ] {
            all.extend(Channel::ALL.map(|channel| Quantity::CrossAxis { channel, which }));
        }
        all
    }

    /// Its value at point `p`, if the point has it: none for a point without the metrics it
    /// follows from (a tracking run has no sensitivity), and none for the excited axis's own
    /// channel of a cross-axis term.
    pub fn of(self, p: &super::PointResult) -> Option<f64> {
        match self {
            Quantity::Metric(m) => m.of(p),
            Quantity::Slider { index, statistic } => {
                p.sliders.get(index).map(|s| match statistic {
                    Statistic::Peak => s.peak_error_m,
                    Statistic::Rms => s.rms_error_m,
                })
            }
            Quantity::SensitivityDeviation => {
                Some(Metric::CorrectedSensitivity.of(p)? / Metric::TrueSensitivity.of(p)? - 1.0)
            }
            Quantity::RelativeExpandedUncertainty => Some(
                Metric::SensitivityExpandedUncertainty.of(p)?
                    / Metric::CorrectedSensitivity.of(p)?,
            ),
            Quantity::CrossAxis { channel, which } => cross_axis(p, channel, which),
        }
    }
}

/// The cross-axis figure `which` of channel `c` at point `p`.
fn cross_axis(p: &super::PointResult, c: Channel, which: CrossAxis) -> Option<f64> {
    let main = Channel::of_name(p.values.get("motion.axis")?.as_str()?)?;
    if main == c {
        return None;
    }
    let term = |axis: Channel| {
        let (re, im) = match which {
            CrossAxis::True => (Metric::TrueColumnRe(axis), Metric::TrueColumnIm(axis)),
            CrossAxis::Measured | CrossAxis::ExpandedUncertainty => {
                (Metric::ColumnRe(axis), Metric::ColumnIm(axis))
            }
        };
        Some(re.of(p)?.hypot(im.of(p)?))
    };
    let diagonal = term(main)?;
    match which {
        CrossAxis::Measured | CrossAxis::True => Some(term(c)? / diagonal),
        CrossAxis::ExpandedUncertainty => Metric::ColumnExpandedUncertainty(c)
            .of(p)
            .map(|u| u / diagonal),
    }
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.key())
    }
}

impl FromStr for Quantity {
    type Err = QuantityError;

    fn from_str(s: &str) -> Result<Quantity, QuantityError> {
        by_name()
            .get(s)
            .copied()
            .ok_or_else(|| QuantityError::of(s))
    }
}

/// Every quantity by its name, built once: a declaration parses its figures' names at every
/// point, and each name would otherwise be looked for among all the names written out anew.
fn by_name() -> &'static std::collections::HashMap<String, Quantity> {
    static TABLE: std::sync::OnceLock<std::collections::HashMap<String, Quantity>> =
        std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        Metric::all()
            .into_iter()
            .map(Quantity::Metric)
            .chain(Quantity::others())
            .map(|q| (q.key(), q))
            .collect()
    })
}

/// A name that is not a metric or quantity.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum QuantityError {
    /// A metric of an earlier results schema.
    #[error("the metric `{found}` is called `{now}` since results schema 2")]
    Renamed {
        /// The name written.
        found: String,
        /// Its name now.
        now: &'static str,
    },
    /// No such name.
    #[error(
        "expected a metric name ({}), {OTHER_QUANTITIES}, found `{found}`",
        Metric::templates().join(", ")
    )]
    Unknown {
        /// The name written.
        found: String,
    },
    /// A name with `<c>` that is not a quantity for every channel.
    #[error(
        "`{found}` with `<c>` as x, y or z is not a quantity of each channel ({each}); expected a metric name ({}), {OTHER_QUANTITIES}",
        Metric::templates().join(", ")
    )]
    NotPerChannel {
        /// The name written.
        found: String,
        /// The first channel's name that is not a quantity.
        each: String,
    },
    /// Not a time series a figure draws, nor a quantity.
    #[error(
        "expected a time series ({}) or a point's quantity: a metric name ({}), {OTHER_QUANTITIES}, found `{found}`",
        SeriesKind::names().join(", "),
        Metric::templates().join(", ")
    )]
    NotPlottable {
        /// The name written.
        found: String,
    },
}

impl QuantityError {
    /// The error of the name `s`: its new name if it was renamed.
    fn of(s: &str) -> QuantityError {
        match RENAMED_METRICS.iter().find(|(old, _)| *old == s) {
            Some((_, now)) => QuantityError::Renamed {
                found: s.to_string(),
                now,
            },
            None => QuantityError::Unknown {
                found: s.to_string(),
            },
        }
    }
}

/// What a metric or bars figure plots of each point: one quantity, or one per channel (a name
/// with `<c>`, one series per channel that has it).
#[derive(Clone, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(try_from = "String")]
pub enum Plotted {
    /// One quantity.
    One(Quantity),
    /// A quantity of each channel x, y, z, as the name with `<c>` gives them.
    PerChannel([Quantity; 3]),
}

impl Plotted {
    /// Whether it is one series per channel.
    pub fn is_per_channel(&self) -> bool {
        matches!(self, Plotted::PerChannel(_))
    }

    /// Whether any of its quantities is a cross-axis term.
    pub fn is_cross_axis(&self) -> bool {
        match self {
            Plotted::One(q) => q.is_cross_axis(),
            Plotted::PerChannel(each) => each.iter().any(|q| q.is_cross_axis()),
        }
    }

    /// The quantity of channel `c` (per channel), or the one quantity whatever `c`; none for a
    /// quantity per channel without a channel.
    pub fn at(&self, c: Option<Channel>) -> Option<Quantity> {
        match (self, c) {
            (Plotted::One(q), _) => Some(*q),
            (Plotted::PerChannel(each), Some(c)) => Some(each[c.index()]),
            (Plotted::PerChannel(_), None) => None,
        }
    }

    /// The quantity that names the axis: the one, or channel x's.
    pub fn first(&self) -> Quantity {
        match self {
            Plotted::One(q) => *q,
            Plotted::PerChannel(each) => each[0],
        }
    }
}

impl fmt::Display for Plotted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Plotted::One(q) => q.fmt(f),
            // Channel x's name with `<c>` where `x` is: the quantities' names differ only there.
            Plotted::PerChannel(each) => {
                let (x, y) = (each[0].key(), each[1].key());
                let at = x
                    .bytes()
                    .zip(y.bytes())
                    .position(|(a, b)| a != b)
                    .unwrap_or(0);
                write!(f, "{}<c>{}", &x[..at], &x[at + 1..])
            }
        }
    }
}

impl FromStr for Plotted {
    type Err = QuantityError;

    fn from_str(s: &str) -> Result<Plotted, QuantityError> {
        if !s.contains("<c>") {
            return s.parse().map(Plotted::One);
        }
        let mut each = [Quantity::SensitivityDeviation; 3];
        for c in Channel::ALL {
            let name = s.replace("<c>", c.name());
            each[c.index()] = name.parse().map_err(|_| QuantityError::NotPerChannel {
                found: s.to_string(),
                each: name,
            })?;
        }
        Ok(Plotted::PerChannel(each))
    }
}

impl TryFrom<String> for Plotted {
    type Error = QuantityError;

    fn try_from(s: String) -> Result<Plotted, QuantityError> {
        s.parse()
    }
}

/// What a time-series figure shows per slider.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SeriesKind {
    /// `following_error`: q_ref - q (µm in figures).
    FollowingError,
    /// `command`: the whole command and its feedforward part (N).
    Command,
    /// `spectrum`: amplitude spectra of the interferometer (µm) and the accelerometer's channels
    /// (mV).
    Spectrum,
    /// `position`: the reference and the encoder's position (mm).
    Position,
    /// `current`: the motor current (A), with the drive chain's limits drawn.
    Current,
}

impl SeriesKind {
    /// Every kind, in the order a message lists them.
    pub const ALL: [SeriesKind; 5] = [
        SeriesKind::FollowingError,
        SeriesKind::Command,
        SeriesKind::Position,
        SeriesKind::Current,
        SeriesKind::Spectrum,
    ];

    /// The name a declaration's `y` writes.
    pub fn name(self) -> &'static str {
        match self {
            SeriesKind::FollowingError => "following_error",
            SeriesKind::Command => "command",
            SeriesKind::Spectrum => "spectrum",
            SeriesKind::Position => "position",
            SeriesKind::Current => "current",
        }
    }

    /// The names of [`SeriesKind::ALL`].
    pub fn names() -> Vec<&'static str> {
        SeriesKind::ALL.map(SeriesKind::name).to_vec()
    }

    /// The kind named `s`, if one is.
    pub fn of_name(s: &str) -> Option<SeriesKind> {
        SeriesKind::ALL.into_iter().find(|k| k.name() == s)
    }
}

/// A figure's `y`: a time series (a "series" figure) or a point's quantity (a "metric" or "bars"
/// figure). Which the figure's kind needs is checked with the figure, where the kind is known.
#[derive(Clone, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(try_from = "String")]
pub enum FigureY {
    /// A time series of each slider.
    Series(SeriesKind),
    /// A quantity of each point.
    Point(Plotted),
}

impl fmt::Display for FigureY {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FigureY::Series(k) => f.write_str(k.name()),
            FigureY::Point(p) => p.fmt(f),
        }
    }
}

impl FromStr for FigureY {
    type Err = QuantityError;

    fn from_str(s: &str) -> Result<FigureY, QuantityError> {
        if let Some(k) = SeriesKind::of_name(s) {
            return Ok(FigureY::Series(k));
        }
        s.parse().map(FigureY::Point).map_err(|e| match e {
            QuantityError::Unknown { found } => QuantityError::NotPlottable { found },
            other => other,
        })
    }
}

impl TryFrom<String> for FigureY {
    type Error = QuantityError;

    fn try_from(s: String) -> Result<FigureY, QuantityError> {
        s.parse()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_parses_back_to_what_wrote_it() {
        let metrics = Metric::all();
        // 21 plain, 2 per budget group, 6 more plain, 5 per channel.
        assert_eq!(metrics.len(), 21 + 2 * Group::ALL.len() + 6 + 5 * 3);
        let mut keys: Vec<String> = metrics.iter().map(|m| m.key()).collect();
        for m in &metrics {
            assert_eq!(m.key().parse::<Metric>(), Ok(*m));
            assert_eq!(Quantity::Metric(*m).key().parse(), Ok(Quantity::Metric(*m)));
        }
        for q in Quantity::others() {
            assert_eq!(q.key().parse::<Quantity>(), Ok(q), "{q}");
            keys.push(q.key());
        }
        // No two quantities share a name.
        let n = keys.len();
        keys.sort();
        keys.dedup();
        assert_eq!(keys.len(), n);
    }

    #[test]
    fn a_name_per_channel_is_the_quantity_of_each_channel_and_prints_back() {
        for s in [
            "cross_axis_<c>_ratio",
            "true_cross_axis_<c>_ratio",
            "cross_axis_<c>_expanded_uncertainty_ratio",
            "column_<c>_re_v_per_m_s2",
            "true_column_<c>_im_v_per_m_s2",
        ] {
            let p: Plotted = s.parse().expect(s);
            assert!(p.is_per_channel());
            assert_eq!(p.to_string(), s);
            assert_eq!(
                p.at(Some(Channel::Z)).map(|q| q.key()),
                Some(s.replace("<c>", "z"))
            );
            assert_eq!(p.at(None), None);
        }
        let e = "rms_error_<c>_m"
            .parse::<Plotted>()
            .expect_err("no slider x");
        assert!(e.to_string().contains("rms_error_x_m"), "{e}");
    }

    #[test]
    fn a_wrong_name_lists_the_names_and_a_renamed_one_its_new_name() {
        let e = "transverse_ratio_raw"
            .parse::<FigureY>()
            .expect_err("renamed");
        assert_eq!(
            e.to_string(),
            "the metric `transverse_ratio_raw` is called `raw_transverse_ratio` since results schema 2"
        );
        let e = "rms_error_7_m"
            .parse::<FigureY>()
            .expect_err("slider 7")
            .to_string();
        for listed in [
            "following_error",
            "spectrum",
            "budget_<g>_relative",
            "true_column_<c>_im_v_per_m_s2",
            "rms_error_<i>_m",
            "cross_axis_<c>_expanded_uncertainty_ratio",
            "found `rms_error_7_m`",
        ] {
            assert!(e.contains(listed), "{listed}: {e}");
        }
        assert_eq!("command".parse(), Ok(FigureY::Series(SeriesKind::Command)));
        // Names are exact: no case folding, no spaces.
        assert!("Command".parse::<FigureY>().is_err());
        assert!(" transverse_ratio".parse::<FigureY>().is_err());
        assert!("".parse::<FigureY>().is_err());
    }
}
