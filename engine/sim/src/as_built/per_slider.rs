//! A rig file's per-slider value: one value for all six sliders, or a list of six.

use serde::de::{DeserializeOwned, Error as _};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A value given once for all six sliders (`coulomb_n = 0.4`) or slider by slider
/// (`coulomb_n = [0.4, 0.5, 0.4, 0.3, 0.4, 0.4]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PerSlider<T> {
    /// One value for all six sliders.
    All(T),
    /// One value per slider, index 0 to 5 for sliders 1 to 6.
    Each([T; 6]),
}

impl<T: Copy> PerSlider<T> {
    /// Slider `i`'s value (0-based).
    pub fn get(&self, i: usize) -> T {
        match self {
            PerSlider::All(v) => *v,
            PerSlider::Each(v) => v[i],
        }
    }

    /// The six values.
    pub fn values(&self) -> [T; 6] {
        std::array::from_fn(|i| self.get(i))
    }
}

impl<T: Serialize> Serialize for PerSlider<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            PerSlider::All(v) => v.serialize(s),
            PerSlider::Each(v) => v.serialize(s),
        }
    }
}

/// Reads the one value first, then the list of six; the error says both forms.
impl<'de, T: DeserializeOwned> Deserialize<'de> for PerSlider<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let value = toml::Value::deserialize(d)?;
        let one = match T::deserialize(value.clone()) {
            Ok(v) => return Ok(PerSlider::All(v)),
            Err(e) => e.message().to_string(),
        };
        match <[T; 6]>::deserialize(value.clone()) {
            Ok(v) => Ok(PerSlider::Each(v)),
            Err(six) => Err(D::Error::custom(format!(
                "expected one value for all six sliders or a list of six, found `{value}` ({one}; as a list: {})",
                six.message()
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    struct T {
        x: PerSlider<f64>,
        v: PerSlider<[f64; 3]>,
    }

    #[test]
    fn one_value_or_six() {
        let t: T = toml::from_str("x = 2\nv = [1.0, 2.0, 3.0]").expect("one each");
        assert_eq!(t.x.values(), [2.0; 6]);
        assert_eq!(t.v.get(4), [1.0, 2.0, 3.0]);
        let t: T = toml::from_str(
            "x = [1, 2, 3, 4, 5, 6]\nv = [[0,0,0],[0,0,1],[0,0,2],[0,0,3],[0,0,4],[0,0,5]]",
        )
        .expect("six each");
        assert_eq!(t.x.get(5), 6.0);
        assert_eq!(t.v.get(3), [0.0, 0.0, 3.0]);
        let e = toml::from_str::<T>("x = [1, 2, 3]\nv = [1.0, 2.0, 3.0]").expect_err("three");
        assert!(e.to_string().contains("list of six"), "{e}");
        assert!(e.to_string().contains("line 1"), "{e}");
    }
}
