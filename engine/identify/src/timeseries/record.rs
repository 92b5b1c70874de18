//! A run's time series as the route reads it: `timeseries.csv` as `sim run --out` and
//! `sim exp --series` write it (sim_lab::RunRecord::csv), or a record of the real rig in the same
//! columns. Only what the route needs is kept: the time, the encoder positions and the measured motor
//! currents of the rows under control (a ramp-down after a failure is left out).
//!
//! The file is plain comma-separated text with a header of column names carrying their SI unit
//! (`q_3_m`, `current_3_a`); no quoting. Columns are found by name, so their order and any other
//! columns do not matter.

use nalgebra::Vector6;
use std::path::Path;

use super::error::IdentifyError;

/// The sample interval may differ from the record's mean by this much (s): the CSV gives times to
/// 1 us, so two rounded times differ from the true interval by up to 1 us; anything beyond that is a
/// gap or a repeated tick.
const INTERVAL_TOLERANCE_S: f64 = 1.5e-6;
/// Longest sample interval a servo record can have (s): the servo periods the simulator accepts go
/// to 10 ms. A longer one is a time column in milliseconds, or no servo record.
const MAX_INTERVAL_S: f64 = 0.01;

/// The samples of one record under control, evenly spaced.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeSeries {
    /// The file (or name) the record came from, for messages.
    pub source: String,
    /// Sample interval (s): the record's mean spacing.
    pub dt_s: f64,
    /// Time of each sample as the record gives it (s).
    pub time_s: Vec<f64>,
    /// Encoder positions q_i along each rail (m).
    pub q_m: Vec<Vector6<f64>>,
    /// Measured motor currents over the servo period before each sample (A).
    pub current_a: Vec<Vector6<f64>>,
    /// The file's line of each sample (1-based, the header is line 1), for messages.
    pub line: Vec<usize>,
}

/// The columns the route reads, by name.
fn required_columns() -> Vec<String> {
    let mut c = vec!["time_s".to_string()];
    c.extend((1..=6).map(|i| format!("q_{i}_m")));
    c.extend((1..=6).map(|i| format!("current_{i}_a")));
    c
}

/// Edit distance between two names (for "did you mean").
fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// What the header has instead of `column`: a column of the same quantity in another unit, or the
/// nearest name.
fn missing_hint(column: &str, header: &[&str]) -> String {
    // q_3_m -> stem "q_3_", unit "m".
    let (stem, unit) = column.rsplit_once('_').unwrap_or((column, ""));
    let stem = format!("{stem}_");
    if let Some(other) = header
        .iter()
        .find(|h| h.starts_with(&stem) && h[stem.len()..].chars().all(|c| c.is_alphanumeric()))
    {
        return format!(
            "; found `{other}`: the route reads `{column}` in {} (SI, the unit in the name)",
            match unit {
                "m" => "metres",
                "a" => "amperes",
                "s" => "seconds",
                u => u,
            }
        );
    }
    // A column the route reads is not a misspelling of another one.
    let required = required_columns();
    let nearest = header
        .iter()
        .filter(|h| !required.iter().any(|r| r == *h))
        .map(|h| (distance(h, column), h))
        .min_by_key(|(d, _)| *d);
    match nearest {
        Some((d, h)) if d <= 3 => format!("; found `{h}`: is it misnamed?"),
        _ => format!(
            " (the header has {} columns: {}{}); a record of `sim run --out` or `sim exp --series` has it",
            header.len(),
            header
                .iter()
                .take(6)
                .copied()
                .collect::<Vec<_>>()
                .join(", "),
            if header.len() > 6 { ", ..." } else { "" }
        ),
    }
}

impl TimeSeries {
    /// Reads a `timeseries.csv`.
    pub fn read(path: &Path) -> Result<TimeSeries, IdentifyError> {
        let file = path.display().to_string();
        let text = sim_model::files::read_bounded(path, sim_model::files::MAX_RECORD_BYTES)
            .map_err(|e| IdentifyError::Io {
                file: file.clone(),
                source: e,
            })?;
        TimeSeries::parse(&text, &file)
    }

    /// Parses the text of a `timeseries.csv`; `source` names it in errors. Checks the columns by
    /// name, every value needed as a finite number, and an even sample interval.
    pub fn parse(text: &str, source: &str) -> Result<TimeSeries, IdentifyError> {
        if text.trim().is_empty() {
            return Err(IdentifyError::Empty {
                file: source.into(),
            });
        }
        let mut lines = text.lines();
        let header: Vec<&str> = lines
            .next()
            .unwrap_or("")
            .split(',')
            .map(str::trim)
            .collect();
        let mut index = Vec::new();
        for column in required_columns() {
            match header.iter().position(|h| *h == column) {
                Some(k) => index.push((column, k)),
                None => {
                    return Err(IdentifyError::MissingColumn {
                        file: source.into(),
                        hint: missing_hint(&column, &header),
                        column,
                    });
                }
            }
        }
        let phase = header.iter().position(|h| *h == "phase");
        let mut ts = TimeSeries {
            source: source.into(),
            dt_s: 0.0,
            time_s: Vec::new(),
            q_m: Vec::new(),
            current_a: Vec::new(),
            line: Vec::new(),
        };
        let mut values = [0.0; 13];
        for (k, row) in lines.enumerate() {
            let line = k + 2;
            if row.trim().is_empty() {
                continue;
            }
            let fields: Vec<&str> = row.split(',').collect();
            if let Some(p) = phase {
                // Rows under control only: a ramp-down after a failure is not the loop's motion.
                // `control` is what records before the hold and the window were marked say.
                match fields.get(p).map_or("", |s| s.trim()) {
                    "hold" | "discard" | "measure" | "control" => {}
                    "ramp_down" => continue,
                    other => {
                        return Err(IdentifyError::BadValue {
                            file: source.into(),
                            line,
                            column: "phase".into(),
                            problem: format!(
                                "expected hold, discard, measure or ramp_down, found `{other}`"
                            ),
                        });
                    }
                }
            }
            for (v, (column, at)) in values.iter_mut().zip(&index) {
                let text = fields.get(*at).map_or("", |s| s.trim());
                *v = match text.parse::<f64>() {
                    Ok(x) if x.is_finite() => x,
                    _ => {
                        return Err(IdentifyError::NotNumeric {
                            file: source.into(),
                            line,
                            column: column.clone(),
                            value: text.into(),
                        });
                    }
                };
            }
            ts.time_s.push(values[0]);
            ts.q_m.push(Vector6::from_fn(|i, _| values[1 + i]));
            ts.current_a.push(Vector6::from_fn(|i, _| values[7 + i]));
            ts.line.push(line);
        }
        ts.check_interval()?;
        Ok(ts)
    }

    /// The number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// Sets `dt_s` from the times and checks that every interval is it.
    fn check_interval(&mut self) -> Result<(), IdentifyError> {
        let n = self.len();
        if n < 3 {
            // Too short for anything; the identification says how many are needed.
            self.dt_s = if n == 2 {
                self.time_s[1] - self.time_s[0]
            } else {
                0.0
            };
            return Ok(());
        }
        let dt = (self.time_s[n - 1] - self.time_s[0]) / (n - 1) as f64;
        for k in 1..n {
            let step = self.time_s[k] - self.time_s[k - 1];
            if (step - dt).abs() > INTERVAL_TOLERANCE_S + 1e-6 * dt {
                return Err(IdentifyError::Interval {
                    file: self.source.clone(),
                    line: self.line[k],
                    found_s: step,
                    expected_s: dt,
                });
            }
        }
        if dt > MAX_INTERVAL_S {
            return Err(IdentifyError::BadValue {
                file: self.source.clone(),
                line: self.line[1],
                column: "time_s".into(),
                problem: format!(
                    "the sample interval is {dt} s, longer than a servo period can be (at most {MAX_INTERVAL_S} s): is the time in milliseconds? It must be in seconds"
                ),
            });
        }
        self.dt_s = dt;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> String {
        let mut h = vec!["time_s".to_string(), "phase".into()];
        h.extend((1..=6).map(|i| format!("q_{i}_m")));
        h.extend((1..=6).map(|i| format!("current_{i}_a")));
        h.join(",")
    }

    fn row(t: f64, phase: &str) -> String {
        let mut r = vec![format!("{t:.6}"), phase.into()];
        r.extend((0..12).map(|k| format!("{}", 0.001 * k as f64)));
        r.join(",")
    }

    #[test]
    fn reads_control_rows_and_the_interval() {
        let text = format!(
            "{}\n{}\n{}\n{}\n{}\n",
            header(),
            row(0.0, "control"),
            row(0.0004, "control"),
            row(0.0008, "control"),
            row(0.0012, "ramp_down")
        );
        let ts = TimeSeries::parse(&text, "t.csv").expect("valid");
        assert_eq!(ts.len(), 3);
        assert!((ts.dt_s - 0.0004).abs() < 1e-12);
        assert_eq!(ts.line, [2, 3, 4]);
        assert_eq!(ts.current_a[1][0], 0.006);
    }

    #[test]
    fn a_column_in_millimetres_is_named_with_what_is_needed() {
        let text = header().replace("q_3_m", "q_3_mm");
        let e = TimeSeries::parse(&text, "t.csv").expect_err("misnamed");
        let m = e.to_string();
        assert!(
            m.contains("q_3_m") && m.contains("q_3_mm") && m.contains("metres"),
            "{m}"
        );
        assert_eq!(distance("current_1_a", "curent_1_a"), 1);
    }

    #[test]
    fn a_record_that_cannot_be_read_keeps_the_io_error_as_the_source() {
        use std::error::Error as _;
        let path = Path::new("/nonexistent/timeseries.csv");
        let e = TimeSeries::read(path).expect_err("missing");
        let io = e
            .source()
            .and_then(|s| s.downcast_ref::<std::io::Error>())
            .expect("an io::Error source");
        assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
        assert_eq!(e.to_string(), format!("{}: {io}", path.display()));
    }
}
