//! Hostile dataset files: over the crafted corpus of `tests/hostile/corpus.rs` (npz, D4RL, Minari,
//! special paths), `aeirl dataset` never panics or aborts, refuses every nonsense file in one
//! `error:` line that says why, accepts every valid one, and stays within 500 MB of memory for any
//! file under 1 MB. Every file it calls valid is then accepted by what consumes datasets: the
//! learners' transitions and the Minari writer, which reads back the same data.

// Unsafe code here: the memory use is read with getrusage (a libc call).
#![allow(unsafe_code)]

mod common;
#[path = "hostile/corpus.rs"]
mod corpus;

use aeirl_core::dataset::Dataset;
use corpus::Expect;

/// The largest resident set of any child process waited for so far, in bytes.
fn children_peak_rss() -> u64 {
    let mut usage = std::mem::MaybeUninit::<libc::rusage>::zeroed();
    // SAFETY: getrusage writes a whole `rusage` into the pointer it is given.
    let usage = unsafe {
        assert_eq!(
            libc::getrusage(libc::RUSAGE_CHILDREN, usage.as_mut_ptr()),
            0
        );
        usage.assume_init()
    };
    usage.ru_maxrss as u64 * 1024
}

#[test]
fn the_corpus_rewrites_hdf5_checksums_as_the_writer_computes_them() {
    assert!(corpus::checksums_match_the_writer());
}

#[test]
fn every_crafted_file_is_read_cleanly_and_every_valid_one_is_accepted_everywhere() {
    // `AEIRL_CORPUS_DIR=DIR` keeps the corpus there, to look at or to run other readers on.
    let dir = tempfile::tempdir().unwrap();
    let dir = match std::env::var_os("AEIRL_CORPUS_DIR") {
        Some(keep) => {
            std::fs::create_dir_all(&keep).unwrap();
            tempfile::Builder::new()
                .prefix("corpus")
                .tempdir_in(keep)
                .unwrap()
                .keep()
        }
        None => dir.path().to_path_buf(),
    };
    let cases = corpus::write(&dir);
    assert!(cases.len() >= 200, "{} cases", cases.len());
    let mut failures = Vec::new();
    let (mut valid, mut invalid) = (0, 0);
    for case in &cases {
        let file_bytes = std::fs::metadata(&case.path).map(|m| m.len()).unwrap_or(0);
        let before = children_peak_rss();
        let o = common::aeirl(&["dataset", &case.path.display().to_string()], &dir);
        let peak = children_peak_rss();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        let what = format!("{} ({})", case.name, case.path.display());
        if err.contains("panicked") || o.status.code().is_none() {
            failures.push(format!("{what}: crashed ({:?}): {err}", o.status));
            continue;
        }
        if peak > before && peak > 500 << 20 && file_bytes < 1 << 20 {
            failures.push(format!("{what}: peak memory {} MB", peak >> 20));
        }
        let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
        match (&case.expect, o.status.code()) {
            (Expect::Valid | Expect::Either, Some(0)) => {
                valid += 1;
                if let Err(e) = consumers_accept(&case.path) {
                    failures.push(format!("{what}: valid, but {e:#}"));
                }
            }
            (Expect::Invalid(_) | Expect::Either, Some(2)) => {
                invalid += 1;
                let words = match &case.expect {
                    Expect::Invalid(w) => w.to_lowercase(),
                    _ => String::new(),
                };
                if errors.len() != 1 || !errors[0].to_lowercase().contains(&words) {
                    failures.push(format!(
                        "{what}: expected one error line with `{words}`: {err}"
                    ));
                }
            }
            (expect, code) => {
                failures.push(format!("{what}: expected {expect:?}, exit {code:?}: {err}"))
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    assert!(
        valid >= 30 && invalid >= 150,
        "{valid} valid, {invalid} invalid"
    );
}

/// What consumes a dataset accepts it: every row as a learner's transition, and the Minari writer,
/// whose file reads back as the same dataset (or which refuses, saying why, a dataset whose next
/// observations are not the following rows' observations: Minari's layout cannot hold it).
fn consumers_accept(path: &std::path::Path) -> anyhow::Result<()> {
    let data = Dataset::load(path, None)?;
    let rows = aeirl_core::transition::Transitions::from_dataset(&data, 0..data.len());
    anyhow::ensure!(
        rows.len() == data.len(),
        "{} transitions of {}",
        rows.len(),
        data.len()
    );
    for i in 0..rows.len() {
        let row = rows.row(i);
        anyhow::ensure!(
            row.observation.len() == data.obs_dim && row.next_observation.len() == data.obs_dim,
            "row {i} has the wrong width"
        );
    }
    let root = tempfile::tempdir()?;
    let (low, high) = (vec![-1.0; data.act_dim], vec![1.0; data.act_dim]);
    let task = aeirl_core::minari::MinariTask {
        env_id: "Crafted-v0",
        max_episode_steps: None,
        action_low: &low,
        action_high: &high,
    };
    let folder =
        match aeirl_core::minari::write_minari(&data, root.path(), "test/crafted-v0", &task, false)
        {
            Ok(folder) => folder,
            // A dataset Minari's layout cannot hold is refused, saying why.
            Err(e) if format!("{e:#}").contains("cannot be written as Minari") => return Ok(()),
            Err(e) => return Err(e),
        };
    let back = Dataset::load(&folder, None)?;
    anyhow::ensure!(
        back.observations == data.observations
            && back.next_observations == data.next_observations
            && back.actions == data.actions
            && back.rewards == data.rewards
            && back.episodes() == data.episodes(),
        "the Minari copy reads back differently"
    );
    Ok(())
}
