//! Core is the plugin contract: it has no config loader (figment), and no plugin depends on the
//! trainer or the command line, so a plugin builds against the contract alone.

/// The crates of `package`'s normal dependency tree (one per line of `cargo tree`), with its
/// default features (`no_default_features`: without them).
fn tree_of(package: &str, no_default_features: bool) -> Vec<String> {
    let features = no_default_features.then_some("--no-default-features");
    let out = std::process::Command::new(env!("CARGO"))
        .args(["tree", "--offline", "-p", package])
        .args(features)
        .args(["-e", "normal", "--prefix", "none"])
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

/// [`tree_of`] with the default features.
fn tree(package: &str) -> Vec<String> {
    tree_of(package, false)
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

/// A third-party reward model (`examples/custom-reward`): its library part depends on core, nn and
/// reward only, not on the command line, the trainer, the learners or the MuJoCo build.
#[test]
fn a_third_party_plugin_builds_against_the_contract_alone() {
    let crates = tree_of("custom-reward", true);
    for needed in ["aeirl-core", "aeirl-nn", "aeirl-reward"] {
        assert!(crates.iter().any(|c| c == needed), "{needed}: {crates:?}");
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
            !crates.iter().any(|c| c == absent),
            "custom-reward depends on {absent}"
        );
    }
}
