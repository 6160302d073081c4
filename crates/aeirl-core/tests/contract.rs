//! Core is the plugin contract: it has no config loader (figment), and no plugin depends on the
//! trainer or the command line, so a plugin builds against the contract alone.

/// The crates of `package`'s normal dependency tree (one per line of `cargo tree`).
fn tree(package: &str) -> Vec<String> {
    let out = std::process::Command::new(env!("CARGO"))
        .args([
            "tree",
            "--offline",
            "-p",
            package,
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
        "cargo tree -p {package}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_owned))
        .collect()
}

#[test]
fn core_has_no_config_loader_and_no_aeirl_dependency() {
    let crates = tree("aeirl-core");
    assert_eq!(crates[0], "aeirl-core");
    for absent in ["figment", "aeirl-train", "aeirl", "burn"] {
        assert!(
            !crates.iter().any(|c| c == absent),
            "aeirl-core depends on {absent}: {crates:?}"
        );
    }
}

#[test]
fn no_plugin_depends_on_the_trainer_or_the_cli() {
    let plugins = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plugins");
    let mut names: Vec<String> = std::fs::read_dir(&plugins)
        .expect("plugins/ is there")
        .filter_map(|e| Some(e.ok()?.file_name().to_string_lossy().into_owned()))
        .filter(|n| plugins.join(n).join("Cargo.toml").is_file())
        .collect();
    names.sort();
    assert!(names.len() >= 6, "the plugin crates: {names:?}");
    for plugin in names {
        let crates = tree(&plugin);
        assert!(
            crates.iter().any(|c| c == "aeirl-core"),
            "{plugin}: {crates:?}"
        );
        for absent in ["aeirl-train", "aeirl", "clap"] {
            assert!(
                !crates.iter().any(|c| c == absent),
                "{plugin} depends on {absent}"
            );
        }
    }
}
