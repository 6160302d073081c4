//! The one row type of experience: (s, a, s', reward, terminated, truncated), with an optional
//! log pi(a|s), an optional absorbing-state flag and an optional demonstration flag. Rollouts, reward models, learners and replay
//! buffers all read and write [`Transitions`]; a [`Dataset`] keeps its file format and converts.

use crate::dataset::Dataset;

/// One transition, borrowed from a [`Transitions`] (or about to be pushed into one).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition<'a> {
    /// The observation the action was taken at (obs_dim).
    pub observation: &'a [f32],
    /// The action taken (act_dim).
    pub action: &'a [f32],
    /// The observation after the action: the next step's, or where the episode ended its last one
    /// (a termination's real terminal observation, a time-out's cut-off one).
    pub next_observation: &'a [f32],
    /// The learner's reward, if the row is scored.
    pub reward: Option<f32>,
    /// The episode ended in a terminal state (s' has no value).
    pub terminated: bool,
    /// The episode was cut off (a time limit) without terminating (s' has a value).
    pub truncated: bool,
    /// log pi(a | s) under some policy (which one is the writer's contract), if known.
    pub log_prob: Option<f32>,
    /// The row is an absorbing state's transition (DAC's wrapping of terminal states), if used.
    pub absorbing: Option<bool>,
    /// The row is the expert's (a demonstration in a learner's minibatch,
    /// `imitation.expert_in_batch`), if marked.
    pub demonstration: Option<bool>,
}

/// Transitions as plain columns, row-major. The optional columns (`rewards`, `log_probs`,
/// `absorbing`, `demonstrations`) are either empty or have a value for every row.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Transitions {
    /// Observation dimensions (the columns of `observations` and `next_observations`).
    pub obs_dim: usize,
    /// Action dimensions (the columns of `actions`).
    pub act_dim: usize,
    /// (len, obs_dim).
    pub observations: Vec<f32>,
    /// (len, act_dim): as the policy produced them (a sampler clips only what the environment gets).
    pub actions: Vec<f32>,
    /// (len, obs_dim).
    pub next_observations: Vec<f32>,
    /// The learner's reward of each row; empty when the rows are not scored (demonstrations: no
    /// learner sees the expert's environment reward).
    pub rewards: Vec<f32>,
    /// Whether each row's episode ended in a terminal state (s' has no value); its length is the
    /// row count.
    pub terminated: Vec<bool>,
    /// Whether each row's episode was cut off without terminating (s' has a value).
    pub truncated: Vec<bool>,
    /// log pi(a | s) of each row, or empty.
    pub log_probs: Vec<f32>,
    /// The absorbing-state flag of each row, or empty.
    pub absorbing: Vec<bool>,
    /// Whether each row is a demonstration (the expert's) rather than the learner's own, or empty.
    pub demonstrations: Vec<bool>,
}

impl Transitions {
    /// No rows, of these dimensions.
    pub fn new(obs_dim: usize, act_dim: usize) -> Self {
        Self {
            obs_dim,
            act_dim,
            ..Self::default()
        }
    }

    /// Room for `rows` transitions with the required columns.
    pub fn with_capacity(obs_dim: usize, act_dim: usize, rows: usize) -> Self {
        Self {
            obs_dim,
            act_dim,
            observations: Vec::with_capacity(rows * obs_dim),
            actions: Vec::with_capacity(rows * act_dim),
            next_observations: Vec::with_capacity(rows * obs_dim),
            terminated: Vec::with_capacity(rows),
            truncated: Vec::with_capacity(rows),
            ..Self::default()
        }
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.terminated.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.terminated.is_empty()
    }

    /// Row `row`'s observation (panics past the end).
    pub fn observation(&self, row: usize) -> &[f32] {
        &self.observations[row * self.obs_dim..(row + 1) * self.obs_dim]
    }

    /// Row `row`'s action (panics past the end).
    pub fn action(&self, row: usize) -> &[f32] {
        &self.actions[row * self.act_dim..(row + 1) * self.act_dim]
    }

    /// Row `row`'s next observation (panics past the end).
    pub fn next_observation(&self, row: usize) -> &[f32] {
        &self.next_observations[row * self.obs_dim..(row + 1) * self.obs_dim]
    }

    /// Whether the episode ended at this row (terminated or truncated).
    pub fn ended(&self, row: usize) -> bool {
        self.terminated[row] || self.truncated[row]
    }

    /// Whether the rows are scored (`rewards` is filled).
    pub fn has_rewards(&self) -> bool {
        !self.rewards.is_empty()
    }

    /// Whether `log_probs` is filled.
    pub fn has_log_probs(&self) -> bool {
        !self.log_probs.is_empty()
    }

    /// Whether `absorbing` is filled.
    pub fn has_absorbing(&self) -> bool {
        !self.absorbing.is_empty()
    }

    /// Whether `demonstrations` is filled.
    pub fn has_demonstrations(&self) -> bool {
        !self.demonstrations.is_empty()
    }

    /// Row `i`, borrowed (panics past the end).
    pub fn row(&self, i: usize) -> Transition<'_> {
        Transition {
            observation: self.observation(i),
            action: self.action(i),
            next_observation: self.next_observation(i),
            reward: self.rewards.get(i).copied(),
            terminated: self.terminated[i],
            truncated: self.truncated[i],
            log_prob: self.log_probs.get(i).copied(),
            absorbing: self.absorbing.get(i).copied(),
            demonstration: self.demonstrations.get(i).copied(),
        }
    }

    /// Appends one transition. Panics if its dimensions, or which optional columns it has, differ
    /// from the rows already here.
    pub fn push(&mut self, t: Transition<'_>) {
        self.check(&t);
        self.observations.extend_from_slice(t.observation);
        self.actions.extend_from_slice(t.action);
        self.next_observations.extend_from_slice(t.next_observation);
        self.terminated.push(t.terminated);
        self.truncated.push(t.truncated);
        self.rewards.extend(t.reward);
        self.log_probs.extend(t.log_prob);
        self.absorbing.extend(t.absorbing);
        self.demonstrations.extend(t.demonstration);
    }

    /// Overwrites row `i` (a ring buffer's oldest row, say), with the same checks as `push`.
    pub fn set(&mut self, i: usize, t: Transition<'_>) {
        self.check(&t);
        let (o, a) = (self.obs_dim, self.act_dim);
        self.observations[i * o..(i + 1) * o].copy_from_slice(t.observation);
        self.actions[i * a..(i + 1) * a].copy_from_slice(t.action);
        self.next_observations[i * o..(i + 1) * o].copy_from_slice(t.next_observation);
        self.terminated[i] = t.terminated;
        self.truncated[i] = t.truncated;
        for (column, value) in [
            (&mut self.rewards, t.reward),
            (&mut self.log_probs, t.log_prob),
        ] {
            if let Some(v) = value {
                column[i] = v;
            }
        }
        if let Some(v) = t.demonstration {
            self.demonstrations[i] = v;
        }
        if let Some(v) = t.absorbing {
            self.absorbing[i] = v;
        }
    }

    fn check(&self, t: &Transition<'_>) {
        assert_eq!(
            (
                t.observation.len(),
                t.next_observation.len(),
                t.action.len()
            ),
            (self.obs_dim, self.obs_dim, self.act_dim),
            "a transition of other dimensions"
        );
        if !self.is_empty() {
            let has = (
                t.reward.is_some(),
                t.log_prob.is_some(),
                t.absorbing.is_some(),
                t.demonstration.is_some(),
            );
            let here = (
                self.has_rewards(),
                self.has_log_probs(),
                self.has_absorbing(),
                self.has_demonstrations(),
            );
            assert_eq!(
                has, here,
                "a transition with other optional columns (reward, log-prob, absorbing, demonstration) than the rows here"
            );
        }
    }

    /// The given rows, in the given order.
    pub fn select(&self, rows: impl IntoIterator<Item = usize>) -> Self {
        let mut b = Self::new(self.obs_dim, self.act_dim);
        for i in rows {
            b.push(self.row(i));
        }
        b
    }

    /// Appends another set's rows (same dimensions and optional columns).
    pub fn append(&mut self, other: &Transitions) {
        for i in 0..other.len() {
            self.push(other.row(i));
        }
    }

    /// The same rows without rewards (what a reward model is shown).
    pub fn unscored(mut self) -> Self {
        self.rewards.clear();
        self
    }

    /// The given rows of a dataset: its terminals and time-outs as `terminated` and `truncated`,
    /// unscored (its rewards are the expert's environment reward, which no learner sees).
    pub fn from_dataset(data: &Dataset, rows: impl IntoIterator<Item = usize>) -> Self {
        let (o, a) = (data.obs_dim, data.act_dim);
        let mut b = Self::new(o, a);
        for i in rows {
            b.push(Transition {
                observation: &data.observations[i * o..(i + 1) * o],
                action: &data.actions[i * a..(i + 1) * a],
                next_observation: &data.next_observations[i * o..(i + 1) * o],
                reward: None,
                terminated: data.terminals[i],
                truncated: data.timeouts.get(i).copied().unwrap_or(false),
                log_prob: None,
                absorbing: None,
                demonstration: None,
            });
        }
        b
    }

    /// The (obs, act) rows side by side, (len, obs_dim + act_dim).
    pub fn concatenated(&self) -> Vec<f32> {
        let mut x = Vec::with_capacity(self.len() * (self.obs_dim + self.act_dim));
        for i in 0..self.len() {
            x.extend_from_slice(self.observation(i));
            x.extend_from_slice(self.action(i));
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row<'a>(o: &'a [f32], a: &'a [f32], n: &'a [f32], end: bool) -> Transition<'a> {
        Transition {
            observation: o,
            action: a,
            next_observation: n,
            reward: None,
            terminated: end,
            truncated: false,
            log_prob: None,
            absorbing: None,
            demonstration: None,
        }
    }

    #[test]
    fn select_and_append_keep_rows_whole() {
        let mut a = Transitions::new(2, 1);
        for i in 0..3 {
            let x = i as f32;
            a.push(row(&[x, x + 0.5], &[-x], &[x + 1.0, x + 1.5], i == 2));
        }
        let picked = a.select([2, 0]);
        assert_eq!(picked.observations, vec![2.0, 2.5, 0.0, 0.5]);
        assert_eq!(picked.next_observation(0), &[3.0, 3.5]);
        assert_eq!(picked.terminated, vec![true, false]);
        let mut joined = picked.clone();
        joined.append(&a.select([1]));
        assert_eq!(joined.len(), 3);
        assert_eq!(joined.action(2), &[-1.0]);
        assert_eq!(joined.select([0, 1]), picked);
        assert_eq!(a.concatenated()[..3], [0.0, 0.5, -0.0]);
    }

    #[test]
    fn optional_columns_are_all_or_nothing() {
        let mut t = Transitions::new(1, 1);
        let scored = Transition {
            reward: Some(2.0),
            log_prob: Some(-0.5),
            ..row(&[0.0], &[1.0], &[1.0], false)
        };
        t.push(scored);
        t.push(Transition {
            reward: Some(3.0),
            ..scored
        });
        assert_eq!((t.rewards.clone(), t.log_probs.len()), (vec![2.0, 3.0], 2));
        assert!(!t.has_absorbing());
        assert_eq!(t.row(1).reward, Some(3.0));
        t.set(
            0,
            Transition {
                reward: Some(7.0),
                ..scored
            },
        );
        assert_eq!(t.rewards, vec![7.0, 3.0]);
        assert!(t.clone().unscored().row(0).reward.is_none());
        let unscored = row(&[0.0], &[1.0], &[1.0], false);
        let pushed = std::panic::catch_unwind(move || t.push(unscored));
        assert!(pushed.is_err(), "an unscored row among scored ones");
    }

    #[test]
    fn a_dataset_converts_with_its_time_outs_and_without_its_rewards() {
        let mut d = Dataset::new(1, 1);
        for t in 0..3 {
            let x = t as f64;
            d.push(&[x], &[0.5], 1.0, &[x + 1.0], false, t == 2, None);
        }
        let t = Transitions::from_dataset(&d, 0..3);
        assert_eq!(t.truncated, vec![false, false, true]);
        assert_eq!(t.next_observations, vec![1.0, 2.0, 3.0]);
        assert!(!t.has_rewards());
    }
}
