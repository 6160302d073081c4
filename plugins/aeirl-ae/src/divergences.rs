//! The divergences of reconstruction-error scores e >= 0 (lower = more expert-like). Each reward is
//! monotonically decreasing in e.

use aeirl_nn::{Tensor, softplus};
use aeirl_reward::divergence::logistic_loss;
use aeirl_reward::{Divergence, ScoreKind};
use serde::{Deserialize, Serialize};

/// The paper's form (Eqs. 6 and 8): r = 1 / (1 + e); loss = mean_policy r - mean_expert r.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeWasserstein {}

aeirl_core::register_plugin!(
    dyn Divergence,
    AeWasserstein,
    "AEIRL: r = 1/(1+e), loss = E_policy[r] - E_expert[r]"
);

pub fn inverse_reward(e: Tensor<1>) -> Tensor<1> {
    e.add_scalar(1.0).recip()
}

#[typetag::serde(name = "ae-wasserstein")]
impl Divergence for AeWasserstein {
    fn accepts(&self) -> ScoreKind {
        ScoreKind::ReconstructionError
    }

    fn loss(&self, expert: Tensor<1>, policy: Tensor<1>) -> Tensor<1> {
        inverse_reward(policy).mean() - inverse_reward(expert).mean()
    }

    fn reward(&self, score: Tensor<1>) -> Tensor<1> {
        inverse_reward(score)
    }

    /// d/de 1/(1+e) = -1/(1+e)^2, over each batch's size.
    fn loss_gradient(
        &self,
        expert: &[f32],
        policy: &[f32],
        _device: &aeirl_nn::Device,
    ) -> aeirl_reward::ScoreLoss {
        let mean_reward =
            |e: &[f32]| e.iter().map(|&x| 1.0 / (1.0 + x as f64)).sum::<f64>() / e.len() as f64;
        let slope = |e: &[f32], sign: f32| -> Vec<f32> {
            let n = e.len() as f32;
            e.iter()
                .map(|&x| sign / (n * (1.0 + x) * (1.0 + x)))
                .collect()
        };
        aeirl_reward::ScoreLoss {
            loss: mean_reward(policy) - mean_reward(expert),
            expert: slope(expert, 1.0),
            policy: slope(policy, -1.0),
        }
    }

    fn export_form(&self, out: &mut aeirl_core::export::ArrayExport) -> anyhow::Result<()> {
        out.meta("form", "inverse");
        Ok(())
    }
}

/// The exponential JS form (Eqs. 11-13 with the signs fixed): D = exp(-e);
/// loss = mean_expert e - mean_policy log(1 - exp(-e)); r = -log(1 - exp(-e)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AeExponential {
    /// 1 - exp(-e) is floored at this value, so e = 0 gives a large finite reward, not infinity.
    /// (For e beyond about 87 the reward exp(-e) underflows f32 and is 0.)
    pub floor: f64,
}

impl Default for AeExponential {
    fn default() -> Self {
        Self { floor: 1e-6 }
    }
}

aeirl_core::register_plugin!(
    dyn Divergence,
    AeExponential,
    "AEIRL-exponential: D = exp(-e), r = -log(1 - D)"
);

impl AeExponential {
    /// log(1 - exp(-e)) = log1p(-exp(-e)) (exact for large e, where 1 - exp(-e) rounds to 1),
    /// floored at log(floor).
    fn log_one_minus_d(&self, e: Tensor<1>) -> Tensor<1> {
        e.neg()
            .exp()
            .neg()
            .log1p()
            .clamp_min(self.floor.ln() as f32)
    }
}

#[typetag::serde(name = "ae-exponential")]
impl Divergence for AeExponential {
    fn validate(&self) -> anyhow::Result<()> {
        if !(self.floor > 0.0 && self.floor < 1.0) {
            aeirl_core::check::fail(
                "reward.divergence.floor",
                format!("must lie in (0, 1), not {}", self.floor),
            )?;
        }
        Ok(())
    }

    fn accepts(&self) -> ScoreKind {
        ScoreKind::ReconstructionError
    }

    fn loss(&self, expert: Tensor<1>, policy: Tensor<1>) -> Tensor<1> {
        expert.mean() - self.log_one_minus_d(policy).mean()
    }

    fn reward(&self, score: Tensor<1>) -> Tensor<1> {
        self.log_one_minus_d(score).neg()
    }

    fn export_form(&self, out: &mut aeirl_core::export::ArrayExport) -> anyhow::Result<()> {
        out.meta("form", "exp-js");
        out.meta("floor", self.floor);
        Ok(())
    }
}

/// The sigmoid JS form (Eqs. 14-15 with the signs fixed): D = sigmoid(-e), the logistic loss with
/// expert = 1; r = -log(1 - D) = softplus(-e).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeSigmoid {}

aeirl_core::register_plugin!(
    dyn Divergence,
    AeSigmoid,
    "AEIRL-sigmoid: D = sigmoid(-e), r = -log(1 - D)"
);

#[typetag::serde(name = "ae-sigmoid")]
impl Divergence for AeSigmoid {
    fn accepts(&self) -> ScoreKind {
        ScoreKind::ReconstructionError
    }

    fn loss(&self, expert: Tensor<1>, policy: Tensor<1>) -> Tensor<1> {
        logistic_loss(expert.neg(), policy.neg())
    }

    fn reward(&self, score: Tensor<1>) -> Tensor<1> {
        softplus(score.neg())
    }

    fn export_form(&self, out: &mut aeirl_core::export::ArrayExport) -> anyhow::Result<()> {
        out.meta("form", "softplus-neg");
        Ok(())
    }
}
