//! A resolved config written out as TOML.

use serde::Serialize;

/// A resolved config as TOML text (what every run writes next to its outputs), floats tidied
/// ([`tidy_floats`]).
pub fn to_toml<T: Serialize>(config: &T) -> anyhow::Result<String> {
    let mut table = toml::Table::try_from(config)?;
    tidy_floats(&mut table);
    Ok(toml::to_string_pretty(&table)?)
}

/// Writes every float that is exactly an f32 as that f32's shortest decimal: an f32 config field
/// serialises widened to f64 (0.99 as 0.9900000095367432), and the short form reads back to the
/// same f32. Floats that are not f32 values (an f64 field's 0.99) are left as they are.
pub fn tidy_floats(table: &mut toml::Table) {
    fn tidy(value: &mut toml::Value) {
        match value {
            toml::Value::Float(x) if x.is_finite() && (*x as f32) as f64 == *x => {
                *x = (*x as f32).to_string().parse().unwrap_or(*x);
            }
            toml::Value::Table(t) => t.iter_mut().for_each(|(_, v)| tidy(v)),
            toml::Value::Array(a) => a.iter_mut().for_each(tidy),
            _ => {}
        }
    }
    table.iter_mut().for_each(|(_, v)| tidy(v));
}
