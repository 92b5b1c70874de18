//! The measured tables a fit starts from: peak and RMS following errors per slider, amplitude and
//! controller, read from CSV files like `experiments/data/paper_table2_peak_error.csv`.
//!
//! A file is recognised by its columns (lines starting with `#` are comments): a peak table has
//! `slider, amplitude_mm, peak_error_without_ff_mm, peak_error_with_ff_mm`; an RMS table of slider 1
//! has `amplitude_mm, rms_error_without_ff_mm, rms_error_with_ff_mm` (and may have
//! `reduction_percent`). Units are in the column names: mm, as the paper prints them.

use std::path::Path;

use super::TableError;

/// Which figure of a run a cell is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Figure {
    /// The largest absolute following error over the run.
    Peak,
    /// The RMS following error over the run.
    Rms,
}

/// Which of the two controllers compared a cell belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Arm {
    /// The servo alone (the paper's "without feedforward").
    Baseline,
    /// With the feedforward.
    Feedforward,
}

/// One measured number: a slider's peak or RMS following error at one amplitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    /// Peak or RMS.
    pub figure: Figure,
    /// Without or with the feedforward.
    pub arm: Arm,
    /// 1-6.
    pub slider: usize,
    /// The motion's amplitude as the table gives it (mm), matched to the simulated points'
    /// `motion.amplitude_mm`.
    pub amplitude_mm: f64,
    /// The measured error (m).
    pub value_m: f64,
}

impl Cell {
    /// A short name for tables: `peak s3 40 mm FF`.
    pub fn name(&self) -> String {
        format!(
            "{} s{} {} mm {}",
            match self.figure {
                Figure::Peak => "peak",
                Figure::Rms => "RMS",
            },
            self.slider,
            self.amplitude_mm,
            match self.arm {
                Arm::Baseline => "servo",
                Arm::Feedforward => "FF",
            }
        )
    }
}

/// Every cell of the tables given.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Tables {
    /// The cells in the order read: per row, the baseline's cell then the feedforward's.
    pub cells: Vec<Cell>,
    /// The files read, for the report.
    pub sources: Vec<String>,
}

const PEAK: [&str; 4] = [
    "slider",
    "amplitude_mm",
    "peak_error_without_ff_mm",
    "peak_error_with_ff_mm",
];
const RMS: [&str; 3] = [
    "amplitude_mm",
    "rms_error_without_ff_mm",
    "rms_error_with_ff_mm",
];

impl Tables {
    /// Reads the table files, each recognised by its columns.
    pub fn read(paths: &[&Path]) -> Result<Tables, TableError> {
        let mut t = Tables::default();
        for p in paths {
            let file = p.display().to_string();
            let text = sim_model::files::read_bounded(p, sim_model::files::MAX_ASSET_BYTES)
                .map_err(|e| TableError::Read {
                    file: file.clone(),
                    source: e,
                })?;
            t.add(&text, &file)?;
        }
        if t.cells.is_empty() {
            return Err(TableError::File {
                file: "the tables".into(),
                problem: "no cell to fit".into(),
            });
        }
        Ok(t)
    }

    /// Adds the cells of one table's text; `file` names it in errors.
    pub fn add(&mut self, text: &str, file: &str) -> Result<(), TableError> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim_start().starts_with('#') && !l.trim().is_empty());
        let Some((_, header)) = lines.next() else {
            return Err(TableError::File {
                file: file.into(),
                problem: "empty: expected a header line and rows".into(),
            });
        };
        let columns: Vec<&str> = header.split(',').map(str::trim).collect();
        let find = |name: &str| columns.iter().position(|c| *c == name);
        let (kind, wanted): (Figure, Vec<&str>) = if PEAK.iter().all(|c| find(c).is_some()) {
            (Figure::Peak, PEAK.to_vec())
        } else if RMS.iter().all(|c| find(c).is_some()) {
            (Figure::Rms, RMS.to_vec())
        } else {
            let missing = |set: &[&str]| {
                set.iter()
                    .filter(|c| find(c).is_none())
                    .copied()
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            return Err(TableError::File {
                file: file.into(),
                problem: format!(
                    "not a table of peak or RMS errors: found the columns `{}`; a peak table lacks {}, an RMS table lacks {}",
                    columns.join(", "),
                    missing(&PEAK),
                    missing(&RMS)
                ),
            });
        };
        let index: Vec<usize> = wanted.iter().filter_map(|c| find(c)).collect();
        let before = self.cells.len();
        for (n, line) in lines {
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let mut v = Vec::with_capacity(index.len());
            for (k, &i) in index.iter().enumerate() {
                let text = fields.get(i).copied().unwrap_or("");
                let x: f64 = text.parse().map_err(|_| TableError::File {
                    file: format!("{file}:{}", n + 1),
                    problem: format!("column `{}`: expected a number, found `{text}`", wanted[k]),
                })?;
                if !(x.is_finite() && x >= 0.0) {
                    return Err(TableError::File {
                        file: format!("{file}:{}", n + 1),
                        problem: format!(
                            "column `{}`: expected zero or a positive number, found {x}",
                            wanted[k]
                        ),
                    });
                }
                v.push(x);
            }
            let (slider, amp, without, with) = match kind {
                Figure::Peak => (v[0], v[1], v[2], v[3]),
                Figure::Rms => (1.0, v[0], v[1], v[2]),
            };
            if slider.fract() != 0.0 || !(1.0..=6.0).contains(&slider) {
                return Err(TableError::File {
                    file: format!("{file}:{}", n + 1),
                    problem: format!("column `slider`: expected 1 to 6, found {slider}"),
                });
            }
            // Following errors of this machine are micrometres to millimetres: a value of 1000 or
            // more "mm" is a table in micrometres.
            if without >= 1000.0 || with >= 1000.0 {
                return Err(TableError::File {
                    file: format!("{file}:{}", n + 1),
                    problem: format!(
                        "an error of {} mm is a metre: is the table in um? The columns say mm",
                        without.max(with)
                    ),
                });
            }
            for (arm, value) in [(Arm::Baseline, without), (Arm::Feedforward, with)] {
                self.cells.push(Cell {
                    figure: kind,
                    arm,
                    slider: slider as usize,
                    amplitude_mm: amp,
                    value_m: value * 1e-3,
                });
            }
        }
        if self.cells.len() == before {
            return Err(TableError::File {
                file: file.into(),
                problem: "a header but no rows".into(),
            });
        }
        self.sources.push(file.to_string());
        Ok(())
    }

    /// The amplitudes the cells need (mm), sorted.
    pub fn amplitudes_mm(&self) -> Vec<f64> {
        let mut a: Vec<f64> = self.cells.iter().map(|c| c.amplitude_mm).collect();
        a.sort_by(f64::total_cmp);
        a.dedup();
        a
    }

    /// The same tables without the cells `drop` selects (a hold-out).
    pub fn without(&self, drop: impl Fn(&Cell) -> bool) -> Tables {
        Tables {
            cells: self.cells.iter().filter(|c| !drop(c)).copied().collect(),
            sources: self.sources.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_tables_read_as_56_cells() {
        let mut t = Tables::default();
        t.add(
            include_str!("../../../../experiments/data/paper_table2_peak_error.csv"),
            "peak.csv",
        )
        .expect("peak table");
        t.add(
            include_str!("../../../../experiments/data/paper_rms_error_slider1.csv"),
            "rms.csv",
        )
        .expect("rms table");
        assert_eq!(t.cells.len(), 56);
        assert_eq!(t.amplitudes_mm(), [10.0, 20.0, 40.0, 60.0]);
        let c = t.cells[0];
        assert_eq!((c.slider, c.amplitude_mm, c.arm), (1, 10.0, Arm::Baseline));
        assert!((c.value_m - 1.069e-3).abs() < 1e-12);
    }

    #[test]
    fn bad_tables_name_the_file_and_the_column() {
        let mut t = Tables::default();
        let e = t
            .add("slider,amp,peak\n1,2,3\n", "x.csv")
            .expect_err("columns");
        assert!(
            e.to_string().contains("x.csv") && e.to_string().contains("amplitude_mm"),
            "{e}"
        );
        let e = t
            .add(
                "slider,amplitude_mm,peak_error_without_ff_mm,peak_error_with_ff_mm\n1,10,abc,0.5\n",
                "y.csv",
            )
            .expect_err("number");
        assert!(
            e.to_string().contains("y.csv:2") && e.to_string().contains("peak_error_without_ff_mm"),
            "{e}"
        );
        let e = t
            .add(
                "slider,amplitude_mm,peak_error_without_ff_mm,peak_error_with_ff_mm\n1,10,1069,638\n",
                "um.csv",
            )
            .expect_err("units");
        assert!(e.to_string().contains("in um"), "{e}");
        let e = t
            .add(
                "slider,amplitude_mm,peak_error_without_ff_mm,peak_error_with_ff_mm\n7,10,1,0.5\n",
                "s.csv",
            )
            .expect_err("slider");
        assert!(e.to_string().contains("1 to 6"), "{e}");
        assert!(t.add("# only a comment\n", "c.csv").is_err());
    }
}
