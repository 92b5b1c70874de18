//! The columns of every table the simulator writes, declared once: the writers build their
//! headers from these lists and `docs/outputs.md` shows them (a test keeps the two equal).
//!
//! One naming scheme everywhere: `<quantity>_<slider>_<unit>` in a flat table (`q_1_m`,
//! `force_3_n`), the unit spelled in SI (`m`, `m_per_s`, `n`, `a`, `v`, `s`); a count or a label
//! has no unit. The quantities: `q_ref` (the reference slider position), `q` (the encoder's),
//! `q_dot` (the velocity estimate), `error` (the following error `q_ref - q`), `feedback`,
//! `feedforward` and `force` (slider forces), `current` (the motor current).

/// One column of a table, or six of them when `per_slider` (`{i}` in the name is 1 to 6).
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    /// The header name; for a per-slider column a pattern with `{i}` for the slider number, and
    /// `<...>` for a placeholder standing for columns the experiment decides.
    pub name: &'static str,
    /// The unit, as in the name; empty for a count, a flag or a label.
    pub unit: &'static str,
    /// What the column holds, one line of plain text (Markdown allowed) for `docs/outputs.md`.
    pub meaning: &'static str,
    /// The column stands for six, one per slider (1 to 6), written next to each other.
    pub per_slider: bool,
}

const fn col(name: &'static str, unit: &'static str, meaning: &'static str) -> Column {
    Column {
        name,
        unit,
        meaning,
        per_slider: false,
    }
}

const fn slider(name: &'static str, unit: &'static str, meaning: &'static str) -> Column {
    Column {
        name,
        unit,
        meaning,
        per_slider: true,
    }
}

/// The values the `phase` column of `timeseries.csv` takes.
pub const PHASES: [&str; 4] = ["hold", "discard", "measure", "ramp_down"];

/// `timeseries.csv` (`sim run --out`, `sim exp --series`): one row per servo tick.
pub fn timeseries() -> Vec<Column> {
    vec![
        col("time_s", "s", "the run's time, from the start of the hold"),
        col(
            "phase",
            "",
            "`hold` (the start pose held), `discard` (motion left out of the figures), `measure` (the window the figures cover) or `ramp_down` (the commands ramped to zero after a failure or a trip)",
        ),
        slider("q_ref_{i}_m", "m", "reference slider position"),
        slider("q_{i}_m", "m", "slider position read by the encoder"),
        slider("q_dot_{i}_m_per_s", "m/s", "slider velocity estimate"),
        slider("error_{i}_m", "m", "following error q_ref - q"),
        slider("feedback_{i}_n", "N", "the servo law's force command"),
        slider(
            "feedforward_{i}_n",
            "N",
            "the model's force command (added at the current loop)",
        ),
        slider("current_{i}_a", "A", "motor current"),
        slider(
            "current_limited_{i}",
            "",
            "1 when the drive limited its current on this tick (DAC, peak or continuous rating), else 0",
        ),
        col(
            "interferometer_m",
            "m",
            "laser interferometer displacement along its beam (NaN on the rig back end)",
        ),
        col(
            "accelerometer_x_v",
            "V",
            "triaxial accelerometer, x channel",
        ),
        col(
            "accelerometer_y_v",
            "V",
            "triaxial accelerometer, y channel",
        ),
        col(
            "accelerometer_z_v",
            "V",
            "triaxial accelerometer, z channel",
        ),
    ]
}

/// `sim invdyn`'s CSV: the model's slider positions and forces along the motion.
pub fn invdyn() -> Vec<Column> {
    vec![
        col("time_s", "s", "time from the start of the motion"),
        slider("q_{i}_m", "m", "slider position (inverse kinematics)"),
        slider(
            "force_{i}_n",
            "N",
            "slider force (virtual-work inverse dynamics, gravity included)",
        ),
    ]
}

/// `summary.csv` (`sim exp`): one row per point. The swept keys and the metrics depend on the
/// experiment: they stand between `index` and `status`, and after the sliders' columns.
pub fn summary_csv() -> Vec<Column> {
    vec![
        col("index", "", "the point's number in the experiment"),
        col(
            "<swept keys>",
            "",
            "one column per dotted key that made the points (`controller` is the controller's label), in name order",
        ),
        col("status", "", "`completed` or `failed`"),
        slider(
            "peak_error_{i}_m",
            "m",
            "peak following error over the window",
        ),
        slider(
            "rms_error_{i}_m",
            "m",
            "RMS following error over the window (eq. 28)",
        ),
        slider(
            "peak_current_{i}_a",
            "A",
            "peak motor current over the window",
        ),
        slider(
            "current_limit_ticks_{i}",
            "",
            "ticks of the window on which the drive limited its current",
        ),
        col(
            "<metrics>",
            "",
            "one column per metric of results.json, in name order (the name carries the unit, or `_ratio` or `_relative` for a fraction)",
        ),
        col(
            "error",
            "",
            "why a failed point failed; empty when completed",
        ),
    ]
}

/// The column names of `cols`, each per-slider column six times (slider 1 to 6, next to each
/// other, as the writers lay them out).
pub fn names(cols: &[Column]) -> Vec<String> {
    cols.iter()
        .flat_map(|c| {
            if c.per_slider {
                (1..=6)
                    .map(|i| c.name.replace("{i}", &i.to_string()))
                    .collect()
            } else {
                vec![c.name.to_string()]
            }
        })
        .collect()
}

/// `cols` as a Markdown table (column, unit, meaning), as `docs/outputs.md` shows it.
pub fn markdown(cols: &[Column]) -> String {
    let mut out = String::from("| column | unit | meaning |\n|---|---|---|\n");
    for c in cols {
        let name = if c.per_slider {
            format!("`{}` (i = 1..6)", c.name.replace("{i}", "i"))
        } else {
            format!("`{}`", c.name)
        };
        let unit = if c.unit.is_empty() { "-" } else { c.unit };
        out.push_str(&format!("| {name} | {unit} | {} |\n", c.meaning));
    }
    out
}

/// Every table, by the name `docs/outputs.md` marks it with (`<!-- schema:NAME -->`).
pub fn tables() -> Vec<(&'static str, Vec<Column>)> {
    vec![
        ("timeseries.csv", timeseries()),
        ("invdyn.csv", invdyn()),
        ("summary.csv", summary_csv()),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_names_follow_the_scheme() {
        for (table, cols) in tables() {
            for name in names(&cols) {
                if name.starts_with('<') {
                    continue;
                }
                assert!(
                    name.chars()
                        .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_'),
                    "{table}: {name}"
                );
            }
            let all = names(&cols);
            let mut unique = all.clone();
            unique.sort();
            unique.dedup();
            assert_eq!(unique.len(), all.len(), "{table}: a name twice");
        }
    }
}
