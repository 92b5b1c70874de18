//! Quantities with their units at the command line: `10mm`, `0.5Hz`, `2deg`, `2s`, `2500Hz`, `5kg`.
//! Everything is converted to SI here; nothing past this module sees millimetres or degrees.

use std::fmt;

/// What a command-line value measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Length,
    Angle,
    Frequency,
    Time,
    Mass,
}

impl fmt::Display for Kind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Kind::Length => "a length (m, mm, um)",
            Kind::Angle => "an angle (rad, deg, mrad)",
            Kind::Frequency => "a frequency (Hz, kHz)",
            Kind::Time => "a time (s, ms)",
            Kind::Mass => "a mass (kg, g)",
        })
    }
}

/// Units known, with their kind and factor to SI.
const UNITS: &[(&str, Kind, f64)] = &[
    ("m", Kind::Length, 1.0),
    ("mm", Kind::Length, 1e-3),
    ("um", Kind::Length, 1e-6),
    // The micro sign and the Greek mu, as the tables print it.
    ("\u{b5}m", Kind::Length, 1e-6),
    ("\u{3bc}m", Kind::Length, 1e-6),
    ("rad", Kind::Angle, 1.0),
    ("mrad", Kind::Angle, 1e-3),
    ("deg", Kind::Angle, std::f64::consts::PI / 180.0),
    ("Hz", Kind::Frequency, 1.0),
    ("kHz", Kind::Frequency, 1e3),
    ("s", Kind::Time, 1.0),
    ("ms", Kind::Time, 1e-3),
    ("kg", Kind::Mass, 1.0),
    ("g", Kind::Mass, 1e-3),
];

/// A number with its unit, converted to SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measure {
    pub si: f64,
    pub kind: Kind,
}

impl std::str::FromStr for Measure {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim();
        // What f64's parser takes for NaN and infinity (`nan`, `inf`, `infinity`, any case and sign).
        let unsigned = s.trim_start_matches(['+', '-']).to_ascii_lowercase();
        if unsigned.starts_with("nan") || unsigned.starts_with("inf") {
            return Err(format!(
                "`{s}`: expected a finite number before the unit, found a NaN or an infinity"
            ));
        }
        let split = number_prefix(s);
        let (num, unit) = s.split_at(split);
        if num.is_empty() {
            return Err(format!(
                "`{s}`: expected a number before the unit, e.g. 10mm, 2deg, 0.5Hz, 2s"
            ));
        }
        let unit = unit.trim();
        if unit.is_empty() {
            return Err(format!(
                "`{s}` has no unit; write it with one, e.g. 10mm, 2deg, 0.5Hz, 2s"
            ));
        }
        let value: f64 = num
            .parse()
            .map_err(|_| format!("`{s}`: expected a number before the unit, found `{num}`"))?;
        if !value.is_finite() {
            return Err(format!(
                "`{s}`: expected a finite number, found `{num}` (beyond the range of a number)"
            ));
        }
        let (_, kind, factor) = UNITS.iter().find(|(u, _, _)| *u == unit).ok_or_else(|| {
            let known: Vec<&str> = UNITS.iter().map(|u| u.0).collect();
            format!(
                "`{s}`: unknown unit `{unit}`; known units: {}",
                known.join(", ")
            )
        })?;
        Ok(Measure {
            si: value * factor,
            kind: *kind,
        })
    }
}

/// The length of the longest leading number in `s`: sign, digits, a point, digits, and an
/// exponent only when digits follow it (so `2e` leaves `e` to the unit).
fn number_prefix(s: &str) -> usize {
    let b = s.as_bytes();
    let digits = |mut i: usize| {
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        i
    };
    let mut i = usize::from(matches!(b.first(), Some(b'+' | b'-')));
    let start = i;
    i = digits(i);
    if b.get(i) == Some(&b'.') {
        i = digits(i + 1);
    }
    if i == start || (i == start + 1 && b[start] == b'.') {
        return 0;
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        let mut j = i + 1;
        if matches!(b.get(j), Some(b'+' | b'-')) {
            j += 1;
        }
        let k = digits(j);
        if k > j {
            i = k;
        }
    }
    i
}

impl Measure {
    /// The SI value if this measures `kind`, else a message naming what was expected and found.
    pub fn expect(&self, kind: Kind, option: &str) -> Result<f64, String> {
        if self.kind == kind {
            Ok(self.si)
        } else {
            Err(format!("{option}: expected {kind}, found {}", self.kind))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(s: &str) -> Measure {
        s.parse().expect("valid measure")
    }

    #[test]
    fn converts_to_si() {
        assert_eq!(
            m("10mm"),
            Measure {
                si: 0.01,
                kind: Kind::Length
            }
        );
        assert_eq!(m("2500Hz").si, 2500.0);
        assert!((m("2deg").si - 2f64.to_radians()).abs() < 1e-18);
        assert_eq!(m("1.5e3 um").si, 1.5e-3);
        assert_eq!(m("400ms").kind, Kind::Time);
    }

    #[test]
    fn rejects_missing_or_unknown_units() {
        assert!(
            "10".parse::<Measure>()
                .expect_err("must fail")
                .contains("no unit")
        );
        assert!(
            "10in"
                .parse::<Measure>()
                .expect_err("must fail")
                .contains("unknown unit `in`")
        );
        for (bad, why) in [
            ("nanmm", "NaN or an infinity"),
            ("NaNmm", "NaN or an infinity"),
            ("-infs", "NaN or an infinity"),
            ("mm", "expected a number before the unit"),
            ("1e999mm", "beyond the range"),
            ("1.2.3mm", "unknown unit `.3mm`"),
        ] {
            let e = bad.parse::<Measure>().expect_err(bad);
            assert!(e.contains(why), "{bad}: {e}");
        }
        assert_eq!(m("10\u{b5}m"), m("10um"));
        assert_eq!(m("10\u{3bc}m"), m("10um"));
        assert_eq!(m("2e-3s").si, 2e-3);
        assert_eq!(m("-90deg").kind, Kind::Angle);
        assert!(
            m("10mm")
                .expect(Kind::Angle, "--amplitude")
                .expect_err("must fail")
                .contains("expected an angle")
        );
    }
}
