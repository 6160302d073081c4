//! `[reward.score] kind = "mlp"`: the discriminator (or critic) network of GAIL and its relatives.

use aeirl_nn::burn;
use aeirl_nn::burn::module::Module;
use aeirl_nn::params::flat_params;
use aeirl_nn::{Device, Init, Mlp, MlpConfig, Tensor};
use aeirl_reward::{ScoreConfig, ScoreDims, ScoreInput, ScoreKind, ScoreNetwork, Scored, Trained};
use anyhow::{Context, Result, ensure};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MlpDiscriminatorConfig {
    /// Hidden widths (tanh); the output is one linear unit.
    pub hidden: Vec<usize>,
    /// AIRL's potential shaping (off unless set).
    pub shaping: Option<ShapingConfig>,
    /// Weight initialisation: `default` (burn's) or `xavier` (Xavier-uniform, zero biases: the
    /// authors' auto-encoder, OpenAI baselines' discriminator).
    pub init: Init,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShapingConfig {
    /// The discount of the shaping term; unset (the default), the learner's own (`optimizer.gamma`).
    pub gamma: Option<f32>,
    /// Hidden widths of the potential network phi(s).
    pub hidden: Vec<usize>,
}

impl Default for ShapingConfig {
    fn default() -> Self {
        Self {
            gamma: None,
            hidden: vec![100, 100],
        }
    }
}

impl Default for MlpDiscriminatorConfig {
    fn default() -> Self {
        Self {
            hidden: vec![100, 100],
            shaping: None,
            init: Init::Default,
        }
    }
}

aeirl_core::register_plugin!(
    dyn ScoreConfig,
    MlpDiscriminatorConfig,
    "MLP discriminator or critic; score = its logit h(s, a)"
);

#[typetag::serde(name = "mlp")]
impl ScoreConfig for MlpDiscriminatorConfig {
    fn output(&self) -> ScoreKind {
        ScoreKind::Logit
    }

    fn has_input_gradient(&self) -> bool {
        true
    }

    fn validate(&self) -> Result<()> {
        aeirl_core::check::widths("reward.score.hidden", &self.hidden)?;
        if let Some(gamma) = self.shaping.as_ref().and_then(|s| s.gamma) {
            ensure!(
                (0.0..=1.0).contains(&gamma),
                "reward.score.shaping.gamma must lie in [0, 1], not {gamma}"
            );
        }
        Ok(())
    }

    fn build(&self, dims: ScoreDims, device: &Device, seed: u64) -> Result<Box<dyn ScoreNetwork>> {
        let width = dims.input_dim;
        let gamma = match &self.shaping {
            None => 0.0,
            Some(s) => s.gamma.or(dims.discount).context(
                "reward.score.shaping needs a discount: the learner has none, so set reward.score.shaping.gamma",
            )?,
        };
        let net = aeirl_nn::seeded(device, seed, || {
            let net = DiscriminatorNet {
                g: MlpConfig::new(width, &self.hidden, 1).init_with(device, self.init, 1.0),
                potential: self.shaping.as_ref().map(|s| {
                    MlpConfig::new(dims.obs_dim, &s.hidden, 1).init_with(device, self.init, 1.0)
                }),
            };
            flat_params(&net);
            net
        });
        Ok(Box::new(MlpDiscriminator {
            net: Trained::new(net),
            gamma,
        }))
    }
}

#[derive(Module, Debug)]
pub struct DiscriminatorNet {
    pub g: Mlp,
    pub potential: Option<Mlp>,
}

fn column(t: Tensor<2>) -> Tensor<1> {
    t.squeeze_dim::<1>(1)
}

impl DiscriminatorNet {
    /// h = g(s, a) [+ gamma (1 - done) phi(s') - phi(s)].
    fn logit(&self, x: &ScoreInput, gamma: f32) -> Tensor<1> {
        let g = column(self.g.forward(x.input.clone()));
        match &self.potential {
            None => g,
            Some(phi) => {
                let now = column(phi.forward(x.obs.clone()));
                let next = column(phi.forward(x.next_obs.clone()));
                let live = x.terminal.clone().neg().add_scalar(1.0);
                g + (next * live).mul_scalar(gamma) - now
            }
        }
    }
}

pub struct MlpDiscriminator {
    pub net: Trained<DiscriminatorNet>,
    gamma: f32,
}

impl ScoreNetwork for MlpDiscriminator {
    aeirl_reward::trained_network_methods!(net, "discriminator");

    fn score(&mut self, x: &ScoreInput, _rng: &mut dyn rand::RngCore) -> Scored {
        Scored {
            score: self.net.module.logit(x, self.gamma),
            regularizer: None,
        }
    }

    fn score_inference(&self, x: &ScoreInput) -> Tensor<1> {
        self.net.inference.logit(x, self.gamma)
    }

    /// The gradient of g(s, a) with respect to its input (the shaping term is not penalised).
    fn input_gradient(&self, x: &ScoreInput) -> Option<(Tensor<1>, Tensor<2>)> {
        let (out, grad) = self.net.module.g.forward_input_gradient(x.input.clone());
        Some((column(out), grad))
    }

    /// `g.{i}` reads the input rows; with shaping, `potential.{i}` reads the normalised
    /// observations, h = g + gamma (1 - terminated) phi(s') - phi(s) (metadata `gamma`).
    fn export(&self, out: &mut aeirl_core::export::ArrayExport) -> Result<()> {
        out.meta("network", "mlp");
        out.meta("score", "logit");
        let net = &self.net.inference;
        aeirl_reward::divergence::export_mlp(&net.g, "g", out);
        if let Some(phi) = &net.potential {
            aeirl_reward::divergence::export_mlp(phi, "potential", out);
            out.meta("gamma", self.gamma);
        }
        Ok(())
    }

    fn latent(&self, x: &ScoreInput) -> Tensor<2> {
        let (_, hidden) = self.net.inference.g.forward_hidden(x.input.clone());
        hidden.into_iter().next().unwrap_or_else(|| x.input.clone())
    }
}
