//! The library behind `aeirl rollout`, used directly: load the layered config (with the same
//! `--config`/`--set` overrides as the command line), build the task, run a random policy, save a dataset.
//!
//! ```sh
//! cargo run --release --example random_rollout -- --set env.kind=Walker2d-v5 --set seed=3
//! ```

use aeirl_core::RandomPolicy;
use aeirl_core::dataset::mean_std;
use aeirl_train::episodes::collect;
use aeirl_train::settings::RunConfig;

fn main() -> anyhow::Result<()> {
    aeirl::plugins::install(&aeirl::builtin_plugins())?;
    let mut sources = aeirl::args::default_sources();
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args
            .next()
            .ok_or_else(|| anyhow::anyhow!("{flag} needs a value"))?;
        match flag.as_str() {
            "--config" => sources.files.push(value.into()),
            "--set" => sources.sets.push(value),
            other => {
                anyhow::bail!("unknown option {other} (expected --config FILE or --set KEY=VALUE)")
            }
        }
    }
    let config: RunConfig = aeirl_train::config::load(&sources)?;
    let mut env = config.env.build()?;
    let mut policy = RandomPolicy::new(&env.spec().action_space, config.seed);
    let data = collect(
        env.as_mut(),
        &mut policy,
        "random",
        false,
        5,
        config.seed,
        |i, ret| {
            println!("episode {i}: return {ret:.2}");
        },
    );
    let (mean, std) = mean_std(&data.metadata.episode_returns);
    println!(
        "{}: {} transitions, return {mean:.2} +- {std:.2}",
        env.spec().id,
        data.len()
    );
    let out = std::env::temp_dir().join("aeirl-random-rollout.npz");
    data.save(&out)?;
    println!("wrote {}", out.display());
    Ok(())
}
