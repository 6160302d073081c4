//! Behaviour of the MuJoCo tasks beyond the Gymnasium replay (tests/gymnasium_parity.rs): spaces,
//! seeding, reset noise, time limits, options and errors.

use aeirl_core::{EnvConfig, Environment, SimState};

fn build(kind: &str, options: serde_json::Value) -> anyhow::Result<Box<dyn Environment>> {
    let mut map = options.as_object().cloned().unwrap_or_default();
    map.insert("kind".into(), kind.into());
    let config: Box<dyn EnvConfig> = serde_json::from_value(serde_json::Value::Object(map))?;
    config.build()
}

fn default(kind: &str) -> Box<dyn Environment> {
    build(kind, serde_json::json!({})).unwrap()
}

const TASKS: [(&str, usize, usize); 7] = [
    ("Hopper-v5", 11, 3),
    ("Walker2d-v5", 17, 6),
    ("HalfCheetah-v5", 17, 6),
    ("Swimmer-v5", 8, 2),
    ("Ant-v5", 105, 8),
    ("Humanoid-v5", 348, 17),
    ("InvertedPendulum-v5", 4, 1),
];

#[test]
fn spaces_match_gymnasium() {
    for (id, obs, act) in TASKS {
        let env = default(id);
        let spec = env.spec();
        assert_eq!(spec.id, id);
        assert_eq!(spec.observation_space.dim(), obs, "{id}");
        assert_eq!(spec.action_space.dim(), act, "{id}");
        assert_eq!(spec.max_episode_steps, Some(1000), "{id}");
    }
    // float32 bounds, as in Gymnasium.
    let humanoid = default("Humanoid-v5");
    assert!(
        humanoid
            .spec()
            .action_space
            .high
            .iter()
            .all(|&h| h == 0.4f32 as f64)
    );
    let pendulum = default("InvertedPendulum-v5");
    assert_eq!(pendulum.spec().action_space.low, vec![-3.0]);
}

#[test]
fn same_seed_same_episode() {
    for (id, _, act) in TASKS {
        let run = |seed| {
            let mut env = default(id);
            let mut trace = vec![env.reset(Some(seed))];
            for t in 0..20 {
                let a: Vec<f32> = (0..act)
                    .map(|i| ((t * 7 + i * 3) % 11) as f32 / 11.0 - 0.5)
                    .collect();
                trace.push(env.step(&a).observation);
            }
            trace
        };
        assert_eq!(run(4), run(4), "{id}");
        assert_ne!(
            run(4)[0],
            run(5)[0],
            "{id}: different seeds, different resets"
        );
    }
}

#[test]
fn reset_without_seed_continues_the_stream() {
    let mut env = default("Hopper-v5");
    let a = env.reset(Some(1));
    let b = env.reset(None);
    assert_ne!(a, b);
    let mut again = default("Hopper-v5");
    again.reset(Some(1));
    assert_eq!(again.reset(None), b);
}

#[test]
fn reset_noise_stays_in_bounds() {
    let mut env = build("Hopper-v5", serde_json::json!({"reset_noise_scale": 0.05})).unwrap();
    let mut max_dev = 0.0f64;
    for seed in 0..50 {
        env.reset(Some(seed));
        let state = env.sim_state().unwrap();
        let init = [0.0, 1.25, 0.0, 0.0, 0.0, 0.0];
        for (q, q0) in state.qpos.iter().zip(init) {
            max_dev = max_dev.max((q - q0).abs());
        }
        assert!(state.qvel.iter().all(|v| v.abs() < 0.05));
    }
    assert!(
        max_dev < 0.05 && max_dev > 0.04,
        "uniform noise fills its range: {max_dev}"
    );
    let mut still = build("Hopper-v5", serde_json::json!({"reset_noise_scale": 0.0})).unwrap();
    assert_eq!(
        still.reset(Some(0)),
        still.reset(Some(1)),
        "no noise, no randomness"
    );
}

#[test]
fn time_limit_truncates_a_never_ending_task() {
    let mut env = build(
        "HalfCheetah-v5",
        serde_json::json!({"max_episode_steps": 50}),
    )
    .unwrap();
    env.reset(Some(0));
    for t in 1..=50 {
        let step = env.step(&[0.0; 6]);
        assert!(!step.terminated);
        assert_eq!(step.truncated, t == 50, "step {t}");
    }
}

#[test]
fn hopper_terminates_when_it_falls() {
    let mut env = default("Hopper-v5");
    env.reset(Some(0));
    let mut steps = 0;
    loop {
        steps += 1;
        let s = env.step(&[1.0, -1.0, 1.0]);
        if s.terminated {
            break;
        }
        assert!(steps < 1000, "a hopper driven this hard falls");
    }
    let mut endless = build(
        "Hopper-v5",
        serde_json::json!({"terminate_when_unhealthy": false}),
    )
    .unwrap();
    endless.reset(Some(0));
    assert!((0..steps + 20).all(|_| !endless.step(&[1.0, -1.0, 1.0]).terminated));
}

#[test]
fn observation_options_change_the_dimension() {
    let with_x = build(
        "Hopper-v5",
        serde_json::json!({"exclude_current_positions_from_observation": false}),
    )
    .unwrap();
    assert_eq!(with_x.spec().observation_space.dim(), 12);
    let ant = build(
        "Ant-v5",
        serde_json::json!({"include_cfrc_ext_in_observation": false}),
    )
    .unwrap();
    assert_eq!(ant.spec().observation_space.dim(), 27);
    let humanoid = build(
        "Humanoid-v5",
        serde_json::json!({"include_cinert_in_observation": false, "include_cvel_in_observation": false}),
    )
    .unwrap();
    assert_eq!(humanoid.spec().observation_space.dim(), 348 - 130 - 78);
}

#[test]
fn a_user_model_file_can_replace_the_bundled_one() {
    let dir = tempfile::tempdir().unwrap();
    let xml = dir.path().join("my_hopper.xml");
    std::fs::write(&xml, aeirl_mujoco::bundled_xml("hopper.xml").unwrap()).unwrap();
    let mut mine = build("Hopper-v5", serde_json::json!({"xml_file": xml})).unwrap();
    let mut theirs = default("Hopper-v5");
    assert_eq!(mine.reset(Some(3)), theirs.reset(Some(3)));
    assert_eq!(mine.step(&[0.1, 0.2, 0.3]), theirs.step(&[0.1, 0.2, 0.3]));

    let err = build(
        "Hopper-v5",
        serde_json::json!({"xml_file": dir.path().join("nope.xml")}),
    )
    .err()
    .unwrap();
    let text = format!("{err:#}");
    assert!(
        text.contains("Hopper-v5: cannot load model") && text.contains("nope.xml"),
        "{text}"
    );
}

#[test]
fn bad_options_and_states_are_errors() {
    let err = build("Hopper-v5", serde_json::json!({"frame_skip": 0}))
        .err()
        .unwrap();
    assert!(
        err.to_string().contains("frame_skip must be at least 1"),
        "{err}"
    );
    let err = build("Hopper-v5", serde_json::json!({"max_episode_steps": 0}))
        .err()
        .unwrap();
    assert!(err.to_string().contains("max_episode_steps"), "{err}");
    let mut env = default("Hopper-v5");
    let err = env
        .set_sim_state(&SimState {
            qpos: vec![0.0; 5],
            qvel: vec![0.0; 6],
        })
        .unwrap_err();
    assert!(err.to_string().contains("5 qpos"), "{err}");
}

/// `configs/models/ant_disabled.xml` (AIRL's transfer task) is the bundled Ant with exactly the
/// documented edit (the two front legs' lower segments shortened from 0.4 to 0.1), loads as Ant-v5
/// with its sizes, and moves otherwise than the standard Ant under the same actions.
#[test]
fn the_disabled_ant_is_the_bundled_ant_with_shortened_front_legs() {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/models/ant_disabled.xml");
    let shipped = std::fs::read_to_string(&file).unwrap();
    let expected = aeirl_mujoco::bundled_xml("ant.xml")
        .unwrap()
        .replace(
            r#"fromto="0.0 0.0 0.0 0.4 0.4 0.0" name="left_ankle_geom""#,
            r#"fromto="0.0 0.0 0.0 0.1 0.1 0.0" name="left_ankle_geom""#,
        )
        .replace(
            r#"fromto="0.0 0.0 0.0 -0.4 0.4 0.0" name="right_ankle_geom""#,
            r#"fromto="0.0 0.0 0.0 -0.1 0.1 0.0" name="right_ankle_geom""#,
        );
    let body = shipped
        .split_once("-->\n")
        .map(|(_, rest)| rest)
        .expect("a header comment");
    assert_eq!(
        body, expected,
        "the bundled ant.xml with the two edits only"
    );
    assert_ne!(expected, aeirl_mujoco::bundled_xml("ant.xml").unwrap());

    let mut disabled = build("Ant-v5", serde_json::json!({"xml_file": file})).unwrap();
    let mut ant = default("Ant-v5");
    assert_eq!(disabled.spec().id, "Ant-v5");
    assert_eq!(
        (
            disabled.spec().observation_space.dim(),
            disabled.spec().action_space.dim()
        ),
        (
            ant.spec().observation_space.dim(),
            ant.spec().action_space.dim()
        )
    );
    disabled.reset(Some(4));
    ant.reset(Some(4));
    let action = [0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5, -0.5];
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..50 {
        a = disabled.step(&action).observation;
        b = ant.step(&action).observation;
    }
    let moved: f64 = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum();
    assert!(
        moved > 1e-3,
        "the disabled Ant moves as the Ant does: {moved}"
    );
}
