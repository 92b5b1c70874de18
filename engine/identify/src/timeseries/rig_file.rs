//! The identified machine as a rig file (the format of assets/rigs/ideal.toml): every field of the
//! known rig, with the identified values in place of the known ones and each identified value's
//! standard uncertainty in a trailing comment. What the record did not identify keeps the known
//! rig's value and says so.
//!
//! A value is written to the digit of a hundredth of its uncertainty (rounding moves it by at most
//! u / 200); a value known, not identified, is written as it was. The rig format bounds some fields
//! (no negative friction, a breakaway at least the Coulomb level): an estimate beyond a bound is
//! written at it, and the comment gives the estimate.

use sim_plant::as_built::{FrictionModel, RigPlatform};

use super::fit::{Status, TimeSeriesFit};
use super::params::Kind;

/// `v` to the digit of u / 100, or as it is when there is no uncertainty.
fn value(v: f64, u: f64) -> String {
    if u.is_finite() && u > 0.0 {
        let decimals = (2.0 - u.log10().floor()).clamp(0.0, 15.0) as usize;
        let s = format!("{v:.decimals$}");
        if s.parse::<f64>() == Ok(0.0) {
            "0.0".into()
        } else {
            s
        }
    } else {
        plain(v)
    }
}

/// A number as TOML takes it, shortest form (always with a decimal point or exponent).
fn plain(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

/// A micro-unit number to 1e-6 of its unit, trailing zeros trimmed.
fn micro(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0');
    let s = if s.ends_with('.') {
        format!("{s}0")
    } else {
        s.to_string()
    };
    if s == "-0.0" { "0.0".into() } else { s }
}

fn list(v: &[String]) -> String {
    format!("[{}]", v.join(", "))
}

fn u_text(u: f64) -> String {
    if u.is_finite() {
        format!("{u:.2e}")
    } else {
        "-".into()
    }
}

/// One per-slider field's values, uncertainties and whether any was identified.
struct Field {
    values: [f64; 6],
    u: [f64; 6],
    identified: [bool; 6],
}

impl Field {
    fn known(values: [f64; 6]) -> Field {
        Field {
            values,
            u: [f64::NAN; 6],
            identified: [false; 6],
        }
    }

    /// The values as written, read back.
    fn written(&self) -> [f64; 6] {
        std::array::from_fn(|i| {
            value(self.values[i], self.u[i])
                .parse()
                .unwrap_or(self.values[i])
        })
    }

    /// `name = [...]` with the uncertainties and `note` in its comment.
    fn line(&self, name: &str, unit: &str, note: &str) -> String {
        let vals: Vec<String> = (0..6).map(|i| value(self.values[i], self.u[i])).collect();
        let any = self.identified.iter().any(|b| *b);
        let comment = if any {
            let us: Vec<String> = (0..6).map(|i| u_text(self.u[i])).collect();
            let held: Vec<String> = (0..6)
                .filter(|&i| !self.identified[i])
                .map(|i| (i + 1).to_string())
                .collect();
            let held = if held.is_empty() {
                String::new()
            } else {
                format!(
                    "; sliders {} not identified (known value kept)",
                    held.join(", ")
                )
            };
            format!("  # u = {} {unit}{held}{note}", list(&us))
        } else {
            format!("  # not identified: the known rig's{note}")
        };
        format!("{name} = {}{comment}\n", list(&vals))
    }
}

impl TimeSeriesFit {
    /// Value, u and whether identified of a per-slider parameter of `kind` on slider `i`.
    fn slider_value(&self, kind: Kind, i: usize) -> Option<(f64, f64, bool)> {
        let e = self
            .estimates
            .iter()
            .find(|e| e.parameter.kind == kind && e.parameter.slider == Some(i))?;
        let identified = matches!(e.status, Status::Identified | Status::InCombination);
        Some((e.value, if identified { e.u } else { f64::NAN }, identified))
    }

    fn field(&self, kind: Kind, known: [f64; 6]) -> Field {
        let mut f = Field::known(known);
        for i in 0..6 {
            if let Some((v, u, true)) = self.slider_value(kind, i) {
                f.values[i] = v;
                f.u[i] = u;
                f.identified[i] = true;
            }
        }
        f
    }

    /// Covariance of two parameters' estimates (0 unless both are in the base set).
    fn cov(&self, a: usize, b: usize) -> f64 {
        let pa = self.base.iter().position(|c| c.lead == a);
        let pb = self.base.iter().position(|c| c.lead == b);
        match (pa, pb) {
            (Some(x), Some(y)) => self.covariance[(x, y)],
            _ => 0.0,
        }
    }

    /// A rig file of the machine as identified. `known_source_text` is the known rig's own text,
    /// whose `platform` entry is kept as written (a path relative to its folder stays relative);
    /// without it, the platform is written as the known rig resolved it.
    pub fn rig_toml(&self, known_source_text: Option<&str>) -> String {
        let k = &self.known;
        let mut out = String::new();
        out.push_str(&format!(
            "# The machine as built, identified by `sim identify` from the time series {}.\n",
            self.source
        ));
        out.push_str(&format!(
            "# Known rig: {} (its fields, with the identified values replaced; each identified value has its\n\
             # standard uncertainty u beside it). {} rows of {:.1} s at {:.0} Hz after a {} Hz zero-phase filter;\n\
             # base regressor condition number {:.1}; residual RMS per slider {} N.\n",
            self.known_rig,
            self.rows,
            self.duration_s,
            self.rate_hz,
            self.options.cutoff_hz,
            self.condition_number,
            list(&self.residual_rms_n.map(|r| format!("{r:.3}")))
        ));
        out.push_str("# Format: assets/rigs/ideal.toml. The force constants are the known rig's: a mass and a force\n\
                      # constant trade off, the record cannot tell them apart.\n\n");
        let title = if k.title.is_empty() {
            "a machine as built"
        } else {
            &k.title
        };
        out.push_str(&format!(
            "title = {:?}\n",
            format!("{title}, identified from {}", self.source)
        ));
        let platform = known_source_text
            .and_then(|t| t.parse::<toml::Table>().ok())
            .and_then(|t| {
                t.get("platform")
                    .and_then(|p| p.as_str().map(str::to_string))
            })
            .or(match &k.platform {
                RigPlatform::Given => None,
                RigPlatform::Builtin => Some("builtin".into()),
                RigPlatform::File(p) => Some(p.display().to_string()),
            });
        if let Some(p) = platform {
            out.push_str(&format!("platform = {p:?}\n"));
        }
        out.push_str(&self.sliders_section());
        out.push_str(&self.friction_section());
        out.push_str(&self.cogging_section());
        out.push_str(&self.cable_section());
        out.push_str(&self.chain_section());
        out.push_str(&self.geometry_section());
        out
    }

    fn sliders_section(&self) -> String {
        let k = &self.known;
        let mut out = String::from("\n[sliders]\n");
        // m_s,i is estimated with the leg mass held at the drawing's (only m_s,i + m_L is
        // identifiable), so it is the slider's own moving mass as the rig file means it.
        let known: [f64; 6] = std::array::from_fn(|i| {
            self.estimates
                .iter()
                .find(|e| e.parameter.kind == Kind::SliderMass && e.parameter.slider == Some(i))
                .map_or(0.0, |e| e.known)
        });
        let f = self.field(Kind::SliderMass, known);
        if f.identified.iter().any(|b| *b)
            || k.deviations.slider_mass_kg.iter().any(Option::is_some)
        {
            out.push_str(&f.line(
                "moving_mass_kg",
                "kg",
                &format!(
                    "; with the legs' {} kg each held (only m_s + m_L is identifiable)",
                    self.drawing_leg_mass_kg
                ),
            ));
        }
        if k.sliders.iter().any(|s| s.force_constant_n_per_a.is_some()) {
            let kf: Vec<String> = self
                .force_constants_n_per_a
                .iter()
                .map(|v| plain(*v))
                .collect();
            out.push_str(&format!(
                "force_constant_n_per_a = {}  # known, not identified\n",
                list(&kf)
            ));
        }
        out
    }

    fn friction_section(&self) -> String {
        let s = &self.known.sliders;
        let mut out = String::from("\n[sliders.friction]\n");
        let model = match s[0].friction.model {
            FrictionModel::Stribeck => "stribeck",
            FrictionModel::Lugre => "lugre",
        };
        out.push_str(&format!("model = {model:?}\n"));
        // Coulomb and cable drag are one column: the bearing gets the total less the known drag,
        // down to zero; below that the drag is lowered too.
        let total = self.field(
            Kind::Coulomb,
            std::array::from_fn(|i| s[i].friction.coulomb_n + s[i].cable.drag_n),
        );
        let mut coulomb = Field::known(std::array::from_fn(|i| s[i].friction.coulomb_n));
        let mut notes = Vec::new();
        for (i, s) in s.iter().enumerate() {
            if total.identified[i] {
                coulomb.identified[i] = true;
                coulomb.u[i] = total.u[i];
                coulomb.values[i] = (total.values[i] - s.cable.drag_n).max(0.0);
                if total.values[i] - s.cable.drag_n < 0.0 {
                    notes.push(format!(
                        "slider {}: estimate {:.4} N with the drag, below it",
                        i + 1,
                        total.values[i]
                    ));
                }
            }
        }
        let note = format!(
            "; bearing and cable drag are one column (the drag in [sliders.cable] is held){}",
            if notes.is_empty() {
                String::new()
            } else {
                format!("; {}", notes.join(", "))
            }
        );
        out.push_str(&coulomb.line("coulomb_n", "N", &note));
        let hump: [f64; 6] =
            std::array::from_fn(|i| (s[i].friction.breakaway_n - s[i].friction.coulomb_n).max(0.0));
        if hump.iter().any(|h| *h > 0.0) {
            let written = coulomb.written();
            let brk: Vec<String> = (0..6).map(|i| plain(written[i] + hump[i])).collect();
            out.push_str(&format!(
                "breakaway_n = {}  # the known hump above the Coulomb level, kept\n",
                list(&brk)
            ));
        }
        let per = |f: &dyn Fn(usize) -> f64| list(&(0..6).map(|i| plain(f(i))).collect::<Vec<_>>());
        out.push_str(&format!(
            "breakaway_velocity_m_per_s = {}  # known: it sets the Coulomb level's smoothing\n",
            per(&|i| s[i].friction.breakaway_velocity_m_per_s)
        ));
        let mut viscous = self.field(
            Kind::Viscous,
            std::array::from_fn(|i| {
                s[i].friction.viscous_n_s_per_m + self.drawing_viscous_n_s_per_m
            }),
        );
        let mut clipped = Vec::new();
        for i in 0..6 {
            let rig = viscous.values[i] - self.drawing_viscous_n_s_per_m;
            if viscous.identified[i] && rig < 0.0 {
                clipped.push(format!("slider {}: estimate {rig:.4}", i + 1));
            }
            viscous.values[i] = rig.max(0.0);
        }
        let note = format!(
            "; beyond the drawing's {} N s/m{}",
            self.drawing_viscous_n_s_per_m,
            if clipped.is_empty() {
                String::new()
            } else {
                format!(
                    "; written as 0, a friction cannot be negative: {}",
                    clipped.join(", ")
                )
            }
        );
        out.push_str(&viscous.line("viscous_n_s_per_m", "N s/m", &note));
        out.push_str(&format!(
            "lugre_stiffness_n_per_m = {}\n",
            per(&|i| s[i].friction.lugre_stiffness_n_per_m)
        ));
        out.push_str(&format!(
            "lugre_damping_n_s_per_m = {}\n",
            per(&|i| s[i].friction.lugre_damping_n_s_per_m)
        ));
        out
    }

    fn cogging_section(&self) -> String {
        let s = &self.known.sliders;
        let orders = super::params::cogging_orders(&self.known);
        let mut out = String::from("\n[sliders.cogging]\n");
        let pitch: Vec<String> = (0..6).map(|i| plain(s[i].cogging.pitch_m)).collect();
        out.push_str(&format!("pitch_m = {}\n", list(&pitch)));
        for n in orders {
            let idx = |kind: Kind, i: usize| {
                self.estimates
                    .iter()
                    .position(|e| e.parameter.kind == kind && e.parameter.slider == Some(i))
            };
            let mut amp = Field::known([0.0; 6]);
            let mut phase = Field::known([0.0; 6]);
            for (i, slider) in s.iter().enumerate() {
                let (a, b) = super::params::cogging_coefficient(slider, n);
                amp.values[i] = a.hypot(b);
                phase.values[i] = b.atan2(a);
                let (Some(ja), Some(jb)) =
                    (idx(Kind::CoggingSin(n), i), idx(Kind::CoggingCos(n), i))
                else {
                    continue;
                };
                let (ea, eb) = (&self.estimates[ja], &self.estimates[jb]);
                let ok = |st: Status| matches!(st, Status::Identified | Status::InCombination);
                if !(ok(ea.status) && ok(eb.status)) {
                    continue;
                }
                let (a, b) = (ea.value, eb.value);
                let r2 = a * a + b * b;
                let (saa, sbb, sab) = (self.cov(ja, ja), self.cov(jb, jb), self.cov(ja, jb));
                amp.values[i] = r2.sqrt();
                phase.values[i] = b.atan2(a);
                amp.u[i] = ((a * a * saa + 2.0 * a * b * sab + b * b * sbb) / r2).sqrt();
                phase.u[i] = ((b * b * saa - 2.0 * a * b * sab + a * a * sbb) / (r2 * r2)).sqrt();
                amp.identified[i] = true;
                phase.identified[i] = true;
            }
            out.push_str(&format!("[[sliders.cogging.harmonic]]\norder = {n}\n"));
            out.push_str(&amp.line(
                "amplitude_n",
                "N",
                "; from the sine and cosine coefficients",
            ));
            out.push_str(&phase.line("phase_rad", "rad", ""));
        }
        out
    }

    fn cable_section(&self) -> String {
        let s = &self.known.sliders;
        let mut out = String::from("\n[sliders.cable]\n");
        let f = self.field(
            Kind::CableForce,
            std::array::from_fn(|i| s[i].cable.force_n),
        );
        out.push_str(&f.line(
            "force_n",
            "N",
            "; with any constant offset of the current measurement",
        ));
        let k = self.field(
            Kind::CableStiffness,
            std::array::from_fn(|i| s[i].cable.stiffness_n_per_m),
        );
        out.push_str(&k.line("stiffness_n_per_m", "N/m", ""));
        let drag: Vec<String> = (0..6).map(|i| plain(s[i].cable.drag_n)).collect();
        out.push_str(&format!(
            "drag_n = {}  # known: it is one column with the Coulomb level\n",
            list(&drag)
        ));
        out
    }

    fn chain_section(&self) -> String {
        let s = &self.known.sliders;
        let per = |f: &dyn Fn(usize) -> f64| list(&(0..6).map(|i| plain(f(i))).collect::<Vec<_>>());
        let mut out = String::from(
            "\n[chain]                          # known: the measured current is downstream of the command chain\n",
        );
        out.push_str(&format!("command_gain = {}\n", per(&|i| s[i].chain.gain)));
        out.push_str(&format!(
            "command_offset_v = {}\n",
            per(&|i| s[i].chain.offset_v)
        ));
        out.push_str(&format!(
            "feedforward_gain = {}\n",
            per(&|i| s[i].chain.feedforward_gain)
        ));
        out.push_str(&format!(
            "feedforward_offset_n = {}\n",
            per(&|i| s[i].chain.feedforward_offset_n)
        ));
        if s.iter().all(|x| x.chain.encoder_resolution_m.is_some()) {
            out.push_str(&format!(
                "encoder_resolution_m = {}\n",
                per(&|i| s[i].chain.encoder_resolution_m.unwrap_or(0.0))
            ));
        }
        out
    }

    fn geometry_section(&self) -> String {
        let d = &self.known.deviations;
        let vectors = |v: &[nalgebra::Vector3<f64>; 6]| {
            list(
                &v.iter()
                    .map(|x| list(&x.iter().map(|c| micro(c * 1e6)).collect::<Vec<_>>()))
                    .collect::<Vec<_>>(),
            )
        };
        let mut out = String::from(
            "\n[geometry]                       # known: the kinematics the regressor was built on\n",
        );
        out.push_str(&format!("rail_origin_um = {}\n", vectors(&d.rail_origin_m)));
        out.push_str(&format!(
            "rail_rotation_urad = {}\n",
            vectors(&d.rail_rotation_rad)
        ));
        out.push_str(&format!(
            "platform_joint_um = {}\n",
            vectors(&d.platform_joint_m)
        ));
        out.push_str(&format!(
            "leg_length_um = {}\n",
            list(
                &d.leg_length_m
                    .iter()
                    .map(|x| micro(x * 1e6))
                    .collect::<Vec<_>>()
            )
        ));
        out
    }
}
