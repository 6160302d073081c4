//! Every reward model a `configs/algo` file selects, built from that file: a learned one's expert
//! reward rises over updates on fixed batches (the loss has the right sign), its checkpoint round-trips,
//! and invalid combinations are refused at config time with a message naming the keys.

use aeirl_core::Transitions;
use aeirl_core::dataset::Dataset;
use aeirl_core::reward::{RewardContext, RewardModel};
use aeirl_core::{BoxSpace, EnvSpec};
use aeirl_train::config::ConfigSources;
use aeirl_train::settings::RunConfig;

const ALGOS: [&str; 9] = [
    "aeirl",
    "aeirl-vae",
    "aeirl-exp",
    "aeirl-sigmoid",
    "gail",
    "wgail",
    "fairl",
    "airl",
    "pwil",
];

fn config(algo: &str, sets: &[&str]) -> Result<RunConfig, String> {
    aeirl::plugins::install(&aeirl::builtin_plugins()).unwrap();
    let sources = ConfigSources {
        algo: Some(algo.into()),
        sets: sets.iter().map(|s| s.to_string()).collect(),
        ..ConfigSources::in_dir(aeirl::args::default_config_dir())
    };
    let config: RunConfig = aeirl_train::config::load(&sources).map_err(|e| e.to_string())?;
    config.validate_imitation().map_err(|e| e.to_string())?;
    Ok(config)
}

fn spec() -> EnvSpec {
    EnvSpec {
        id: "Tiny-v0".into(),
        observation_space: BoxSpace::new(vec![-10.0; 3], vec![10.0; 3]),
        action_space: BoxSpace::new(vec![-1.0; 2], vec![1.0; 2]),
        max_episode_steps: Some(50),
    }
}

/// Points around `centre`, (s, a) with s in R^3, a in R^2, as episodes of 50 steps.
fn cloud(centre: f32, n: usize, phase: f32) -> Dataset {
    let mut d = Dataset::new(3, 2);
    for i in 0..n {
        let t = i as f32 * 0.7 + phase;
        let obs = [
            centre + t.sin(),
            2.0 * centre + (1.3 * t).cos(),
            centre * 0.5 + (0.4 * t).sin(),
        ];
        let next = [obs[0] + 0.01, obs[1], obs[2]];
        let act = [
            (centre * 0.5 + 0.3 * t.cos()).clamp(-1.0, 1.0),
            (0.2 * t.sin()).clamp(-1.0, 1.0),
        ];
        let o: Vec<f64> = obs.iter().map(|&x| x as f64).collect();
        let nx: Vec<f64> = next.iter().map(|&x| x as f64).collect();
        d.push(&o, &act, 0.0, &nx, false, (i + 1) % 50 == 0, None);
    }
    d
}

fn build(config: &RunConfig, expert: &Dataset) -> Box<dyn RewardModel> {
    config
        .reward
        .as_ref()
        .expect("[reward]")
        .build(&RewardContext {
            spec: &spec(),
            expert,
            seed: 3,
            discount: Some(0.99),
        })
        .expect("builds")
}

/// The rows with log pi(a|s) = -1 if the model reads it.
fn with_log_probs(model: &dyn RewardModel, rows: &Transitions) -> Transitions {
    let mut rows = rows.clone();
    if model.needs_log_probs() {
        rows.log_probs = vec![-1.0; rows.len()];
    }
    rows
}

fn softplus(x: f64) -> f64 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

#[test]
fn airl_scores_f_net_of_the_policy_log_density_and_trains_the_logistic_loss_on_it() {
    // D = exp(f) / (exp(f) + pi) = sigmoid(f - log pi): the reward log D - log(1 - D) and the logit
    // the logistic loss reads are both f - log pi. No observation normaliser, so an update's scores
    // are the ones computed before it.
    let config = config("airl", &["reward.normalize_observations=false"]).unwrap();
    let expert_data = cloud(1.0, 64, 0.0);
    let mut model = build(&config, &expert_data);
    assert!(model.needs_log_probs());
    let expert = Transitions::from_dataset(&expert_data, 0..64);
    let policy = Transitions::from_dataset(&cloud(-1.0, 64, 0.5), 0..64);
    let missing = model.reward(&expert).unwrap_err().to_string();
    assert!(missing.contains("log pi"), "{missing}");
    let with = |rows: &Transitions, lp: fn(usize) -> f32| {
        let mut rows = rows.clone();
        rows.log_probs = (0..rows.len()).map(lp).collect();
        rows
    };
    fn lp_e(i: usize) -> f32 {
        -0.1 * i as f32
    }
    fn lp_p(i: usize) -> f32 {
        0.5 - 0.05 * i as f32
    }
    let f_e = model.reward(&with(&expert, |_| 0.0)).unwrap();
    let f_p = model.reward(&with(&policy, |_| 0.0)).unwrap();
    let r_e = model.reward(&with(&expert, lp_e)).unwrap();
    for i in 0..64 {
        let by_hand = f_e[i] - lp_e(i);
        assert!(
            (r_e[i] - by_hand).abs() < 1e-5,
            "row {i}: {} vs {by_hand}",
            r_e[i]
        );
    }
    // The loss by hand: mean softplus(-(f_e - lp_e)) + mean softplus(f_p - lp_p).
    let by_hand = (0..64)
        .map(|i| softplus(-(f_e[i] - lp_e(i)) as f64) + softplus((f_p[i] - lp_p(i)) as f64))
        .sum::<f64>()
        / 64.0;
    let stats = model
        .update(&with(&expert, lp_e), &with(&policy, lp_p))
        .unwrap();
    let loss = stats["loss/reward_model"];
    assert!((loss - by_hand).abs() < 1e-4, "{loss} vs {by_hand}");
}

#[test]
fn airl_shaping_takes_the_learners_discount_unless_one_is_set() {
    let expert = cloud(1.0, 16, 0.0);
    let build_with = |sets: &[&str], discount: Option<f32>| {
        config("airl", sets)
            .unwrap()
            .reward
            .unwrap()
            .build(&RewardContext {
                spec: &spec(),
                expert: &expert,
                seed: 0,
                discount,
            })
            .map(|_| ())
    };
    assert!(build_with(&[], Some(0.99)).is_ok());
    let err = build_with(&[], None).unwrap_err().to_string();
    assert!(err.contains("reward.score.shaping.gamma"), "{err}");
    assert!(build_with(&["reward.score.shaping.gamma=0.9"], None).is_ok());
}

fn mean(v: &[f32]) -> f64 {
    v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64
}

#[test]
fn every_learned_model_raises_the_expert_reward_on_fixed_batches() {
    let expert_data = cloud(1.0, 256, 0.0);
    let policy_data = cloud(-1.0, 256, 0.5);
    let expert = Transitions::from_dataset(&expert_data, 0..256);
    let policy = Transitions::from_dataset(&policy_data, 0..256);
    let variants = ALGOS.iter().map(|a| (*a, vec![])).chain([
        ("aeirl", vec!["reward.score.target=input"]),
        ("aeirl", vec!["reward.score.target=expert-std"]),
        ("aeirl", vec!["reward.score.reduction=mean"]),
        ("aeirl-vae", vec!["reward.score.target=input"]),
        // The paper's Eq. 9 form (the default keeps the expert side only, weight 0.01).
        (
            "aeirl-vae",
            vec![
                "reward.regularizer_sides=both",
                "reward.regularizer_weight=1",
            ],
        ),
        (
            "wgail",
            vec!["reward.gradient_penalty=0", "reward.weight_clip=0.05"],
        ),
    ]);
    for (algo, sets) in variants {
        let config = config(algo, &sets).unwrap();
        let mut model = build(&config, &expert_data);
        if !model.is_learned() {
            continue;
        }
        // AIRL reads log pi(a|s): a constant here, so its logit moves with f alone.
        let (expert, policy) = (
            with_log_probs(model.as_ref(), &expert),
            with_log_probs(model.as_ref(), &policy),
        );
        // Fit the normaliser once, so "before" is scored on the same input scale as "after".
        model.update(&expert, &policy).unwrap();
        let before = model.reward(&expert).unwrap();
        let before_policy = model.reward(&policy).unwrap();
        for _ in 0..150 {
            let stats = model.update(&expert, &policy).unwrap();
            assert!(stats.values().all(|v| v.is_finite()), "{algo}: {stats:?}");
        }
        let after = model.reward(&expert).unwrap();
        let after_policy = model.reward(&policy).unwrap();
        let gap_before = mean(&before) - mean(&before_policy);
        let gap_after = mean(&after) - mean(&after_policy);
        if algo == "fairl" {
            // FAIRL's reward -h e^h is not monotone in h (it peaks at h = -1): check the logit's
            // direction through the gap's growth only.
            assert!(
                gap_after.abs() > gap_before.abs(),
                "{algo}: {gap_before} -> {gap_after}"
            );
            continue;
        }
        assert!(
            mean(&after) > mean(&before),
            "{algo}: expert reward {} -> {}",
            mean(&before),
            mean(&after)
        );
        assert!(
            gap_after > 0.0 && gap_after > gap_before,
            "{algo}: expert - policy reward {gap_before} -> {gap_after}"
        );
    }
}

#[test]
fn the_vae_policy_kl_grows_without_bound_under_eq_9_and_stays_put_when_only_the_expert_side_counts()
{
    let expert_data = cloud(1.0, 256, 0.0);
    let expert = Transitions::from_dataset(&expert_data, 0..256);
    let policy = Transitions::from_dataset(&cloud(-1.0, 256, 0.5), 0..256);
    // Both at the paper's weight 1, so only the sides differ.
    let run = |sides: &str| {
        let sides = format!("reward.regularizer_sides={sides}");
        let config = config("aeirl-vae", &[&sides, "reward.regularizer_weight=1"]).unwrap();
        let mut model = build(&config, &expert_data);
        let mut kl = Vec::new();
        for _ in 0..300 {
            let stats = model.update(&expert, &policy).unwrap();
            kl.push(stats["reward/regularizer_policy"]);
        }
        (kl[0], kl[kl.len() - 1])
    };
    let (first, last) = run("both");
    println!("both: policy KL {first} -> {last}");
    assert!(last > 50.0 * first, "both: policy KL {first} -> {last}");
    let (first, last) = run("expert");
    println!("expert: policy KL {first} -> {last}");
    assert!(last < 5.0 * first, "expert: policy KL {first} -> {last}");
}

#[test]
fn the_reconstruction_target_and_reduction_options_take_effect() {
    let data = cloud(3.0, 64, 0.0);
    let batch = Transitions::from_dataset(&data, 0..64);
    let other = Transitions::from_dataset(&cloud(-2.0, 64, 0.3), 0..64);
    let rewards = |algo: &str, sets: &[&str]| {
        let config = config(algo, sets).unwrap();
        let mut model = build(&config, &data);
        // One update, so the normaliser is no longer the identity.
        model.update(&batch, &other).unwrap();
        model.reward(&batch).unwrap()
    };
    for algo in ["aeirl", "aeirl-vae"] {
        // The shipped AE configs reconstruct in the expert's units; the plugins' own default is raw.
        assert_eq!(
            rewards(algo, &[]),
            rewards(algo, &["reward.score.target=expert-std"]),
            "{algo}: expert-std is the configs' default"
        );
        let raw = rewards(algo, &["reward.score.target=raw"]);
        assert_ne!(raw, rewards(algo, &[]), "{algo}: target");
        assert_ne!(
            raw,
            rewards(algo, &["reward.score.target=input"]),
            "{algo}: target"
        );
        assert_ne!(
            raw,
            rewards(algo, &["reward.score.reduction=mean"]),
            "{algo}: reduction"
        );
    }
    // In the expert's units the error does not depend on the data's own units: the same data with
    // its observations in centimetres instead of metres scores (almost) the same, where the raw target
    // makes the error grow with the square of the scale.
    let mut scaled = data.clone();
    scaled.observations.iter_mut().for_each(|x| *x *= 100.0);
    scaled
        .next_observations
        .iter_mut()
        .for_each(|x| *x *= 100.0);
    let scaled_batch = Transitions::from_dataset(&scaled, 0..64);
    let mut scaled_other = other.clone();
    scaled_other
        .observations
        .iter_mut()
        .for_each(|x| *x *= 100.0);
    let reward_of = |d: &Dataset, b: &Transitions, o: &Transitions, sets: &[&str]| {
        let mut model = build(&config("aeirl", sets).unwrap(), d);
        model.update(b, o).unwrap();
        mean(&model.reward(b).unwrap())
    };
    let units = ["reward.score.target=expert-std"];
    let (m, cm) = (
        reward_of(&data, &batch, &other, &units),
        reward_of(&scaled, &scaled_batch, &scaled_other, &units),
    );
    assert!((m - cm).abs() < 1e-3 * m, "expert-std: {m} vs {cm}");
    let raw = ["reward.score.target=raw"];
    let (m, cm) = (
        reward_of(&data, &batch, &other, &raw),
        reward_of(&scaled, &scaled_batch, &scaled_other, &raw),
    );
    assert!(cm < 0.01 * m, "raw: {m} vs {cm}");
}

#[test]
fn checkpoints_round_trip_every_model() {
    let expert_data = cloud(1.0, 128, 0.0);
    let policy_data = cloud(-1.0, 128, 0.5);
    let expert = Transitions::from_dataset(&expert_data, 0..128);
    let policy = Transitions::from_dataset(&policy_data, 0..128);
    for algo in ALGOS {
        let config = config(algo, &[]).unwrap();
        let mut a = build(&config, &expert_data);
        let (expert, policy) = (
            with_log_probs(a.as_ref(), &expert),
            with_log_probs(a.as_ref(), &policy),
        );
        for _ in 0..3 {
            a.update(&expert, &policy).unwrap();
        }
        let dir = tempfile::tempdir().unwrap();
        a.save(dir.path()).unwrap();
        let mut b = build(&config, &expert_data);
        b.load(dir.path()).unwrap();
        assert_eq!(
            a.reward(&policy).unwrap(),
            b.reward(&policy).unwrap(),
            "{algo}: same rewards"
        );
        // And the same next update (optimiser state and generator restored).
        let (sa, sb) = (
            a.update(&expert, &policy).unwrap(),
            b.update(&expert, &policy).unwrap(),
        );
        assert_eq!(sa, sb, "{algo}: same next update");
        let (la, width) = a.inspect().expect("a latent").latent(&policy).unwrap();
        assert_eq!(la.len(), 128 * width, "{algo}: latent rows");
    }
}

#[test]
fn invalid_combinations_are_refused_with_the_keys_named() {
    let err = config("aeirl", &["reward.divergence.kind=logistic"]).unwrap_err();
    assert!(
        err.contains("reward.divergence.kind = \"logistic\"")
            && err.contains("reward.score.kind = \"autoencoder\"")
            && err.contains("ae-wasserstein"),
        "{err}"
    );
    let err = config(
        "gail",
        &[
            "reward.divergence.kind=ae-sigmoid",
            "reward.divergence.entropy_coef=0",
        ],
    )
    .unwrap_err();
    assert!(err.contains("reward.divergence"), "{err}");
    let err = config("wgail", &["reward.gradient_penalty=0"]).unwrap_err();
    assert!(
        err.contains("Lipschitz") && err.contains("reward.weight_clip"),
        "{err}"
    );
    assert!(
        config(
            "wgail",
            &["reward.gradient_penalty=0", "reward.weight_clip=0.01"]
        )
        .is_ok()
    );
    // The VAE has no input gradient (the auto-encoder has, see below).
    let err = config("aeirl-vae", &["reward.gradient_penalty=10"]).unwrap_err();
    assert!(err.contains("reward.gradient_penalty"), "{err}");
    assert!(config("aeirl", &["reward.gradient_penalty=10"]).is_ok());
    let err = config("pwil", &["reward.subsampling=0"]).unwrap_err();
    assert!(err.contains("reward.subsampling"), "{err}");
    let err = config("gail", &["reward.score.kind=transformer"]).unwrap_err();
    assert!(
        err.contains("reward.score") && err.contains("transformer"),
        "{err}"
    );
    let err = config("aeirl", &["imitation.g_steps=0"]).unwrap_err();
    assert!(err.contains("imitation.g_steps"), "{err}");
}

#[test]
fn pretraining_on_the_demonstrations_alone_rewards_them_before_any_policy_sample() {
    let expert_data = cloud(1.0, 256, 0.0);
    let far = Transitions::from_dataset(&cloud(-1.0, 256, 0.5), 0..256);
    let expert = Transitions::from_dataset(&expert_data, 0..256);
    for algo in ["aeirl", "aeirl-vae", "aeirl-sigmoid"] {
        // On the raw target, where 300 steps halve the error for every form (the VAE's KL term slows
        // it in the expert's units: 5.3 -> 3.1).
        let plain = config(algo, &["reward.score.target=raw"]).unwrap();
        let pretrained = config(
            algo,
            &["reward.score.target=raw", "reward.pretrain_steps=300"],
        )
        .unwrap();
        let (mut a, mut b) = (
            build(&plain, &expert_data),
            build(&pretrained, &expert_data),
        );
        assert!(
            a.pretrain(&expert_data).unwrap().is_empty(),
            "{algo}: off by default"
        );
        let stats = b.pretrain(&expert_data).unwrap();
        let (first, last) = (stats["pretrain/error_first"], stats["pretrain/error_last"]);
        assert!(
            last < 0.5 * first,
            "{algo}: reconstruction error {first} -> {last}"
        );
        // The pretrained model prefers the demonstrations to pairs it has not seen, and more so than
        // the untrained one.
        let gap = |m: &mut Box<dyn RewardModel>| {
            mean(&m.reward(&expert).unwrap()) - mean(&m.reward(&far).unwrap())
        };
        let (gap_a, gap_b) = (gap(&mut a), gap(&mut b));
        assert!(
            gap_b > 0.0 && gap_b > gap_a,
            "{algo}: gap {gap_a} -> {gap_b}"
        );
    }
    let err = config("gail", &["reward.pretrain_steps=10"]).unwrap_err();
    assert!(
        err.contains("reward.pretrain_steps") && err.contains("discriminator logit"),
        "{err}"
    );
}

/// A gradient penalty on the auto-encoder needs d e / d input, where the reconstruction target is
/// the raw (or expert-standardised) data while the input is normalised: the gradient follows the
/// target through both. It matches central differences of the error in the raw rows, for each
/// target and reduction, after an update has moved the normaliser off the identity.
#[test]
fn the_auto_encoders_input_gradient_matches_finite_differences_through_its_target() {
    use aeirl_reward::adversarial::AdversarialConfig;
    let expert = cloud(1.0, 64, 0.0);
    let e_rows = Transitions::from_dataset(&expert, 0..64);
    let p_rows = Transitions::from_dataset(&cloud(-0.5, 64, 0.3), 0..64);
    let rows = Transitions::from_dataset(&cloud(0.2, 4, 0.9), 0..4);
    let (o, a) = (3, 2);
    for sets in [
        &["reward.score.target=expert-std"][..],
        &["reward.score.target=raw"],
        &["reward.score.target=input", "reward.score.reduction=mean"],
    ] {
        let config = config("aeirl", sets).unwrap();
        let table = serde_json::to_value(config.reward.as_ref().unwrap()).unwrap();
        let mut table = table.as_object().unwrap().clone();
        assert_eq!(table.remove("kind"), Some("adversarial".into()));
        let adversarial: AdversarialConfig =
            serde_json::from_value(serde_json::Value::Object(table)).unwrap();
        let mut model = adversarial
            .build_adversarial(&RewardContext {
                spec: &spec(),
                expert: &expert,
                seed: 3,
                discount: Some(0.99),
            })
            .unwrap();
        model.update(&e_rows, &p_rows).unwrap();
        let device = model.device().clone();
        let (_, grad) = model
            .score
            .input_gradient(&model.input(&rows, &device).unwrap())
            .expect("the auto-encoder has an input gradient");
        let grad = aeirl_nn::values(grad);
        let inference = device.without_autodiff();
        let error_and_input = |rows: &Transitions| {
            let x = model.input(rows, &inference).unwrap();
            (
                aeirl_nn::values(model.score.score_inference(&x)),
                aeirl_nn::values(x.input),
            )
        };
        let h = 1e-2f32;
        for i in 0..rows.len() {
            for d in 0..o + a {
                let shifted = |by: f32| {
                    let mut r = rows.clone();
                    if d < o {
                        r.observations[i * o + d] += by;
                    } else {
                        r.actions[i * a + d - o] += by;
                    }
                    error_and_input(&r)
                };
                let ((e_up, x_up), (e_down, x_down)) = (shifted(h), shifted(-h));
                let k = i * (o + a) + d;
                let fd = (e_up[i] - e_down[i]) / (x_up[k] - x_down[k]);
                assert!(
                    (fd - grad[k]).abs() < 2e-3 + 2e-2 * fd.abs(),
                    "{sets:?}: d e / d input[{i}, {d}]: {fd} by differences, {} by the pass",
                    grad[k]
                );
            }
        }
    }
}

#[test]
fn a_target_tau_below_one_scores_with_a_polyak_average_of_the_trained_network() {
    let expert_data = cloud(1.0, 128, 0.0);
    let policy_data = cloud(-1.0, 128, 0.5);
    let expert = Transitions::from_dataset(&expert_data, 0..128);
    let policy = Transitions::from_dataset(&policy_data, 0..128);
    for algo in ["aeirl", "gail"] {
        // Without the running observation normaliser, which an update moves for both alike.
        let fixed_input = "reward.normalize_observations=false";
        let tracking = config(algo, &[fixed_input]).unwrap();
        let lagging = config(algo, &[fixed_input, "reward.target_tau=0.1"]).unwrap();
        let (mut a, mut b) = (
            build(&tracking, &expert_data),
            build(&lagging, &expert_data),
        );
        let before = a.reward(&policy).unwrap();
        assert_eq!(before, b.reward(&policy).unwrap(), "{algo}: same start");
        // One step trains both alike; the target moves a tenth of the way, so (to first order in
        // the step) its rewards do too.
        a.update(&expert, &policy).unwrap();
        b.update(&expert, &policy).unwrap();
        let (trained, target) = (a.reward(&policy).unwrap(), b.reward(&policy).unwrap());
        let moved: f64 = trained
            .iter()
            .zip(&before)
            .map(|(t, b)| (t - b).abs() as f64)
            .sum();
        let off: f64 = target
            .iter()
            .zip(&trained)
            .zip(&before)
            .map(|((g, t), b)| (g - (b + 0.1 * (t - b))).abs() as f64)
            .sum();
        assert!(
            moved > 0.0 && off < 0.05 * moved,
            "{algo}: moved {moved}, off a tenth by {off}"
        );
        // The target is checkpointed: a restored model scores as the saved one.
        let dir = tempfile::tempdir().unwrap();
        b.save(dir.path()).unwrap();
        let mut c = build(&lagging, &expert_data);
        c.load(dir.path()).unwrap();
        assert_eq!(
            c.reward(&policy).unwrap(),
            target,
            "{algo}: target restored"
        );
        // A checkpoint without one (written with target_tau = 1) is refused, not silently copied.
        let plain = tempfile::tempdir().unwrap();
        a.save(plain.path()).unwrap();
        let err = format!("{:#}", c.load(plain.path()).unwrap_err());
        assert!(err.contains("reward.target_tau < 1"), "{algo}: {err}");
    }
    for (sets, key) in [
        (&["reward.target_tau=0"][..], "reward.target_tau"),
        (&["reward.target_tau=1.5"][..], "reward.target_tau"),
    ] {
        let err = config("aeirl", sets).unwrap_err();
        assert!(err.contains(key), "{sets:?}: {err}");
    }
    let err = config(
        "wgail",
        &["reward.target_tau=0.5", "reward.weight_clip=0.01"],
    )
    .unwrap_err();
    assert!(err.contains("reward.weight_clip"), "{err}");
}

/// `reward.update = "hand-written"` trains the auto-encoder as burn's autodiff does: after 20
/// updates on the same batches its rewards, statistics and weights agree to float rounding, for
/// every reconstruction target, both reductions, a Polyak target and each auto-encoder divergence
/// (ae-wasserstein's closed-form loss gradient, the others' autodiff one); a checkpoint resumes it
/// exactly, and one of the other update is refused by name.
#[test]
fn the_hand_written_auto_encoder_update_trains_as_autodiff_does() {
    let expert_data = cloud(1.0, 128, 0.0);
    let expert = Transitions::from_dataset(&expert_data, 0..128);
    let policy = Transitions::from_dataset(&cloud(-1.0, 96, 0.5), 0..96);
    let hand = "reward.update=hand-written";
    let cases: [(&str, &[&str]); 6] = [
        ("aeirl", &[]),
        (
            "aeirl",
            &["reward.score.target=raw", "reward.score.reduction=mean"],
        ),
        (
            "aeirl",
            &["reward.score.target=input", "reward.target_tau=0.2"],
        ),
        ("aeirl", &["reward.input=state-next-state"]),
        ("aeirl-exp", &[]),
        ("aeirl-sigmoid", &[]),
    ];
    for (algo, sets) in cases {
        let with = |extra: &[&str]| {
            let all: Vec<&str> = sets.iter().chain(extra).copied().collect();
            config(algo, &all).unwrap()
        };
        let (mut a, mut b) = (
            build(&with(&[]), &expert_data),
            build(&with(&[hand]), &expert_data),
        );
        let (mut sa, mut sb) = (Default::default(), Default::default());
        for _ in 0..20 {
            sa = a.update(&expert, &policy).unwrap();
            sb = b.update(&expert, &policy).unwrap();
        }
        let close = |what: &str, x: f64, y: f64| {
            assert!(
                (x - y).abs() <= 1e-4 * (1.0 + y.abs()),
                "{algo} {sets:?} {what}: hand-written {y} vs autodiff {x}"
            );
        };
        for key in [
            "loss/reward_model",
            "reward/expert_mean",
            "reward/policy_mean",
            "weights/reward_model",
        ] {
            close(key, sa[key], sb[key]);
        }
        // The updates moved the rewards (the comparison is not of two untrained networks).
        let fresh = build(&with(&[]), &expert_data).reward(&expert).unwrap();
        let (ra, rb) = (a.reward(&expert).unwrap(), b.reward(&expert).unwrap());
        assert!(
            mean(&ra) > mean(&fresh) + 1e-3,
            "{algo} {sets:?}: trained {} vs fresh {}",
            mean(&ra),
            mean(&fresh)
        );
        for (i, (x, y)) in ra.iter().zip(&rb).enumerate() {
            close(&format!("reward[{i}]"), *x as f64, *y as f64);
        }
        // A checkpoint of the hand-written update resumes it bit for bit.
        let dir = tempfile::tempdir().unwrap();
        b.save(dir.path()).unwrap();
        let mut c = build(&with(&[hand]), &expert_data);
        c.load(dir.path()).unwrap();
        assert_eq!(
            b.update(&expert, &policy).unwrap(),
            c.update(&expert, &policy).unwrap(),
            "{algo} {sets:?}: resumed"
        );
        assert_eq!(b.reward(&policy).unwrap(), c.reward(&policy).unwrap());
        // One of the autodiff update has no hand-written Adam state: refused by name.
        let other = tempfile::tempdir().unwrap();
        a.save(other.path()).unwrap();
        let err = format!("{:#}", c.load(other.path()).unwrap_err());
        assert!(err.contains("reward.update = \"autodiff\""), "{err}");
    }
    for (algo, sets, key) in [
        ("aeirl-vae", &[hand][..], "reward.score.kind = \"vae\""),
        ("gail", &[hand][..], "reward.score.kind = \"mlp\""),
        (
            "aeirl",
            &[hand, "reward.gradient_penalty=10"][..],
            "reward.gradient_penalty",
        ),
        (
            "aeirl",
            &[hand, "reward.pretrain_steps=10"][..],
            "reward.pretrain_steps",
        ),
        (
            "aeirl",
            &[hand, "reward.weight_clip=0.1"][..],
            "reward.weight_clip",
        ),
    ] {
        let err = config(algo, sets).unwrap_err();
        assert!(
            err.contains(key) && err.contains("reward.update = \"autodiff\""),
            "{algo} {sets:?}: {err}"
        );
    }
}
