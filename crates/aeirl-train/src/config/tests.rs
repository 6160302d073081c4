//! The loader's tests, over a small config folder of the `Walk-v0` test task.

// Unsafe code here: the environment-variable layer is tested by setting variables (unsafe in edition 2024).
#![allow(unsafe_code)]

use super::*;
use crate::config::{tidy_floats, to_toml};
use crate::settings::{RunConfig, VecEnvConfig};
use aeirl_core::testing::WalkConfig;
use std::fs;
use std::path::Path;

/// A config folder: base.toml, env/walk.toml, algo/fast.toml.
fn folder() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    fs::create_dir_all(p.join("env")).unwrap();
    fs::create_dir_all(p.join("algo")).unwrap();
    fs::write(
        p.join("base.toml"),
        "seed = 1\nout_dir = \"runs\"\n[env]\nkind = \"Walk-v0\"\n",
    )
    .unwrap();
    fs::write(
        p.join("env/walk.toml"),
        "[env]\nkind = \"Walk-v0\"\nstep_size = 0.2\n",
    )
    .unwrap();
    fs::write(p.join("algo/fast.toml"), "[vec_env]\nnum_envs = 4\n").unwrap();
    dir
}

fn sources(dir: &Path) -> ConfigSources {
    ConfigSources::in_dir(dir)
}

/// The resolved test-task config.
fn walk(config: &RunConfig) -> WalkConfig {
    let mut table = aeirl_core::registry::config_table(&config.env).unwrap();
    assert_eq!(table.remove("kind").unwrap().as_str(), Some("Walk-v0"));
    table.try_into().unwrap()
}

#[test]
fn layers_apply_in_order() {
    let dir = folder();
    let user1 = dir.path().join("u1.toml");
    let user2 = dir.path().join("u2.toml");
    fs::write(
        &user1,
        "seed = 2\n[env]\nstep_size = 0.3\nmax_episode_steps = 9\n",
    )
    .unwrap();
    fs::write(&user2, "seed = 3\n").unwrap();
    let mut s = sources(dir.path());
    s.task = Some("walk".into());
    s.algo = Some("fast".into());
    let c: RunConfig = load(&s).unwrap();
    assert_eq!(
        (c.seed, walk(&c).step_size, c.vec_env.num_envs),
        (1, 0.2, 4)
    );
    s.files = vec![user1.clone(), user2.clone()];
    let c: RunConfig = load(&s).unwrap();
    assert_eq!(
        (c.seed, walk(&c).step_size, walk(&c).max_episode_steps),
        (3, 0.3, 9)
    );
    s.sets = vec!["env.step_size=0.5".into(), "seed=7".into()];
    let c: RunConfig = load(&s).unwrap();
    assert_eq!((c.seed, walk(&c).step_size), (7, 0.5));
    // A task id finds the file whose env.kind matches.
    let mut s = sources(dir.path());
    s.task = Some("Walk-v0".into());
    assert_eq!(walk(&load::<RunConfig>(&s).unwrap()).step_size, 0.2);
}

#[test]
fn an_included_file_applies_before_the_file_that_includes_it() {
    let dir = folder();
    let p = dir.path();
    let write = |name: &str, text: &str| fs::write(p.join(name), text).unwrap();
    fs::create_dir_all(p.join("profile")).unwrap();
    write(
        "profile/shared.toml",
        "seed = 7\n[vec_env]\nnum_envs = 3\n[env]\nstep_size = 0.4\n",
    );
    write(
        "algo/fast.toml",
        "include = [\"../profile/shared.toml\"]\n[vec_env]\nnum_envs = 4\n",
    );
    let mut s = sources(p);
    s.task = Some("walk".into());
    s.algo = Some("fast".into());
    let c: RunConfig = load(&s).unwrap();
    // The including file wins over what it includes; the include wins over earlier layers.
    assert_eq!(
        (c.seed, c.vec_env.num_envs, walk(&c).step_size),
        (7, 4, 0.4)
    );
    let user = p.join("u.toml");
    fs::write(&user, "seed = 8\n").unwrap();
    s.files = vec![user];
    assert_eq!(load::<RunConfig>(&s).unwrap().seed, 8);

    write("algo/fast.toml", "include = [\"../profile/none.toml\"]\n");
    let e = load::<RunConfig>(&s).unwrap_err().to_string();
    assert!(e.contains("none.toml") && e.contains("fast.toml"), "{e}");

    write("profile/shared.toml", "include = [\"../algo/fast.toml\"]\n");
    write("algo/fast.toml", "include = [\"../profile/shared.toml\"]\n");
    let e = load::<RunConfig>(&s).unwrap_err().to_string();
    assert!(e.contains("includes itself"), "{e}");

    write("algo/fast.toml", "include = \"../profile/shared.toml\"\n");
    let e = load::<RunConfig>(&s).unwrap_err().to_string();
    assert!(e.contains("list of file paths"), "{e}");
}

#[test]
fn when_tables_apply_only_to_their_kind_and_yield_to_later_layers() {
    let dir = folder();
    let profile = dir.path().join("profile.toml");
    fs::write(
        &profile,
        concat!(
            "seed = 5\n",
            "[when.env.\"Walk-v0\"]\nstep_size = 0.4\n",
            "[when.env.\"Run-v0\"]\nstep_size = 9.0\nno_such_field = 1\n",
            // A section this config does not have (no [reward]): ignored.
            "[when.reward.adversarial.score]\ninit = \"xavier\"\n",
        ),
    )
    .unwrap();
    let mut s = sources(dir.path());
    s.task = Some("walk".into());
    s.files = vec![profile.clone()];
    let c: RunConfig = load(&s).unwrap();
    assert_eq!((c.seed, walk(&c).step_size), (5, 0.4));
    assert!(c.reward.is_none());
    // A later layer overrides a `when` value, as it would a plain one.
    s.sets = vec!["env.step_size=0.6".into()];
    assert_eq!(walk(&load::<RunConfig>(&s).unwrap()).step_size, 0.6);
    // A `when` table placed before a layer that sets the same key yields to it.
    let later = dir.path().join("later.toml");
    fs::write(&later, "[env]\nstep_size = 0.7\n").unwrap();
    s.sets.clear();
    s.files = vec![profile.clone(), later];
    assert_eq!(walk(&load::<RunConfig>(&s).unwrap()).step_size, 0.7);
    // Its errors name the key and the file.
    fs::write(&profile, "[when.env.\"Walk-v0\"]\nstep_sise = 1.0\n").unwrap();
    s.files = vec![profile.clone()];
    let e = load::<RunConfig>(&s).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("env.step_sise"));
    assert!(e.to_string().contains("profile.toml"), "{e}");
    fs::write(&profile, "[when.env.\"Walk-v0\"]\nkind = \"Run-v0\"\n").unwrap();
    let e = load::<RunConfig>(&s).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("when.env.Walk-v0.kind"));
    fs::write(&profile, "when = 3\n").unwrap();
    assert!(
        load::<RunConfig>(&s)
            .unwrap_err()
            .to_string()
            .contains("[when.<section>.<kind>]")
    );
}

#[test]
fn without_a_config_folder_only_files_and_sets_are_layered() {
    let dir = folder();
    // A base.toml that would set num_envs, in the working directory's way.
    fs::write(
        dir.path().join("base.toml"),
        "seed = 1\nout_dir = \"runs\"\n[vec_env]\nnum_envs = 9\n",
    )
    .unwrap();
    let user = dir.path().join("user.toml");
    fs::write(
        &user,
        "seed = 7\nout_dir = \"r\"\n[vec_env]\nthreads = 2\n[env]\nkind = \"Walk-v0\"\n",
    )
    .unwrap();
    let s = ConfigSources {
        files: vec![user],
        sets: vec!["vec_env.threads=3".into()],
        ..ConfigSources::default()
    };
    let c: RunConfig = load(&s).unwrap();
    assert_eq!((c.seed, c.vec_env.threads), (7, 3));
    assert_eq!(
        c.vec_env.num_envs,
        VecEnvConfig::default().num_envs,
        "no base.toml"
    );
    let err = load::<RunConfig>(&ConfigSources {
        algo: Some("fast".into()),
        ..s
    })
    .unwrap_err()
    .to_string();
    assert!(err.contains("no config folder"), "{err}");
}

#[test]
fn environment_variables_sit_between_files_and_set() {
    let dir = folder();
    // Only this test uses this prefix; `LOG` under it is a program setting, ignored.
    let vars = [
        ("CFGTEST_VEC_ENV__THREADS", "3"),
        ("CFGTEST_VEC_ENV__NUM_ENVS", "6"),
        ("CFGTEST_LOG", "debug"),
    ];
    for (k, v) in vars {
        unsafe { std::env::set_var(k, v) };
    }
    let mut s = sources(dir.path());
    s.env = Some(EnvVars {
        prefix: "CFGTEST_".into(),
        ignore: vec!["LOG".into()],
    });
    s.algo = Some("fast".into());
    s.sets = vec!["vec_env.num_envs=8".into()];
    let c = load::<RunConfig>(&s);
    s.env.as_mut().unwrap().ignore.clear();
    let unignored = load::<RunConfig>(&s).unwrap_err().to_string();
    for (k, _) in vars {
        unsafe { std::env::remove_var(k) };
    }
    let c = c.unwrap();
    assert_eq!((c.vec_env.threads, c.vec_env.num_envs), (3, 8));
    assert!(unignored.contains("CFGTEST_LOG"), "{unignored}");
}

#[test]
fn errors_name_the_key_and_the_file() {
    let dir = folder();
    let user = dir.path().join("user.toml");
    let err = |body: &str, sets: &[&str]| {
        fs::write(&user, body).unwrap();
        let mut s = sources(dir.path());
        s.files = vec![user.clone()];
        s.sets = sets.iter().map(|x| x.to_string()).collect();
        s.unknown_kind_hint = Some("add `my_plugin::plugin()` to the list".into());
        load::<RunConfig>(&s).unwrap_err()
    };
    let e = err("[env]\nstep_sise = 1.0\n", &[]);
    assert_eq!(e.key.as_deref(), Some("env.step_sise"));
    assert_eq!(
        e.source.as_deref(),
        Some(user.display().to_string().as_str())
    );
    assert!(e.message.contains("unknown field `step_sise`"), "{e}");

    let e = err("[env]\nstep_size = \"big\"\n", &[]);
    assert_eq!(e.key.as_deref(), Some("env.step_size"));
    assert!(e.message.contains("invalid type"), "{e}");

    let e = err("[env]\nkind = \"Wlak-v0\"\n", &[]);
    assert_eq!(e.key.as_deref(), Some("env.kind"));
    assert!(
        e.message.contains("unknown variant `Wlak-v0`") && e.message.contains("`Walk-v0`"),
        "{e}"
    );
    assert!(
        e.message
            .ends_with("the program must link its crate: add `my_plugin::plugin()` to the list"),
        "the caller's hint: {e}"
    );

    let e = err("", &["vec_env.threads=-2"]);
    assert_eq!(e.source.as_deref(), Some("--set vec_env.threads=-2"));

    let e = err("seed = [\n", &[]);
    assert!(e.to_string().contains("TOML parse error"), "{e}");
    assert!(!e.to_string().contains('\n'), "one line: {e}");

    let mut s = sources(dir.path());
    s.files = vec![dir.path().join("missing.toml")];
    assert!(
        load::<RunConfig>(&s)
            .unwrap_err()
            .message
            .contains("cannot read config file")
    );
    let mut s = sources(dir.path());
    s.algo = Some("slow".into());
    assert!(
        load::<RunConfig>(&s)
            .unwrap_err()
            .message
            .contains("known: fast")
    );
}

#[test]
fn set_values_are_read_as_toml() {
    assert_eq!(
        parse_set("a.b=0.1").unwrap(),
        ("a.b".into(), toml::Value::Float(0.1))
    );
    assert_eq!(
        parse_set("a=[1, 2]").unwrap().1,
        toml::Value::Array(vec![1.into(), 2.into()])
    );
    assert_eq!(
        parse_set("a=Hopper-v5").unwrap().1,
        toml::Value::String("Hopper-v5".into())
    );
    assert!(parse_set("a..b=1").is_err());
    assert!(parse_set("novalue").is_err());
}

#[test]
fn infinities_survive_the_round_trip() {
    let dir = folder();
    let user = dir.path().join("inf.toml");
    fs::write(&user, "[env]\nstep_size = inf\n").unwrap();
    let mut s = sources(dir.path());
    s.files = vec![user];
    let c: RunConfig = load(&s).unwrap();
    assert_eq!(walk(&c).step_size, f64::INFINITY);
    let back = dir.path().join("back.toml");
    fs::write(&back, to_toml(&c).unwrap()).unwrap();
    let mut s = sources(dir.path());
    s.files = vec![back];
    assert_eq!(
        walk(&load::<RunConfig>(&s).unwrap()).step_size,
        f64::INFINITY
    );
}

#[test]
fn resolved_config_round_trips() {
    let dir = folder();
    let c: RunConfig = load(&sources(dir.path())).unwrap();
    let text = to_toml(&c).unwrap();
    assert!(text.contains("kind = \"Walk-v0\""), "{text}");
    let back = dir.path().join("resolved.toml");
    fs::write(&back, &text).unwrap();
    let mut s = sources(dir.path());
    s.files = vec![back];
    let again: RunConfig = load(&s).unwrap();
    assert_eq!(to_toml(&again).unwrap(), text);
}

#[test]
fn f32_values_are_written_short_and_read_back_the_same() {
    let mut t: toml::Table = toml::from_str(
        "a = 0.9900000095367432\nb = 0.99\n[c]\nd = [0.004999999888241291, 1e-8, 2.5]",
    )
    .unwrap();
    tidy_floats(&mut t);
    let text = toml::to_string(&t).unwrap();
    assert!(text.contains("a = 0.99\n"), "{text}");
    assert!(text.contains("b = 0.99\n"), "{text}");
    assert!(text.contains("d = [0.005, 0.00000001, 2.5]"), "{text}");
    let back: toml::Table = toml::from_str(&text).unwrap();
    let a = back["a"].as_float().unwrap();
    assert_eq!(a as f32, 0.99f32);
    // An f64 that is not an f32 value keeps every digit.
    assert_eq!(back["b"].as_float().unwrap(), 0.99f64);
}

#[test]
fn registry_lists_the_test_plugin() {
    assert!(aeirl_core::registry::kinds("env").contains(&"Walk-v0".to_string()));
}
