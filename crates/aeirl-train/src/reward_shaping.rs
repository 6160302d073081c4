//! What the learner sees of a learned reward: the reward model's values, raised to a power and
//! scaled by running statistics (`imitation.reward_power`, `imitation.reward_normalization`). The
//! reward model itself, its training and the logged `reward/learned_mean` stay on its own scale.

use aeirl_core::normalize::RunningMeanStd;
use anyhow::{Result, bail};
use serde::{Deserialize, Serialize};

/// `imitation.reward_normalization`: how the learner's rewards are scaled by running statistics of
/// every batch of them so far (the current batch folded in first).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RewardNormalization {
    /// As they come.
    #[default]
    None,
    /// Divided by their running standard deviation: the sign (and so a positive reward's bonus
    /// for staying alive) is kept.
    Scale,
    /// Minus their running mean, divided by their running standard deviation (zero-mean rewards:
    /// with terminations and no absorbing states, a negative reward makes ending an episode early
    /// attractive).
    Standardize,
}

/// The learner-side transform of learned rewards. Its running statistics are the caller's to keep
/// (the trainer checkpoints them with its state, so a resumed run scales as an uninterrupted one).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardShaping {
    pub power: f64,
    pub normalization: RewardNormalization,
}

impl RewardShaping {
    /// Whether nothing changes (power 1, no normalization).
    pub fn is_identity(&self) -> bool {
        self.power == 1.0 && self.normalization == RewardNormalization::None
    }

    /// Transforms `rewards` in place: `r^power` (which needs r >= 0; a power below 1 raises the
    /// small rewards far from the expert the most, so the reward has more slope there, and tends to
    /// 1 + power x ln r), then the normalization, by `stats` (one dimension; created on first use)
    /// with this batch folded in first.
    pub fn apply(&self, stats: &mut Option<RunningMeanStd>, rewards: &mut [f32]) -> Result<()> {
        if self.power != 1.0 {
            for (i, r) in rewards.iter_mut().enumerate() {
                if *r < 0.0 {
                    bail!(
                        "imitation.reward_power raises the learned reward to a power, which needs rewards >= 0, and row {i} of this batch has {r}: use a reward model whose rewards are non-negative (AEIRL's 1/(1+e), GAIL's -log(1-D)) or reward_power = 1"
                    );
                }
                *r = (*r as f64).powf(self.power) as f32;
            }
        }
        if self.normalization == RewardNormalization::None || rewards.is_empty() {
            return Ok(());
        }
        let stats = stats.get_or_insert_with(|| RunningMeanStd::new(1));
        if stats.dim() != 1 {
            bail!(
                "the reward statistics have {} dimensions, not 1 (a damaged checkpoint?)",
                stats.dim()
            );
        }
        stats.update(rewards);
        let std = stats.std()[0];
        let mean = match self.normalization {
            RewardNormalization::Standardize => stats.mean[0],
            _ => 0.0,
        };
        for r in rewards.iter_mut() {
            *r = ((*r as f64 - mean) / std) as f32;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shaping(power: f64, normalization: RewardNormalization) -> RewardShaping {
        RewardShaping {
            power,
            normalization,
        }
    }

    #[test]
    fn the_defaults_change_nothing() {
        assert!(shaping(1.0, RewardNormalization::None).is_identity());
        assert!(!shaping(0.5, RewardNormalization::None).is_identity());
        assert!(!shaping(1.0, RewardNormalization::Scale).is_identity());
        let mut r = vec![0.3, 2.0];
        let mut stats = None;
        shaping(1.0, RewardNormalization::None)
            .apply(&mut stats, &mut r)
            .unwrap();
        assert_eq!((r, stats), (vec![0.3, 2.0], None));
    }

    #[test]
    fn a_power_below_one_lifts_small_rewards_most() {
        let s = shaping(0.5, RewardNormalization::None);
        let mut r = vec![0.04, 0.25, 1.0, 0.0];
        s.apply(&mut None, &mut r).unwrap();
        // A far row's reward against an expert-like row's: from 4% to 20%.
        assert_eq!(r, vec![0.2, 0.5, 1.0, 0.0]);
        let err = s
            .apply(&mut None, &mut [0.5, -0.1])
            .unwrap_err()
            .to_string();
        assert!(err.contains("row 1 of this batch has -0.1"), "{err}");
    }

    #[test]
    fn scale_keeps_the_sign_and_standardize_centres() {
        let batch = [1.0f32, 2.0, 3.0, 4.0];
        let mut scaled = batch;
        let mut stats = None;
        shaping(1.0, RewardNormalization::Scale)
            .apply(&mut stats, &mut scaled)
            .unwrap();
        // Population variance 1.25 after the first batch: the divisor is sqrt(1.25).
        let sd = 1.25f64.sqrt();
        for (a, b) in scaled.iter().zip(batch) {
            assert!((*a as f64 - b as f64 / sd).abs() < 1e-3, "{a} vs {b}");
        }
        let s = shaping(1.0, RewardNormalization::Standardize);
        let mut centred = batch;
        let mut stats = None;
        s.apply(&mut stats, &mut centred).unwrap();
        let mean: f32 = centred.iter().sum::<f32>() / 4.0;
        assert!(mean.abs() < 1e-3, "{centred:?}");
        // The statistics run on: a second batch is folded into them.
        let before = stats.clone().unwrap();
        s.apply(&mut stats, &mut [10.0, 20.0]).unwrap();
        let after = stats.as_ref().unwrap();
        assert!(after.var[0] > before.var[0] && after.count > before.count);
        let mut wrong = Some(RunningMeanStd::new(2));
        assert!(s.apply(&mut wrong, &mut [1.0]).is_err());
    }
}
