//! AEIRL on Hopper through the library alone (no command line): the config layered from the
//! repository's files, every part built from it, the trainer's builder, the outcome.
//!
//! ```sh
//! cargo run --release --example library                       # Hopper, 153,600 env steps
//! cargo run --release --example library -- walker2d train.total_steps=1000000
//! ```
//! Arguments: a task (a file stem of `configs/env`), then `key=value` overrides.

use aeirl_train::Trainer;
use aeirl_train::config::{ConfigSources, Layers};

fn main() -> anyhow::Result<()> {
    // The program's plugin crates: the built-in tasks, learners and reward models.
    aeirl::plugins::install(&aeirl::builtin_plugins())?;
    let configs = std::env::var("AEIRL_CONFIG_DIR").unwrap_or_else(|_| "configs".into());
    let mut args = std::env::args().skip(1);
    let mut sources = ConfigSources::in_dir(&configs);
    sources.task = Some(args.next().unwrap_or_else(|| "hopper".into()));
    sources.algo = Some("aeirl".into());
    sources.sets = ["train.total_steps=153600".to_string()]
        .into_iter()
        .chain(args)
        .collect();
    let config = Layers::load(&sources)?.run_config()?;
    let outcome = Trainer::new(config, "runs/examples/library")
        .fresh(true) // start over if an earlier run is there
        .imitate(&configs) // demonstrations and reward model from [imitation] and [reward]
        .run()?;
    for (env_steps, ret) in &outcome.evaluations {
        println!("{env_steps} env steps: ground-truth return {ret:.1}");
    }
    Ok(())
}
