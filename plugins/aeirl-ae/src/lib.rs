//! The auto-encoding reward models of AEIRL.
//!
//! Score networks (`[reward.score]`): `autoencoder` (the paper's: [normalised obs, act] -> 100 tanh ->
//! 100 tanh -> obs_dim + act_dim, scored by the reconstruction error against the raw [obs, act]) and
//! `vae` (a variational auto-encoder whose KL to N(0, I) is the regulariser of Eq. 19).
//!
//! Divergences (`[reward.divergence]`), all monotonically decreasing in the error e:
//! `ae-wasserstein` (r = 1 / (1 + e), the paper's), `ae-exponential` (D = exp(-e)) and `ae-sigmoid`
//! (D = sigmoid(-e)), both with r = -log(1 - D) (Appendix A.5).

pub mod autoencoder;
pub mod divergences;
pub mod vae;

pub use autoencoder::AutoEncoderConfig;
pub use divergences::{AeExponential, AeSigmoid, AeWasserstein};
pub use vae::VaeConfig;

// `plugin()`: this crate in a program's plugin list.
aeirl_core::plugin!();

/// How the squared reconstruction differences are reduced over dimensions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reduction {
    /// The sum over dimensions (the authors' code).
    #[default]
    Sum,
    /// The mean over dimensions (the paper's text).
    Mean,
}

impl Reduction {
    /// d error / d (sum of squared differences) over `dims` dimensions.
    pub fn weight(self, dims: usize) -> f32 {
        match self {
            Self::Sum => 1.0,
            Self::Mean => 1.0 / dims as f32,
        }
    }
}

/// What the auto-encoder reconstructs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Target {
    /// The raw [obs, act] (the authors' code and the paper's text).
    #[default]
    Raw,
    /// Its own input, [normalised obs, act]: every observation dimension on the same scale.
    Input,
    /// The raw [obs, act] standardised by the demonstrations' per-dimension mean and std: every
    /// dimension, actions included, in units of the expert's spread, on a fixed scale.
    #[serde(rename = "expert-std")]
    ExpertStd,
}

impl Target {
    pub fn of(self, x: &aeirl_reward::ScoreInput) -> aeirl_nn::Tensor<2> {
        match self {
            Self::Raw => x.target.clone(),
            Self::Input => x.input.clone(),
            Self::ExpertStd => x.standardized.clone(),
        }
    }

    /// The target among a batch's flat rows (for the hand-written update).
    pub fn of_rows(self, rows: &aeirl_reward::ScoreRows) -> &[f32] {
        match self {
            Self::Raw => &rows.raw,
            Self::Input => &rows.input,
            Self::ExpertStd => &rows.standardized,
        }
    }

    /// d target / d input per dimension, (1, obs_dim + act_dim).
    pub fn slope(self, x: &aeirl_reward::ScoreInput) -> aeirl_nn::Tensor<2> {
        match self {
            Self::Raw => x.target_slope.clone(),
            Self::Input => x.target_slope.ones_like(),
            Self::ExpertStd => x.standardized_slope.clone(),
        }
    }
}

/// The reconstruction's keys of an export: `target` (`raw`, `input`, `expert-std`) and `reduction`
/// (`sum`, `mean`).
pub fn export_reconstruction(
    target: Target,
    reduction: Reduction,
    out: &mut aeirl_core::export::ArrayExport,
) {
    let target = match target {
        Target::Raw => "raw",
        Target::Input => "input",
        Target::ExpertStd => "expert-std",
    };
    out.meta("target", target);
    out.meta(
        "reduction",
        match reduction {
            Reduction::Sum => "sum",
            Reduction::Mean => "mean",
        },
    );
}

/// The per-row reconstruction error of `output` against `target`.
pub fn reconstruction_error(
    output: aeirl_nn::Tensor<2>,
    target: aeirl_nn::Tensor<2>,
    reduction: Reduction,
) -> aeirl_nn::Tensor<1> {
    let sq = (output - target).square();
    let reduced = match reduction {
        Reduction::Sum => sq.sum_dim(1),
        Reduction::Mean => sq.mean_dim(1),
    };
    reduced.squeeze_dim::<1>(1)
}
