//! Exact t-SNE (van der Maaten and Hinton 2008) with scikit-learn's defaults, the settings the paper
//! reports (Appendix A.4): 2 components, perplexity 30, early exaggeration 12 for the first 250
//! iterations (momentum 0.5, then 0.8), learning rate 200, 1000 iterations, delta-bar-delta gains, PCA
//! initialisation scaled to a first-component std of 1e-4, stop after 300 iterations without progress or
//! a gradient norm under 1e-7 (both checked every 50 iterations), momentum and gains restarted when the
//! exaggeration ends. One deviation: scikit-learn's default `method` is Barnes-Hut (an approximation);
//! this is the exact gradient, O(n^2) per iteration, meant for the paper's few thousand points.

use anyhow::{Result, ensure};

/// How the embedding is optimised.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum TsneMethod {
    /// The exact gradient, O(n^2) per iteration (ours, scikit-learn's `method="exact"`).
    Exact,
    /// The Barnes-Hut approximation (theta 0.5) of the `bhtsne` crate, scikit-learn's default
    /// `method`; P from each point's 3 x perplexity nearest neighbours. Same PCA start, exaggeration,
    /// learning rate, momenta and gains; no early stop (it runs every iteration).
    BarnesHut,
}

#[derive(Clone, Debug)]
pub struct TsneConfig {
    pub method: TsneMethod,
    pub perplexity: f64,
    pub early_exaggeration: f64,
    pub learning_rate: f64,
    pub iterations: usize,
    pub exaggeration_iterations: usize,
    pub no_progress_iterations: usize,
    pub min_grad_norm: f64,
}

impl Default for TsneConfig {
    fn default() -> Self {
        Self {
            method: TsneMethod::Exact,
            perplexity: 30.0,
            early_exaggeration: 12.0,
            learning_rate: 200.0,
            iterations: 1000,
            exaggeration_iterations: 250,
            no_progress_iterations: 300,
            min_grad_norm: 1e-7,
        }
    }
}

/// The embedding and its final KL divergence KL(P || Q).
pub struct Embedding {
    /// (n, 2), row-major.
    pub points: Vec<f64>,
    pub kl: f64,
    pub iterations: usize,
}

/// Squared Euclidean distances between the rows of `x` (n, d).
fn squared_distances(x: &[f64], n: usize, d: usize) -> Vec<f64> {
    let mut out = vec![0.0; n * n];
    for i in 0..n {
        for j in (i + 1)..n {
            let s: f64 = (0..d).map(|k| (x[i * d + k] - x[j * d + k]).powi(2)).sum();
            out[i * n + j] = s;
            out[j * n + i] = s;
        }
    }
    out
}

/// The conditional distributions p(j|i) with each row's Gaussian precision found by bisection so that
/// its entropy (nats) is log(perplexity); row-major (n, n).
pub fn conditional_probabilities(dist: &[f64], n: usize, perplexity: f64) -> Vec<f64> {
    let target = perplexity.ln();
    let mut p = vec![0.0; n * n];
    for i in 0..n {
        let row = &dist[i * n..(i + 1) * n];
        let (mut beta, mut lo, mut hi) = (1.0f64, f64::NEG_INFINITY, f64::INFINITY);
        // Distances relative to the nearest neighbour keep exp() away from underflow.
        let d0 = (0..n)
            .filter(|&j| j != i)
            .map(|j| row[j])
            .fold(f64::INFINITY, f64::min);
        for _ in 0..100 {
            let mut sum = 0.0;
            let mut weighted = 0.0;
            for j in 0..n {
                if j == i {
                    p[i * n + j] = 0.0;
                    continue;
                }
                let e = (-(row[j] - d0) * beta).exp();
                p[i * n + j] = e;
                sum += e;
                weighted += (row[j] - d0) * e;
            }
            let sum = sum.max(1e-300);
            // H = log(sum) + beta * E[d].
            let entropy = sum.ln() + beta * weighted / sum;
            for j in 0..n {
                p[i * n + j] /= sum;
            }
            let diff = entropy - target;
            if diff.abs() < 1e-5 {
                break;
            }
            if diff > 0.0 {
                lo = beta;
                beta = if hi.is_finite() {
                    (beta + hi) / 2.0
                } else {
                    beta * 2.0
                };
            } else {
                hi = beta;
                beta = if lo.is_finite() {
                    (beta + lo) / 2.0
                } else {
                    beta / 2.0
                };
            }
        }
    }
    p
}

/// The first `k` principal components' scores of the rows of `x` (n, d), by power iteration with
/// deflation on the covariance.
fn pca(x: &[f64], n: usize, d: usize, k: usize) -> Vec<f64> {
    let mut centred = x.to_vec();
    for c in 0..d {
        let m = (0..n).map(|i| x[i * d + c]).sum::<f64>() / n as f64;
        for i in 0..n {
            centred[i * d + c] -= m;
        }
    }
    let mut cov = vec![0.0; d * d];
    for i in 0..n {
        let r = &centred[i * d..(i + 1) * d];
        for a in 0..d {
            for b in 0..d {
                cov[a * d + b] += r[a] * r[b];
            }
        }
    }
    let mut scores = vec![0.0; n * k];
    for comp in 0..k {
        // A deterministic start that is not orthogonal to any axis.
        let mut v: Vec<f64> = (0..d).map(|i| 1.0 + 0.1 * i as f64).collect();
        for _ in 0..500 {
            let mut w: Vec<f64> = (0..d)
                .map(|a| (0..d).map(|b| cov[a * d + b] * v[b]).sum())
                .collect();
            let norm = w.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm < 1e-300 {
                break;
            }
            w.iter_mut().for_each(|x| *x /= norm);
            let change: f64 = w.iter().zip(&v).map(|(a, b)| (a - b).abs()).sum();
            v = w;
            if change < 1e-12 {
                break;
            }
        }
        let lambda: f64 = (0..d)
            .map(|a| v[a] * (0..d).map(|b| cov[a * d + b] * v[b]).sum::<f64>())
            .sum();
        for a in 0..d {
            for b in 0..d {
                cov[a * d + b] -= lambda * v[a] * v[b];
            }
        }
        for i in 0..n {
            scores[i * k + comp] = (0..d).map(|c| centred[i * d + c] * v[c]).sum();
        }
    }
    scores
}

/// Embeds the rows of `x` (n, d) in 2 dimensions.
pub fn embed(x: &[f64], n: usize, d: usize, config: &TsneConfig) -> Result<Embedding> {
    ensure!(
        n >= 4 && x.len() == n * d,
        "t-SNE needs at least 4 points of equal dimension"
    );
    ensure!(
        config.perplexity > 0.0 && config.perplexity < (n - 1) as f64,
        "perplexity {} must be in (0, {}) for {n} points",
        config.perplexity,
        n - 1
    );
    ensure!(
        x.iter().all(|v| v.is_finite()),
        "t-SNE input holds NaN or Inf"
    );
    let dist = squared_distances(x, n, d);
    let p = joint_probabilities(&dist, n, config.perplexity);
    let y = pca_start(x, n, d);
    let (y, kl, iterations) = match config.method {
        TsneMethod::Exact => exact(&p, n, y, config),
        TsneMethod::BarnesHut => {
            let (y, iterations) = barnes_hut(&dist, n, y, config)?;
            // Its own KL is the tree's approximation over the sparse P; the exact one over the
            // dense P is comparable between the methods.
            let kl = kl_divergence(&p, &y, n);
            (y, kl, iterations)
        }
    };
    ensure!(
        y.iter().all(|v| v.is_finite()),
        "t-SNE diverged (non-finite embedding); try a smaller learning rate"
    );
    Ok(Embedding {
        points: y,
        kl,
        iterations,
    })
}

/// The symmetric joint probabilities p_ij = (p(j|i) + p(i|j)) / 2n, floored at machine epsilon as
/// scikit-learn does.
fn joint_probabilities(dist: &[f64], n: usize, perplexity: f64) -> Vec<f64> {
    let cond = conditional_probabilities(dist, n, perplexity);
    let mut p = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            p[i * n + j] =
                ((cond[i * n + j] + cond[j * n + i]) / (2.0 * n as f64)).max(f64::EPSILON);
        }
    }
    p
}

/// KL(P || Q) of a 2-d embedding `y` (n, 2) against the dense joint probabilities `p`.
fn kl_divergence(p: &[f64], y: &[f64], n: usize) -> f64 {
    let w = |i: usize, j: usize| {
        1.0 / (1.0 + (y[2 * i] - y[2 * j]).powi(2) + (y[2 * i + 1] - y[2 * j + 1]).powi(2))
    };
    let sum_q: f64 = (0..n)
        .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
        .map(|(i, j)| w(i, j))
        .sum();
    let mut kl = 0.0;
    for i in 0..n {
        for j in (0..n).filter(|&j| j != i) {
            let q = (w(i, j) / sum_q).max(f64::EPSILON);
            kl += p[i * n + j] * (p[i * n + j] / q).ln();
        }
    }
    kl
}

/// scikit-learn's `init="pca"`: the first two principal components, scaled so that the first has a
/// standard deviation of 1e-4.
fn pca_start(x: &[f64], n: usize, d: usize) -> Vec<f64> {
    let mut y = pca(x, n, d, 2);
    let sd = {
        let m = (0..n).map(|i| y[2 * i]).sum::<f64>() / n as f64;
        ((0..n).map(|i| (y[2 * i] - m).powi(2)).sum::<f64>() / n as f64).sqrt()
    };
    let scale = if sd > 0.0 { 1e-4 / sd } else { 1e-4 };
    y.iter_mut().for_each(|v| *v *= scale);
    y
}

/// The Barnes-Hut fit by `bhtsne`, given each point's exact nearest neighbours (so no random
/// vantage-point tree) and run on one thread (so its parallel sums add in one order: the same
/// embedding every time).
fn barnes_hut(
    dist: &[f64],
    n: usize,
    y: Vec<f64>,
    config: &TsneConfig,
) -> Result<(Vec<f64>, usize)> {
    let k = ((3.0 * config.perplexity) as usize).clamp(1, n - 1);
    let neighbours: Vec<Vec<bhtsne::Neighbor<f64>>> = (0..n)
        .map(|i| {
            let row = &dist[i * n..(i + 1) * n];
            let mut order: Vec<usize> = (0..n).filter(|&j| j != i).collect();
            order.sort_by(|&a, &b| row[a].total_cmp(&row[b]).then(a.cmp(&b)));
            order[..k]
                .iter()
                .map(|&j| bhtsne::Neighbor {
                    index: j,
                    distance: row[j].sqrt(),
                })
                .collect()
        })
        .collect();
    let ids: Vec<usize> = (0..n).collect();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    pool.install(|| {
        let mut tsne: bhtsne::tSNE<f64, usize> = bhtsne::tSNE::new(&ids);
        tsne.embedding_dim(2)
            .perplexity(config.perplexity)
            .learning_rate(config.learning_rate)
            .epochs(config.iterations)
            .stop_lying_epoch(config.exaggeration_iterations)
            .momentum_switch_epoch(config.exaggeration_iterations)
            .initial_embedding(y)
            .barnes_hut_with_neighbors(0.5, &neighbours);
        Ok((tsne.embedding(), config.iterations))
    })
}

/// The exact-gradient descent, as scikit-learn's `method="exact"` runs it.
fn exact(p: &[f64], n: usize, mut y: Vec<f64>, config: &TsneConfig) -> (Vec<f64>, f64, usize) {
    let mut update = vec![0.0; 2 * n];
    let mut gains = vec![1.0; 2 * n];
    let mut grad = vec![0.0; 2 * n];
    let mut q = vec![0.0; n * n];
    let (mut best_kl, mut best_iter, mut kl) = (f64::INFINITY, 0, f64::INFINITY);
    let mut done = 0;
    for it in 0..config.iterations {
        let exaggerating = it < config.exaggeration_iterations;
        let (ex, momentum) = if exaggerating {
            (config.early_exaggeration, 0.5)
        } else {
            (1.0, 0.8)
        };
        // Student-t affinities.
        let mut sum_q = 0.0;
        for i in 0..n {
            for j in (i + 1)..n {
                let dy = (y[2 * i] - y[2 * j]).powi(2) + (y[2 * i + 1] - y[2 * j + 1]).powi(2);
                let w = 1.0 / (1.0 + dy);
                q[i * n + j] = w;
                q[j * n + i] = w;
                sum_q += 2.0 * w;
            }
        }
        grad.iter_mut().for_each(|g| *g = 0.0);
        kl = 0.0;
        for i in 0..n {
            for j in 0..n {
                if i == j {
                    continue;
                }
                let w = q[i * n + j];
                let pij = ex * p[i * n + j];
                let qij = (w / sum_q).max(f64::EPSILON);
                let f = 4.0 * (pij - qij) * w;
                grad[2 * i] += f * (y[2 * i] - y[2 * j]);
                grad[2 * i + 1] += f * (y[2 * i + 1] - y[2 * j + 1]);
                kl += pij * (pij / qij).ln();
            }
        }
        if it == config.exaggeration_iterations {
            // scikit-learn runs the two phases as separate descents.
            update.iter_mut().for_each(|u| *u = 0.0);
            gains.iter_mut().for_each(|g| *g = 1.0);
        }
        for k in 0..2 * n {
            // Delta-bar-delta: grow the gain where the step reverses the gradient's sign.
            let inc = update[k] * grad[k] < 0.0;
            gains[k] = if inc { gains[k] + 0.2 } else { gains[k] * 0.8 };
            gains[k] = f64::max(gains[k], 0.01);
            update[k] = momentum * update[k] - config.learning_rate * gains[k] * grad[k];
            y[k] += update[k];
        }
        done = it + 1;
        // Checked every 50 iterations of each phase, as scikit-learn does.
        let phase_start = if exaggerating {
            0
        } else {
            config.exaggeration_iterations
        };
        if (it + 1 - phase_start) % 50 == 0 {
            let grad_norm = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
            if it == phase_start + 49 || kl < best_kl {
                (best_kl, best_iter) = (kl, it);
            } else if it - best_iter > config.no_progress_iterations {
                break;
            }
            if grad_norm < config.min_grad_norm {
                break;
            }
        }
    }
    (y, kl, done)
}

/// The mean fraction of each point's `k` nearest neighbours (Euclidean, in `x` (n, d)) that share its
/// label: about the label's share of the points when two sets are indistinguishable, 1 when they
/// separate.
pub fn neighbour_agreement(x: &[f64], n: usize, d: usize, labels: &[usize], k: usize) -> f64 {
    let dist = squared_distances(x, n, d);
    let k = k.min(n - 1);
    let mut total = 0.0;
    for i in 0..n {
        let mut order: Vec<usize> = (0..n).filter(|&j| j != i).collect();
        order.sort_by(|&a, &b| dist[i * n + a].total_cmp(&dist[i * n + b]));
        let same = order[..k]
            .iter()
            .filter(|&&j| labels[j] == labels[i])
            .count();
        total += same as f64 / k as f64;
    }
    total / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn gaussian(rng: &mut rand_pcg::Pcg64, n: usize, d: usize, centre: f64) -> Vec<f64> {
        (0..n * d)
            .map(|_| {
                // Box-Muller.
                let (u, v): (f64, f64) = (rng.random::<f64>().max(1e-12), rng.random());
                centre + (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
            })
            .collect()
    }

    #[test]
    fn each_row_reaches_the_perplexity() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
        let n = 60;
        let x = gaussian(&mut rng, n, 5, 0.0);
        let p = conditional_probabilities(&squared_distances(&x, n, 5), n, 10.0);
        for i in 0..n {
            let row = &p[i * n..(i + 1) * n];
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            let h: f64 = row.iter().filter(|&&v| v > 0.0).map(|v| -v * v.ln()).sum();
            assert!(
                (h.exp() - 10.0).abs() < 1e-2,
                "row {i}: perplexity {}",
                h.exp()
            );
        }
    }

    #[test]
    fn pca_finds_the_direction_of_largest_spread() {
        // Points along (1, 1, 0) with small noise: the first score spreads, the second hardly.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(2);
        let n = 200;
        let mut x = Vec::new();
        for _ in 0..n {
            let t: f64 = rng.random::<f64>() * 10.0 - 5.0;
            x.extend([
                t + 0.01 * rng.random::<f64>(),
                t,
                0.01 * rng.random::<f64>(),
            ]);
        }
        let s = pca(&x, n, 3, 2);
        let var = |c: usize| (0..n).map(|i| s[2 * i + c].powi(2)).sum::<f64>() / n as f64;
        assert!(var(0) > 1000.0 * var(1), "{} vs {}", var(0), var(1));
    }

    #[test]
    fn separated_clusters_stay_apart_and_one_distribution_mixes() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let (n, d) = (80, 10);
        let labels: Vec<usize> = (0..2 * n).map(|i| i / n).collect();
        let config = TsneConfig {
            perplexity: 15.0,
            ..TsneConfig::default()
        };
        let mut apart = gaussian(&mut rng, n, d, 0.0);
        apart.extend(gaussian(&mut rng, n, d, 8.0));
        let e = embed(&apart, 2 * n, d, &config).unwrap();
        let agree = neighbour_agreement(&e.points, 2 * n, 2, &labels, 10);
        assert!(agree > 0.98, "separate clusters: agreement {agree}");
        assert!(e.kl.is_finite() && e.kl < 2.0, "KL {}", e.kl);

        let mut mixed = gaussian(&mut rng, n, d, 0.0);
        mixed.extend(gaussian(&mut rng, n, d, 0.0));
        let e = embed(&mixed, 2 * n, d, &config).unwrap();
        let agree = neighbour_agreement(&e.points, 2 * n, 2, &labels, 10);
        assert!(
            (0.35..0.65).contains(&agree),
            "one distribution: agreement {agree}"
        );
    }

    #[test]
    fn barnes_hut_separates_like_exact_and_repeats_itself() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let (n, d) = (120, 8);
        let labels: Vec<usize> = (0..2 * n).map(|i| i / n).collect();
        let mut x = gaussian(&mut rng, n, d, 0.0);
        x.extend(gaussian(&mut rng, n, d, 1.5));
        let exact = embed(&x, 2 * n, d, &TsneConfig::default()).unwrap();
        let config = TsneConfig {
            method: TsneMethod::BarnesHut,
            ..TsneConfig::default()
        };
        let bh = embed(&x, 2 * n, d, &config).unwrap();
        let latent = neighbour_agreement(&x, 2 * n, d, &labels, 10);
        let (a_exact, a_bh) = (
            neighbour_agreement(&exact.points, 2 * n, 2, &labels, 10),
            neighbour_agreement(&bh.points, 2 * n, 2, &labels, 10),
        );
        // Overlapping clusters: neither 0.5 nor 1, so a wrong embedding would show.
        assert!((0.7..0.99).contains(&latent), "latent agreement {latent}");
        assert!(
            (a_bh - a_exact).abs() < 0.05,
            "exact {a_exact}, Barnes-Hut {a_bh}"
        );
        assert!(
            (a_bh - latent).abs() < 0.08,
            "latent {latent}, Barnes-Hut {a_bh}"
        );
        // The approximation does not beat the exact descent on the exact KL, by much.
        assert!(
            bh.kl < exact.kl * 1.5,
            "KL exact {}, Barnes-Hut {}",
            exact.kl,
            bh.kl
        );
        let again = embed(&x, 2 * n, d, &config).unwrap();
        assert_eq!(again.points, bh.points, "one thread, one summation order");
    }

    #[test]
    fn bad_inputs_are_refused() {
        let x = vec![0.0; 20];
        let config = TsneConfig::default();
        let err = embed(&x, 10, 2, &config).err().unwrap().to_string();
        assert!(err.contains("perplexity 30"), "{err}");
        let mut nan = vec![0.0; 200];
        nan[3] = f64::NAN;
        let config = TsneConfig {
            perplexity: 5.0,
            ..config
        };
        assert!(embed(&nan, 100, 2, &config).is_err());
    }
}
