//! The `aeirl` command line with this crate's reward model in its plugin list:
//!
//! ```sh
//! cargo run --release -p custom-reward -- train --env hopper --config examples/custom-reward/red.toml
//! ```

fn main() -> std::process::ExitCode {
    let mut plugins = aeirl::builtin_plugins();
    plugins.push(custom_reward::plugin());
    aeirl::main_with(&plugins)
}
