//! Conjugate gradients for `A x = b` with A symmetric positive definite, given only `x -> A x`.

/// Runs at most `iters` iterations from x = 0 (stops early when the residual is below `tol`).
pub fn conjugate_gradient(
    mut apply: impl FnMut(&[f32]) -> Vec<f32>,
    b: &[f32],
    iters: usize,
    tol: f64,
) -> Vec<f32> {
    let mut x = vec![0.0f32; b.len()];
    let mut r = b.to_vec();
    let mut p = b.to_vec();
    let mut rr = dot(&r, &r);
    for _ in 0..iters {
        if rr < tol {
            break;
        }
        let ap = apply(&p);
        let alpha = rr / dot(&p, &ap);
        for i in 0..x.len() {
            x[i] += (alpha * p[i] as f64) as f32;
            r[i] -= (alpha * ap[i] as f64) as f32;
        }
        let rr_new = dot(&r, &r);
        let beta = rr_new / rr;
        for i in 0..p.len() {
            p[i] = (r[i] as f64 + beta * p[i] as f64) as f32;
        }
        rr = rr_new;
    }
    x
}

pub fn dot(a: &[f32], b: &[f32]) -> f64 {
    a.iter().zip(b).map(|(&x, &y)| x as f64 * y as f64).sum()
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops mirror the elimination formulas
mod tests {
    use super::*;

    #[test]
    fn matches_a_direct_solve() {
        // A = M^T M + 0.1 I (SPD), 6x6.
        let n = 6;
        let m: Vec<f64> = (0..n * n)
            .map(|i| ((i * 7919 % 23) as f64 / 23.0) - 0.4)
            .collect();
        let mut a = vec![0.0f64; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] = (0..n).map(|k| m[k * n + i] * m[k * n + j]).sum::<f64>()
                    + if i == j { 0.1 } else { 0.0 };
            }
        }
        let b: Vec<f32> = (0..n).map(|i| i as f32 - 2.5).collect();
        let apply = |v: &[f32]| -> Vec<f32> {
            (0..n)
                .map(|i| (0..n).map(|j| a[i * n + j] * v[j] as f64).sum::<f64>() as f32)
                .collect()
        };
        let x = conjugate_gradient(apply, &b, 50, 1e-20);
        // Gaussian elimination on [A | b].
        let mut aug: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let mut row = a[i * n..(i + 1) * n].to_vec();
                row.push(b[i] as f64);
                row
            })
            .collect();
        for c in 0..n {
            let pivot = (c..n)
                .max_by(|&x, &y| aug[x][c].abs().total_cmp(&aug[y][c].abs()))
                .unwrap();
            aug.swap(c, pivot);
            for r in 0..n {
                if r != c {
                    let f = aug[r][c] / aug[c][c];
                    for k in c..=n {
                        aug[r][k] -= f * aug[c][k];
                    }
                }
            }
        }
        for i in 0..n {
            let direct = aug[i][n] / aug[i][i];
            assert!(
                (x[i] as f64 - direct).abs() < 1e-3 * direct.abs().max(1.0),
                "{i}: {} vs {direct}",
                x[i]
            );
        }
        // Exact arithmetic converges in n iterations; 10 (the TRPO default) is plenty here.
        let ten = conjugate_gradient(apply, &b, 10, 1e-20);
        assert!(ten.iter().zip(&x).all(|(p, q)| (p - q).abs() < 1e-3));
    }
}
