//! SAC through the whole tool: it learns InvertedPendulum-v5 on the environment's reward from
//! replay minibatches within 30k env steps (about 40 s here), and imitates it off-policy with
//! AEIRL's reward (`--algo aeirl-sac`, relabelled replay) and DAC's (`--algo gail-sac`, absorbing
//! states); every reward model composes with SAC.

mod common;
use aeirl_train::config::ConfigSources;
use common::config_dir;

fn sets(pairs: &[&str]) -> Vec<String> {
    pairs.iter().map(|s| s.to_string()).collect()
}

/// Trains on InvertedPendulum-v5 in `dir/run`, seed 0, with `config`'s layers (its task and config
/// folder are set here), and returns the outcome.
fn train_pendulum(
    mut layers: ConfigSources,
    objective: aeirl_train::Objective,
    dir: &std::path::Path,
) -> anyhow::Result<aeirl_train::TrainOutcome> {
    layers.sets.push("seed=0".into());
    let layers = ConfigSources {
        task: Some("inverted_pendulum".into()),
        config_dir: Some(config_dir()),
        ..layers
    };
    aeirl_train::RunSpec {
        run_dir: Some(dir.join("run")),
        ..aeirl_train::RunSpec::from_layers(layers, objective)
    }
    .run()
}

/// The evaluations, which must start below 200 (the untrained and the warming-up policy drop the
/// pole within about 100 steps) and reach 900 in one of the last three.
fn check_learned(what: &str, outcome: &aeirl_train::TrainOutcome) {
    let returns: Vec<f64> = outcome.evaluations.iter().map(|e| e.1).collect();
    println!("{what}: evaluations {returns:?}");
    assert!(returns[0] < 200.0, "{what}: {returns:?}");
    let best_late = returns[returns.len() - 3..]
        .iter()
        .cloned()
        .fold(0.0, f64::max);
    assert!(best_late >= 900.0, "{what}: {returns:?}");
}

#[test]
fn sac_learns_inverted_pendulum() {
    let dir = tempfile::tempdir().unwrap();
    let outcome = train_pendulum(
        ConfigSources {
            sets: sets(&[
                "optimizer.kind=sac",
                "optimizer.hidden=[64, 64]",
                "optimizer.learning_starts=1000",
                "train.total_steps=30000",
                "train.eval_every=2000",
                "train.eval_episodes=5",
                "train.checkpoint_every=10000",
                "train.log_every=500",
            ]),
            ..aeirl::args::default_sources()
        },
        aeirl_train::Objective::Environment,
        dir.path(),
    )
    .unwrap();
    check_learned("sac", &outcome);
    // One metrics row per 500 env steps, and the buffer saved with the checkpoint.
    let metrics = std::fs::read_to_string(outcome.run_dir.join("metrics.csv")).unwrap();
    assert_eq!(metrics.lines().count(), 1 + 30000 / 500);
    assert!(
        outcome
            .run_dir
            .join("checkpoint/replay_position.json")
            .is_file()
            && outcome.run_dir.join("replay/replay.json").is_file()
    );
}

/// Imitation of InvertedPendulum-v5 with `algo` (an off-policy one) for `steps` env steps; its
/// evaluations, which must start low and reach 900 at the end.
fn imitates_pendulum(algo: &str, steps: usize, dir: &std::path::Path) -> aeirl_train::TrainOutcome {
    imitates_pendulum_with(algo, steps, dir, &[])
}

/// [`imitates_pendulum`] with `extra` settings.
fn imitates_pendulum_with(
    algo: &str,
    steps: usize,
    dir: &std::path::Path,
    extra: &[&str],
) -> aeirl_train::TrainOutcome {
    let total_steps = format!("train.total_steps={steps}");
    let mut all = sets(&[
        "optimizer.hidden=[64, 64]",
        "optimizer.learning_starts=1000",
        &total_steps,
        "train.eval_every=2000",
        "train.eval_episodes=5",
        "train.checkpoint_every=10000",
        "train.log_every=500",
    ]);
    all.extend(sets(extra));
    let outcome = train_pendulum(
        ConfigSources {
            algo: Some(algo.into()),
            sets: all,
            ..aeirl::args::default_sources()
        },
        aeirl_train::Objective::Imitation,
        dir,
    )
    .unwrap();
    check_learned(algo, &outcome);
    // The learner trained on relabelled minibatches.
    let metrics = outcome.run_dir.join("metrics.csv");
    let learned = aeirl_train::metrics::read_columns(&metrics, &["reward/learned_mean"]).unwrap();
    assert!(learned.iter().any(|r| r[0].is_finite() && r[0] > 0.0));
    outcome
}

/// The saved replay buffer's observations, `dim` per row: the rows of the run's store at the
/// checkpoint's position.
fn replay_observations(run: &std::path::Path, dim: usize) -> Vec<Vec<f32>> {
    use aeirl_train::replay_store::{ReplayStore, read_position};
    let position = read_position(&run.join("checkpoint")).unwrap().unwrap();
    let buffer = ReplayStore::open(&run.join("replay"))
        .unwrap()
        .read(position, Some(&run.join("checkpoint")))
        .unwrap();
    assert_eq!(buffer.dims().0, dim);
    buffer
        .rows()
        .observations
        .chunks_exact(dim)
        .map(<[f32]>::to_vec)
        .collect()
}

#[test]
fn aeirl_with_sac_imitates_inverted_pendulum() {
    let dir = tempfile::tempdir().unwrap();
    let outcome = imitates_pendulum("aeirl-sac", 20_000, dir.path());
    // No absorbing states in AEIRL's layer: the task's own 4 dimensions.
    assert_eq!(replay_observations(&outcome.run_dir, 4).len(), 20_000);
    // The expert's actions got SAC's own exploration noise in the reward updates.
    let metrics = outcome.run_dir.join("metrics.csv");
    let noise =
        aeirl_train::metrics::read_columns(&metrics, &["reward/expert_action_noise"]).unwrap();
    assert!(
        noise.iter().any(|r| r[0].is_finite() && r[0] > 0.0),
        "{noise:?}"
    );
}

#[test]
fn dac_imitates_inverted_pendulum_through_absorbing_states() {
    let dir = tempfile::tempdir().unwrap();
    // 30k env steps: with the absorbing state's own action and no entropy bonus there, seed 0
    // balances the pole from 24k on (1000 at every evaluation from then to 30k), not by 20k.
    let outcome = imitates_pendulum("gail-sac", 30_000, dir.path());
    // The buffer holds observations with the indicator (4 + 1 dimensions), and every fall led into
    // the absorbing state: one row whose indicator is 1 and the rest 0 per terminated episode.
    let rows = replay_observations(&outcome.run_dir, 5);
    let absorbing = rows
        .iter()
        .filter(|o| o[4] == 1.0 && o[..4].iter().all(|&x| x == 0.0))
        .count();
    assert!(rows.iter().all(|o| o[4] == 0.0 || o[4] == 1.0));
    let episodes = outcome.state.episodes as usize;
    assert!(
        absorbing > 50 && absorbing <= episodes,
        "{absorbing} absorbing rows for {episodes} episodes"
    );
    assert_eq!(rows.len(), 30_000 + absorbing);
}

/// Every reward model runs with SAC through the off-policy layer (`configs/profile/off-policy.toml`):
/// the AE variants, the discriminators (AIRL reading SAC's log pi) and PWIL (scored once at
/// collection, its rewards stored in the buffer).
#[test]
fn every_reward_model_composes_with_sac() {
    for algo in [
        "aeirl-vae",
        "aeirl-exp",
        "aeirl-sigmoid",
        "wgail",
        "fairl",
        "airl",
        "pwil",
    ] {
        let dir = tempfile::tempdir().unwrap();
        let outcome = train_pendulum(
            ConfigSources {
                algo: Some(algo.into()),
                files: vec![config_dir().join("profile/off-policy.toml")],
                sets: sets(&[
                    "optimizer.hidden=[16, 16]",
                    "optimizer.learning_starts=300",
                    "train.total_steps=600",
                    "train.eval_every=600",
                    "train.eval_episodes=1",
                    "train.log_every=100",
                ]),
                ..aeirl::args::default_sources()
            },
            aeirl_train::Objective::Imitation,
            dir.path(),
        )
        .unwrap_or_else(|e| panic!("{algo}: {e:#}"));
        let metrics = outcome.run_dir.join("metrics.csv");
        let rows =
            aeirl_train::metrics::read_columns(&metrics, &["env_steps", "reward/learned_mean"]);
        let stored = algo == "pwil";
        match rows {
            // A learned reward relabels the minibatches after the warm-up.
            Ok(rows) => assert!(
                !stored && rows.iter().any(|r| r[0] > 300.0 && r[1].is_finite()),
                "{algo}: {rows:?}"
            ),
            // PWIL's reward is stored at collection, not relabelled.
            Err(e) => assert!(stored, "{algo}: {e:#}"),
        }
        assert_eq!(outcome.state.env_steps, 600, "{algo}");
    }
}

/// A short `aeirl-sac` run on InvertedPendulum in `dir` (1000 warm-up and 1500 update steps), with
/// `extra` settings; its evaluations and its metrics rows without the clock's columns.
fn short_aeirl_sac(dir: &std::path::Path, extra: &[&str]) -> (String, Vec<Vec<(String, String)>>) {
    let mut all = sets(&[
        "optimizer.hidden=[32, 32]",
        "optimizer.learning_starts=1000",
        "train.total_steps=2500",
        "train.eval_every=500",
        "train.eval_episodes=2",
        "train.log_every=250",
    ]);
    all.extend(sets(extra));
    let outcome = train_pendulum(
        ConfigSources {
            algo: Some("aeirl-sac".into()),
            sets: all,
            ..aeirl::args::default_sources()
        },
        aeirl_train::Objective::Imitation,
        dir,
    )
    .unwrap();
    let evals = std::fs::read_to_string(outcome.run_dir.join("eval.csv")).unwrap();
    let text = std::fs::read_to_string(outcome.run_dir.join("metrics.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows = lines
        .map(|l| {
            header
                .iter()
                .zip(l.split(','))
                .filter(|(k, _)| !k.starts_with("time/") && **k != "wall_seconds")
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect()
        })
        .collect();
    (evals, rows)
}

/// `imitation.overlap_reward_update` runs the reward model's update beside SAC's gradient steps: with
/// the expert's noise not drawn from the policy, every evaluation and every logged value is the
/// sequential run's, bit for bit; with SAC's matched noise (the shipped aeirl-sac) the runs part
/// (the noise's sigma(s) comes from the actor one update earlier), which also shows that the
/// comparison sees a difference when there is one.
#[test]
fn overlapping_the_reward_update_keeps_the_sequential_bits() {
    let no_noise = "imitation.match_exploration_noise=false";
    let overlap = "imitation.overlap_reward_update=true";
    let (a, b, c, d) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    let sequential = short_aeirl_sac(a.path(), &[no_noise]);
    let overlapped = short_aeirl_sac(b.path(), &[no_noise, overlap]);
    assert_eq!(sequential.0, overlapped.0, "evaluations");
    assert_eq!(sequential.1, overlapped.1, "metrics");
    assert!(sequential.1.iter().any(|r| {
        r.iter()
            .any(|(k, v)| k == "loss/reward_model" && !v.is_empty())
    }));
    let matched = short_aeirl_sac(c.path(), &[]);
    let matched_overlapped = short_aeirl_sac(d.path(), &[overlap]);
    assert_ne!(matched.1, matched_overlapped.1, "matched noise");
    // And overlapped with the matched noise, it learns as the shipped aeirl-sac does.
    let e = tempfile::tempdir().unwrap();
    imitates_pendulum_with("aeirl-sac", 20_000, e.path(), &[overlap]);
}

/// The overlap is refused where it cannot hold: an on-policy learner (which overlaps by itself when
/// the bits allow) and a reward model that reads log pi(a|s), which the learner's update changes.
#[test]
fn overlapping_the_reward_update_is_refused_where_it_cannot_hold() {
    let dir = tempfile::tempdir().unwrap();
    let off_policy = config_dir().join("profile/off-policy.toml");
    let off_policy = off_policy.to_str().unwrap();
    for (algo, extra, expected) in [
        ("aeirl", vec![], "this learner is on-policy"),
        ("airl", vec!["--config", off_policy], "log pi(a|s)"),
    ] {
        let mut args = vec![
            "train",
            "--algo",
            algo,
            "--env",
            "inverted_pendulum",
            "--run-dir",
            "run",
            "--set",
            "imitation.overlap_reward_update=true",
        ];
        args.extend(extra);
        let out = common::aeirl(&args, dir.path());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{algo}: {err}");
        assert!(
            err.contains("imitation.overlap_reward_update") && err.contains(expected),
            "{algo}: {err}"
        );
        assert!(!err.contains("panicked"), "{algo}: {err}");
        assert!(!dir.path().join("run/checkpoint").exists(), "{algo} ran");
    }
}

/// `aeirl bench sac` prints both tables: the training run's and the gradient step alone, each
/// round's step beside the FMA peak measured right after it. Not a speed test: it holds the
/// printed figures to each other, the rate to the FLOPs of InvertedPendulum's 64-64 SAC step (an
/// actor 4-64-64-2 and twin critics 5-64-64-1, 4480 multiply-adds a row each: 4 actor and 12
/// critic passes over 256 rows, 36.7 MFLOP) and the rounds' shares in order. (Not below 100%: on a
/// loaded machine the peak's 0.1 s window can be preempted, and a round's share pass it.)
#[test]
fn bench_sac_times_the_gradient_step_beside_the_fma_peak() {
    let dir = tempfile::tempdir().unwrap();
    let out = common::aeirl(
        &[
            "bench",
            "sac",
            "--env",
            "inverted_pendulum",
            "--steps",
            "1000",
            "--rounds",
            "3",
            "--set",
            "optimizer.hidden=[64, 64]",
        ],
        dir.path(),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    if !stdout.contains("The gradient step alone") {
        // A CPU without AVX2 (scalar matmuls) has no FMA peak to divide by.
        assert!(stdout.contains("scalar"), "{stdout}");
        return;
    }
    let row = stdout.lines().last().unwrap();
    let cells: Vec<f64> = row
        .trim_matches('|')
        .split('|')
        .map(|c| c.trim().trim_end_matches('%').parse().unwrap())
        .collect();
    let [ms, gflops, peak, median, lowest, highest] = cells[..] else {
        panic!("six cells in {row}")
    };
    assert!(ms > 0.0 && gflops > 0.0 && peak > 0.0, "{row}");
    let step_mflop = 2.0 * 256.0 * 16.0 * 4480.0 / 1e6;
    let printed = gflops * ms;
    assert!(
        (printed - step_mflop).abs() <= 0.06 * step_mflop,
        "GFLOP/s x ms = {printed:.1} MFLOP, the step has {step_mflop:.1}: {row}"
    );
    assert!(
        lowest <= median && median <= highest && lowest > 0.0,
        "{row}"
    );
    let share = 100.0 * gflops / peak;
    assert!(
        (share - median).abs() <= 0.5 * median,
        "the median share {median}% is far from its medians' {share:.0}%: {row}"
    );
}
