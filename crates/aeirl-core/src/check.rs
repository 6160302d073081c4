//! Range checks of config values. A failed check is an [`InvalidValue`] naming the dotted key, so the
//! layer that knows the config's sources (`config::Layers::invalid`) can also say which file, variable
//! or `--set` the value came from.

use std::fmt;

/// A config value out of its range.
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidValue {
    /// The dotted key, e.g. `optimizer.gamma`.
    pub key: String,
    /// What the value must be, and what it is.
    pub message: String,
}

impl fmt::Display for InvalidValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}", self.key, self.message)
    }
}

impl std::error::Error for InvalidValue {}

/// The outcome of a check: `Ok`, or the refused value's key and message.
pub type Check = Result<(), InvalidValue>;

/// A refusal of `key`'s value, with what it must be (a check of its own).
pub fn fail(key: &str, message: String) -> Check {
    Err(InvalidValue {
        key: key.to_string(),
        message,
    })
}

/// A count or size: at least 1 (0 is never read as another value).
pub fn count(key: &str, value: u64) -> Check {
    if value == 0 {
        return fail(key, "must be at least 1, not 0".into());
    }
    Ok(())
}

/// Every entry of a list of sizes (layer widths) at least 1, and at least one entry.
pub fn widths(key: &str, values: &[usize]) -> Check {
    if values.is_empty() {
        return fail(key, "must list at least one width".into());
    }
    if let Some(w) = values.iter().find(|&&w| w == 0) {
        return fail(key, format!("must list widths of at least 1, not {w}"));
    }
    Ok(())
}

/// A finite number.
pub fn finite(key: &str, value: impl Into<f64> + fmt::Display) -> Check {
    let shown = value.to_string();
    let value: f64 = value.into();
    if !value.is_finite() {
        return fail(key, format!("must be a finite number, not {shown}"));
    }
    Ok(())
}

/// A finite number > 0.
pub fn positive(key: &str, value: impl Into<f64> + fmt::Display) -> Check {
    let shown = value.to_string();
    let value: f64 = value.into();
    if !(value.is_finite() && value > 0.0) {
        return fail(key, format!("must be a finite number > 0, not {shown}"));
    }
    Ok(())
}

/// A finite number >= 0.
pub fn non_negative(key: &str, value: impl Into<f64> + fmt::Display) -> Check {
    let shown = value.to_string();
    let value: f64 = value.into();
    if !(value.is_finite() && value >= 0.0) {
        return fail(key, format!("must be a finite number >= 0, not {shown}"));
    }
    Ok(())
}

/// A discount factor: in (0, 1].
pub fn discount(key: &str, value: impl Into<f64> + fmt::Display) -> Check {
    up_to_one(key, value)
}

/// A fraction: in [0, 1].
pub fn fraction(key: &str, value: impl Into<f64> + fmt::Display) -> Check {
    let shown = value.to_string();
    let value: f64 = value.into();
    if !(0.0..=1.0).contains(&value) {
        return fail(key, format!("must lie in [0, 1], not {shown}"));
    }
    Ok(())
}

/// A learning rate: in (0, 1] (larger steps only ever diverge).
pub fn learning_rate(key: &str, value: impl Into<f64> + fmt::Display) -> Check {
    up_to_one(key, value)
}

/// A number in (0, 1].
fn up_to_one(key: &str, value: impl Into<f64> + fmt::Display) -> Check {
    let shown = value.to_string();
    let value: f64 = value.into();
    if !(value > 0.0 && value <= 1.0) {
        return fail(key, format!("must lie in (0, 1], not {shown}"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_key_and_the_value() {
        assert!(count("a.b", 1).is_ok());
        assert_eq!(
            count("a.b", 0).unwrap_err().to_string(),
            "a.b must be at least 1, not 0"
        );
        assert!(widths("w", &[64, 64]).is_ok());
        assert!(widths("w", &[]).is_err() && widths("w", &[64, 0]).is_err());
        assert!(finite("x", -3.0).is_ok() && finite("x", f64::NAN).is_err());
        assert!(positive("x", 1e-9).is_ok());
        for bad in [0.0, -1.0, f64::INFINITY, f64::NAN] {
            assert!(positive("x", bad).is_err(), "{bad}");
        }
        assert!(non_negative("x", 0.0).is_ok() && non_negative("x", -1e-9).is_err());
        assert!(non_negative("x", f64::INFINITY).is_err());
        assert!(discount("g", 1.0).is_ok() && discount("g", 0.99).is_ok());
        for bad in [0.0, -1.0, 2.0, f64::NAN] {
            assert!(discount("g", bad).is_err(), "{bad}");
        }
        assert!(fraction("l", 0.0).is_ok() && fraction("l", 1.0).is_ok());
        assert!(fraction("l", 5.0).is_err() && fraction("l", f64::NAN).is_err());
        assert!(learning_rate("lr", 3e-4).is_ok());
        assert_eq!(
            learning_rate("reward.lr", 1e30).unwrap_err().to_string(),
            "reward.lr must lie in (0, 1], not 1000000000000000000000000000000"
        );
    }
}
