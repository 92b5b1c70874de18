//! The fit as a Markdown report: what was used, the estimates with their uncertainties, the
//! identifiable combinations, what the record cannot identify and why, and the residuals.

use super::LoadTiming;
use super::fit::{Status, TimeSeriesFit};

fn number(v: f64) -> String {
    if !v.is_finite() {
        "-".into()
    } else if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e-3 && v.abs() < 1e4 {
        format!("{v:.5}")
    } else {
        format!("{v:.4e}")
    }
}

fn status_text(s: Status) -> &'static str {
    match s {
        Status::Identified => "identified",
        Status::InCombination => "in a combination (partners held)",
        Status::HeldAtKnown => "not identifiable here: known value held",
        Status::Structural => "structural: known value held",
        Status::NotExcited => "not excited: known value held",
    }
}

impl TimeSeriesFit {
    /// The report: tables of the estimates with u, the combinations, the condition number and the
    /// residuals, and the route's method in a few lines.
    pub fn report_markdown(&self) -> String {
        let mut s = String::new();
        self.report_method(&mut s);
        self.report_estimates(&mut s);
        self.report_not_identifiable(&mut s);
        self.report_residuals(&mut s);
        s
    }

    /// The report's title and its table of what was used: the record, the filters, the rows, the
    /// loads' timing, the parameters, the condition number, the uncertainties' method and the force
    /// constants.
    fn report_method(&self, s: &mut String) {
        let o = &self.options;
        s.push_str(&format!(
            "# Identification from the time series {}\n\n",
            self.source
        ));
        s.push_str(&format!("Known rig: {}.\n\n", self.known_rig));
        s.push_str("| | |\n|---|---|\n");
        // A filtered record's samples are what the derivative filter leaves of it (its ends
        // trimmed): say so, not to read as the file's length.
        s.push_str(&format!(
            "| record | {:.2} s at {:.0} Hz{} |\n",
            self.duration_s,
            self.record_rate_hz,
            if self.filtered {
                ", after the derivative filter's ends are trimmed"
            } else {
                ""
            }
        ));
        if self.filtered {
            s.push_str(&format!(
                "| filters | positions: zero-phase 2nd-order Butterworth at {} Hz (forward and backward), then central differences; every regressor column and the forces: the same at {} Hz; ends trimmed by 2 / cutoff; decimated by {} to {:.0} Hz |\n",
                o.derivative_cutoff_hz, o.cutoff_hz, self.decimation, self.rate_hz
            ));
        } else {
            s.push_str("| filters | none: exact rates and accelerations |\n");
        }
        s.push_str(&format!(
            "| rows | {} (instant x slider); {} left out at rest (below {} m/s for {} s) |\n",
            self.rows, self.rows_at_rest, o.rest_speed_m_per_s, o.rest_duration_s
        ));
        s.push_str(&format!(
            "| loads | {} |\n",
            match o.load_timing {
                LoadTiming::Continuous => "acting continuously (a real rig)",
                LoadTiming::HeldOverPeriod =>
                    "held over each servo period from its start (the simulator)",
            }
        ));
        s.push_str(&format!(
            "| parameters | {} ({} base combinations) |\n",
            self.estimates.len(),
            self.base.len()
        ));
        s.push_str(&format!(
            "| condition number | {:.2} (weighted base regressor, unit-norm columns); smallest relative singular value of all excited parameters {:.2e}; rank threshold {:.0e} of the largest parameter force |\n",
            self.condition_number,
            self.spectrum.last().copied().unwrap_or(0.0),
            o.rank_tolerance
        ));
        s.push_str(&format!(
            "| uncertainties | Newey-West over {} lags of the decimated residuals (they are correlated by the filter); the plain sigma^2 (X'WX)^-1 would be {:.2} times smaller (median) |\n",
            self.hac_lags,
            self.inflation()
        ));
        s.push_str(&format!(
            "| force constants | {:?} N/A, from the known rig (not identifiable with the masses) |\n\n",
            self.force_constants_n_per_a
        ));
    }

    /// The report's tables of the estimates (with u, the known value and the status) and of the
    /// identifiable combinations.
    fn report_estimates(&self, s: &mut String) {
        s.push_str("## Estimates\n\n| parameter | unit | estimate | u | known | status |\n|---|---|---|---|---|---|\n");
        for e in &self.estimates {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} |\n",
                e.parameter.name,
                e.parameter.unit,
                number(e.value),
                number(e.u),
                number(e.known),
                status_text(e.status)
            ));
        }
        s.push_str("\n## Identifiable combinations\n\nEach base parameter is the combination below; the others in it are held at their known values, so the estimate above is the lead parameter's own value given them.\n\n| combination | value | u |\n|---|---|---|\n");
        for b in self.base.iter().filter(|b| !b.terms.is_empty()) {
            s.push_str(&format!(
                "| {} | {} | {} |\n",
                b.text,
                number(b.value),
                number(b.u)
            ));
        }
    }

    /// The report's list of what the record cannot identify, and why.
    fn report_not_identifiable(&self, s: &mut String) {
        s.push_str("\n## Not identifiable\n\n");
        for e in self
            .estimates
            .iter()
            .filter(|e| e.parameter.structural.is_some())
        {
            s.push_str(&format!(
                "- {}: {}.\n",
                e.parameter.name,
                e.parameter.structural.unwrap_or("")
            ));
        }
        for l in self.not_identifiable() {
            s.push_str(&format!("- {l}.\n"));
        }
    }

    /// The report's table of each slider's residual and force RMS (N), and what this route does
    /// not see.
    fn report_residuals(&self, s: &mut String) {
        s.push_str(
            "\n## Residuals\n\n| slider | residual RMS (N) | force RMS (N) |\n|---|---|---|\n",
        );
        for i in 0..6 {
            s.push_str(&format!(
                "| {} | {:.4} | {:.3} |\n",
                i + 1,
                self.residual_rms_n[i],
                self.force_rms_n[i]
            ));
        }
        s.push_str("\nNot seen by this route: the command chain's gain and offset (the measured current is downstream of them; an offset of the current measurement is one column with the cable force f0); the cable drag apart from the Coulomb level (one column); the Stribeck hump (the known rig's is kept).\n");
    }

    /// Median ratio of the correlation-corrected uncertainty to the plain one.
    pub fn inflation(&self) -> f64 {
        let mut r: Vec<f64> = self
            .estimates
            .iter()
            .filter(|e| e.u.is_finite() && e.u_uncorrelated > 0.0)
            .map(|e| e.u / e.u_uncorrelated)
            .collect();
        if r.is_empty() {
            return f64::NAN;
        }
        r.sort_by(f64::total_cmp);
        r[r.len() / 2]
    }
}
