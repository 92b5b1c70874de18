//! A script's parameters as `params()` declares them: numbers, true/false and text, and for a text
//! parameter optionally its allowed values (`choice(default, [allowed, ...])`); the checks of
//! overrides and changes against the declaration; and the map a script reads as `p`.

use rhai::{Dynamic, Map};
use sim_control::{Param, ParamError, Params};
use std::collections::BTreeMap;

use crate::types::Choice;

/// What `params()` declares: each parameter's default, and the allowed values of the text
/// parameters declared with `choice`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Declared {
    pub params: Params,
    pub choices: BTreeMap<String, Choice>,
}

/// A value `params()` declared that is not a parameter.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "params(): `{name}` is {type_name}; a parameter is a number, true/false, text or choice(default, [allowed, ...])"
)]
pub struct NotAParameter {
    pub name: String,
    /// The Rhai type of the value declared.
    pub type_name: String,
}

impl Declared {
    /// The declaration from the map `params()` returned; the error names the parameter whose
    /// value is not a number, true/false, text or a choice.
    pub fn from_map(map: Map) -> Result<Declared, NotAParameter> {
        let mut declared = Declared::default();
        for (k, v) in map {
            let p = if let Ok(f) = v.as_float() {
                Param::Number(f)
            } else if let Ok(i) = v.as_int() {
                Param::Number(i as f64)
            } else if let Ok(b) = v.as_bool() {
                Param::Bool(b)
            } else if let Some(c) = v.clone().try_cast::<Choice>() {
                let text = Param::Text(c.default.clone());
                declared.choices.insert(k.to_string(), c);
                text
            } else if let Ok(s) = v.clone().into_string() {
                Param::Text(s)
            } else {
                return Err(NotAParameter {
                    name: k.to_string(),
                    type_name: v.type_name().to_string(),
                });
            };
            declared.params.0.insert(k.to_string(), p);
        }
        Ok(declared)
    }

    /// Every name of `params` is declared, with the kind it was declared with.
    pub fn check_kinds(&self, params: &Params) -> Result<(), ParamError> {
        for (k, v) in &params.0 {
            match self.params.0.get(k) {
                None => {
                    return Err(ParamError::Unknown {
                        name: k.clone(),
                        known: self.params.0.keys().cloned().collect::<Vec<_>>().join(", "),
                    });
                }
                Some(d) if std::mem::discriminant(d) != std::mem::discriminant(v) => {
                    return Err(ParamError::WrongKind {
                        name: k.clone(),
                        expected: d.kind(),
                        found: v.to_string(),
                    });
                }
                Some(_) => {}
            }
        }
        Ok(())
    }

    /// Every text of `params` declared with `choice` is one of its allowed values; the message
    /// lists them.
    pub fn check_choices(&self, params: &Params) -> Result<(), ParamError> {
        for (k, c) in &self.choices {
            if let Some(Param::Text(v)) = params.0.get(k)
                && !c.allows(v)
            {
                return Err(ParamError::NotAllowed {
                    name: k.clone(),
                    allowed: c.listed(),
                    found: v.clone(),
                });
            }
        }
        Ok(())
    }
}

/// The map a script reads as `p`.
pub fn params_to_map(params: &Params) -> Map {
    params
        .0
        .iter()
        .map(|(k, v)| {
            let d = match v {
                Param::Number(x) => Dynamic::from_float(*x),
                Param::Bool(b) => Dynamic::from_bool(*b),
                Param::Text(s) => Dynamic::from(s.clone()),
            };
            (k.as_str().into(), d)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_choice_declares_text_with_its_allowed_values() {
        let allowed: rhai::Array = vec!["paper".into(), "full_rate".into()];
        let mut map = Map::new();
        map.insert(
            "mode".into(),
            Dynamic::from(Choice::new("paper", &allowed).expect("valid")),
        );
        map.insert("kp".into(), Dynamic::from_int(2));
        let d = Declared::from_map(map).expect("valid");
        assert_eq!(d.params.text("mode"), Ok("paper"));
        assert_eq!(d.params.number("kp"), Ok(2.0));
        let mut p = d.params.clone();
        assert_eq!(d.check_choices(&p), Ok(()));
        p.set("mode", "ful").expect("text");
        let e = d.check_choices(&p).expect_err("not allowed");
        assert!(matches!(&e, ParamError::NotAllowed { name, .. } if name == "mode"));
        assert_eq!(
            e.to_string(),
            "parameter `mode`: expected one of \"paper\", \"full_rate\"; found \"ful\""
        );
        p.set("kp", "3").expect("number");
        assert!(d.check_kinds(&p).is_ok());
        let mut unknown = Params::default();
        unknown.0.insert("kq".into(), Param::Number(1.0));
        assert!(matches!(
            d.check_kinds(&unknown),
            Err(ParamError::Unknown { .. })
        ));
    }
}
