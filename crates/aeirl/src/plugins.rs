//! `aeirl plugins`: every registered kind of every family, with its default config.

use aeirl_core::registry;
use anyhow::Result;

pub fn list() -> Result<()> {
    let all = registry::registrations();
    let mut family = "";
    for r in all {
        if r.family != family {
            family = r.family;
            println!("# family `{}`: {}\n", r.family, r.family_description);
        }
        println!("## {} ({})", r.kind(), r.summary);
        let mut table = (r.default_config)().map_err(|e| anyhow::anyhow!("{}: {e}", r.kind()))?;
        aeirl_train::config::tidy_floats(&mut table);
        let mut wrapped = toml::Table::new();
        wrapped.insert(r.family.to_string(), toml::Value::Table(table));
        println!("{}", toml::to_string(&wrapped)?);
    }
    Ok(())
}
