//! The plugin registry.
//!
//! A plugin family is a config trait made into a `typetag` trait object (`#[typetag::serde(tag = "kind")]`),
//! so a config file selects the implementation with `kind = "..."`. Each plugin also submits a
//! [`Registration`] with [`register_plugin!`](crate::register_plugin), which is what `aeirl plugins`
//! lists. One mechanism serves every family (environments now; reward models, divergences and policy
//! optimisers later): a family only implements [`PluginFamily`] for its `dyn` config trait.

use serde::Serialize;

/// Implemented for a family's `dyn` config trait, e.g. `impl PluginFamily for dyn EnvConfig`.
pub trait PluginFamily {
    /// The family's name, also its section in config files (`env`, `reward`, ...).
    const NAME: &'static str;
    /// A few words for listings.
    const DESCRIPTION: &'static str;
}

/// One registered plugin: its family, and how to make its default config.
pub struct Registration {
    /// The family's [`PluginFamily::NAME`].
    pub family: &'static str,
    /// The family's [`PluginFamily::DESCRIPTION`].
    pub family_description: &'static str,
    /// A few words on the plugin, for `aeirl plugins`.
    pub summary: &'static str,
    /// The default config, serialised with its `kind` tag.
    pub default_config: fn() -> Result<toml::Table, String>,
    /// The module that registered it (`module_path!()`); its first segment is the crate.
    pub module: &'static str,
}

inventory::collect!(Registration);

impl Registration {
    /// The crate that registered it (`aeirl_ae`, say).
    pub fn crate_name(&self) -> &'static str {
        self.module.split("::").next().unwrap_or(self.module)
    }

    /// The plugin's `kind`, read off its default config.
    pub fn kind(&self) -> String {
        (self.default_config)()
            .ok()
            .and_then(|t| t.get("kind").and_then(|k| k.as_str()).map(str::to_owned))
            .unwrap_or_else(|| "?".into())
    }
}

/// Serialises a boxed plugin config (with its `kind` tag) into a TOML table.
pub fn config_table<T: Serialize + ?Sized>(config: &T) -> Result<toml::Table, String> {
    toml::Table::try_from(config).map_err(|e| e.to_string())
}

/// Every registered plugin, sorted by family then kind.
pub fn registrations() -> Vec<&'static Registration> {
    let mut all: Vec<_> = inventory::iter::<Registration>.into_iter().collect();
    all.sort_by_key(|r| (r.family, r.kind()));
    all
}

/// The kinds registered in one family.
pub fn kinds(family: &str) -> Vec<String> {
    registrations()
        .into_iter()
        .filter(|r| r.family == family)
        .map(Registration::kind)
        .collect()
}

/// A plugin crate as a program names it: every program passes the list of the plugin crates it
/// uses (the `aeirl` command line's is `aeirl::builtin_plugins()`), each made by the crate's
/// `plugin()` function ([`plugin!`](crate::plugin)). Calling it is what keeps the crate's
/// registrations in the program (the linker drops a crate nothing names), so a plugin left out of
/// the list is an omission in the program's text, and the program can name its plugins in an error
/// for an unknown `kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Plugin {
    /// The crate's name as code names it (`aeirl_ae`).
    pub crate_name: &'static str,
}

impl Plugin {
    /// The plugins the crate registered, sorted by family then kind.
    pub fn registrations(&self) -> Vec<&'static Registration> {
        registrations()
            .into_iter()
            .filter(|r| r.crate_name() == self.crate_name)
            .collect()
    }
}

impl std::fmt::Display for Plugin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.crate_name)
    }
}

/// Checks a program's plugin list: every crate in it registered at least one plugin (else the
/// crate is not a plugin crate, or its `plugin()` is not the one `plugin!` makes).
pub fn check_plugins(plugins: &[Plugin]) -> Result<(), String> {
    for plugin in plugins {
        if plugin.registrations().is_empty() {
            return Err(format!(
                "the plugin crate `{plugin}` registered no plugin (no `register_plugin!` in it)"
            ));
        }
    }
    Ok(())
}

/// Defines the crate's `pub fn plugin() -> Plugin`, the entry a program puts in its plugin list.
///
/// ```ignore
/// aeirl_core::plugin!(); // at the crate's root
/// ```
#[macro_export]
macro_rules! plugin {
    () => {
        /// This crate as a plugin, for a program's plugin list (see
        /// `aeirl_core::registry::Plugin`).
        pub fn plugin() -> $crate::registry::Plugin {
            $crate::registry::Plugin {
                crate_name: ::core::module_path!(),
            }
        }
    };
}

/// Registers a plugin config type `$config` (which implements the family trait `$family` with
/// `#[typetag::serde]` and `Default`) so that `aeirl plugins` lists it.
///
/// ```ignore
/// aeirl_core::register_plugin!(dyn EnvConfig, HopperConfig, "Hopper-v5: one-legged hopper");
/// ```
#[macro_export]
macro_rules! register_plugin {
    ($family:ty, $config:ty, $summary:expr) => {
        $crate::inventory::submit! {
            $crate::registry::Registration {
                family: <$family as $crate::registry::PluginFamily>::NAME,
                family_description: <$family as $crate::registry::PluginFamily>::DESCRIPTION,
                summary: $summary,
                default_config: || {
                    let boxed: Box<$family> = Box::new(<$config as ::core::default::Default>::default());
                    $crate::registry::config_table(&boxed)
                },
                module: ::core::module_path!(),
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_listed_crate_that_registered_nothing_is_refused_by_name() {
        let listed = [Plugin {
            crate_name: "no_such_plugin",
        }];
        let error = check_plugins(&listed).unwrap_err();
        assert!(
            error.contains("`no_such_plugin` registered no plugin"),
            "{error}"
        );
        assert!(check_plugins(&[]).is_ok());
    }

    #[test]
    fn a_registration_names_its_crate_by_the_first_segment_of_its_module() {
        let r = Registration {
            family: "env",
            family_description: "",
            summary: "",
            default_config: || Ok(toml::Table::new()),
            module: "my_plugin::tasks::walk",
        };
        assert_eq!(r.crate_name(), "my_plugin");
        assert_eq!(r.kind(), "?");
    }
}
