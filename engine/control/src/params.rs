//! Controller parameters: named values with defaults declared by the controller, overridden by name
//! from an experiment or the command line (`--set kp_n_per_m=2e5`) without editing the controller.

use std::collections::BTreeMap;
use std::fmt;

/// One parameter value. An override must keep the default's kind (a number stays a number).
#[derive(Clone, Debug, PartialEq)]
pub enum Param {
    Number(f64),
    Bool(bool),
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
    #[error("unknown parameter `{name}`; the parameters are: {known}")]
    Unknown { name: String, known: String },
    #[error("parameter `{name}`: expected {expected}, found `{found}`")]
    WrongKind {
        name: String,
        expected: &'static str,
        found: String,
    },
    #[error("parameter override `{text}`: expected name=value")]
    Syntax { text: String },
    #[error("parameter `{name}` is missing")]
    Missing { name: String },
    #[error("this controller takes its parameters at start only")]
    AtStartOnly,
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
        let known = || self.0.keys().cloned().collect::<Vec<_>>().join(", ");
        let Some(old) = self.0.get(name) else {
            return Err(ParamError::Unknown {
                name: name.to_string(),
                known: known(),
            });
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
        self.0.insert(name.to_string(), new);
        Ok(())
    }

    /// Applies overrides written `name=value`.
    pub fn apply(&mut self, overrides: &[String]) -> Result<(), ParamError> {
        for text in overrides {
            let Some((name, value)) = text.split_once('=') else {
                return Err(ParamError::Syntax { text: text.clone() });
            };
            self.set(name.trim(), value)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
