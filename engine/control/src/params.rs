//! Controller parameters: named values with defaults declared by the controller, overridden by name
//! from an experiment or the command line (`--set kp_n_per_m=2e5`) without editing the controller.

use std::collections::BTreeMap;
use std::fmt;

/// One parameter value. An override must keep the default's kind (a number stays a number).
#[derive(Clone, Debug, PartialEq)]
pub enum Param {
    /// A number; an override must be finite.
    Number(f64),
    /// `true` or `false`.
    Bool(bool),
    /// A text, such as a mode's name.
    Text(String),
}

impl fmt::Display for Param {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Param::Number(v) => write!(f, "{v}"),
            Param::Bool(v) => write!(f, "{v}"),
            Param::Text(v) => write!(f, "\"{v}\""),
        }
    }
}

impl Param {
    /// "a number", "true or false" or "text": what a value of this kind is, for messages.
    pub fn kind(&self) -> &'static str {
        match self {
            Param::Number(_) => "a number",
            Param::Bool(_) => "true or false",
            Param::Text(_) => "text",
        }
    }
}

/// A parameter that is unknown, of the wrong kind, or cannot be parsed.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ParamError {
    /// An override names a parameter the controller does not declare.
    #[error("unknown parameter `{name}`; the parameters are: {known}")]
    Unknown {
        /// The name given.
        name: String,
        /// The declared names, comma-separated, in name order.
        known: String,
    },
    /// A value is not of the declared kind, or a written number does not parse or is not finite.
    #[error("parameter `{name}`: expected {expected}, found `{found}`")]
    WrongKind {
        /// The parameter's name.
        name: String,
        /// The declared kind, as [`Param::kind`] says it.
        expected: &'static str,
        /// The value found, as written or displayed.
        found: String,
    },
    /// A text parameter declared with its allowed values, given another.
    #[error("parameter `{name}`: expected one of {allowed}; found \"{found}\"")]
    NotAllowed {
        /// The parameter's name.
        name: String,
        /// The allowed values, quoted and comma-separated.
        allowed: String,
        /// The text given.
        found: String,
    },
    /// An override without `=`.
    #[error("parameter override `{text}`: expected name=value")]
    Syntax {
        /// The override as written.
        text: String,
    },
    /// A controller reads a parameter its parameters do not have.
    #[error("parameter `{name}` is missing")]
    Missing {
        /// The parameter's name.
        name: String,
    },
    /// New parameters were given while running to a controller that reads them only at start
    /// ([`crate::Controller::set_params`]).
    #[error("this controller takes its parameters at start only")]
    AtStartOnly,
    /// The controller's model that the parameters give fails the platform's checks.
    #[error("the model these parameters give is refused: {0}")]
    Model(sim_model::DescriptionError),
}

/// A parameter's new value: as written by a user (`--set kp_n_per_m=2e5`: parsed as the default's
/// kind), or already typed (an experiment's JSON, the viewer's form), which keeps its kind.
#[derive(Clone, Debug, PartialEq)]
pub enum OverrideValue {
    /// The text after `=`, parsed as the default's kind when applied.
    Written(String),
    /// A typed value, applied only if it is of the default's kind.
    Typed(Param),
}

/// One parameter override: a name and its new value, kept typed from where it was given to where
/// it is applied ([`Params::apply_overrides`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// The parameter's name.
    pub name: String,
    /// The new value.
    pub value: OverrideValue,
}

impl Override {
    /// `name=value` as written on a command line.
    pub fn parse(text: &str) -> Result<Override, ParamError> {
        let Some((name, value)) = text.split_once('=') else {
            return Err(ParamError::Syntax {
                text: text.to_string(),
            });
        };
        Ok(Override {
            name: name.trim().to_string(),
            value: OverrideValue::Written(value.to_string()),
        })
    }

    /// `name` set to the typed `value`.
    pub fn typed(name: &str, value: Param) -> Override {
        Override {
            name: name.to_string(),
            value: OverrideValue::Typed(value),
        }
    }

    /// Every `name=value` of `texts`, or the first that does not read.
    pub fn parse_all(texts: &[String]) -> Result<Vec<Override>, ParamError> {
        texts.iter().map(|t| Override::parse(t)).collect()
    }
}

impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.value {
            OverrideValue::Written(v) => write!(f, "{}={v}", self.name),
            OverrideValue::Typed(v) => write!(f, "{}={v}", self.name),
        }
    }
}

/// A controller's parameters by name, in name order.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Params(pub BTreeMap<String, Param>);

impl Params {
    /// Parameters from (name, value) pairs.
    pub fn from_numbers(pairs: &[(&str, f64)]) -> Params {
        Params(
            pairs
                .iter()
                .map(|(k, v)| (k.to_string(), Param::Number(*v)))
                .collect(),
        )
    }

    /// The number `name` (an error names it when it is missing or not a number).
    pub fn number(&self, name: &str) -> Result<f64, ParamError> {
        match self.0.get(name) {
            Some(Param::Number(v)) => Ok(*v),
            Some(other) => Err(ParamError::WrongKind {
                name: name.to_string(),
                expected: "a number",
                found: other.to_string(),
            }),
            None => Err(ParamError::Missing {
                name: name.to_string(),
            }),
        }
    }

    /// The text `name`.
    pub fn text(&self, name: &str) -> Result<&str, ParamError> {
        match self.0.get(name) {
            Some(Param::Text(v)) => Ok(v),
            Some(other) => Err(ParamError::WrongKind {
                name: name.to_string(),
                expected: "text",
                found: other.to_string(),
            }),
            None => Err(ParamError::Missing {
                name: name.to_string(),
            }),
        }
    }

    /// Sets `name` to `value` parsed as the default's kind; an unknown name is an error that lists
    /// the known ones, so a typo never passes silently.
    pub fn set(&mut self, name: &str, value: &str) -> Result<(), ParamError> {
        let Some(old) = self.0.get(name) else {
            return Err(self.unknown(name));
        };
        let wrong = || ParamError::WrongKind {
            name: name.to_string(),
            expected: old.kind(),
            found: value.to_string(),
        };
        let new = match old {
            Param::Number(_) => Param::Number(
                value
                    .trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(wrong)?,
            ),
            Param::Bool(_) => Param::Bool(value.trim().parse::<bool>().map_err(|_| wrong())?),
            Param::Text(_) => Param::Text(value.trim_matches('"').to_string()),
        };
        self.put(name, new)
    }

    /// `name` is not one of these parameters: the error lists them.
    fn unknown(&self, name: &str) -> ParamError {
        ParamError::Unknown {
            name: name.to_string(),
            known: self.0.keys().cloned().collect::<Vec<_>>().join(", "),
        }
    }

    /// Sets `name` to the typed `value`, which must be of the default's kind (a number finite);
    /// an unknown name is an error that lists the known ones.
    pub fn put(&mut self, name: &str, value: Param) -> Result<(), ParamError> {
        let Some(old) = self.0.get(name) else {
            return Err(self.unknown(name));
        };
        let same_kind = std::mem::discriminant(old) == std::mem::discriminant(&value);
        if !same_kind || matches!(value, Param::Number(v) if !v.is_finite()) {
            return Err(ParamError::WrongKind {
                name: name.to_string(),
                expected: old.kind(),
                found: value.to_string(),
            });
        }
        self.0.insert(name.to_string(), value);
        Ok(())
    }

    /// Applies overrides, each as its kind says: a written value parsed as the default's kind, a
    /// typed one kept as it is.
    pub fn apply_overrides(&mut self, overrides: &[Override]) -> Result<(), ParamError> {
        for o in overrides {
            match &o.value {
                OverrideValue::Written(v) => self.set(&o.name, v)?,
                OverrideValue::Typed(v) => self.put(&o.name, v.clone())?,
            }
        }
        Ok(())
    }

    /// Applies overrides written `name=value`.
    pub fn apply(&mut self, overrides: &[String]) -> Result<(), ParamError> {
        self.apply_overrides(&Override::parse_all(overrides)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typed_overrides_keep_their_kind_and_written_ones_take_the_defaults() {
        let mut p = Params::from_numbers(&[("kp_n_per_m", 1.0)]);
        p.0.insert("mode".into(), Param::Text("paper".into()));
        p.0.insert("on".into(), Param::Bool(false));
        p.apply_overrides(&[
            Override::typed("kp_n_per_m", Param::Number(2.5e5)),
            Override::typed("on", Param::Bool(true)),
            Override::parse("mode=full_rate").expect("name=value"),
        ])
        .expect("valid");
        assert_eq!(p.number("kp_n_per_m"), Ok(2.5e5));
        assert_eq!(p.0["on"], Param::Bool(true));
        assert_eq!(p.text("mode"), Ok("full_rate"));
        // A typed value of another kind is refused, not converted: a number is not text.
        for (name, v) in [
            ("mode", Param::Number(5.0)),
            ("kp_n_per_m", Param::Text("1e5".into())),
            ("kp_n_per_m", Param::Number(f64::INFINITY)),
            ("on", Param::Number(1.0)),
        ] {
            assert!(
                matches!(
                    p.apply_overrides(&[Override::typed(name, v.clone())]),
                    Err(ParamError::WrongKind { .. })
                ),
                "{name} = {v}"
            );
        }
        assert_eq!(
            Override::typed("kp_n_per_m", Param::Number(2.0)).to_string(),
            "kp_n_per_m=2"
        );
        assert!(matches!(
            Override::parse("kp"),
            Err(ParamError::Syntax { .. })
        ));
    }

    #[test]
    fn overrides_keep_the_kind_and_reject_unknown_names() {
        let mut p = Params::from_numbers(&[("kp_n_per_m", 1.0)]);
        p.0.insert("mode".into(), Param::Text("paper".into()));
        p.apply(&["kp_n_per_m=2e5".into(), "mode=full_rate".into()])
            .expect("valid");
        assert_eq!(p.number("kp_n_per_m"), Ok(2e5));
        assert_eq!(p.text("mode"), Ok("full_rate"));
        let err = p.apply(&["kpp=1".into()]).expect_err("unknown");
        assert_eq!(
            err.to_string(),
            "unknown parameter `kpp`; the parameters are: kp_n_per_m, mode"
        );
        assert!(matches!(
            p.apply(&["kp_n_per_m=fast".into()]),
            Err(ParamError::WrongKind { .. })
        ));
        assert!(matches!(
            p.apply(&["kp_n_per_m=nan".into()]),
            Err(ParamError::WrongKind { .. })
        ));
        assert!(matches!(
            p.apply(&["kp".into()]),
            Err(ParamError::Syntax { .. })
        ));
    }
}
