//! The discriminator forms: rewards move the right way in the logit, the losses point the right way,
//! the entropy bonus is the Bernoulli entropy, and the gradient penalty is exact.

use aeirl_discriminator::{Airl, ForwardKl, Logistic, Wasserstein};
use aeirl_nn::burn::module::Module;
use aeirl_nn::burn::nn::Linear;
use aeirl_nn::params::{flat_grads, flat_params, set_flat_params};
use aeirl_nn::{Device, Mlp, MlpConfig, matrix, values, vector};
use aeirl_reward::Divergence;
use aeirl_reward::adversarial::PenaltySides;
use aeirl_reward::divergence::bernoulli_entropy;

fn dev() -> Device {
    Device::flex()
}

fn logits() -> Vec<f32> {
    vec![-8.0, -3.0, -1.0, -0.2, 0.0, 0.3, 1.0, 4.0, 9.0]
}

fn rewards(d: &dyn Divergence, h: &[f32]) -> Vec<f32> {
    values(d.reward(vector(h.to_vec(), &dev())))
}

#[test]
fn gail_wgail_airl_rewards_increase_in_the_logit() {
    let forms: [(&str, Box<dyn Divergence>); 3] = [
        ("logistic", Box::new(Logistic::default())),
        ("wasserstein", Box::new(Wasserstein {})),
        ("airl", Box::new(Airl {})),
    ];
    for (name, d) in &forms {
        let r = rewards(d.as_ref(), &logits());
        for w in r.windows(2) {
            assert!(w[0] < w[1], "{name} not increasing: {r:?}");
        }
    }
    // GAIL's reward is -log(1 - sigmoid(h)), and stays finite for large logits.
    let r = rewards(&Logistic::default(), &[0.0, 2.0, 80.0]);
    assert!((r[0] - 2f32.ln()).abs() < 1e-6);
    let sig = 1.0 / (1.0 + (-2f32).exp());
    assert!((r[1] + (1.0 - sig).ln()).abs() < 1e-5);
    assert!((r[2] - 80.0).abs() < 1e-3);
}

#[test]
fn fairl_reward_is_minus_h_exp_h() {
    let h = logits();
    let r = rewards(&ForwardKl {}, &h);
    for (ri, hi) in r.iter().zip(&h) {
        let want = -hi * hi.exp();
        assert!(
            (ri - want).abs() <= 1e-5 * want.abs().max(1.0),
            "{ri} vs {want}"
        );
    }
    // It rises up to h = -1 and falls after: the policy is pushed towards where
    // rho_expert / rho_policy = e^h is below 1/e, never to ignore it.
    let peak = h.iter().position(|&x| x == -1.0).unwrap();
    assert!(r[..=peak].windows(2).all(|w| w[0] < w[1]));
    assert!(r[peak..].windows(2).all(|w| w[0] > w[1]));
}

#[test]
fn losses_fall_as_the_logits_separate() {
    let forms: [Box<dyn Divergence>; 4] = [
        Box::new(Logistic { entropy_coef: 0.0 }),
        Box::new(Wasserstein {}),
        Box::new(ForwardKl {}),
        Box::new(Airl {}),
    ];
    let loss = |d: &dyn Divergence, e: f32, p: f32| -> f32 {
        values(d.loss(vector(vec![e; 4], &dev()), vector(vec![p; 4], &dev())))[0]
    };
    for d in &forms {
        let base = loss(d.as_ref(), 0.0, 0.0);
        assert!(loss(d.as_ref(), 1.0, 0.0) < base, "{d:?}: expert logit up");
        assert!(
            loss(d.as_ref(), 0.0, -1.0) < base,
            "{d:?}: policy logit down"
        );
    }
}

#[test]
fn entropy_bonus_is_the_bernoulli_entropy() {
    let h = [-2.0f32, 0.0, 3.0];
    let got = values(bernoulli_entropy(vector(h.to_vec(), &dev())));
    for (g, hi) in got.iter().zip(h) {
        let p = 1.0 / (1.0 + (-hi).exp());
        let want = -p * p.ln() - (1.0 - p) * (1.0 - p).ln();
        assert!((g - want).abs() < 1e-6, "{g} vs {want}");
    }
    // The bonus lowers the loss by coef * mean entropy.
    let (e, p) = (
        vector(vec![1.0, 2.0], &dev()),
        vector(vec![-1.0, 0.5], &dev()),
    );
    let plain = values(Logistic { entropy_coef: 0.0 }.loss(e.clone(), p.clone()))[0];
    let bonus = values(Logistic { entropy_coef: 0.5 }.loss(e, p))[0];
    let ent: f32 = values(bernoulli_entropy(vector(vec![1.0, 2.0, -1.0, 0.5], &dev())))
        .iter()
        .sum::<f32>()
        / 4.0;
    assert!((plain - bonus - 0.5 * ent).abs() < 1e-6);
}

fn penalty(net: &Mlp, x: Vec<f32>, n: usize, d: usize) -> aeirl_nn::Tensor<1> {
    let (_, g) = net.forward_input_gradient(matrix(x, n, d, &dev().autodiff()));
    PenaltySides::TwoSided.of(g)
}

#[test]
fn the_one_sided_penalty_only_charges_slopes_above_one() {
    // Row gradients of norm 0.5 and 2.
    let g = || matrix(vec![0.3, 0.4, 0.0, 0.0, 1.2, 1.6], 2, 3, &dev());
    let two = values(PenaltySides::TwoSided.of(g()))[0];
    let one = values(PenaltySides::OneSided.of(g()))[0];
    assert!((two - (0.25 + 1.0) / 2.0).abs() < 1e-6, "two-sided {two}");
    assert!((one - 1.0 / 2.0).abs() < 1e-6, "one-sided {one}");
}

#[test]
fn gradient_penalty_is_zero_for_a_unit_slope_linear_critic() {
    let device = dev().autodiff();
    let mut net = MlpConfig::new(3, &[], 1).init(&device, 1.0);
    // f(x) = w . x + b with |w| = 1.
    let w = [0.6f32, 0.0, -0.8];
    let layer: &Linear = &net.layers[0];
    let bias_len = layer.bias.as_ref().map_or(0, |b| b.val().dims()[0]);
    let mut flat = w.to_vec();
    flat.extend(std::iter::repeat_n(0.3, bias_len));
    net = set_flat_params(net, &flat);
    let x: Vec<f32> = (0..12).map(|i| (i as f32 * 0.37).sin() * 3.0).collect();
    let p = values(penalty(&net, x.clone(), 4, 3))[0];
    assert!(p.abs() < 1e-10, "penalty {p}");
    // Twice the slope: (2 - 1)^2 = 1.
    let doubled: Vec<f32> = flat.iter().map(|v| v * 2.0).collect();
    let net2 = set_flat_params(net, &doubled);
    let p = values(penalty(&net2, x, 4, 3))[0];
    assert!((p - 1.0).abs() < 1e-5, "penalty {p}");
}

#[test]
fn input_gradient_and_its_parameter_gradient_match_finite_differences() {
    let device = dev().autodiff();
    let net: Mlp = aeirl_nn::seeded(&device, 3, || {
        let n = MlpConfig::new(3, &[5, 4], 1).init(&device, 1.0);
        flat_params(&n);
        n
    });
    let x: Vec<f32> = vec![0.3, -0.7, 1.1, -0.2, 0.5, 0.9];
    // d f / d x by central differences.
    let f = |net: &Mlp, x: &[f32]| values(net.valid().forward(matrix(x.to_vec(), 2, 3, &dev())));
    let (_, g) = net.forward_input_gradient(matrix(x.clone(), 2, 3, &device));
    let g = values(g);
    let h = 1e-2f32;
    for i in 0..6 {
        let (mut up, mut down) = (x.clone(), x.clone());
        up[i] += h;
        down[i] -= h;
        let fd = (f(&net, &up)[i / 3] - f(&net, &down)[i / 3]) / (2.0 * h);
        assert!((fd - g[i]).abs() < 2e-3, "d f / d x[{i}]: {fd} vs {}", g[i]);
    }
    // The penalty's gradient in the parameters, by autodiff through the hand-written pass,
    // against central differences in f64-ish steps.
    let loss = penalty(&net, x.clone(), 2, 3);
    let grads = flat_grads(&net, &loss.backward());
    let theta = flat_params(&net);
    let mut checked = 0;
    for k in (0..theta.len()).step_by(7) {
        let (mut up, mut down) = (theta.clone(), theta.clone());
        up[k] += h;
        down[k] -= h;
        let pu = values(penalty(&set_flat_params(net.clone(), &up), x.clone(), 2, 3))[0];
        let pd = values(penalty(
            &set_flat_params(net.clone(), &down),
            x.clone(),
            2,
            3,
        ))[0];
        let fd = (pu - pd) / (2.0 * h);
        assert!(
            (fd - grads[k]).abs() < 5e-3 + 0.02 * fd.abs(),
            "d penalty / d theta[{k}]: {fd} vs {}",
            grads[k]
        );
        checked += 1;
    }
    assert!(
        checked > 5 && grads.iter().any(|g| g.abs() > 1e-4),
        "the penalty trains the network"
    );
}
