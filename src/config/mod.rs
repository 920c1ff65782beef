//! Configuration: the TOML schema, the built-in presets and their resolution
//! into immutable [`Params`].

pub mod error;
pub mod resolve;
pub mod schema;

pub use error::ConfigError;
pub use resolve::{resolve, Params};
pub use schema::Config;

/// Built-in presets; each is also an example file under `runs/`.
pub const PRESETS: &[(&str, &str)] = &[
    ("paper", include_str!("../../runs/paper.toml")),
    ("quick", include_str!("../../runs/quick.toml")),
    (
        "bench-liggghts",
        include_str!("../../runs/bench-liggghts.toml"),
    ),
];

pub fn preset_names() -> Vec<&'static str> {
    PRESETS.iter().map(|(n, _)| *n).collect()
}

pub fn parse(text: &str, origin: &str) -> Result<Config, ConfigError> {
    toml::from_str(text)
        .map_err(|e| ConfigError::new("", format!("{origin}: {}", e.to_string().trim_end())))
}

pub fn preset(name: &str) -> Result<Config, ConfigError> {
    let text = PRESETS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| {
            ConfigError::new(
                "--preset",
                format!(
                    "value {name:?} is not a preset; the presets are {:?}",
                    preset_names()
                ),
            )
        })?;
    parse(text, &format!("preset {name}"))
}

pub fn load_file(path: &std::path::Path) -> Result<Config, ConfigError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| ConfigError::new("", format!("cannot read {}: {e}", path.display())))?;
    parse(&text, &path.display().to_string())
}
