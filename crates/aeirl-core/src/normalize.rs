//! Running mean and variance of vectors (OpenAI baselines' `RunningMeanStd`), for normalising
//! network inputs.

use serde::{Deserialize, Serialize};

/// The running mean and variance of each dimension of rows, and the normaliser they make.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunningMeanStd {
    /// The mean of each dimension.
    pub mean: Vec<f64>,
    /// The (population) variance of each dimension.
    pub var: Vec<f64>,
    /// The rows folded in so far, plus the prior count of 1e-4.
    pub count: f64,
    /// The smallest standard deviation `normalize` divides by (0: none; OpenAI baselines' filter
    /// floors it at 0.1, i.e. sqrt(max(var, 1e-2))).
    #[serde(default)]
    pub min_std: f64,
}

impl RunningMeanStd {
    /// Mean 0 and variance 1 in each of `dim` dimensions, with a prior count of 1e-4 and no floor.
    pub fn new(dim: usize) -> Self {
        Self {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            // A tiny prior count, as in baselines, so the first batch dominates.
            count: 1e-4,
            min_std: 0.0,
        }
    }

    /// A normaliser whose standard deviation is floored at `min_std`.
    pub fn with_min_std(dim: usize, min_std: f64) -> Self {
        Self {
            min_std,
            ..Self::new(dim)
        }
    }

    /// The number of dimensions.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Folds in a batch of rows (row-major, `dim` columns), with the parallel-variance formula.
    pub fn update(&mut self, rows: &[f32]) {
        let dim = self.dim();
        let n = rows.len() / dim;
        if n == 0 {
            return;
        }
        let mut mean = vec![0.0f64; dim];
        for row in rows.chunks_exact(dim) {
            for (m, &x) in mean.iter_mut().zip(row) {
                *m += x as f64;
            }
        }
        mean.iter_mut().for_each(|m| *m /= n as f64);
        let mut var = vec![0.0f64; dim];
        for row in rows.chunks_exact(dim) {
            for ((v, &x), m) in var.iter_mut().zip(row).zip(&mean) {
                *v += (x as f64 - m).powi(2);
            }
        }
        var.iter_mut().for_each(|v| *v /= n as f64);
        let (count, batch) = (self.count, n as f64);
        let total = count + batch;
        for d in 0..dim {
            let delta = mean[d] - self.mean[d];
            let m2 = self.var[d] * count + var[d] * batch + delta * delta * count * batch / total;
            self.mean[d] += delta * batch / total;
            self.var[d] = m2 / total;
        }
        self.count = total;
    }

    /// The divisor of [`RunningMeanStd::normalize`] per dimension, max(sqrt(var + eps), min_std).
    pub fn std(&self) -> Vec<f64> {
        self.var
            .iter()
            .map(|v| (v + 1e-8).sqrt().max(self.min_std))
            .collect()
    }

    /// `clip((x - mean) / max(sqrt(var + eps), min_std), -clip, clip)`, row by row, in place.
    pub fn normalize(&self, rows: &mut [f32], clip: f32) {
        let dim = self.dim();
        let scale: Vec<f64> = self.std().iter().map(|s| 1.0 / s).collect();
        for row in rows.chunks_exact_mut(dim) {
            for ((x, m), s) in row.iter_mut().zip(&self.mean).zip(&scale) {
                *x = (((*x as f64 - m) * s) as f32).clamp(-clip, clip);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batches_agree_with_the_whole() {
        let data: Vec<f32> = (0..60)
            .map(|i| ((i * 37) % 17) as f32 * 0.5 - (i % 2) as f32)
            .collect();
        let mut whole = RunningMeanStd::new(3);
        whole.update(&data);
        let mut parts = RunningMeanStd::new(3);
        parts.update(&data[..21]);
        parts.update(&data[21..]);
        for d in 0..3 {
            assert!((whole.mean[d] - parts.mean[d]).abs() < 1e-9);
            assert!((whole.var[d] - parts.var[d]).abs() < 1e-9);
        }
        // Direct statistics of column 0.
        let col: Vec<f64> = data.chunks(3).map(|r| r[0] as f64).collect();
        let mean = col.iter().sum::<f64>() / col.len() as f64;
        assert!(
            (whole.mean[0] - mean).abs() < 1e-4,
            "only the tiny prior count differs"
        );
    }

    #[test]
    fn normalize_standardises_and_clips() {
        let mut rms = RunningMeanStd::new(1);
        rms.update(&[1.0, 3.0]);
        let mut x = [3.0f32, 1.0, 1000.0];
        rms.normalize(&mut x, 5.0);
        assert!((x[0] - 1.0).abs() < 1e-3 && (x[1] + 1.0).abs() < 1e-3);
        assert_eq!(x[2], 5.0);
    }

    #[test]
    fn the_std_floor_bounds_the_scale_of_near_constant_dimensions() {
        // Column 0 varies (std 1), column 1 hardly (std 0.001).
        let rows: Vec<f32> = (0..1000)
            .flat_map(|i| {
                let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
                [sign, 0.001 * sign]
            })
            .collect();
        let mut free = RunningMeanStd::new(2);
        free.update(&rows);
        let mut floored = RunningMeanStd::with_min_std(2, 0.1);
        floored.update(&rows);
        let (mut a, mut b) = ([1.0f32, 0.001], [1.0f32, 0.001]);
        free.normalize(&mut a, f32::INFINITY);
        floored.normalize(&mut b, f32::INFINITY);
        assert!(
            (a[0] - 1.0).abs() < 1e-3 && (b[0] - 1.0).abs() < 1e-3,
            "{a:?} {b:?}"
        );
        assert!((a[1] - 1.0).abs() < 0.1, "unfloored: one std {}", a[1]);
        assert!(
            (b[1] - 0.01).abs() < 1e-3,
            "floored: 0.001 / 0.1 = {}",
            b[1]
        );
        // The floor travels with the saved state; old states without it read as no floor.
        let text = serde_json::to_string(&floored).unwrap();
        assert_eq!(
            serde_json::from_str::<RunningMeanStd>(&text).unwrap(),
            floored
        );
        let old = r#"{"mean":[0.0],"var":[1.0],"count":1.0}"#;
        assert_eq!(
            serde_json::from_str::<RunningMeanStd>(old).unwrap().min_std,
            0.0
        );
    }
}
