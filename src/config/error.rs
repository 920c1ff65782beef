//! Errors that name the key, the value and the allowed range.

use std::fmt;

#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    pub key: String,
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "config error: {}", self.message)
        } else {
            write!(f, "config error: `{}`: {}", self.key, self.message)
        }
    }
}

impl std::error::Error for ConfigError {}

impl ConfigError {
    pub fn new(key: &str, message: impl Into<String>) -> Self {
        ConfigError {
            key: key.to_string(),
            message: message.into(),
        }
    }
}

/// Checks `lo <= value <= hi` (and that the value is finite).
pub fn check_range(key: &str, value: f64, lo: f64, hi: f64) -> Result<f64, ConfigError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(ConfigError::new(
            key,
            format!("value {value:?} is out of the allowed range [{lo}, {hi}]"),
        ))
    }
}

/// Checks `lo < value <= hi`.
pub fn check_open_low(key: &str, value: f64, lo: f64, hi: f64) -> Result<f64, ConfigError> {
    if value.is_finite() && value > lo && value <= hi {
        Ok(value)
    } else {
        Err(ConfigError::new(
            key,
            format!("value {value:?} is out of the allowed range ({lo}, {hi}]"),
        ))
    }
}
