//! DAC's absorbing states applied to data ([`aeirl_core::absorbing`] has the states, the flag and the
//! indicator environment): rollouts and demonstrations wrapped alike, each termination leading into
//! the self-looping absorbing state.

use aeirl_core::absorbing::state;
use aeirl_core::dataset::Dataset;
use aeirl_core::transition::{Transition, Transitions};

/// Rows of an environment with the [`Indicator`](aeirl_core::absorbing::Indicator), wrapped: each terminated row leads into the
/// absorbing state (no longer terminated) and is followed by the absorbing state's own transition
/// (absorbing state, zero action, absorbing state). Stored rewards give that transition 0; every
/// row gets its absorbing flag.
pub fn transitions(rows: &Transitions) -> Transitions {
    let (o, a) = (rows.obs_dim, rows.act_dim);
    let absorbing = state(o);
    let zero_action = vec![0.0; a];
    let ends = rows.terminated.iter().filter(|&&t| t).count();
    let mut out = Transitions::with_capacity(o, a, rows.len() + ends);
    for i in 0..rows.len() {
        let row = rows.row(i);
        let mut real = Transition {
            absorbing: Some(false),
            ..row
        };
        if !row.terminated {
            out.push(real);
            continue;
        }
        real.next_observation = &absorbing;
        real.terminated = false;
        out.push(real);
        out.push(Transition {
            observation: &absorbing,
            action: &zero_action,
            next_observation: &absorbing,
            reward: row.reward.map(|_| 0.0),
            terminated: false,
            truncated: false,
            log_prob: row.log_prob.map(|_| 0.0),
            absorbing: Some(true),
            demonstration: None,
        });
    }
    out
}

/// Demonstrations wrapped as [`transitions`] wraps rows: the indicator dimension (0) on every
/// observation; each episode that terminated leads into the absorbing state and ends with its
/// transition (marked a time-out, so that the episode still ends there, with reward 0). The
/// simulator states are dropped (they have no absorbing state).
pub fn dataset(data: &Dataset) -> Dataset {
    let (o, a) = (data.obs_dim, data.act_dim);
    let dim = o + 1;
    let absorbing = state(dim);
    let mut out = Dataset {
        metadata: data.metadata.clone(),
        ..Dataset::new(dim, a)
    };
    let with_indicator = |out: &mut Vec<f32>, x: &[f32]| {
        out.extend_from_slice(x);
        out.push(0.0);
    };
    for i in 0..data.len() {
        with_indicator(
            &mut out.observations,
            &data.observations[i * o..(i + 1) * o],
        );
        out.actions
            .extend_from_slice(&data.actions[i * a..(i + 1) * a]);
        out.rewards
            .push(data.rewards.get(i).copied().unwrap_or(0.0));
        let timeout = data.timeouts.get(i).copied().unwrap_or(false);
        if !data.terminals[i] {
            with_indicator(
                &mut out.next_observations,
                &data.next_observations[i * o..(i + 1) * o],
            );
            out.terminals.push(false);
            out.timeouts.push(timeout);
            continue;
        }
        out.next_observations.extend_from_slice(&absorbing);
        out.terminals.push(false);
        out.timeouts.push(false);
        out.observations.extend_from_slice(&absorbing);
        out.actions.extend(std::iter::repeat_n(0.0, a));
        out.next_observations.extend_from_slice(&absorbing);
        out.rewards.push(0.0);
        out.terminals.push(false);
        out.timeouts.push(true);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three rows of a 1-d task with the indicator: a step, a termination, a time-out.
    fn rows(scored: bool) -> Transitions {
        let mut b = Transitions::new(2, 1);
        for (i, (terminated, truncated)) in [(false, false), (true, false), (false, true)]
            .into_iter()
            .enumerate()
        {
            let x = i as f32;
            b.push(Transition {
                observation: &[x, 0.0],
                action: &[0.5 + x],
                next_observation: &[x + 1.0, 0.0],
                reward: scored.then_some(1.0 + x),
                terminated,
                truncated,
                log_prob: None,
                absorbing: None,
                demonstration: None,
            });
        }
        b
    }

    #[test]
    fn a_termination_leads_into_the_absorbing_state_which_loops() {
        let w = transitions(&rows(true));
        assert_eq!(
            w.len(),
            4,
            "one absorbing transition for the one termination"
        );
        assert_eq!(w.absorbing, vec![false, false, true, false]);
        assert!(w.terminated.iter().all(|&t| !t), "nothing is terminal");
        // The step is kept as it was.
        assert_eq!(w.row(0).next_observation, &[1.0, 0.0]);
        // The terminated row leads into the absorbing state, with its own reward.
        assert_eq!(
            (w.row(1).observation, w.row(1).next_observation),
            (&[1.0f32, 0.0][..], &[0.0f32, 1.0][..])
        );
        assert_eq!(w.rewards, vec![1.0, 2.0, 0.0, 3.0]);
        // The absorbing state's transition: zero action, back into itself.
        let abs = w.row(2);
        assert_eq!(
            (abs.observation, abs.action, abs.next_observation),
            (&[0.0f32, 1.0][..], &[0.0f32][..], &[0.0f32, 1.0][..])
        );
        // A time-out is not a termination: left alone.
        assert_eq!(w.row(3).next_observation, &[3.0, 0.0]);
        assert!(w.truncated[3]);
        assert!(!transitions(&rows(false)).has_rewards());
    }

    #[test]
    fn demonstrations_are_wrapped_like_rollouts() {
        let r = rows(true);
        let mut data = Dataset::new(1, 1);
        for i in 0..r.len() {
            data.observations.push(r.observation(i)[0]);
            data.next_observations.push(r.next_observation(i)[0]);
            data.actions.extend_from_slice(r.action(i));
            data.rewards.push(r.rewards[i]);
            data.terminals.push(r.terminated[i]);
            data.timeouts.push(r.truncated[i]);
        }
        let w = dataset(&data);
        assert_eq!((w.obs_dim, w.len()), (2, 4));
        let as_rows = Transitions::from_dataset(&w, 0..w.len());
        let expected = transitions(&r);
        assert_eq!(as_rows.observations, expected.observations);
        assert_eq!(as_rows.next_observations, expected.next_observations);
        assert_eq!(as_rows.actions, expected.actions);
        assert_eq!(w.rewards, expected.rewards);
        assert!(w.terminals.iter().all(|&t| !t));
        // The absorbing transition ends the terminated episode: two episodes, as before.
        assert_eq!(w.episodes().len(), data.episodes().len());
    }
}
