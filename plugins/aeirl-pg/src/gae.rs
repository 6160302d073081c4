//! Generalised advantage estimation over a time-major rollout.

use aeirl_core::Rollout;

/// What the value function is asked to evaluate so that every row has a bootstrap target.
pub struct BootstrapPlan {
    /// Rows whose next value is V of the next row's observation.
    pub continues: Vec<bool>,
    /// Extra observations to evaluate, (k, obs_dim): the copies' observations after the last step,
    /// then (with time-out bootstrapping) the last observation of each truncated episode.
    pub extra_observations: Vec<f32>,
    /// For each row, which extra observation gives its next value (`None`: the next row's, or 0).
    pub extra_index: Vec<Option<usize>>,
}

/// Decides, per row, where the next state's value comes from. With `bootstrap_timeouts`, a time-out is
/// not terminal: its value is V(final observation); without, it counts as terminal (the authors' code).
pub fn plan(r: &Rollout, bootstrap_timeouts: bool) -> BootstrapPlan {
    let t = &r.transitions;
    let rows = r.len();
    let n = r.num_envs;
    let mut continues = vec![false; rows];
    let mut extra_index = vec![None; rows];
    // First each copy's observation after the last step, then the time-outs' last observations.
    let last_step = (r.steps.max(1) - 1) * n;
    let mut extra: Vec<f32> = (last_step..last_step + n)
        .flat_map(|row| t.next_observation(row).iter().copied())
        .collect();
    for row in 0..rows {
        let (step, e) = (row / n, row % n);
        if t.truncated[row] && bootstrap_timeouts {
            extra_index[row] = Some(extra.len() / t.obs_dim);
            extra.extend_from_slice(t.next_observation(row));
        } else if !t.ended(row) {
            if step + 1 < r.steps {
                continues[row] = true;
            } else {
                extra_index[row] = Some(e);
            }
        }
    }
    BootstrapPlan {
        continues,
        extra_observations: extra,
        extra_index,
    }
}

/// Advantages and value targets (`advantage + value`, the "lambda-returns").
pub fn gae(
    r: &Rollout,
    values: &[f32],
    extra_values: &[f32],
    plan: &BootstrapPlan,
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let rows = r.len();
    let n = r.num_envs;
    let mut adv = vec![0.0f32; rows];
    for row in (0..rows).rev() {
        let next_value = if plan.continues[row] {
            values[row + n]
        } else {
            plan.extra_index[row].map_or(0.0, |k| extra_values[k])
        };
        let delta = r.transitions.rewards[row] + gamma * next_value - values[row];
        let carry = if plan.continues[row] {
            adv[row + n]
        } else {
            0.0
        };
        adv[row] = delta + gamma * lambda * carry;
    }
    let returns = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, returns)
}

/// Zero mean, unit variance (population std, plus 1e-8).
pub fn standardize(x: &mut [f32]) {
    let n = x.len().max(1) as f64;
    let mean = x.iter().map(|&v| v as f64).sum::<f64>() / n;
    let var = x.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
    let std = var.sqrt() + 1e-8;
    x.iter_mut()
        .for_each(|v| *v = ((*v as f64 - mean) / std) as f32);
}

#[cfg(test)]
mod tests {
    use super::*;
    use aeirl_core::Transitions;

    /// One copy, 4 steps: reward 1 each; step 1 terminates, step 3 is cut by the time limit.
    fn rollout() -> Rollout {
        let transitions = Transitions {
            obs_dim: 1,
            act_dim: 1,
            observations: vec![0.0, 1.0, 2.0, 3.0],
            actions: vec![0.0; 4],
            // Step 1's terminal observation is 1.5, step 3's cut-off one 4.
            next_observations: vec![1.0, 1.5, 3.0, 4.0],
            rewards: vec![1.0; 4],
            terminated: vec![false, true, false, false],
            truncated: vec![false, false, false, true],
            ..Transitions::default()
        };
        Rollout {
            num_envs: 1,
            steps: 4,
            transitions,
            env_rewards: vec![1.0; 4],
            episodes: Vec::new(),
        }
    }

    #[test]
    fn advantages_by_hand() {
        let r = rollout();
        let values = [0.5, 0.25, 0.75, 0.125];
        let (g, l) = (0.9f32, 0.5f32);
        let p = plan(&r, true);
        // Extra observations: the copy's observation after the last step (index 0), then the
        // truncated row's final one (the same row here).
        assert_eq!(p.extra_observations, vec![4.0, 4.0]);
        let extra = [7.0, 2.0];
        let (adv, ret) = gae(&r, &values, &extra, &p, g, l);
        let d3 = 1.0 + g * 2.0 - 0.125; // bootstrap from V(final obs) = 2
        let d2 = 1.0 + g * 0.125 - 0.75;
        let d1 = 1.0 - 0.25; // terminal
        let d0 = 1.0 + g * 0.25 - 0.5;
        let expected = [d0 + g * l * d1, d1, d2 + g * l * d3, d3];
        for i in 0..4 {
            assert!(
                (adv[i] - expected[i]).abs() < 1e-6,
                "{i}: {} vs {}",
                adv[i],
                expected[i]
            );
            assert!((ret[i] - (adv[i] + values[i])).abs() < 1e-6);
        }
        // Treating the time-out as terminal drops the bootstrap.
        let p = plan(&r, false);
        let (adv, _) = gae(&r, &values, &[7.0], &p, g, l);
        assert!((adv[3] - (1.0 - 0.125)).abs() < 1e-6);
    }

    #[test]
    fn the_last_step_bootstraps_from_the_next_observation() {
        let mut r = rollout();
        r.transitions.truncated[3] = false;
        let p = plan(&r, true);
        assert_eq!(p.extra_index[3], Some(0));
        let (adv, _) = gae(&r, &[0.0; 4], &[3.0], &p, 0.5, 1.0);
        assert!((adv[3] - (1.0 + 0.5 * 3.0)).abs() < 1e-6);
    }
}
