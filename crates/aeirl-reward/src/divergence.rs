//! The `Divergence` plugin family: how scores on expert and policy batches become the score network's
//! loss, and how a score becomes the policy's reward.

use aeirl_nn::{Tensor, softplus};

/// A divergence, selected by `kind` in `[reward.divergence]`. Stateless: the config is the divergence.
#[typetag::serde(tag = "kind")]
pub trait Divergence: Send + Sync + std::fmt::Debug {
    /// Checks its settings' ranges (keys named under `reward.divergence`).
    fn validate(&self) -> anyhow::Result<()> {
        Ok(())
    }

    /// The kind of score it reads.
    fn accepts(&self) -> crate::ScoreKind;

    /// The score network's loss (minimised) from the scores of an expert and a policy batch.
    fn loss(&self, expert: Tensor<1>, policy: Tensor<1>) -> Tensor<1>;

    /// The policy's reward of each score.
    fn reward(&self, score: Tensor<1>) -> Tensor<1>;

    /// [`loss`](Self::loss) of these scores and its gradient with respect to each of them (for a
    /// hand-written update). The default differentiates `loss` with burn's autodiff on `device`
    /// (an autodiff device); a divergence may give the closed form.
    fn loss_gradient(
        &self,
        expert: &[f32],
        policy: &[f32],
        device: &aeirl_nn::Device,
    ) -> crate::ScoreLoss {
        let e = aeirl_nn::vector(expert.to_vec(), device).require_grad();
        let p = aeirl_nn::vector(policy.to_vec(), device).require_grad();
        let loss = self.loss(e.clone(), p.clone());
        let value = aeirl_nn::values(loss.clone().inner())[0] as f64;
        let grads = loss.backward();
        let grad = |t: &Tensor<1>, n: usize| {
            t.grad(&grads)
                .map_or_else(|| vec![0.0; n], aeirl_nn::values)
        };
        crate::ScoreLoss {
            loss: value,
            expert: grad(&e, expert.len()),
            policy: grad(&p, policy.len()),
        }
    }

    /// The gradient-penalty weight when `reward.gradient_penalty` is unset.
    fn default_gradient_penalty(&self) -> f64 {
        0.0
    }

    /// Whether the divergence reads the score net of the policy's log-density, h = f(s, a, s') -
    /// log pi(a|s) (AIRL's D = exp(f) / (exp(f) + pi)): its loss and reward then see h, not f.
    fn uses_log_prob(&self) -> bool {
        false
    }

    /// Whether the loss is unbounded without a Lipschitz constraint (a Wasserstein critic).
    fn needs_lipschitz(&self) -> bool {
        false
    }

    /// The reward's form for a reader outside aeirl: the metadata `form` (one of
    /// `scripts/load_reward.py`'s: `inverse` 1/(1+h), `exp-js` -log(max(1 - exp(-h), floor)),
    /// `softplus-neg` softplus(-h), `softplus` softplus(h), `identity` h, `fairl` -h exp(h)) and its
    /// parameters, added to `out`. The default: not exportable.
    fn export_form(&self, _out: &mut aeirl_core::export::ArrayExport) -> anyhow::Result<()> {
        anyhow::bail!("this divergence's reward has no export form")
    }
}

/// The layers of `mlp` as `{prefix}.{i}.weight` (in, out) and `{prefix}.{i}.bias`, and the metadata
/// `{prefix}.layers` (tanh between them, linear at the end).
pub fn export_mlp(mlp: &aeirl_nn::Mlp, prefix: &str, out: &mut aeirl_core::export::ArrayExport) {
    use aeirl_core::export::ExportData;
    for (i, layer) in mlp.layers.iter().enumerate() {
        let w = layer.weight.val();
        let dims = w.dims().to_vec();
        out.push(
            format!("{prefix}.{i}.weight"),
            dims.clone(),
            ExportData::F32(aeirl_nn::values(w)),
        );
        let bias = match &layer.bias {
            Some(b) => aeirl_nn::values(b.val()),
            None => vec![0.0; dims[1]],
        };
        out.push(
            format!("{prefix}.{i}.bias"),
            vec![dims[1]],
            ExportData::F32(bias),
        );
    }
    out.meta(&format!("{prefix}.layers"), mlp.layers.len());
}

impl aeirl_core::registry::PluginFamily for dyn Divergence {
    const NAME: &'static str = "divergence";
    const DESCRIPTION: &'static str = "objectives of learned reward models ([reward.divergence])";
}

/// The binary cross-entropy of a logistic classifier with expert = 1, policy = 0, from logits:
/// mean softplus(-h_expert) + mean softplus(h_policy).
pub fn logistic_loss(expert: Tensor<1>, policy: Tensor<1>) -> Tensor<1> {
    softplus(expert.neg()).mean() + softplus(policy).mean()
}

/// The entropy of Bernoulli(sigmoid(h)), per logit: softplus(h) - sigmoid(h) h.
pub fn bernoulli_entropy(h: Tensor<1>) -> Tensor<1> {
    let p = aeirl_nn::burn::tensor::activation::sigmoid(h.clone());
    softplus(h.clone()) - p * h
}
