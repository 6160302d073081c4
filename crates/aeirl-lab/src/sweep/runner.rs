//! Running a sweep on this machine: each run's folder prepared, its worker process started, at most
//! `--jobs` at once, finished runs summarised.

// Unsafe code here: a worker process group and its signals are libc calls.
#![allow(unsafe_code)]

use super::{RunSpec, SUMMARY_FILES, Summaries};
use crate::provenance::{self, RunRecord, SeedRole};
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// The run's resolved config, checked as its worker will check it, and its seed as the sweep's
/// seed role allows.
pub(super) fn resolve(run: &RunSpec, role: SeedRole) -> Result<aeirl_train::settings::RunConfig> {
    let config = run
        .layers
        .load()
        .with_context(|| format!("run {}", run.name))?;
    config
        .validate_imitation()
        .with_context(|| format!("run {}", run.name))?;
    role.check(config.seed)
        .with_context(|| format!("run {}", run.name))?;
    Ok(config)
}

/// The method a run is made from: its algorithm file and the profile and sweep-wide config files
/// layered over it (`gail+aeirl-schedule`); noise files are data, not method.
fn method(run: &RunSpec) -> String {
    let mut name = run.layers.algo.clone().unwrap_or_else(|| "base".into());
    for file in &run.layers.files {
        let under_noise = file
            .parent()
            .and_then(Path::file_name)
            .is_some_and(|p| p == "noise");
        if !under_noise && let Some(stem) = file.file_stem() {
            name.push('+');
            name.push_str(&stem.to_string_lossy());
        }
    }
    name
}

/// The run's `run.json`: its axes and provenance.
fn record(
    run: &RunSpec,
    config: &aeirl_train::settings::RunConfig,
    role: SeedRole,
) -> Result<RunRecord> {
    let table: toml::Table = toml::from_str(&aeirl_train::config::to_toml(config)?)?;
    Ok(RunRecord {
        axes: run.axes.iter().cloned().collect(),
        seed_role: Some(role),
        method: Some(method(run)),
        config_id: Some(provenance::config_id(&provenance::identity(&table))),
        behaviour: Some(aeirl_core::BEHAVIOUR_VERSION),
        machine: Some(provenance::machine()),
    })
}

/// Writes the run's resolved config and `run.json` into its folder; returns the worker's `aeirl`
/// arguments. A folder that holds a started or finished run made as another run (another method,
/// config, seed role or behaviour version) is refused, so that no run is resumed or counted under
/// a provenance it does not have.
pub(super) fn prepare(run: &RunSpec, dir: &Path, role: SeedRole) -> Result<Vec<String>> {
    let config = resolve(run, role)?;
    let mut record = record(run, &config, role)?;
    let started = is_done(dir) || aeirl_train::RunDir::new(dir).has_saved_state()?;
    if started && dir.join("run.json").is_file() {
        let mut before = RunRecord::read(dir)?;
        // The folder's config as this build reads it (a key added since gets its default), so a
        // new key alone does not make an unchanged run another one.
        if let Ok(config) = provenance::resolved_config(&dir.join("requested.toml")) {
            before.config_id = Some(provenance::config_id(&provenance::identity(&config)));
        }
        let differences = record.differences(&before);
        if !differences.is_empty() {
            bail!(
                "run {}: {} holds a run made as another one (now vs then: {}); move that folder away to run it anew",
                run.name,
                dir.display(),
                differences.join("; ")
            );
        }
        // Resumed on another CPU: both, in order.
        if let Some(then) = before
            .machine
            .filter(|m| !m.ends_with(record.machine.as_deref().unwrap_or("")))
        {
            record.machine = record.machine.map(|now| format!("{then}, then {now}"));
        }
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let requested = dir.join("requested.toml");
    std::fs::write(&requested, aeirl_train::config::to_toml(&config)?)?;
    std::fs::write(dir.join("run.json"), record.to_json(&run.axes)?)?;
    let mut args = vec![
        "train".to_string(),
        "--config".to_string(),
        requested.display().to_string(),
        "--run-dir".to_string(),
        dir.display().to_string(),
    ];
    if let Some(d) = &run.layers.config_dir {
        args.extend(["--config-dir".to_string(), d.display().to_string()]);
    }
    Ok(args)
}

fn is_done(dir: &Path) -> bool {
    dir.join("done").is_file()
}

/// Copies a finished run's summary files (and its `done` marker, and with `checkpoint` its final
/// checkpoint folder) into `to`.
pub fn summarize(run: &Path, to: &Path, checkpoint: bool) -> Result<()> {
    std::fs::create_dir_all(to).with_context(|| format!("cannot create {}", to.display()))?;
    for f in SUMMARY_FILES.iter().chain(&["done"]) {
        if run.join(f).is_file() {
            std::fs::copy(run.join(f), to.join(f))
                .with_context(|| format!("cannot copy {} into {}", f, to.display()))?;
        }
    }
    if checkpoint {
        copy_tree(&run.join("checkpoint"), &to.join("checkpoint"))?;
    }
    Ok(())
}

/// Copies a folder and everything in it.
fn copy_tree(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to).with_context(|| format!("cannot create {}", to.display()))?;
    for entry in
        std::fs::read_dir(from).with_context(|| format!("cannot read {}", from.display()))?
    {
        let path = entry?.path();
        let target = to.join(path.file_name().unwrap_or_default());
        if path.is_dir() {
            copy_tree(&path, &target)?;
        } else {
            std::fs::copy(&path, &target)
                .with_context(|| format!("cannot copy {}", path.display()))?;
        }
    }
    Ok(())
}

/// The signal (SIGTERM, SIGINT) that asked the sweep to stop, once one has.
static STOP: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(0);

extern "C" fn on_stop(signal: libc::c_int) {
    STOP.store(signal, std::sync::atomic::Ordering::SeqCst);
}

/// Makes SIGTERM and SIGINT ask the sweep to stop (see [`stop_workers`]) instead of killing it.
fn catch_stop_signals() {
    let handler = on_stop as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGTERM, handler);
        libc::signal(libc::SIGINT, handler);
    }
}

fn stop_signal() -> Option<i32> {
    match STOP.load(std::sync::atomic::Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// A worker gets SIGTERM when the sweep dies, however it dies (SIGKILL included), so that no run
/// goes on writing into the sweep's folders unwatched.
fn stop_with_parent(command: &mut Command) {
    use std::os::unix::process::CommandExt;
    // SAFETY: prctl is async-signal-safe and touches no memory of the parent.
    unsafe {
        command.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

/// Passes the stop signal on to every running worker, waits for them, and ends the sweep with an
/// error that says how to go on (their runs resume from their saved state).
fn stop_workers(running: &mut [(String, PathBuf, Child)], signal: i32) -> Result<()> {
    for (_, _, child) in running.iter() {
        // SAFETY: kill() on our own child's pid.
        unsafe {
            libc::kill(child.id() as libc::pid_t, signal);
        }
    }
    for (name, _, child) in running.iter_mut() {
        let _ = child.wait();
        tracing::info!("stopped {name}");
    }
    bail!(
        "the sweep was stopped by signal {signal} and stopped its {} running workers; run it again to resume them",
        running.len()
    )
}

/// Runs every unfinished run as a worker process, at most `jobs` at once.
pub(super) fn execute(
    exe: &Path,
    runs: &[(String, PathBuf, Vec<String>)],
    jobs: usize,
    summaries: Option<&Summaries>,
) -> Result<()> {
    catch_stop_signals();
    let (mut finished, mut failed) = (0usize, Vec::new());
    let summarized = |name: &str| summaries.is_some_and(|s| is_done(&s.dir.join(name)));
    let pending: Vec<_> = runs
        .iter()
        .filter(|(name, dir, _)| !(is_done(dir) || summarized(name)))
        .collect();
    let (todo, skipped) = (pending.len(), runs.len() - pending.len());
    tracing::info!(
        "{} runs: {todo} to run, {skipped} already done, {jobs} at a time",
        runs.len()
    );
    let start = std::time::Instant::now();
    let mut running: Vec<(String, PathBuf, Child)> = Vec::new();
    let mut queue = pending.into_iter();
    loop {
        while running.len() < jobs {
            let Some((name, dir, args)) = queue.next() else {
                break;
            };
            if let Some(signal) = stop_signal() {
                return stop_workers(&mut running, signal);
            }
            let mut args = args.clone();
            let resume = aeirl_train::RunDir::new(dir).has_saved_state()?;
            // A run with no state to resume starts over, whatever a killed first attempt logged.
            args.push(if resume { "--resume" } else { "--fresh" }.into());
            // A resumed run keeps the log of its earlier part.
            let log = std::fs::OpenOptions::new()
                .create(true)
                .write(true)
                .append(resume)
                .truncate(!resume)
                .open(dir.join("log.txt"))?;
            let mut command = Command::new(exe);
            command
                .args(&args)
                .stdout(log.try_clone()?)
                .stderr(log)
                .stdin(Stdio::null());
            stop_with_parent(&mut command);
            let child = command
                .spawn()
                .with_context(|| format!("cannot start run {name}"))?;
            tracing::info!("started {name}");
            running.push((name.clone(), dir.clone(), child));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
        if let Some(signal) = stop_signal() {
            return stop_workers(&mut running, signal);
        }
        let mut i = 0;
        while i < running.len() {
            if let Some(status) = running[i].2.try_wait()? {
                let (name, dir, _) = running.swap_remove(i);
                if status.success() {
                    std::fs::write(dir.join("done"), "")?;
                    if let Some(s) = summaries {
                        summarize(&dir, &s.dir.join(&name), s.checkpoint)?;
                    }
                    finished += 1;
                    tracing::info!(
                        "finished {name} ({finished}/{todo}){}; {}",
                        final_return(&dir),
                        time_left(start.elapsed(), finished, todo)
                    );
                } else {
                    tracing::error!("{name} failed; see {}", dir.join("log.txt").display());
                    failed.push(name);
                }
            } else {
                i += 1;
            }
        }
    }
    println!(
        "{} runs: {finished} finished now, {skipped} already done, {} failed",
        runs.len(),
        failed.len()
    );
    if !failed.is_empty() {
        bail!("runs failed: {}", failed.join(", "));
    }
    Ok(())
}

/// `, final return R` from a finished run's last evaluation, or nothing.
fn final_return(dir: &Path) -> String {
    aeirl_train::metrics::evaluations(&dir.join("eval.csv"))
        .ok()
        .and_then(|rows| rows.last().copied())
        .map(|(_, ret)| format!(", final return {ret:.1}"))
        .unwrap_or_default()
}

/// The remaining time at the rate so far (runs finished per wall-clock second, all workers together).
fn time_left(elapsed: std::time::Duration, finished: usize, todo: usize) -> String {
    let left = elapsed.as_secs_f64() / finished.max(1) as f64 * (todo - finished) as f64;
    let minutes = (left / 60.0).round() as u64;
    format!("about {}h{:02}m left", minutes / 60, minutes % 60)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_left_is_the_rate_so_far_times_the_runs_left() {
        let ten_minutes = std::time::Duration::from_secs(600);
        assert_eq!(time_left(ten_minutes, 2, 6), "about 0h20m left");
        assert_eq!(time_left(ten_minutes, 1, 10), "about 1h30m left");
        assert_eq!(time_left(ten_minutes, 6, 6), "about 0h00m left");
    }
}
