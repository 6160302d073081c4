//! The divergences of discriminator logits h (higher = more expert-like).

use aeirl_nn::{Tensor, softplus};
use aeirl_reward::divergence::{bernoulli_entropy, logistic_loss};
use aeirl_reward::{Divergence, ScoreKind};
use serde::{Deserialize, Serialize};

/// GAIL: D = sigmoid(h) is trained by binary cross-entropy (expert = 1) minus an entropy bonus on
/// D's output distribution (1e-3, as in the baselines); r = -log(1 - D) = softplus(h).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Logistic {
    pub entropy_coef: f64,
}

impl Default for Logistic {
    fn default() -> Self {
        Self { entropy_coef: 1e-3 }
    }
}

aeirl_core::register_plugin!(
    dyn Divergence,
    Logistic,
    "GAIL: binary cross-entropy, r = -log(1 - sigmoid(h))"
);

#[typetag::serde(name = "logistic")]
impl Divergence for Logistic {
    fn validate(&self) -> anyhow::Result<()> {
        Ok(aeirl_core::check::non_negative(
            "reward.divergence.entropy_coef",
            self.entropy_coef,
        )?)
    }

    fn accepts(&self) -> ScoreKind {
        ScoreKind::Logit
    }

    fn loss(&self, expert: Tensor<1>, policy: Tensor<1>) -> Tensor<1> {
        let bce = logistic_loss(expert.clone(), policy.clone());
        if self.entropy_coef == 0.0 {
            return bce;
        }
        let entropy = Tensor::cat(vec![expert, policy], 0);
        bce - bernoulli_entropy(entropy)
            .mean()
            .mul_scalar(self.entropy_coef)
    }

    fn reward(&self, score: Tensor<1>) -> Tensor<1> {
        softplus(score)
    }

    fn export_form(&self, out: &mut aeirl_core::export::ArrayExport) -> anyhow::Result<()> {
        out.meta("form", "softplus");
        Ok(())
    }
}

/// WGAIL: an unsquashed critic f; loss = mean_policy f - mean_expert f; r = f.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wasserstein {}

aeirl_core::register_plugin!(
    dyn Divergence,
    Wasserstein,
    "WGAIL: critic f, loss = E_policy[f] - E_expert[f], r = f"
);

#[typetag::serde(name = "wasserstein")]
impl Divergence for Wasserstein {
    fn accepts(&self) -> ScoreKind {
        ScoreKind::Logit
    }

    fn loss(&self, expert: Tensor<1>, policy: Tensor<1>) -> Tensor<1> {
        policy.mean() - expert.mean()
    }

    fn reward(&self, score: Tensor<1>) -> Tensor<1> {
        score
    }

    fn export_form(&self, out: &mut aeirl_core::export::ArrayExport) -> anyhow::Result<()> {
        out.meta("form", "identity");
        Ok(())
    }

    fn default_gradient_penalty(&self) -> f64 {
        10.0
    }

    fn needs_lipschitz(&self) -> bool {
        true
    }
}

/// FAIRL (forward KL): the logistic loss; r = -h e^h.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForwardKl {}

aeirl_core::register_plugin!(
    dyn Divergence,
    ForwardKl,
    "FAIRL: binary cross-entropy, r = -h exp(h)"
);

#[typetag::serde(name = "forward-kl")]
impl Divergence for ForwardKl {
    fn accepts(&self) -> ScoreKind {
        ScoreKind::Logit
    }

    fn loss(&self, expert: Tensor<1>, policy: Tensor<1>) -> Tensor<1> {
        logistic_loss(expert, policy)
    }

    fn reward(&self, score: Tensor<1>) -> Tensor<1> {
        score.clone().exp().mul(score).neg()
    }

    fn export_form(&self, out: &mut aeirl_core::export::ArrayExport) -> anyhow::Result<()> {
        out.meta("form", "fairl");
        Ok(())
    }

    fn default_gradient_penalty(&self) -> f64 {
        10.0
    }
}

/// AIRL (Fu et al., 2018): D = exp(f) / (exp(f) + pi(a|s)) = sigmoid(f - log pi), trained by the
/// logistic loss; r = log D - log(1 - D) = f - log pi(a|s). f is the score network's output (with
/// its potential shaping g(s, a) + gamma phi(s') - phi(s), if configured); log pi comes from the
/// learner's current policy.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Airl {}

aeirl_core::register_plugin!(
    dyn Divergence,
    Airl,
    "AIRL: D = exp(f) / (exp(f) + pi), binary cross-entropy, r = f - log pi"
);

#[typetag::serde(name = "airl")]
impl Divergence for Airl {
    fn accepts(&self) -> ScoreKind {
        ScoreKind::Logit
    }

    fn loss(&self, expert: Tensor<1>, policy: Tensor<1>) -> Tensor<1> {
        logistic_loss(expert, policy)
    }

    fn reward(&self, score: Tensor<1>) -> Tensor<1> {
        score
    }

    fn uses_log_prob(&self) -> bool {
        true
    }
}
