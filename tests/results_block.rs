//! The README's results block is what the command it records writes from the committed run
//! summaries: running that command again (with the report written elsewhere) leaves the README's
//! text unchanged, byte for byte.

mod common;
use aeirl_lab::report::readme_block;
use std::path::Path;

#[test]
fn the_readmes_results_block_is_regenerated_from_the_committed_runs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let command = readme_block::recorded_command(&readme).expect("the README has a results block");
    let args = command
        .strip_prefix("aeirl report ")
        .expect("the block records an `aeirl report` command");
    assert!(
        args.contains("--references "),
        "the block's command reads committed references, so it needs no rollouts: {command}"
    );
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("README.md");
    std::fs::write(&copy, &readme).unwrap();
    // The command as a shell runs it (its run folders may be in brace form).
    let line = format!(
        "'{}' report {args} --out '{}' --readme '{}'",
        env!("CARGO_BIN_EXE_aeirl"),
        dir.path().join("report").display(),
        copy.display()
    );
    let o = std::process::Command::new("bash")
        .args(["-c", &line])
        .current_dir(&root)
        .env("AEIRL_CONFIG_DIR", common::config_dir())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{line}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let regenerated = std::fs::read_to_string(&copy).unwrap();
    assert!(
        regenerated == readme,
        "the README's results block differs from what `{command}` writes now:\n{}",
        regenerated
            .lines()
            .zip(readme.lines())
            .filter(|(a, b)| a != b)
            .map(|(a, b)| format!("now:    {a}\nREADME: {b}"))
            .collect::<Vec<_>>()
            .join("\n")
    );
}
