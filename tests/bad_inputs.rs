//! The corpus of bad inputs: every one is refused before anything runs, with exit status 2, no
//! panic, and one `error:` line that names the offending key (and where its value came from) or file.

mod common;
use common::aeirl;
use std::path::Path;
use std::process::Output;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The one `error:` line of a clean failure (exit status 2, no panic, no backtrace).
fn clean_error(o: &Output, case: &str) -> String {
    let err = stderr(o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{case}: exit status; stderr: {err}"
    );
    assert!(
        !err.contains("panicked") && !err.contains("backtrace"),
        "{case}: {err}"
    );
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(lines.len(), 1, "{case}: one error line: {err}");
    lines[0].to_string()
}

/// A short imitation run of `algo` on InvertedPendulum with `extra` arguments, in `dir`.
fn train(dir: &Path, algo: &str, extra: &[&str]) -> Output {
    let mut args = vec![
        "train",
        "--algo",
        algo,
        "--env",
        "inverted_pendulum",
        "--run-dir",
        "run",
        "--set",
        "train.total_steps=2048",
    ];
    args.extend_from_slice(extra);
    aeirl(&args, dir)
}

/// `--set key=value` overrides that must be refused, each with the text its error must contain
/// (besides the key itself): (algorithm, override, expected).
const BAD_SETS: &[(&str, &str, &str)] = &[
    ("gail", "optimizer.network.hidden=[0]", "at least 1"),
    ("gail", "optimizer.network.hidden=[]", "at least one width"),
    ("gail", "reward.score.hidden=[0]", "at least 1"),
    ("gail", "optimizer.network.obs_clip=-1", "> 0, not -1"),
    ("gail", "optimizer.network.obs_clip=0", "> 0, not 0"),
    ("gail", "optimizer.network.init_log_std=nan", "finite"),
    ("gail", "optimizer.network.min_log_std=inf", "finite"),
    ("gail", "optimizer.network.obs_min_std=-1", ">= 0"),
    (
        "gail",
        "env.reset_noise_scale=inf",
        "finite number >= 0, not inf",
    ),
    ("gail", "env.reset_noise_scale=nan", "not NaN"),
    ("gail", "env.reset_noise_scale=-1", ">= 0, not -1"),
    ("gail", "env.frame_skip=0", "at least 1"),
    ("gail", "env.max_episode_steps=0", "at least 1"),
    ("gail", "optimizer.gamma=2", "(0, 1], not 2"),
    ("gail", "optimizer.gamma=-1", "(0, 1]"),
    ("gail", "optimizer.gamma=0", "(0, 1], not 0"),
    ("gail", "optimizer.lambda=5", "[0, 1], not 5"),
    ("gail", "optimizer.lambda=-0.1", "[0, 1], not -0.1"),
    ("gail", "optimizer.max_kl=nan", "> 0, not NaN"),
    ("gail", "optimizer.max_kl=0", "> 0, not 0"),
    ("gail", "optimizer.cg_iters=0", "at least 1"),
    ("gail", "optimizer.cg_damping=-1", ">= 0"),
    ("gail", "optimizer.fvp_subsample=0", "at least 1"),
    ("gail", "optimizer.line_search_steps=0", "at least 1"),
    ("gail", "optimizer.steps_per_update=0", "at least 1"),
    ("gail", "optimizer.entropy_coef=nan", "finite"),
    ("gail", "optimizer.vf_epochs=0", "at least 1"),
    ("gail", "optimizer.vf_lr=0", "(0, 1], not 0"),
    ("gail", "optimizer.vf_lr=inf", "(0, 1], not inf"),
    ("gail", "optimizer.vf_minibatch=0", "at least 1"),
    (
        "gail",
        "optimizer.gradient_variance_batches=1",
        "no variance",
    ),
    ("gail", "reward.lr=1e30", "(0, 1]"),
    ("gail", "reward.lr=0", "(0, 1], not 0"),
    ("gail", "reward.lr=-1", "(0, 1], not -1"),
    ("gail", "reward.lr=nan", "not NaN"),
    ("gail", "reward.normalizer_min_std=-1", ">= 0"),
    ("gail", "reward.gradient_penalty=-1", ">= 0"),
    ("gail", "reward.weight_clip=0", "> 0"),
    ("gail", "reward.divergence.entropy_coef=nan", "not NaN"),
    ("gail", "reward.divergence.entropy_coef=-1", ">= 0"),
    ("gail", "train.total_steps=0", "at least 1"),
    ("gail", "train.eval_every=0", "at least 1"),
    ("gail", "train.eval_episodes=0", "at least 1"),
    ("gail", "train.checkpoint_every=0", "at least 1"),
    ("gail", "vec_env.num_envs=0", "at least 1"),
    ("gail", "vec_env.threads=0", "at least 1"),
    ("gail", "imitation.g_steps=0", "at least 1"),
    ("gail", "imitation.d_steps=0", "at least 1"),
    ("gail", "imitation.policy_buffer=0", "at least 1"),
    ("gail", "imitation.reward_batch=0", "at least 1"),
    ("gail", "imitation.episodes=0", "at least 1"),
    (
        "gail",
        "imitation.episodes_seed=3",
        "set imitation.episodes too",
    ),
    (
        "gail",
        "reward.update=hand-written",
        "reward.score.kind = \"mlp\"",
    ),
    ("gail", "imitation.noise.sigma=-1", ">= 0, not -1"),
    ("gail", "imitation.noise.sigma=nan", "not NaN"),
    ("gail", "imitation.bc.lr=0", "(0, 1]"),
    ("gail", "imitation.bc.batch_size=0", "at least 1"),
    ("gail", "imitation.bc.train_fraction=0", "(0, 1], not 0"),
    ("bc", "imitation.bc.iterations=0", "at least 1"),
    ("aeirl", "reward.score.hidden=[]", "at least one width"),
    ("aeirl-vae", "reward.score.latent=0", "at least 1"),
    (
        "aeirl-vae",
        "reward.regularizer_weight=-0.5",
        ">= 0, not -0.5",
    ),
    (
        "gail",
        "imitation.noise.by_task.Hopper-v4=0.1",
        "`Hopper-v4` is not a task",
    ),
    ("aeirl-vae", "reward.score.log_var_clamp=0", "> 0"),
    ("aeirl-exp", "reward.divergence.floor=0", "(0, 1)"),
    ("pwil", "reward.alpha=0", "> 0"),
    ("pwil", "reward.horizon=0", "at least 1"),
    ("pwil", "reward.subsampling=0", "at least 1"),
    ("gail", "seed=-1", "u64"),
    ("gail", "seed=18446744073709551615", "beyond the range"),
    ("gail", "train.total_steps=abc", "expected u64"),
    ("gail", "env.kind=Nope-v5", "unknown variant"),
    ("gail", "optimizer.kind=nope", "unknown variant"),
    ("gail", "nonsense.key=1", "unknown field"),
];

#[test]
fn out_of_range_values_are_refused_naming_the_key_and_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    for (algo, set, expected) in BAD_SETS {
        let key = set.split_once('=').unwrap().0;
        let case = format!("{algo} --set {set}");
        let line = clean_error(&train(dir.path(), algo, &["--set", set]), &case);
        let named = key.split('.').next().unwrap();
        assert!(
            line.contains(&format!("`{key}`")) || line.contains(&format!("`{named}`")),
            "{case}: the key: {line}"
        );
        assert!(line.contains(expected), "{case}: {line}");
        assert!(line.contains("--set"), "{case}: the source: {line}");
        assert!(!dir.path().join("run/checkpoint").exists(), "{case} ran");
    }
    // PPO's own settings.
    for (set, expected) in [
        ("optimizer.clip_range=0", "> 0"),
        ("optimizer.learning_rate=2", "(0, 1]"),
        ("optimizer.epochs=0", "at least 1"),
        ("optimizer.minibatch=0", "at least 1"),
    ] {
        let line = clean_error(
            &train(
                dir.path(),
                "gail",
                &["--set", "optimizer.kind=ppo", "--set", set],
            ),
            set,
        );
        assert!(line.contains(expected), "ppo {set}: {line}");
    }
    assert!(
        BAD_SETS.len() + 4 >= 60,
        "the corpus keeps at least 60 cases"
    );
}

#[test]
fn a_bad_value_in_a_file_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.toml"), "[optimizer]\ngamma = 1.5\n").unwrap();
    let line = clean_error(
        &train(dir.path(), "gail", &["--config", "bad.toml"]),
        "file",
    );
    assert!(
        line.contains("`optimizer.gamma`") && line.contains("bad.toml") && line.contains("1.5"),
        "{line}"
    );
    // A folder or a missing file where a config file should be.
    std::fs::create_dir(dir.path().join("folder.toml")).unwrap();
    for name in ["folder.toml", "missing.toml"] {
        let line = clean_error(&train(dir.path(), "gail", &["--config", name]), name);
        assert!(line.contains(name), "{name}: {line}");
    }
    let line = clean_error(&train(dir.path(), "gail", &["--set", "noequals"]), "--set");
    assert!(line.contains("key=value"), "{line}");
}

#[test]
fn a_model_file_of_another_task_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // One hinge and two motors: 2-d observations and 2-d actions, where InvertedPendulum has 4 and 1.
    std::fs::write(
        dir.path().join("other.xml"),
        r#"<mujoco><worldbody><body><joint name="a" type="hinge"/><geom size="0.1"/></body></worldbody><actuator><motor joint="a"/><motor joint="a"/></actuator></mujoco>"#,
    )
    .unwrap();
    let line = clean_error(
        &train(dir.path(), "gail", &["--set", "env.xml_file=other.xml"]),
        "xml_file",
    );
    assert!(
        line.contains("env.xml_file") && line.contains("InvertedPendulum-v5 has 4 and 1"),
        "{line}"
    );
}

#[test]
fn empty_and_malformed_datasets_are_invalid_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty.npz");
    aeirl_core::dataset::Dataset::new(4, 1)
        .save(&empty)
        .unwrap();
    let line = clean_error(&aeirl(&["dataset", "empty.npz"], dir.path()), "dataset");
    assert!(
        line.contains("empty.npz") && line.contains("no transitions"),
        "{line}"
    );
    let line = clean_error(
        &train(
            dir.path(),
            "gail",
            &["--set", "imitation.dataset=empty.npz"],
        ),
        "train on empty",
    );
    assert!(line.contains("no transitions"), "{line}");
    std::fs::write(dir.path().join("garbage.npz"), "not a zip file").unwrap();
    let line = clean_error(&aeirl(&["dataset", "garbage.npz"], dir.path()), "garbage");
    assert!(line.contains("garbage.npz"), "{line}");
}

#[test]
fn a_resume_with_another_config_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let o = train(dir.path(), "gail", &["--set", "train.eval_every=1024"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let line = clean_error(
        &train(
            dir.path(),
            "gail",
            &["--set", "train.eval_every=1024", "--seed", "1", "--resume"],
        ),
        "resume with another seed",
    );
    assert!(
        line.contains("`seed` was 0") && line.contains("config.toml"),
        "{line}"
    );
    // The run's own config may be extended.
    let o = train(
        dir.path(),
        "gail",
        &[
            "--set",
            "train.eval_every=1024",
            "--set",
            "train.total_steps=3072",
            "--resume",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // And `--resume --run-dir` alone continues with the run's own config.
    let o = aeirl(&["train", "--run-dir", "run", "--resume"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn tsne_refuses_folders_without_a_run_and_zero_columns_before_writing() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("empty")).unwrap();
    let line = clean_error(
        &aeirl(&["analyze", "tsne", "empty", "--out", "out"], dir.path()),
        "an empty folder",
    );
    assert!(
        line.contains("empty holds no run with a checkpoint"),
        "{line}"
    );
    let line = clean_error(
        &aeirl(
            &["analyze", "tsne", "empty", "--columns", "0", "--out", "out"],
            dir.path(),
        ),
        "--columns 0",
    );
    assert!(line.contains("--columns must be at least 1"), "{line}");
    assert!(!dir.path().join("out").exists(), "nothing written");
}

#[test]
fn logs_without_a_saved_state_are_never_written_over_without_fresh() {
    let dir = tempfile::tempdir().unwrap();
    let o = train(dir.path(), "gail", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run = dir.path().join("run");
    let metrics = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    // The saved states gone, the logs stay: neither a new run nor a resume writes over them.
    for state in ["checkpoint", "best"] {
        std::fs::remove_dir_all(run.join(state)).unwrap();
    }
    for (extra, case) in [(vec![], "a new run"), (vec!["--resume"], "a resume")] {
        let line = clean_error(&train(dir.path(), "gail", &extra), case);
        assert!(
            line.contains("holds the logs of an earlier run (metrics.csv, eval.csv, tensorboard)")
                && line.contains("--fresh"),
            "{case}: {line}"
        );
        assert_eq!(
            std::fs::read_to_string(run.join("metrics.csv")).unwrap(),
            metrics,
            "{case}: the log is untouched"
        );
    }
    let line = clean_error(
        &train(dir.path(), "gail", &["--fresh", "--resume"]),
        "--fresh with --resume",
    );
    assert!(
        line.contains("--fresh") && line.contains("--resume"),
        "{line}"
    );
    // --fresh starts over: one event file, the old logs replaced.
    let o = train(dir.path(), "gail", &["--fresh"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let events = std::fs::read_dir(run.join("tensorboard")).unwrap().count();
    assert_eq!(events, 1, "no stale event file");
    // A checkpoint is never replaced by a new run either, but --fresh does it.
    let line = clean_error(&train(dir.path(), "gail", &[]), "over a checkpoint");
    assert!(
        line.contains("already holds a checkpoint") && line.contains("--fresh"),
        "{line}"
    );
}

#[test]
fn report_refuses_a_malformed_paper_file_and_nan_returns_and_warns_about_skipped_runs() {
    let dir = tempfile::tempdir().unwrap();
    let runs = dir.path().join("runs");
    let axes = [
        ("algo", "gail"),
        ("env", "hopper"),
        ("noise", "clean"),
        ("seed", "0"),
    ];
    let write_run = |name: &str, ret: &str| {
        common::finished_run(&runs.join(name), &axes, &format!("0,{ret},0,0\n"), None)
    };
    write_run("gail-hopper-clean-s0", "100");
    // A run folder with a garbage eval.csv, one without run.json.
    let garbage = runs.join("garbage");
    std::fs::create_dir_all(&garbage).unwrap();
    std::fs::write(garbage.join("run.json"), "{}").unwrap();
    std::fs::write(garbage.join("eval.csv"), "\u{0}\u{1}nonsense").unwrap();
    std::fs::create_dir_all(runs.join("orphan")).unwrap();
    std::fs::write(runs.join("orphan/config.toml"), "").unwrap();
    std::fs::write(dir.path().join("paper.csv"), "nothing,like,a,table\n").unwrap();
    let line = clean_error(
        &aeirl(
            &["report", "runs", "--paper", "paper.csv", "--out", "out"],
            dir.path(),
        ),
        "paper",
    );
    assert!(
        line.contains("paper.csv") && line.contains("header"),
        "{line}"
    );
    let o = aeirl(&["report", "runs", "--out", "out"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("garbage") && err.contains("orphan") && err.contains("left out"),
        "one warning per skipped run: {err}"
    );
    // --rename moves a row's runs to another row; a FROM that names no row is refused.
    let o = aeirl(
        &["report", "runs", "--out", "out", "--rename", "gail=dac"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.path().join("out/tables.csv")).unwrap();
    assert!(
        csv.contains("clean,dac,hopper,1,") && !csv.contains(",gail,"),
        "{csv}"
    );
    let line = clean_error(
        &aeirl(
            &["report", "runs", "--out", "out", "--rename", "gial=dac"],
            dir.path(),
        ),
        "rename typo",
    );
    assert!(
        line.contains("gial") && line.contains("rows: gail"),
        "{line}"
    );
    let line = clean_error(
        &aeirl(
            &["report", "runs", "--out", "out", "--rename", "gail"],
            dir.path(),
        ),
        "rename without =",
    );
    assert!(line.contains("FROM=TO"), "{line}");
    // Two runs of one row whose configs differ beyond task, data, noise and seed are two methods.
    write_run("gail-hopper-clean-s1", "120");
    for (seed, d_steps) in [(0, 1), (1, 10)] {
        std::fs::write(
            runs.join(format!("gail-hopper-clean-s{seed}/config.toml")),
            format!("seed = {seed}\n[imitation]\nd_steps = {d_steps}\n"),
        )
        .unwrap();
    }
    let line = clean_error(
        &aeirl(&["report", "runs", "--out", "out"], dir.path()),
        "mixed pool",
    );
    assert!(
        line.contains("row `gail` pools runs whose configs differ")
            && line.contains("`imitation.d_steps` (1 in ")
            && line.contains("--pool-despite"),
        "{line}"
    );
    let o = aeirl(
        &[
            "report",
            "runs",
            "--out",
            "out",
            "--pool-despite",
            "imitation.d_steps",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_dir_all(runs.join("gail-hopper-clean-s1")).unwrap();
    // --final takes last, best or last-K, and says so for anything else.
    let line = clean_error(
        &aeirl(
            &["report", "runs", "--out", "out", "--final", "last-0"],
            dir.path(),
        ),
        "--final",
    );
    assert!(line.contains("last-0") && line.contains("last-K"), "{line}");
    // --metric names a metrics.csv column; one that no run records is refused by name, before
    // anything is written.
    let line = clean_error(
        &aeirl(
            &["report", "runs", "--out", "typo", "--metric", "reward/typo"],
            dir.path(),
        ),
        "--metric",
    );
    assert!(
        line.contains("reward/typo") && line.contains("metrics.csv"),
        "{line}"
    );
    assert!(!dir.path().join("typo").exists(), "a half-made report");
    write_run("gail-hopper-clean-s1", "NaN");
    let line = clean_error(
        &aeirl(&["report", "runs", "--out", "out"], dir.path()),
        "nan",
    );
    assert!(
        line.contains("NaN") && line.contains("--allow-nan"),
        "{line}"
    );
    let o = aeirl(
        &["report", "runs", "--out", "out", "--allow-nan"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn sweeps_refuse_repeated_grid_points_and_dry_runs_check_what_runs_check() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("twice.toml"),
        "seed_role = \"tuning\"\n[grid]\nalgo = [\"gail\"]\nenv = [\"inverted_pendulum\"]\nseed = [0, 0]\n",
    )
    .unwrap();
    let line = clean_error(
        &aeirl(
            &["sweep", "--config", "twice.toml", "--dry-run"],
            dir.path(),
        ),
        "twice",
    );
    assert!(line.contains("twice"), "{line}");
    std::fs::write(
        dir.path().join("bad.toml"),
        "seed_role = \"tuning\"\n[grid]\nalgo = [\"gail\"]\nenv = [\"inverted_pendulum\"]\noptimizer.gamma = [0.99, 2.0]\n",
    )
    .unwrap();
    let line = clean_error(
        &aeirl(&["sweep", "--config", "bad.toml", "--dry-run"], dir.path()),
        "dry run",
    );
    assert!(line.contains("optimizer.gamma"), "{line}");
    // Every sweep says what its seeds are for, and the seeds must fit: evaluation seeds (10-19) are
    // for evaluation sweeps only.
    for (file, body, expected) in [
        ("norole", "", "no `seed_role`"),
        (
            "early",
            "seed_role = \"evaluation\"\n",
            "seed 3 is not an evaluation seed",
        ),
        (
            "peek",
            "seed_role = \"tuning\"\n",
            "seed 12 is an evaluation seed (10-19)",
        ),
        ("odd", "seed_role = \"testing\"\n", "seed_role"),
    ] {
        let seed = if file == "peek" { 12 } else { 3 };
        std::fs::write(
            dir.path().join(format!("{file}.toml")),
            format!(
                "{body}[grid]\nalgo = [\"gail\"]\nenv = [\"inverted_pendulum\"]\nseed = [{seed}]\n"
            ),
        )
        .unwrap();
        let line = clean_error(
            &aeirl(
                &["sweep", "--config", &format!("{file}.toml"), "--dry-run"],
                dir.path(),
            ),
            file,
        );
        assert!(line.contains(expected), "{file}: {line}");
    }
}

/// `aeirl report --seeds` keeps only the runs of the named seeds (a five-seed table beside the same
/// five of a ten-seed sweep).
#[test]
fn report_seeds_keeps_only_the_runs_of_those_seeds() {
    let dir = tempfile::tempdir().unwrap();
    for (seed, ret) in [(0, 100), (1, 300)] {
        let seed = seed.to_string();
        let axes = [
            ("algo", "gail"),
            ("env", "hopper"),
            ("noise", "clean"),
            ("seed", &seed),
        ];
        let d = dir.path().join(format!("runs/gail-hopper-clean-s{seed}"));
        common::finished_run(&d, &axes, &format!("0,{ret},0,0\n"), None);
    }
    let row = |out: &str, extra: &[&str]| -> String {
        let mut args = vec!["report", "runs", "--out", out];
        args.extend_from_slice(extra);
        let o = aeirl(&args, dir.path());
        assert!(o.status.success(), "{}", stderr(&o));
        let tables = std::fs::read_to_string(dir.path().join(out).join("tables.csv")).unwrap();
        tables.lines().nth(1).unwrap().to_string()
    };
    assert!(
        row("all", &[]).starts_with("clean,gail,hopper,2,200,"),
        "both seeds"
    );
    assert!(
        row("one", &["--seeds", "1"]).starts_with("clean,gail,hopper,1,300,"),
        "seed 1 only"
    );
}

/// The report scales each task by the expert of the demonstrations its runs read (their
/// `imitation.dataset`), and refuses a task whose runs read different ones unless `--references`
/// names the scale.
#[test]
fn report_takes_the_expert_of_the_runs_own_demonstrations() {
    let dir = tempfile::tempdir().unwrap();
    let runs = dir.path().join("runs");
    let write_run = |name: &str, seed: &str, dataset: &str| {
        let axes = [
            ("algo", "gail"),
            ("env", "hopper"),
            ("noise", "clean"),
            ("seed", seed),
        ];
        let config = format!("[train]\ntotal_steps = 1000\n[imitation]\ndataset = \"{dataset}\"\n");
        common::finished_run(
            &runs.join(name),
            &axes,
            "0,10,0,0\n1000,2000,0,1\n",
            Some(&config),
        )
    };
    write_run("gail-hopper-clean-s0", "0", "data/hopper-strong-16.npz");
    let o = aeirl(&["report", "runs", "--out", "out"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let refs = std::fs::read_to_string(dir.path().join("out/references.csv")).unwrap();
    let hopper = refs.lines().find(|l| l.starts_with("hopper,")).unwrap();
    let dataset_mean: f64 = hopper.rsplit(',').next().unwrap().parse().unwrap();
    // The 16-episode dataset's mean (3652.5), not the 25-episode default's (3654.4).
    let sixteen = aeirl_core::dataset::Dataset::load(
        &common::config_dir().join("../data/hopper-strong-16.npz"),
        None,
    )
    .unwrap();
    let returns = sixteen.episode_returns();
    let mean = returns.iter().sum::<f64>() / returns.len() as f64;
    assert!((dataset_mean - mean).abs() < 1e-6, "{hopper} vs {mean}");
    write_run("gail-hopper-clean-s1", "1", "data/hopper-expert-25.npz");
    let line = clean_error(
        &aeirl(&["report", "runs", "--out", "out"], dir.path()),
        "mixed",
    );
    assert!(
        line.contains("different demonstrations")
            && line.contains("hopper-strong-16")
            && line.contains("--references"),
        "{line}"
    );
}
