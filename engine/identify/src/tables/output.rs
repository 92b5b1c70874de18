//! A table fit written out: the rig file with the identified values (their standard uncertainties
//! in a comment beside them) and the report.

use super::fit::TableFit;
use super::simulate::{Kind, ParamSpec};

/// The six values of `kind` in a fit (NaN where the slider's value was not fitted).
fn six(fit: &TableFit, kind: Kind, values: &[f64]) -> [f64; 6] {
    let mut out = [f64::NAN; 6];
    for (p, v) in fit.params.iter().zip(values) {
        if p.kind == kind {
            out[p.slider] = *v;
        }
    }
    out
}

fn list(v: &[f64; 6], digits: usize) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:.digits$}")).collect();
    format!("[{}]", items.join(", "))
}

/// `text` with `field = value` set in `[table]` (the old line replaced, or a new one after the
/// table's header, or a new table at the end), with `comment` after it.
fn set_field(text: &str, table: &str, field: &str, value: &str, comment: &str) -> String {
    let header = format!("[{table}]");
    let lines: Vec<&str> = text.lines().collect();
    let mut out: Vec<String> = Vec::with_capacity(lines.len() + 2);
    let mut in_table = false;
    let mut done = false;
    let line = format!("{field} = {value}  # {comment}");
    for l in &lines {
        let t = l.trim_start();
        if t.starts_with('[') {
            if in_table && !done {
                out.push(line.clone());
                done = true;
            }
            in_table = t.starts_with(&header);
        }
        if in_table && !done {
            let key = t.split('=').next().map(str::trim).unwrap_or("");
            if !t.starts_with('#') && key == field {
                out.push(line.clone());
                done = true;
                continue;
            }
        }
        out.push((*l).to_string());
    }
    if !done {
        if !in_table {
            out.push(String::new());
            out.push(header);
        }
        out.push(line);
    }
    let mut s = out.join("\n");
    s.push('\n');
    s
}

impl TableFit {
    /// The rig file: `base` (the rig's own text) with every fitted field set to the estimate and
    /// its standard uncertainties in a comment, under a header that says where the numbers come
    /// from.
    pub fn rig_toml(&self, base: &str, tables: &[String], command: &str) -> String {
        let mut text = format!(
            "# Identified by `sim identify` from {} ({} cells), starting from {}:\n#   {command}\n# \
             Each fitted field carries its standard uncertainty (k = 1) in the comment beside it.\n",
            tables.join(", "),
            self.cells.len(),
            self.rig
        );
        text.push_str(base);
        for kind in Kind::ALL {
            let est = six(self, kind, &self.estimate);
            if est.iter().all(|v| v.is_nan()) {
                continue;
            }
            let u = six(self, kind, &self.uncertainty);
            let digits = match kind {
                Kind::MovingMass | Kind::FeedforwardGain => 3,
                Kind::ForceConstant | Kind::FeedforwardOffset | Kind::Viscous => 2,
            };
            let (table, field) = kind.field();
            text = set_field(
                &text,
                table,
                field,
                &list(&est, digits),
                &format!("identified; u = {}", list(&u, digits + 1)),
            );
        }
        text
    }

    /// The report: the estimates with their uncertainties against the start and the prior, every
    /// cell measured, at the start and fitted with its residual, and the parameters' correlations.
    pub fn report_markdown(&self, title: &str) -> String {
        let mut out = format!("# {title}\n\n");
        self.report_summary(&mut out);
        self.report_parameters(&mut out);
        self.report_mirrored_biases(&mut out);
        self.report_cells(&mut out);
        self.report_correlations(&mut out);
        out
    }

    /// The report's opening paragraph: how many cells fit how well, the fit's effort and the
    /// residual scale.
    fn report_summary(&self, out: &mut String) {
        let worst = self
            .cells
            .iter()
            .map(|c| c.residual().abs())
            .fold(0.0, f64::max);
        let within = |lim: f64| {
            self.cells
                .iter()
                .filter(|c| c.residual().abs() <= lim)
                .count()
        };
        out.push_str(&format!(
            "{} cells; fitted within 5 %: {}, within 10 %: {}, within 30 %: {}; the largest deviation {:.1} %. \
             {} iterations, {} simulations of the table, {:.0} s. Residual scale s^2 = {:.3} (the cells' scatter about the \
             model in units of the assumed 2 %; the uncertainties below include it).\n\n",
            self.cells.len(),
            within(0.05),
            within(0.10),
            within(0.30),
            worst * 100.0,
            self.iterations,
            self.evaluations,
            self.elapsed_s,
            self.scale
        ));
    }

    /// The report's table of parameters: start, estimate, uncertainty and prior of each.
    fn report_parameters(&self, out: &mut String) {
        out.push_str("## Parameters\n\n| parameter | start | identified | u (k = 1) | prior |\n|---|---|---|---|---|\n");
        for (i, p) in self.params.iter().enumerate() {
            out.push_str(&format!(
                "| {} | {:.4} | {:.4} | {:.4} | {:.3} +- {:.3} {} |\n",
                p.name(),
                self.start[i],
                self.estimate[i],
                self.uncertainty[i],
                p.prior,
                p.prior_sigma,
                p.kind.unit()
            ));
        }
    }

    /// The report's section on the sign a table cannot see: each slider's static miss and mirrored
    /// bias, where both its feedforward gain and bias were fitted (nothing otherwise).
    fn report_mirrored_biases(&self, out: &mut String) {
        let gains = six(self, Kind::FeedforwardGain, &self.estimate);
        let biases = six(self, Kind::FeedforwardOffset, &self.estimate);
        if (0..6).any(|i| gains[i].is_finite() && biases[i].is_finite()) {
            out.push_str(
                "\n## The sign the tables hardly see\n\nA peak or RMS error sees the static part of the \
                 feedforward's miss, D = G (1 - g) - o (G the slider's static load at home), mostly by its \
                 size: its sign shows only through (1 - g) times the change of the static load along the \
                 motion. Where g is near 1 the mirrored bias o' = 2 G (1 - g) - o fits the cells nearly \
                 alike, and a fit may end on either (the start decides); a record of the error's sign (a \
                 time series) tells them apart.\n\n\
                 | slider | G (N) | g | o (N) | D (N) | o' (N) |\n|---|---|---|---|---|---|\n",
            );
            for i in 0..6 {
                let (g, o) = (gains[i], biases[i]);
                if !(g.is_finite() && o.is_finite()) {
                    continue;
                }
                let big_g = self.static_load_n.get(i).copied().unwrap_or(f64::NAN);
                let d = super::fit::static_miss_n(big_g, g, o);
                out.push_str(&format!(
                    "| {} | {big_g:.3} | {g:.3} | {o:.2} | {d:+.2} | {:.2} |\n",
                    i + 1,
                    super::fit::mirrored_bias_n(big_g, g, o)
                ));
            }
        }
    }

    /// The report's table of cells: measured, at the start and fitted (um), with the residual.
    fn report_cells(&self, out: &mut String) {
        out.push_str("\n## Cells\n\n| cell | measured (um) | start (um) | fitted (um) | fitted / measured - 1 |\n|---|---|---|---|---|\n");
        for c in &self.cells {
            out.push_str(&format!(
                "| {} | {:.1} | {:.1} | {:.1} | {:+.1} % |\n",
                c.cell.name(),
                c.cell.value_m * 1e6,
                c.start_m * 1e6,
                c.fitted_m * 1e6,
                c.residual() * 100.0
            ));
        }
    }

    /// The report's correlations: the strongest pairs (|r| > 0.5), strongest first, then the whole
    /// matrix.
    fn report_correlations(&self, out: &mut String) {
        out.push_str(
            "\n## Correlations\n\nThe strongest correlations between estimates (|r| > 0.5):\n\n",
        );
        let mut pairs = Vec::new();
        for i in 0..self.params.len() {
            for j in 0..i {
                let r = self.correlation[(i, j)];
                if r.abs() > 0.5 {
                    pairs.push((r, i, j));
                }
            }
        }
        pairs.sort_by(|a, b| b.0.abs().total_cmp(&a.0.abs()));
        if pairs.is_empty() {
            out.push_str("none.\n");
        }
        for (r, i, j) in pairs {
            out.push_str(&format!(
                "- {} and {}: {r:+.2}\n",
                self.params[i].name(),
                self.params[j].name()
            ));
        }
        self.report_correlation_matrix(out);
    }

    /// The report's whole correlation matrix, each parameter named by a letter for its kind and
    /// its slider's number.
    fn report_correlation_matrix(&self, out: &mut String) {
        let symbol = |p: &ParamSpec| {
            format!(
                "{}{}",
                match p.kind {
                    Kind::MovingMass => "m",
                    Kind::ForceConstant => "K",
                    Kind::FeedforwardGain => "g",
                    Kind::FeedforwardOffset => "f",
                    Kind::Viscous => "b",
                },
                p.slider + 1
            )
        };
        out.push_str(
            "\nThe whole correlation matrix (m: moving mass, K: force constant, g: feedforward gain, \
             f: feedforward bias, b: viscous friction; the digit is the slider):\n\n|   |",
        );
        for p in &self.params {
            out.push_str(&format!(" {} |", symbol(p)));
        }
        out.push_str("\n|---|");
        out.push_str(&"---|".repeat(self.params.len()));
        out.push('\n');
        for (i, p) in self.params.iter().enumerate() {
            out.push_str(&format!("| {} |", symbol(p)));
            for j in 0..self.params.len() {
                out.push_str(&format!(" {:+.2} |", self.correlation[(i, j)]));
            }
            out.push('\n');
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_field_is_replaced_inserted_or_added_with_its_table() {
        let t = "[sliders]\nmoving_mass_kg = [1, 2]  # old\nother = 1\n[chain]\ngain = 1\n";
        let s = set_field(t, "sliders", "moving_mass_kg", "[3]", "new");
        assert!(
            s.contains("moving_mass_kg = [3]  # new") && !s.contains("# old"),
            "{s}"
        );
        let s = set_field(t, "chain", "feedforward_gain", "[2]", "c");
        assert!(
            s.ends_with("gain = 1\nfeedforward_gain = [2]  # c\n"),
            "{s}"
        );
        let s = set_field("title = \"x\"\n", "chain", "feedforward_gain", "[2]", "c");
        assert!(s.contains("[chain]\nfeedforward_gain = [2]  # c"), "{s}");
        let s = set_field(t, "sliders", "force_constant_n_per_a", "[9]", "k");
        assert!(
            s.contains("other = 1\nforce_constant_n_per_a = [9]  # k\n[chain]"),
            "{s}"
        );
    }
}
