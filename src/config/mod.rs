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
        "paper-protocol",
        include_str!("../../runs/paper-protocol.toml"),
    ),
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

/// The keys an override table sets, each as `section.key` with its value. A
/// table value (`[pair.set]` written with an unquoted dotted key,
/// `time.dt = 1e-10`, is the table `time = { dt = 1e-10 }`) stands for each
/// of its keys, so that it changes those keys only and never replaces a
/// whole section.
pub fn override_keys(overrides: &toml::Table) -> Vec<(String, &toml::Value)> {
    fn walk<'a>(prefix: &str, table: &'a toml::Table, out: &mut Vec<(String, &'a toml::Value)>) {
        for (k, v) in table {
            let dotted = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(inner) => walk(&dotted, inner, out),
                _ => out.push((dotted, v)),
            }
        }
    }
    let mut out = Vec::new();
    walk("", overrides, &mut out);
    out
}

/// Sets one override, `"section.key" = value` (a leaf of [`override_keys`]).
fn set_override(
    table: &mut toml::Table,
    dotted: &str,
    value: &toml::Value,
) -> Result<(), ConfigError> {
    let mut keys: Vec<&str> = dotted.split('.').collect();
    let last = keys.pop().filter(|k| !k.is_empty()).ok_or_else(|| {
        ConfigError::new(dotted, "an override key must be `section.key` or `key`")
    })?;
    let mut at = table;
    for k in keys {
        at = at
            .entry(k.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| ConfigError::new(dotted, format!("`{k}` is not a table")))?;
    }
    at.insert(last.to_string(), value.clone());
    Ok(())
}

/// A preset name or a config file path, with `"section.key" = value`
/// overrides applied before the schema is checked (validation and pair cases
/// start from a preset and change a few values).
pub fn load_with_overrides(base: &str, overrides: &toml::Table) -> Result<Config, ConfigError> {
    let text = match PRESETS.iter().find(|(n, _)| *n == base) {
        Some((_, t)) => t.to_string(),
        None => std::fs::read_to_string(base).map_err(|e| {
            ConfigError::new(
                "preset",
                format!(
                    "value {base:?} is neither a preset {:?} nor a readable file: {e}",
                    preset_names()
                ),
            )
        })?,
    };
    let mut table: toml::Table = toml::from_str(&text)
        .map_err(|e| ConfigError::new("", format!("{base}: {}", e.to_string().trim_end())))?;
    for (dotted, value) in override_keys(overrides) {
        set_override(&mut table, &dotted, value)?;
    }
    toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| {
            ConfigError::new(
                "",
                format!("{base} with overrides: {}", e.to_string().trim_end()),
            )
        })
}
