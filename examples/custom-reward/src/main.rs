//! The `aeirl` command line with this crate's reward model linked in:
//!
//! ```sh
//! cargo run --release -p custom-reward -- train --env hopper --config examples/custom-reward/red.toml
//! ```

fn main() {
    custom_reward::link();
    if let Err(e) = aeirl::cli::main() {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
