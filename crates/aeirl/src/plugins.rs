//! The program's plugin list (`main_with(&plugins)`), and `aeirl plugins`.
//!
//! A program names the plugin crates it uses, each by its `plugin()` ([`Plugin`]): naming a crate
//! keeps its registrations in the program, and the list is what an error for an unknown `kind`
//! names. The `aeirl` command line's list is [`builtin_plugins`]; a third-party crate joins it:
//!
//! ```ignore
//! let mut plugins = aeirl::builtin_plugins();
//! plugins.push(custom_reward::plugin());
//! aeirl::main_with(&plugins)
//! ```

use aeirl_core::registry::{self, Plugin};
use anyhow::{Result, anyhow, bail};
use std::sync::OnceLock;

/// The list [`install`] recorded.
static INSTALLED: OnceLock<Vec<Plugin>> = OnceLock::new();

/// The plugin crates of this repository: the MuJoCo tasks, the on-policy learners, SAC, and the
/// reward models (adversarial, auto-encoders, discriminators, PWIL).
pub fn builtin_plugins() -> Vec<Plugin> {
    vec![
        aeirl_mujoco::plugin(),
        aeirl_pg::plugin(),
        aeirl_sac::plugin(),
        aeirl_reward::plugin(),
        aeirl_ae::plugin(),
        aeirl_discriminator::plugin(),
        aeirl_pwil::plugin(),
        aeirl_train::plugin(),
    ]
}

/// Makes `plugins` the program's plugin list, after checking that each registered something. A
/// program installs one list (a second, different one is refused).
pub fn install(plugins: &[Plugin]) -> Result<()> {
    registry::check_plugins(plugins).map_err(|e| anyhow!(e))?;
    let installed = INSTALLED.get_or_init(|| plugins.to_vec());
    if installed != plugins {
        bail!(
            "this program already installed the plugin list {}",
            names(installed)
        );
    }
    Ok(())
}

/// The program's plugin list: the one [`install`]ed, else [`builtin_plugins`].
pub fn installed() -> Vec<Plugin> {
    INSTALLED.get().cloned().unwrap_or_else(builtin_plugins)
}

/// The crates' names, comma-separated.
pub fn names(plugins: &[Plugin]) -> String {
    plugins
        .iter()
        .map(Plugin::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

/// `aeirl plugins`: every registered kind of every family, the crate it comes from, and its
/// default config.
pub fn list() -> Result<()> {
    let all = registry::registrations();
    let mut family = "";
    for r in all {
        if r.family != family {
            family = r.family;
            println!("# family `{}`: {}\n", r.family, r.family_description);
        }
        println!(
            "## {} ({}; crate `{}`)",
            r.kind(),
            r.summary,
            r.crate_name()
        );
        let mut table = (r.default_config)().map_err(|e| anyhow!("{}: {e}", r.kind()))?;
        aeirl_train::config::tidy_floats(&mut table);
        let mut wrapped = toml::Table::new();
        wrapped.insert(r.family.to_string(), toml::Value::Table(table));
        println!("{}", toml::to_string(&wrapped)?);
    }
    Ok(())
}
