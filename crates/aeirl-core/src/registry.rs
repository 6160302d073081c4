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
}

inventory::collect!(Registration);

impl Registration {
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
            }
        }
    };
}
