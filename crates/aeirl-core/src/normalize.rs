//! Running mean and variance of vectors (OpenAI baselines' `RunningMeanStd`), for normalising
//! network inputs.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunningMeanStd {
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    pub count: f64,
}

impl RunningMeanStd {
    pub fn new(dim: usize) -> Self {
        Self {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            // A tiny prior count, as in baselines, so the first batch dominates.
            count: 1e-4,
        }
    }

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

    /// `clip((x - mean) / sqrt(var + eps), -clip, clip)`, row by row, in place.
    pub fn normalize(&self, rows: &mut [f32], clip: f32) {
        let dim = self.dim();
        let scale: Vec<f64> = self.var.iter().map(|v| 1.0 / (v + 1e-8).sqrt()).collect();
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
}
