//! The report's aggregate statistics against the `rliable` package itself (pinned, in a virtual
//! environment made from PyPI the first time): on the same score matrices, every point estimate
//! (IQM, median, mean, optimality gap, probability of improvement, performance profile, IQM curve)
//! agrees to 1e-9, and every 95% interval to within what two independent bootstraps of that many
//! resamples differ by.

mod common;
use aeirl_lab::report::aggregate;

/// rliable 1.2.0 and what it imports, at versions that work together.
const RLIABLE: [&str; 9] = [
    "rliable==1.2.0",
    "arch==7.2.0",
    "numpy==2.2.6",
    "scipy==1.15.3",
    "pandas==2.2.3",
    "statsmodels==0.14.4",
    "seaborn==0.13.2",
    "matplotlib==3.11.2",
    "absl-py==2.5.1",
];

/// A fixed score matrix, `tasks` x `runs`, spread over [-0.2, 1.3] with repeated values (ties).
fn scores(tasks: usize, runs: usize, salt: u64) -> Vec<Vec<f64>> {
    let mut state = salt
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..tasks)
        .map(|t| {
            (0..runs)
                .map(|_| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    let u = (state >> 33) as f64 / (1u64 << 31) as f64;
                    // Rounded to 0.05 so that runs tie within and across methods.
                    (((u * 1.5 - 0.2) + t as f64 * 0.03) * 20.0).round() / 20.0
                })
                .collect()
        })
        .collect()
}

const PYTHON: &str = r#"
import json, sys
import numpy as np
from rliable import library as rly, metrics
d = json.load(open(sys.argv[1]))
# rliable's layout: runs x tasks (x points)
x, y = np.array(d["x"]).T, np.array(d["y"]).T
curves = np.transpose(np.array(d["curves"]), (1, 0, 2))
taus = np.array(d["taus"])
np.random.seed(0)  # rliable's StratifiedBootstrap draws from numpy's global generator
agg = lambda s: np.array([metrics.aggregate_iqm(s), metrics.aggregate_median(s),
                          metrics.aggregate_mean(s), metrics.aggregate_optimality_gap(s)])
out = {}
p, ci = rly.get_interval_estimates({"x": x}, agg, reps=d["reps"])
out["aggregates"] = [p["x"].tolist(), ci["x"].tolist()]
p, ci = rly.get_interval_estimates({"xy": [x, y]}, metrics.probability_of_improvement,
                                   reps=d["poi_reps"])
out["improvement"] = [float(p["xy"]), np.ravel(ci["xy"]).tolist()]
p, ci = rly.create_performance_profile({"x": x}, taus, reps=d["reps"])
out["profile"] = [p["x"].tolist(), ci["x"].tolist()]
curve = lambda s: np.array([metrics.aggregate_iqm(s[..., k]) for k in range(s.shape[-1])])
p, ci = rly.get_interval_estimates({"x": curves}, curve, reps=d["reps"])
out["curve"] = [p["x"].tolist(), ci["x"].tolist()]
print(json.dumps(out))
"#;

/// `ours` within `tolerance` of rliable's. Two independent bootstraps of 20,000 resamples put a 95%
/// endpoint of these statistics about 0.001 apart (4,000 resamples: 0.003); the tolerances are
/// several times that, and far below what resampling runs without strata, or another percentile
/// rule, would move an endpoint by.
fn close(ours: f64, theirs: f64, tolerance: f64, what: &str) {
    assert!(
        (ours - theirs).abs() <= tolerance,
        "{what}: ours {ours}, rliable's {theirs} (tolerance {tolerance})"
    );
}

#[test]
fn the_reports_statistics_are_rliables() {
    let python = common::python_venv("rliable", &RLIABLE);
    let (x, y) = (scores(5, 10, 1), scores(5, 10, 2));
    let curves: Vec<Vec<Vec<f64>>> = (0..5)
        .map(|t| {
            (0..10)
                .map(|r| (0..4).map(|k| x[t][r] * (k + 1) as f64 / 4.0).collect())
                .collect()
        })
        .collect();
    let taus = [0.0, 0.25, 0.5, 0.9, 1.0];
    let (reps, poi_reps) = (20_000usize, 4_000usize);
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("scores.json");
    std::fs::write(
        &input,
        serde_json::json!({
            "x": x, "y": y, "curves": curves, "taus": taus, "reps": reps, "poi_reps": poi_reps
        })
        .to_string(),
    )
    .unwrap();
    let script = dir.path().join("check.py");
    std::fs::write(&script, PYTHON).unwrap();
    let o = std::process::Command::new(&python)
        .arg(&script)
        .arg(&input)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let theirs: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    let list =
        |v: &serde_json::Value| -> Vec<f64> { v.as_array().unwrap().iter().map(num).collect() };

    // IQM, median, mean, optimality gap.
    let ours = aggregate::bootstrap(
        &x,
        aggregate::aggregates,
        reps,
        &mut aggregate::generator("x"),
    );
    let (points, bounds) = (list(&theirs["aggregates"][0]), &theirs["aggregates"][1]);
    let (low, high) = (list(&bounds[0]), list(&bounds[1]));
    for (i, e) in ours.iter().enumerate() {
        let what = aggregate::METRICS[i];
        close(e.point, points[i], 1e-9, what);
        close(e.low, low[i], 0.01, &format!("{what} low"));
        close(e.high, high[i], 0.01, &format!("{what} high"));
    }
    // The probability of improvement of x over y.
    let e = aggregate::improvement(&x, &y, poi_reps, &mut aggregate::generator("xy"));
    let ci = list(&theirs["improvement"][1]);
    close(e.point, num(&theirs["improvement"][0]), 1e-9, "P(x > y)");
    close(e.low, ci[0], 0.02, "P(x > y) low");
    close(e.high, ci[1], 0.02, "P(x > y) high");
    // Performance profile: fractions move in steps of 1/50.
    let ours = aggregate::bootstrap(
        &x,
        |s| aggregate::profile(s, &taus),
        reps,
        &mut aggregate::generator("profile"),
    );
    let (points, bounds) = (list(&theirs["profile"][0]), &theirs["profile"][1]);
    let (low, high) = (list(&bounds[0]), list(&bounds[1]));
    for (i, e) in ours.iter().enumerate() {
        close(e.point, points[i], 1e-9, &format!("profile at {}", taus[i]));
        close(e.low, low[i], 0.021, &format!("profile low at {}", taus[i]));
        close(
            e.high,
            high[i],
            0.021,
            &format!("profile high at {}", taus[i]),
        );
    }
    // The IQM curve.
    let ours = aggregate::bootstrap(
        &curves,
        aggregate::iqm_curve,
        reps,
        &mut aggregate::generator("curve"),
    );
    let (points, bounds) = (list(&theirs["curve"][0]), &theirs["curve"][1]);
    let (low, high) = (list(&bounds[0]), list(&bounds[1]));
    for (k, e) in ours.iter().enumerate() {
        close(e.point, points[k], 1e-9, &format!("IQM curve at {k}"));
        close(e.low, low[k], 0.01, &format!("IQM curve low at {k}"));
        close(e.high, high[k], 0.01, &format!("IQM curve high at {k}"));
    }
}
