//! `aeirl bench datasets`: the time to read Minari datasets of growing episode counts.

use anyhow::Result;
use clap::Args;

#[derive(Args, Debug)]
pub struct BenchDatasetsArgs {
    /// Episode counts of the Minari datasets to read (each episode 10 steps of Hopper's sizes).
    #[arg(long, value_delimiter = ',', default_value = "1000,2000,4000,8000")]
    pub episodes: Vec<usize>,
}

/// `aeirl bench datasets`: the time to read (and validate) Minari datasets of growing episode
/// counts, and the same transitions as an `.npz`: reading should grow linearly with the episodes.
pub fn datasets(args: &BenchDatasetsArgs) -> Result<()> {
    use aeirl_core::dataset::Dataset;
    let dir = tempfile::tempdir()?;
    let (obs_dim, act_dim, steps) = (11, 3, 10);
    println!(
        "| episodes | transitions | Minari read (s) | per 1000 episodes (s) | .npz read (s) |"
    );
    println!("|---:|---:|---:|---:|---:|");
    for &episodes in &args.episodes {
        let mut data = Dataset::new(obs_dim, act_dim);
        for e in 0..episodes {
            for t in 0..steps {
                let x = (e * steps + t) as f64 * 1e-3;
                data.push(
                    &vec![x; obs_dim],
                    &vec![0.1; act_dim],
                    1.0,
                    &vec![x + 1e-3; obs_dim],
                    t + 1 == steps,
                    false,
                    None,
                );
            }
        }
        let (low, high) = (vec![-1.0; act_dim], vec![1.0; act_dim]);
        let task = aeirl_core::minari::MinariTask {
            env_id: "Hopper-v5",
            max_episode_steps: Some(1000),
            action_low: &low,
            action_high: &high,
        };
        let id = format!("bench/hopper/e{episodes}-v0");
        let folder = aeirl_core::minari::write_minari(&data, dir.path(), &id, &task, false)?;
        let npz = dir.path().join(format!("e{episodes}.npz"));
        data.save(&npz)?;
        let start = std::time::Instant::now();
        let back = Dataset::load(&folder, None)?;
        let minari = start.elapsed().as_secs_f64();
        anyhow::ensure!(back.len() == data.len(), "read back {} rows", back.len());
        let start = std::time::Instant::now();
        Dataset::load(&npz, None)?;
        let npz_s = start.elapsed().as_secs_f64();
        println!(
            "| {episodes} | {} | {minari:.3} | {:.3} | {npz_s:.3} |",
            data.len(),
            minari / episodes as f64 * 1000.0
        );
    }
    Ok(())
}
