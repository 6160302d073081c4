//! SAC's parts against their definitions: the actor's and the critics' loss gradients against
//! central finite differences, the hand-written step's gradients and targets against burn's
//! autodiff of those losses, the temperature moving towards its target entropy, and a checkpoint
//! that resumes into the identical next update.

use aeirl_core::{
    BoxSpace, EnvSpec, OffPolicyOptimizer, Policy, PolicyOptimizer, Transition, Transitions,
};
use aeirl_nn::burn::module::Module;
use aeirl_nn::params::{flat_grads, flat_params, set_flat_params};
use aeirl_nn::{Device, Tensor, matrix, values, vector};
use aeirl_sac::{Sac, SacConfig};
use rand::{Rng, SeedableRng};

const OBS: usize = 3;
const ACT: usize = 2;

fn spec() -> EnvSpec {
    EnvSpec {
        id: "Box-v0".into(),
        observation_space: BoxSpace::unbounded(OBS),
        // Not the unit box: the affine map between the actor's (-1, 1) and the task's actions is
        // part of what is tested.
        action_space: BoxSpace::new(vec![-0.4, 0.0], vec![0.4, 2.0]),
        max_episode_steps: None,
    }
}

fn small(config: SacConfig) -> SacConfig {
    SacConfig {
        hidden: vec![16, 16],
        batch_size: 32,
        ..config
    }
}

fn batch(rng: &mut rand_pcg::Pcg64, n: usize) -> Transitions {
    let mut b = Transitions::new(OBS, ACT);
    for i in 0..n {
        let o: Vec<f32> = (0..OBS).map(|_| rng.random_range(-1.0..1.0)).collect();
        let s: Vec<f32> = (0..OBS).map(|_| rng.random_range(-1.0..1.0)).collect();
        let a = [rng.random_range(-0.4..0.4), rng.random_range(0.0..2.0)];
        b.push(Transition {
            observation: &o,
            action: &a,
            next_observation: &s,
            reward: Some(rng.random_range(-1.0..1.0)),
            terminated: i % 5 == 0,
            truncated: i % 7 == 0,
            log_prob: None,
            absorbing: None,
            demonstration: None,
        });
    }
    b
}

fn random_unit(rng: &mut rand_pcg::Pcg64, n: usize) -> Vec<f32> {
    let v: Vec<f32> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let norm = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    v.into_iter().map(|x| x / norm).collect()
}

/// `loss` as a function of flat parameters; the analytic gradient `grad` must give its
/// directional derivatives to finite-difference accuracy: along the gradient itself and along
/// directions half random (a random unit vector alone sees only a sliver of the gradient).
fn check_directions(name: &str, theta: &[f32], grad: &[f32], loss: impl Fn(&[f32]) -> f64) {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
    let h = 1e-3f32;
    let g_norm = grad.iter().map(|g| g * g).sum::<f32>().sqrt();
    assert!(g_norm > 1e-3, "{name}: a vanishing gradient tests nothing");
    for k in 0..5 {
        let r = random_unit(&mut rng, theta.len());
        let mix = if k == 0 { 0.0 } else { 1.0 };
        let v: Vec<f32> = grad
            .iter()
            .zip(&r)
            .map(|(g, r)| g / g_norm + mix * r)
            .collect();
        let v_norm = v.iter().map(|x| x * x).sum::<f32>().sqrt();
        let v: Vec<f32> = v.iter().map(|x| x / v_norm).collect();
        let shifted =
            |s: f32| -> Vec<f32> { theta.iter().zip(&v).map(|(t, d)| t + s * d).collect() };
        let numeric = (loss(&shifted(h)) - loss(&shifted(-h))) / (2.0 * h as f64);
        let analytic: f64 = grad.iter().zip(&v).map(|(g, d)| (g * d) as f64).sum();
        let tolerance = 0.01 * analytic.abs() + 3e-4;
        assert!(
            (numeric - analytic).abs() <= tolerance,
            "{name}, direction {k}: finite differences {numeric}, gradient {analytic}"
        );
    }
}

#[test]
fn the_losses_gradients_match_finite_differences() {
    let sac = Sac::new(small(SacConfig::default()), &spec(), 3).unwrap();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    let b = batch(&mut rng, 32);
    let n = b.len();
    let ad = Device::flex().autodiff();
    let inf = Device::flex();
    let eps: Vec<f32> = (0..n * ACT).map(|_| rng.random_range(-2.0..2.0)).collect();
    let alpha = 0.3;

    // The actor's loss, through the squashed sample and the (frozen) critics.
    let obs = |d: &Device| matrix(b.observations.clone(), n, OBS, d);
    let (actor, critics) = (sac.actor_module(), sac.critics_module());
    let (loss, _) = sac.actor_loss(
        &actor,
        &critics,
        obs(&ad),
        matrix(eps.clone(), n, ACT, &ad),
        alpha,
    );
    let grad = flat_grads(&actor, &loss.backward());
    let frozen = critics.valid();
    check_directions("actor loss", &flat_params(&actor), &grad, |theta| {
        let actor = set_flat_params(actor.valid(), theta);
        let (l, _) = sac.actor_loss(
            &actor,
            &frozen,
            obs(&inf),
            matrix(eps.clone(), n, ACT, &inf),
            alpha,
        );
        values(l)[0] as f64
    });

    // The critics' loss towards fixed targets.
    let targets: Vec<f32> = (0..n).map(|_| rng.random_range(-3.0..3.0)).collect();
    let actions = |d: &Device| matrix(b.actions.clone(), n, ACT, d);
    let t = |d: &Device| -> Tensor<1> { vector(targets.clone(), d) };
    let loss = Sac::critic_loss(&critics, obs(&ad), actions(&ad), t(&ad));
    let grad = flat_grads(&critics, &loss.backward());
    check_directions("critic loss", &flat_params(&critics), &grad, |theta| {
        let critics = set_flat_params(critics.valid(), theta);
        values(Sac::critic_loss(
            &critics,
            obs(&inf),
            actions(&inf),
            t(&inf),
        ))[0] as f64
    });
}

#[test]
fn the_targets_bootstrap_only_rows_that_did_not_terminate() {
    let mut sac = Sac::new(small(SacConfig::default()), &spec(), 4).unwrap();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(6);
    let b = batch(&mut rng, 20);
    let eps = vec![0.0; 20 * ACT];
    let y = sac.targets(&b, &eps, 0.5);
    let mut scored_zero = b.clone();
    scored_zero.rewards.iter_mut().for_each(|r| *r = 0.0);
    let soft = sac.targets(&scored_zero, &eps, 0.5);
    for i in 0..b.len() {
        if b.terminated[i] {
            assert_eq!(y[i], b.rewards[i], "row {i} terminated: no bootstrap");
        } else {
            // Truncated rows bootstrap like any other.
            assert!((y[i] - (b.rewards[i] + soft[i])).abs() < 1e-5, "row {i}");
            assert!(soft[i] != 0.0);
        }
    }
    // The reward scale multiplies the reward and leaves the bootstrap alone (the same seed builds
    // the same networks).
    let scaled = Sac::new(
        small(SacConfig {
            reward_scale: 3.0,
            ..SacConfig::default()
        }),
        &spec(),
        4,
    )
    .unwrap()
    .targets(&b, &[0.0; 20 * ACT], 0.5);
    for i in 0..b.len() {
        assert!(
            (scaled[i] - (y[i] + 2.0 * b.rewards[i])).abs() < 1e-5,
            "row {i}: {} vs {} + 2 x {}",
            scaled[i],
            y[i],
            b.rewards[i]
        );
    }
}

/// DAC's absorbing state has one action, the zero action: rows that lead into it bootstrap
/// min target Q(absorbing, 0) whatever the actor's draws and the temperature (no entropy bonus for
/// ending an episode), and rows in it train neither the actor nor the temperature.
#[test]
fn the_absorbing_state_bootstraps_its_zero_action_without_entropy_and_trains_no_actor() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(12);
    // The last observation dimension is the indicator: 0 in every real state.
    let mut real = batch(&mut rng, 20);
    for x in real
        .observations
        .iter_mut()
        .chain(real.next_observations.iter_mut())
        .skip(OBS - 1)
        .step_by(OBS)
    {
        *x = 0.0;
    }
    let mut wrapped = aeirl_train::absorbing::transitions(&real);
    // As a replay minibatch arrives (the buffer keeps no flags) and is flagged again.
    wrapped.absorbing.clear();
    aeirl_core::absorbing::flag(&mut wrapped);
    let into: Vec<usize> = (0..wrapped.len())
        .filter(|&i| aeirl_core::absorbing::is_state(wrapped.next_observation(i)))
        .collect();
    assert_eq!(into.len(), 2 * 4, "4 terminations, each entered and looped");
    let mut sac = Sac::new(small(SacConfig::default()), &spec(), 4).unwrap();
    let n = wrapped.len();
    let calm = sac.targets(&wrapped, &vec![0.0; n * ACT], 0.5);
    let wild = sac.targets(&wrapped, &random_unit(&mut rng, n * ACT), 3.0);
    let bootstrap = calm[into[0]] - wrapped.rewards[into[0]];
    for i in 0..n {
        if into.contains(&i) {
            assert_eq!(calm[i], wild[i], "row {i} leads into the absorbing state");
            assert!((calm[i] - wrapped.rewards[i] - bootstrap).abs() < 1e-6);
        } else {
            assert_ne!(calm[i], wild[i], "row {i} bootstraps the actor's draw");
        }
    }
    // A minibatch of absorbing rows alone: the critics learn, the actor and temperature stay.
    let looped: Vec<usize> = (0..n).filter(|&i| wrapped.absorbing[i]).collect();
    let mut only = Transitions::new(OBS, ACT);
    for &i in &looped {
        only.push(wrapped.row(i));
    }
    let (actor, critics, alpha) = (
        sac.actor_params().to_vec(),
        sac.critic_params().to_vec(),
        sac.alpha(),
    );
    sac.update_batch(&only).unwrap();
    assert_eq!(sac.actor_params(), actor);
    assert_eq!(sac.alpha(), alpha);
    assert_ne!(sac.critic_params(), critics);
}

#[test]
fn the_temperature_moves_towards_its_target_entropy() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    let b = batch(&mut rng, 32);
    // A squashed distribution on a 2-d box has at most 2 ln 2 = 1.39 nats: +5 is out of reach (alpha
    // must rise), -50 far below any policy's entropy here (alpha must fall).
    for (target, rises) in [(5.0, true), (-50.0, false)] {
        let config = SacConfig {
            target_entropy: Some(target),
            ..small(SacConfig::default())
        };
        let mut sac = Sac::new(config, &spec(), 8).unwrap();
        let mut last = sac.alpha();
        assert_eq!(last, 1.0);
        for _ in 0..20 {
            let stats = sac.update_batch(&b).unwrap();
            assert!(stats["losses/critic_loss"].is_finite());
            let alpha = sac.alpha();
            assert_eq!(
                alpha > last,
                rises,
                "target {target}: alpha {last} -> {alpha}"
            );
            last = alpha;
        }
    }
}

#[test]
fn a_checkpoint_resumes_into_the_identical_next_update() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
    let batches: Vec<Transitions> = (0..6).map(|_| batch(&mut rng, 32)).collect();
    let mut sac = Sac::new(small(SacConfig::default()), &spec(), 10).unwrap();
    for b in &batches[..5] {
        sac.update_batch(b).unwrap();
    }
    let dir = tempfile::tempdir().unwrap();
    sac.save(dir.path()).unwrap();
    let mut resumed = Sac::new(small(SacConfig::default()), &spec(), 99).unwrap();
    resumed.load(dir.path()).unwrap();
    let a = sac.update_batch(&batches[5]).unwrap();
    let b = resumed.update_batch(&batches[5]).unwrap();
    assert_eq!(a, b, "the same losses");
    assert_eq!(sac.actor_params(), resumed.actor_params());
    assert_eq!(sac.critic_params(), resumed.critic_params());
    assert_eq!(sac.alpha(), resumed.alpha());
    let obs = &batches[0].observations;
    let (mut x, mut y) = (vec![0.0; 32 * ACT], vec![0.0; 32 * ACT]);
    sac.act(obs, false, &mut x);
    resumed.act(obs, false, &mut y);
    assert_eq!(x, y, "the same exploration draws");
    // Actions lie in the task's box, and have a density there.
    assert!(
        x.chunks(2)
            .all(|a| a[0].abs() < 0.4 && (0.0..2.0).contains(&a[1]))
    );
    let lp = sac.log_prob(obs, &x).unwrap();
    assert!(lp.iter().all(|l| l.is_finite()));

    // A policy snapshot acts like the learner, without the training state.
    let snap = tempfile::tempdir().unwrap();
    sac.save_policy(snap.path()).unwrap();
    let mut actor_only = Sac::new(small(SacConfig::default()), &spec(), 5).unwrap();
    actor_only.load_policy(snap.path()).unwrap();
    let (mut p, mut q) = (vec![0.0; 32 * ACT], vec![0.0; 32 * ACT]);
    sac.act(obs, true, &mut p);
    actor_only.act(obs, true, &mut q);
    assert_eq!(p, q);
}

#[test]
fn an_unscored_minibatch_is_refused() {
    let mut sac = Sac::new(small(SacConfig::default()), &spec(), 1).unwrap();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(2);
    let mut b = batch(&mut rng, 8);
    b.rewards.clear();
    let err = sac.update_batch(&b).unwrap_err().to_string();
    assert!(err.contains("unscored"), "{err}");
}

/// The expert actions of a matched-noise reward update (`imitation.match_exploration_noise`): the
/// policy's own mode, explored around with `explore_around`, is distributed as the policy's own
/// stochastic actions (mean and std per dimension over 20k draws at one state), inside the box.
#[test]
fn exploring_around_the_mode_draws_the_policys_own_actions() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    let mut sac = Sac::new(small(SacConfig::default()), &spec(), 4).unwrap();
    // A few updates so that the actor's std is not its initial one everywhere.
    let b = batch(&mut rng, 32);
    for _ in 0..5 {
        sac.update_batch(&b).unwrap();
    }
    let n = 20_000;
    let obs: Vec<f32> = b.observations[..OBS].repeat(n);
    let mut mode = vec![0.0; n * ACT];
    sac.act(&obs, true, &mut mode);
    let mut own = vec![0.0; n * ACT];
    sac.act(&obs, false, &mut own);
    let mut around = mode.clone();
    let mut noise_rng = rand_pcg::Pcg64::seed_from_u64(5);
    let Some(aeirl_core::ExplorationNoise::StateDependent(noise)) = sac.exploration_noise() else {
        panic!("SAC's noise depends on the state")
    };
    let sigma = noise.explore_around(&obs, &mut around, &mut noise_rng);
    assert!(sigma > 0.05 && sigma.is_finite(), "{sigma}");
    assert!(
        around
            .chunks(2)
            .all(|a| a[0].abs() < 0.4 && (0.0..2.0).contains(&a[1])),
        "in the task's box"
    );
    let moments = |x: &[f32], d: usize| {
        let v: Vec<f64> = x.iter().skip(d).step_by(ACT).map(|&v| v as f64).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
        (mean, var.sqrt())
    };
    for d in 0..ACT {
        let ((m1, s1), (m2, s2)) = (moments(&own, d), moments(&around, d));
        println!("dim {d}: own {m1:.4} ± {s1:.4}, around the mode {m2:.4} ± {s2:.4}");
        assert!(s1 > 0.01, "the policy explores in dim {d}");
        assert!((m1 - m2).abs() < 0.05 * s1, "dim {d}: mean {m1} vs {m2}");
        assert!((s1 / s2 - 1.0).abs() < 0.03, "dim {d}: std {s1} vs {s2}");
    }
    // A policy without such noise has none to match.
    let mut random = aeirl_core::RandomPolicy::new(&spec().action_space, 0);
    assert!(random.exploration_noise().is_none());
}

/// The mean squared distance of the actor's mode from the batch's demonstration actions, in the
/// task's action units.
fn mode_distance(sac: &mut Sac, b: &Transitions) -> f64 {
    let rows: Vec<usize> = (0..b.len()).filter(|&i| b.demonstrations[i]).collect();
    let mut total = 0.0;
    for &i in &rows {
        let mut a = [0.0f32; ACT];
        sac.act(b.observation(i), true, &mut a);
        total += a
            .iter()
            .zip(b.action(i))
            .map(|(x, y)| ((x - y) as f64).powi(2))
            .sum::<f64>();
    }
    total / rows.len() as f64
}

/// `optimizer.bc_weight`: the actor's mode moves onto the demonstrations' actions far faster with the
/// term than without it from the same start and the same minibatches, the weight decays to nothing
/// over `bc_decay_steps`, and a minibatch with no demonstration rows is refused, naming the option
/// that puts them there.
#[test]
fn the_bc_term_pulls_the_mode_onto_the_demonstrations_and_decays() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
    let mut b = batch(&mut rng, 32);
    b.demonstrations = (0..32).map(|i| i % 2 == 0).collect();
    let train = |config: SacConfig, steps: usize| {
        let mut sac = Sac::new(small(config), &spec(), 5).unwrap();
        let before = mode_distance(&mut sac, &b);
        let mut weights = Vec::new();
        for _ in 0..steps {
            let stats = sac.update_batch(&b).unwrap();
            weights.push(stats.get("train/bc_weight").copied().unwrap_or(0.0));
        }
        (before, mode_distance(&mut sac, &b), weights)
    };
    let (start, plain, _) = train(SacConfig::default(), 1500);
    let cloning = SacConfig {
        bc_weight: 10.0,
        ..SacConfig::default()
    };
    let (start_bc, with_bc, weights) = train(cloning.clone(), 1500);
    assert_eq!(start, start_bc, "the same initial actor");
    println!(
        "mode distance: start {start:.4}, plain SAC {plain:.4}, with the BC term {with_bc:.4}"
    );
    assert!(with_bc < 0.25 * start, "{with_bc} vs {start}");
    assert!(with_bc < 0.5 * plain, "{with_bc} vs {plain}");
    assert!(weights.iter().all(|&w| w == 10.0), "{weights:?}");

    let decaying = SacConfig {
        bc_decay_steps: 10,
        ..cloning.clone()
    };
    let (_, _, weights) = train(decaying, 12);
    assert!(
        (weights[0] - 10.0).abs() < 1e-5 && (weights[5] - 5.0).abs() < 1e-5,
        "{weights:?}"
    );
    assert!(weights[10..].iter().all(|&w| w == 0.0), "{weights:?}");

    let mut sac = Sac::new(small(cloning), &spec(), 5).unwrap();
    b.demonstrations = vec![false; 32];
    let err = sac.update_batch(&b).unwrap_err().to_string();
    assert!(err.contains("imitation.expert_in_batch"), "{err}");
}

/// The hand-written step computes what burn's autodiff computes from the loss definitions: the
/// critics' targets (min target Q of the actor's next draw, the zero action and no entropy into
/// the absorbing state), the critics' gradient towards them, and the actor's gradient with the BC
/// term on the demonstration rows.
#[test]
fn the_hand_written_gradients_are_burns_autodiff_of_the_losses() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(21);
    let mut real = batch(&mut rng, 24);
    real.demonstrations = (0..24).map(|i| i % 3 == 0).collect();
    let config = SacConfig {
        bc_weight: 2.5,
        ..small(SacConfig::default())
    };
    let mut sac = Sac::new(config, &spec(), 6).unwrap();
    // A few steps first, so that the targets are not the critics and alpha is not 1.
    for _ in 0..3 {
        sac.update_batch(&real).unwrap();
    }
    let n = real.len();
    let eps: Vec<f32> = (0..n * ACT).map(|_| rng.random_range(-2.0..2.0)).collect();
    let eps_next: Vec<f32> = (0..n * ACT).map(|_| rng.random_range(-2.0..2.0)).collect();
    let alpha = 0.37;
    let (critic_grad, actor_grad) = sac.loss_gradients(&real, &eps, &eps_next, alpha).unwrap();

    let ad = Device::flex().autodiff();
    let inf = Device::flex();
    // Unit-box actions: the box is [-0.4, 0.4] x [0, 2].
    let unit: Vec<f32> = real
        .actions
        .chunks(2)
        .flat_map(|a| [a[0] / 0.4, a[1] - 1.0])
        .collect();

    // The critic gradient towards the targets the step regresses on.
    let y = sac.targets(&real, &eps_next, alpha);
    let actor = sac.actor_module();
    let critics = sac.critics_module();
    let loss = Sac::critic_loss(
        &critics,
        matrix(real.observations.clone(), n, OBS, &ad),
        matrix(unit.clone(), n, ACT, &ad),
        vector(y.clone(), &ad),
    );
    let burn_critic = flat_grads(&critics, &loss.backward());
    let close = |what: &str, a: &[f32], b: &[f32]| {
        assert_eq!(a.len(), b.len(), "{what}");
        let scale = b.iter().map(|x| x.abs()).fold(0.0f32, f32::max);
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                (x - y).abs() <= 2e-5 * scale + 1e-6,
                "{what}[{i}]: {x} vs {y}"
            );
        }
    };
    close("critic gradient", &critic_grad, &burn_critic);

    // The targets against the burn forms, with the online critics standing in for the target
    // ones on a fresh learner (where the two are equal).
    let mut fresh = Sac::new(small(SacConfig::default()), &spec(), 6).unwrap();
    let y_fresh = fresh.targets(&real, &eps_next, alpha);
    let (f_actor, f_critics) = (fresh.actor_module().valid(), fresh.critics_module().valid());
    let (mu, log_std) = f_actor.heads(
        matrix(real.next_observations.clone(), n, OBS, &inf),
        (fresh.config.log_std_min, fresh.config.log_std_max),
    );
    let (a_f, lp_f) =
        aeirl_sac::squashed::sample(mu, log_std, matrix(eps_next.clone(), n, ACT, &inf));
    let q_f = values(f_critics.min_q(matrix(real.next_observations.clone(), n, OBS, &inf), a_f));
    let lp_f = values(lp_f);
    let expected: Vec<f32> = (0..n)
        .map(|i| {
            let soft = if real.terminated[i] {
                0.0
            } else {
                q_f[i] - alpha * lp_f[i]
            };
            real.rewards[i] + fresh.config.gamma * soft
        })
        .collect();
    close("targets", &y_fresh, &expected);

    // The actor's gradient: the loss definition plus bc_weight x the BC term.
    let (loss, _) = sac.actor_loss(
        &actor,
        &critics.valid(),
        matrix(real.observations.clone(), n, OBS, &ad),
        matrix(eps.clone(), n, ACT, &ad),
        alpha,
    );
    let bc = sac.bc_loss(&actor, &real, &ad).unwrap();
    let total = loss + bc.mul_scalar(2.5);
    let burn_actor = flat_grads(&actor, &total.backward());
    close("actor gradient", &actor_grad, &burn_actor);
}
