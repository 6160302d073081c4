//! The paper's Section 5 analyses on a short AEIRL run on InvertedPendulum-v5 (which reaches the
//! expert's 1000 within 12,288 env steps): the diagnostics do not change training, t-SNE embeds
//! policy and expert latents, the learned reward ranks the trained policy's level above the
//! untrained one's, stability curves come from the metrics, and misuse fails with a clear message.

use aeirl_lab::analysis::{denseness, latent, stability};
mod common;
use aeirl_train::TrainOutcome;
use std::path::{Path, PathBuf};

fn run(algo: &str, dir: &Path, sets: &[&str]) -> TrainOutcome {
    let mut all = vec![
        "train.eval_every=3072".to_string(),
        "train.eval_episodes=3".to_string(),
    ];
    all.extend(sets.iter().map(|s| s.to_string()));
    common::train_pendulum(algo, dir, all, false).unwrap()
}

/// `aeirl analyze replot` of an analysis folder.
fn replot(dir: &Path, task: &str, columns: usize) {
    aeirl_lab::analysis::replot::run(&aeirl_lab::analysis::replot::ReplotArgs {
        dir: dir.to_path_buf(),
        task: task.into(),
        columns,
    })
    .unwrap();
}

fn csv(file: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(file)
        .unwrap_or_else(|e| panic!("{}: {e}", file.display()))
        .lines()
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect()
}

fn column(rows: &[Vec<String>], name: &str) -> Vec<f64> {
    let i = rows[0].iter().position(|h| h == name).expect(name);
    rows[1..].iter().map(|r| r[i].parse().unwrap()).collect()
}

#[test]
fn analyses_of_a_trained_run() {
    let root = tempfile::tempdir().unwrap();
    let (plain, run_dir) = (root.path().join("plain"), root.path().join("runs/aeirl"));
    let steps = "train.total_steps=12288";
    // The paper's schedule: it reaches the expert within 12,288 steps (the shipped one, with its
    // log-std floor and ten auto-encoder steps, takes longer on this task).
    let a = run("aeirl-paper", &plain, &[steps]);
    let b = run(
        "aeirl-paper",
        &run_dir,
        &[
            steps,
            "train.snapshot_every=3072",
            "optimizer.gradient_variance_batches=4",
        ],
    );
    // Snapshots and the gradient-variance diagnostic leave training exactly as it was.
    assert_eq!(a.evaluations, b.evaluations);
    assert!(
        b.evaluations.last().unwrap().1 >= 900.0,
        "{:?}",
        b.evaluations
    );
    let snapshots = denseness::snapshots(&run_dir).unwrap();
    assert_eq!(
        snapshots.len(),
        5,
        "steps 0, 3072, ..., 12288: {snapshots:?}"
    );
    // A snapshot holds the policy alone, and acts as the trained learner does.
    let last = snapshots.last().unwrap();
    assert!(last.join("policy.bpk").is_file() && !last.join("value.bpk").exists());
    let (config, mut snapshot) = aeirl_train::load_policy(last).unwrap();
    let (_, mut trained) = aeirl_train::load_checkpoint(&run_dir.join("checkpoint")).unwrap();
    let mut env = config.env.build().unwrap();
    let mut returns = |policy: &mut dyn aeirl_core::Policy| {
        aeirl_train::episodes::evaluate(env.as_mut(), policy, 2, 7)
    };
    assert_eq!(returns(snapshot.policy()), returns(trained.policy()));
    let metrics = csv(&run_dir.join("metrics.csv"));
    let variance = column(&metrics, "grad/relative_variance");
    assert!(
        variance.iter().all(|v| v.is_finite() && *v > 0.0),
        "{variance:?}"
    );
    assert!(column(&metrics, "weights/policy").iter().all(|w| *w > 0.0));

    // t-SNE of the reward's latent space, by either method.
    for method in [latent::TsneMethod::Exact, latent::TsneMethod::BarnesHut] {
        let out = root.path().join(format!("tsne-{method:?}"));
        latent::run(&latent::TsneArgs {
            runs: vec![run_dir.clone()],
            samples: 60,
            perplexity: 10.0,
            iterations: 300,
            method,
            neighbours: 5,
            seed: 0,
            columns: 4,
            out: out.clone(),
        })
        .unwrap();
        let points = csv(&out.join("tsne.csv"));
        assert_eq!(points.len(), 1 + 120);
        let experts = points.iter().filter(|r| r[2] == "expert").count();
        assert_eq!(experts, 60);
        let summary = csv(&out.join("tsne-summary.csv"));
        for name in ["agreement_embedding", "agreement_latent"] {
            let v = column(&summary, name)[0];
            assert!((0.0..=1.0).contains(&v), "{method:?}: {name} {v}");
        }
        assert!(column(&summary, "kl")[0].is_finite());
        assert!(out.join("tsne.png").is_file());
        // The figure is its table's: redrawn from tsne.csv alone, the same SVG.
        let drawn = std::fs::read(out.join("tsne.svg")).unwrap();
        replot(&out, "InvertedPendulum-v5", 4);
        assert_eq!(std::fs::read(out.join("tsne.svg")).unwrap(), drawn);
    }

    // Denseness: levels from the run's own snapshots, scored by its reward.
    let out = root.path().join("denseness");
    denseness::run(&denseness::DensenessArgs {
        levels: run_dir.clone(),
        rewards: vec![run_dir.clone()],
        count: 5,
        episodes: 2,
        seed: 0,
        out: out.clone(),
    })
    .unwrap();
    let levels = csv(&out.join("denseness.csv"));
    assert_eq!(levels.len(), 1 + 5);
    let returns = column(&levels, "return");
    assert!(
        returns.windows(2).all(|w| w[0] <= w[1]),
        "ordered by return: {returns:?}"
    );
    assert!(returns[4] > 10.0 * returns[0].max(1.0), "{returns:?}");
    let scores = column(&levels, "aeirl");
    assert!(
        scores[4] > scores[0],
        "the learned reward ranks the best level above the worst: {scores:?}"
    );
    assert!(out.join("denseness.png").is_file());
    let drawn = std::fs::read(out.join("denseness.svg")).unwrap();
    replot(&out, "InvertedPendulum-v5", 4);
    assert_eq!(std::fs::read(out.join("denseness.svg")).unwrap(), drawn);

    // A reward learned with absorbing states (DAC: gail-sac) reads one more observation dimension.
    // Scoring the bare task's rows with it is a clear error, not a slice panic; denseness scores
    // the levels as its learner saw them, first in the list or not.
    let dac = root.path().join("runs/gail-sac");
    let sac = [
        "optimizer.hidden=[16, 16]",
        "optimizer.learning_starts=200",
        "train.total_steps=600",
        "train.eval_every=600",
        "train.eval_episodes=1",
    ];
    common::train_pendulum("gail-sac", &dac, sac.map(String::from).to_vec(), false).unwrap();
    let mut trained = aeirl_lab::analysis::load_run(&dac).unwrap();
    assert!(trained.loaded.config.imitation.absorbing);
    let mut bare_env = trained.loaded.config.env.build().unwrap();
    let mut random = aeirl_core::RandomPolicy::new(&bare_env.spec().action_space.clone(), 3);
    let bare = aeirl_train::episodes::collect(
        bare_env.as_mut(),
        &mut random,
        "random",
        false,
        1,
        3,
        |_, _| {},
    );
    let rows = aeirl_core::Transitions::from_dataset(&bare, 0..bare.len());
    let err = trained.loaded.reward.reward(&rows).unwrap_err();
    assert!(format!("{err:#}").contains("absorbing"), "{err:#}");
    let out = root.path().join("denseness-dac");
    denseness::run(&denseness::DensenessArgs {
        levels: run_dir.clone(),
        rewards: vec![dac.clone(), run_dir.clone()],
        count: 5,
        episodes: 2,
        seed: 0,
        out: out.clone(),
    })
    .unwrap();
    let both = csv(&out.join("denseness.csv"));
    assert_eq!(
        column(&both, "aeirl"),
        scores,
        "the same levels, the same scores"
    );
    assert!(column(&both, "gail-sac").iter().all(|v| v.is_finite()));

    // Stability curves from the metrics of the runs in a folder.
    std::fs::write(
        run_dir.join("run.json"),
        r#"{"algo": "aeirl", "env": "inverted_pendulum", "noise": "clean", "seed": "0"}"#,
    )
    .unwrap();
    let out = root.path().join("stability");
    stability::run(&stability::StabilityArgs {
        runs: root.path().join("runs"),
        bins: 2,
        out: out.clone(),
    })
    .unwrap();
    let rows = csv(&out.join("stability.csv"));
    assert_eq!(rows.len(), 1 + 2, "{rows:?}");
    assert!(column(&rows, "variance_mean").iter().all(|v| *v > 0.0));
    assert!(out.join("stability-variance.png").is_file());

    // Misuse: no snapshots; no reward model.
    let err = denseness::run(&denseness::DensenessArgs {
        levels: plain.clone(),
        rewards: vec![run_dir.clone()],
        count: 5,
        episodes: 1,
        seed: 0,
        out: root.path().join("x"),
    })
    .unwrap_err();
    assert!(format!("{err:#}").contains("snapshot_every"), "{err:#}");
    let bc = root.path().join("bc");
    run(
        "bc",
        &bc,
        &["imitation.bc.iterations=10", "imitation.bc.eval_every=10"],
    );
    let err = latent::run(&latent::TsneArgs {
        runs: vec![PathBuf::from(&bc)],
        samples: 20,
        perplexity: 5.0,
        iterations: 10,
        method: latent::TsneMethod::Exact,
        neighbours: 5,
        seed: 0,
        columns: 1,
        out: root.path().join("y"),
    })
    .unwrap_err();
    assert!(format!("{err:#}").contains("no reward model"), "{err:#}");
}
