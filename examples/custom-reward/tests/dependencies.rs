//! The reward model's library part depends on core, nn and reward only: not on the command line, the
//! trainer, the training loop's plugins, or the MuJoCo build.

#[test]
fn the_library_builds_without_the_cli_or_mujoco() {
    let out = std::process::Command::new(env!("CARGO"))
        .args([
            "tree",
            "--offline",
            "-p",
            "custom-reward",
            "--no-default-features",
            "-e",
            "normal",
            "--prefix",
            "none",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let tree = String::from_utf8_lossy(&out.stdout);
    let crates: Vec<&str> = tree
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    for needed in ["aeirl-core", "aeirl-nn", "aeirl-reward"] {
        assert!(crates.contains(&needed), "{needed} missing:\n{tree}");
    }
    for absent in [
        "aeirl",
        "aeirl-train",
        "aeirl-mujoco",
        "mujoco-rs",
        "aeirl-pg",
        "clap",
    ] {
        assert!(
            !crates.contains(&absent),
            "{absent} is a dependency:\n{tree}"
        );
    }
}
