//! Aggregate statistics over tasks and seeds, as the `rliable` library computes them (Agarwal et
//! al., 2021, "Deep RL at the edge of the statistical precipice"): the interquartile mean, median,
//! mean and optimality gap of the scaled score with 95% stratified-bootstrap confidence intervals,
//! the probability of improvement of one method over another, and performance profiles.
//!
//! Scores are a method's scaled scores per task, one per run (seed): `scores[task][run]`. A task may
//! have its own number of runs. As in `rliable`:
//! - IQM: the 25%-trimmed mean of all scores pooled (`scipy.stats.trim_mean(x, 0.25)`: the lowest and
//!   highest `floor(n / 4)` dropped).
//! - median and mean: of the per-task mean scores.
//! - optimality gap: `1 - mean(min(score, 1))` over all scores.
//! - probability of improvement of X over Y: per task, P(X > Y) + P(X = Y) / 2 over all pairs of their
//!   runs (the Mann-Whitney U statistic over nx * ny), averaged over tasks.
//! - stratified bootstrap: each resample draws, for every task on its own, that task's runs with
//!   replacement; the interval is the 2.5th and 97.5th percentile of the resampled statistic, linearly
//!   interpolated (`numpy.percentile`). The probability of improvement resamples X and Y independently.
//!
//! The resamples come from a PCG generator seeded by a hash of what is resampled (the method and
//! setting), so a report is byte-identical on every rerun and one method's interval does not move when
//! another method joins the report.

use rand::{Rng, SeedableRng};
use sha2::Digest;

/// Resamples for the intervals unless `--bootstrap-reps` says otherwise.
pub const REPS: u64 = 2000;

/// One method's scores: per task, one scaled score per run.
pub type Scores = [Vec<f64>];

/// A point estimate with its 95% interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub point: f64,
    pub low: f64,
    pub high: f64,
}

/// The four aggregate metrics, in the order [`aggregates`] returns them.
pub const METRICS: [&str; 4] = ["IQM", "median", "mean", "optimality gap"];

/// The 25%-trimmed mean of all scores pooled.
pub fn iqm(scores: &Scores) -> f64 {
    let mut all: Vec<f64> = scores.iter().flatten().copied().collect();
    all.sort_by(f64::total_cmp);
    let cut = all.len() / 4;
    let kept = &all[cut..all.len() - cut];
    kept.iter().sum::<f64>() / kept.len() as f64
}

fn task_means(scores: &Scores) -> Vec<f64> {
    scores
        .iter()
        .map(|t| t.iter().sum::<f64>() / t.len() as f64)
        .collect()
}

/// The median of the per-task mean scores.
pub fn median(scores: &Scores) -> f64 {
    let mut m = task_means(scores);
    m.sort_by(f64::total_cmp);
    let n = m.len();
    match n % 2 {
        1 => m[n / 2],
        _ => (m[n / 2 - 1] + m[n / 2]) / 2.0,
    }
}

/// The mean of the per-task mean scores.
pub fn mean(scores: &Scores) -> f64 {
    let m = task_means(scores);
    m.iter().sum::<f64>() / m.len() as f64
}

/// How far the scores fall short of the expert (1), scores above it counting as 1.
pub fn optimality_gap(scores: &Scores) -> f64 {
    let all: Vec<f64> = scores.iter().flatten().map(|&s| s.min(1.0)).collect();
    1.0 - all.iter().sum::<f64>() / all.len() as f64
}

/// IQM, median, mean and optimality gap.
pub fn aggregates(scores: &Scores) -> Vec<f64> {
    vec![
        iqm(scores),
        median(scores),
        mean(scores),
        optimality_gap(scores),
    ]
}

/// The probability that a run of X scores above a run of Y on the same task (ties count half),
/// averaged over tasks. `x` and `y` have the same tasks in the same order.
pub fn probability_of_improvement(x: &Scores, y: &Scores) -> f64 {
    assert_eq!(x.len(), y.len(), "the same tasks");
    let per_task: Vec<f64> = x
        .iter()
        .zip(y)
        .map(|(xs, ys)| {
            let mut wins = 0.0;
            for a in xs {
                for b in ys {
                    wins += match a.partial_cmp(b) {
                        Some(std::cmp::Ordering::Greater) => 1.0,
                        Some(std::cmp::Ordering::Equal) => 0.5,
                        _ => 0.0,
                    };
                }
            }
            wins / (xs.len() * ys.len()) as f64
        })
        .collect();
    per_task.iter().sum::<f64>() / per_task.len() as f64
}

/// The IQM at each point of runs' curves (`scores[task][run][point]`, every run the same points).
pub fn iqm_curve(scores: &[Vec<Vec<f64>>]) -> Vec<f64> {
    let points = scores.first().and_then(|t| t.first()).map_or(0, Vec::len);
    (0..points)
        .map(|k| {
            let at: Vec<Vec<f64>> = scores
                .iter()
                .map(|t| t.iter().map(|run| run[k]).collect())
                .collect();
            iqm(&at)
        })
        .collect()
}

/// The fraction of all runs whose score is above each threshold.
pub fn profile(scores: &Scores, taus: &[f64]) -> Vec<f64> {
    let all: Vec<f64> = scores.iter().flatten().copied().collect();
    taus.iter()
        .map(|&tau| all.iter().filter(|&&s| s > tau).count() as f64 / all.len() as f64)
        .collect()
}

/// A generator for the resamples of `label` (e.g. `clean/aeirl`).
pub fn generator(label: &str) -> rand_pcg::Pcg64 {
    let digest = sha2::Sha256::digest(label.as_bytes());
    let mut seed = [0u8; 32];
    seed.copy_from_slice(&digest);
    rand_pcg::Pcg64::from_seed(seed)
}

/// One stratified resample: every task's runs drawn with replacement, as many as it has. A run may
/// carry one score or several (a curve), drawn together.
fn resample<T: Clone>(scores: &[Vec<T>], rng: &mut impl Rng) -> Vec<Vec<T>> {
    scores
        .iter()
        .map(|t| {
            (0..t.len())
                .map(|_| t[rng.random_range(0..t.len())].clone())
                .collect()
        })
        .collect()
}

/// `numpy.percentile(values, q)` (linear interpolation) of sorted values.
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    let pos = q / 100.0 * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// Point estimates of `statistic` (a vector of values) with their 95% percentile intervals over
/// `reps` resamples drawn by `draw`.
fn intervals(point: Vec<f64>, reps: usize, mut draw: impl FnMut() -> Vec<f64>) -> Vec<Estimate> {
    let mut columns: Vec<Vec<f64>> = vec![Vec::with_capacity(reps); point.len()];
    for _ in 0..reps {
        for (c, v) in columns.iter_mut().zip(draw()) {
            c.push(v);
        }
    }
    point
        .into_iter()
        .zip(columns)
        .map(|(point, mut c)| {
            c.sort_by(f64::total_cmp);
            Estimate {
                point,
                low: percentile(&c, 2.5),
                high: percentile(&c, 97.5),
            }
        })
        .collect()
}

/// `statistic` of `scores` (per task, per run: a score, or a run's scores at several points) with
/// stratified-bootstrap intervals.
pub fn bootstrap<T: Clone>(
    scores: &[Vec<T>],
    statistic: impl Fn(&[Vec<T>]) -> Vec<f64>,
    reps: usize,
    rng: &mut impl Rng,
) -> Vec<Estimate> {
    intervals(statistic(scores), reps, || {
        statistic(&resample(scores, &mut *rng))
    })
}

/// The probability of improvement of X over Y with its interval (X and Y resampled independently).
pub fn improvement(x: &Scores, y: &Scores, reps: usize, rng: &mut impl Rng) -> Estimate {
    intervals(vec![probability_of_improvement(x, y)], reps, || {
        let (rx, ry) = (resample(x, &mut *rng), resample(y, &mut *rng));
        vec![probability_of_improvement(&rx, &ry)]
    })[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_estimates_are_rliables_arithmetic() {
        // Two tasks of 4 runs: 8 scores; the IQM drops the lowest 2 and the highest 2.
        let s = vec![vec![0.1, 0.9, 0.5, 1.2], vec![0.3, 0.7, 0.0, 0.6]];
        // sorted: 0.0 0.1 0.3 0.5 0.6 0.7 0.9 1.2 -> mean of 0.3 0.5 0.6 0.7
        assert!((iqm(&s) - 0.525).abs() < 1e-12);
        // task means 0.675 and 0.4
        assert!((mean(&s) - 0.5375).abs() < 1e-12);
        assert!((median(&s) - 0.5375).abs() < 1e-12);
        assert!((median(&[vec![1.0], vec![0.0], vec![0.5]]) - 0.5).abs() < 1e-12);
        // min(s, 1) sums to 4.1 over 8
        assert!((optimality_gap(&s) - (1.0 - 4.1 / 8.0)).abs() < 1e-12);
        // 5 runs: floor(5/4) = 1 cut each side.
        assert!((iqm(&[vec![0.0, 1.0, 2.0, 3.0, 100.0]]) - 2.0).abs() < 1e-12);
        let x = vec![vec![1.0, 2.0], vec![0.5]];
        let y = vec![vec![1.0, 0.0], vec![0.5]];
        // task 1: pairs (1>1 half, 1>0, 2>1, 2>0) = 3.5/4; task 2: a tie, 0.5
        assert!((probability_of_improvement(&x, &y) - (3.5 / 4.0 + 0.5) / 2.0).abs() < 1e-12);
        assert!((probability_of_improvement(&x, &x) - 0.5).abs() < 1e-12);
        assert_eq!(
            profile(&s, &[0.0, 0.6, 2.0]),
            vec![7.0 / 8.0, 3.0 / 8.0, 0.0]
        );
        let sorted = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(percentile(&sorted, 50.0), 3.0);
        assert!((percentile(&sorted, 2.5) - 1.1).abs() < 1e-12);
    }

    #[test]
    fn intervals_cover_the_point_and_repeat_exactly() {
        let s: Vec<Vec<f64>> = (0..3)
            .map(|t| {
                (0..10)
                    .map(|r| ((t * 10 + r) as f64 * 0.37).sin())
                    .collect()
            })
            .collect();
        let a = bootstrap(&s, aggregates, 500, &mut generator("x"));
        let b = bootstrap(&s, aggregates, 500, &mut generator("x"));
        assert_eq!(a, b, "the same label gives the same resamples");
        for e in &a {
            assert!(e.low <= e.point && e.point <= e.high, "{e:?}");
            assert!(e.high > e.low, "{e:?}");
        }
        let c = bootstrap(&s, aggregates, 500, &mut generator("y"));
        assert_ne!(a, c);
        // One score per task and run leaves nothing to resample: the interval is the point.
        let one = vec![vec![0.4], vec![0.8]];
        let e = bootstrap(&one, aggregates, 50, &mut generator("z"))[0];
        assert_eq!((e.low, e.high), (e.point, e.point));
        // Curves: the IQM at each point, resampled a run's whole curve at a time.
        let curves = vec![vec![vec![0.0, 1.0], vec![0.2, 0.5]], vec![vec![0.1, 0.9]]];
        let iqms = iqm_curve(&curves);
        assert!((iqms[0] - 0.1).abs() < 1e-12 && (iqms[1] - 0.8).abs() < 1e-12);
        let e = bootstrap(&curves, iqm_curve, 100, &mut generator("c"));
        assert!(e[1].low >= 0.5 && e[1].high <= 1.0, "{e:?}");
        let one3 = vec![vec![0.4], vec![0.8], vec![0.1]];
        let p = improvement(&s, &one3, 200, &mut generator("p"));
        assert!(p.low <= p.point && p.point <= p.high);
    }
}
