//! The auto-encoder forms: rewards decrease in the reconstruction error, the losses point the right
//! way, and the VAE's KL and the reductions are what they claim.

use aeirl_ae::vae::kl_to_prior;
use aeirl_ae::{AeExponential, AeSigmoid, AeWasserstein, Reduction, reconstruction_error};
use aeirl_nn::{Device, Tensor, matrix, values, vector};
use aeirl_reward::Divergence;

fn dev() -> Device {
    Device::flex()
}

fn errors() -> Vec<f32> {
    vec![0.0, 1e-4, 0.01, 0.1, 0.5, 1.0, 2.0, 5.0, 20.0, 40.0, 80.0]
}

fn rewards(d: &dyn Divergence, e: &[f32]) -> Vec<f32> {
    values(d.reward(vector(e.to_vec(), &dev())))
}

#[test]
fn every_reward_decreases_in_the_error() {
    let forms: [(&str, Box<dyn Divergence>); 3] = [
        ("ae-wasserstein", Box::new(AeWasserstein {})),
        ("ae-exponential", Box::new(AeExponential::default())),
        ("ae-sigmoid", Box::new(AeSigmoid {})),
    ];
    for (name, d) in &forms {
        let r = rewards(d.as_ref(), &errors());
        assert!(r.iter().all(|x| x.is_finite()), "{name}: {r:?}");
        for w in r.windows(2) {
            assert!(w[0] > w[1], "{name} not decreasing: {r:?}");
        }
    }
}

#[test]
fn rewards_match_their_formulas() {
    let e = [0.5f32, 2.0];
    let r = rewards(&AeWasserstein {}, &e);
    assert!((r[0] - 1.0 / 1.5).abs() < 1e-6 && (r[1] - 1.0 / 3.0).abs() < 1e-6);
    let r = rewards(&AeExponential::default(), &e);
    for (ri, ei) in r.iter().zip(e) {
        let want = -(1.0 - (-ei).exp()).ln();
        assert!((ri - want).abs() < 1e-5, "{ri} vs {want}");
    }
    let r = rewards(&AeSigmoid {}, &e);
    for (ri, ei) in r.iter().zip(e) {
        // -log(1 - sigmoid(-e)) = log(1 + exp(-e))
        let want = (1.0 + (-ei).exp()).ln();
        assert!((ri - want).abs() < 1e-6, "{ri} vs {want}");
    }
}

/// Moving expert errors down and policy errors up lowers every loss.
#[test]
fn losses_fall_as_expert_errors_fall_and_policy_errors_rise() {
    let forms: [Box<dyn Divergence>; 3] = [
        Box::new(AeWasserstein {}),
        Box::new(AeExponential::default()),
        Box::new(AeSigmoid {}),
    ];
    let loss = |d: &dyn Divergence, e: f32, p: f32| -> f32 {
        values(d.loss(vector(vec![e; 4], &dev()), vector(vec![p; 4], &dev())))[0]
    };
    for d in &forms {
        let base = loss(d.as_ref(), 1.0, 1.0);
        assert!(
            loss(d.as_ref(), 0.5, 1.0) < base,
            "{d:?}: expert error down"
        );
        assert!(loss(d.as_ref(), 1.0, 2.0) < base, "{d:?}: policy error up");
    }
}

#[test]
fn kl_to_the_prior_and_reductions() {
    let zero = kl_to_prior(
        matrix(vec![0.0; 6], 2, 3, &dev()),
        matrix(vec![0.0; 6], 2, 3, &dev()),
    );
    assert_eq!(values(zero), vec![0.0, 0.0]);
    // One dimension: KL(N(mu, s^2) || N(0, 1)) = (mu^2 + s^2 - 1 - ln s^2) / 2.
    let (mu, lv) = (0.7f32, -0.4f32);
    let kl = values(kl_to_prior(
        matrix(vec![mu], 1, 1, &dev()),
        matrix(vec![lv], 1, 1, &dev()),
    ))[0];
    let want = 0.5 * (mu * mu + lv.exp() - 1.0 - lv);
    assert!((kl - want).abs() < 1e-6, "{kl} vs {want}");

    let out: Tensor<2> = matrix(vec![1.0, 2.0, 0.0, 0.0], 2, 2, &dev());
    let target: Tensor<2> = matrix(vec![0.0, 0.0, 3.0, 1.0], 2, 2, &dev());
    assert_eq!(
        values(reconstruction_error(
            out.clone(),
            target.clone(),
            Reduction::Sum
        )),
        vec![5.0, 10.0]
    );
    assert_eq!(
        values(reconstruction_error(out, target, Reduction::Mean)),
        vec![2.5, 5.0]
    );
}
