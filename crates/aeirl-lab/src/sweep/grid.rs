//! A sweep file's grid: its axes, flattened, and the runs they expand to.

use aeirl_train::config::ConfigSources;
use anyhow::{Result, bail, ensure};
use std::path::PathBuf;

/// One run of a sweep.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// The run folder's name: the axis values, in axis order.
    pub name: String,
    /// The config layers of the run.
    pub layers: ConfigSources,
    /// (axis, value) of each grid axis, in axis order (written to the run's `run.json`).
    pub axes: Vec<(String, String)>,
}

/// The leaves of a (possibly nested) table as (dotted key, value), in file order.
fn leaves<'a>(prefix: &str, t: &'a toml::Table, out: &mut Vec<(String, &'a toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(inner) => leaves(&key, inner, out),
            other => out.push((key, other)),
        }
    }
}

/// A sweep file's axes, as (dotted key, values), in file order; nested tables flattened.
fn axes(grid: &toml::Table) -> Result<Vec<(String, Vec<toml::Value>)>> {
    let mut flat = Vec::new();
    leaves("", grid, &mut flat);
    ensure!(!flat.is_empty(), "the sweep's [grid] has no axes");
    flat.into_iter()
        .map(|(key, v)| match v {
            toml::Value::Array(values) => {
                ensure!(!values.is_empty(), "sweep axis `{key}` has no values");
                Ok((key, values.clone()))
            }
            other => bail!("sweep axis `{key}` must be a list of values, not {other}"),
        })
        .collect()
}

/// Dotted `key=value` overrides of a (possibly nested) table.
fn sets(t: &toml::Table) -> Vec<String> {
    let mut flat = Vec::new();
    leaves("", t, &mut flat);
    flat.into_iter()
        .map(|(key, v)| format!("{key}={}", value_text(v)))
        .collect()
}

fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The runs of a grid: the cartesian product of its axes, the first axis varying slowest.
pub fn expand(grid: &toml::Table, shared: &toml::Table) -> Result<Vec<RunSpec>> {
    let axes = axes(grid)?;
    let shared_sets = sets(shared);
    let total: usize = axes.iter().map(|(_, v)| v.len()).product();
    let mut runs = Vec::with_capacity(total);
    for index in 0..total {
        let mut rest = index;
        let mut picks = Vec::with_capacity(axes.len());
        for (key, values) in axes.iter().rev() {
            picks.push((key.as_str(), &values[rest % values.len()]));
            rest /= values.len();
        }
        picks.reverse();
        let mut layers = ConfigSources {
            sets: shared_sets.clone(),
            ..ConfigSources::standard()
        };
        let mut name = Vec::new();
        let mut chosen = Vec::new();
        for (key, value) in picks {
            let text = value_text(value);
            chosen.push((key.to_string(), text.clone()));
            match key {
                "algo" => layers.algo = Some(text.clone()),
                "env" => layers.task = Some(text.clone()),
                "noise" if text == "clean" => {}
                "noise" => layers
                    .files
                    .push(PathBuf::from(format!("noise/{text}.toml"))),
                "profile" if text == "none" => {}
                "profile" => layers
                    .files
                    .push(PathBuf::from(format!("profile/{text}.toml"))),
                "seed" => layers.sets.push(format!("seed={text}")),
                other => layers.sets.push(format!("{other}={text}")),
            }
            name.push(match key {
                "algo" | "env" | "noise" => text,
                "profile" => format!("profile={text}"),
                "seed" => format!("s{text}"),
                other => format!("{}={text}", other.rsplit('.').next().unwrap_or(other)),
            });
        }
        let name: String = name
            .join("-")
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "-_.=".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        // `{axis}` in a value (of `[set]` or of another axis) is this run's value of that axis,
        // e.g. `reward.run = "runs/sweeps/sources/aeirl-ant-clean-s{seed}"`.
        for set in layers.sets.iter_mut() {
            for (axis, text) in &chosen {
                let short = axis.rsplit('.').next().unwrap_or(axis);
                for key in [axis.as_str(), short] {
                    *set = set.replace(&format!("{{{key}}}"), text);
                }
            }
        }
        if runs.iter().any(|r: &RunSpec| r.name == name) {
            bail!(
                "the grid holds the run `{name}` twice (an axis lists a value twice?): each run needs its own folder"
            );
        }
        runs.push(RunSpec {
            name,
            layers,
            axes: chosen,
        });
    }
    Ok(runs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_expand_in_order_with_nested_keys() {
        let grid: toml::Table = toml::from_str(
            r#"
            algo = ["aeirl", "gail"]
            noise = ["clean", "paper"]
            seed = [0, 1]
            [train]
            total_steps = [1000, 2000]
            "#,
        )
        .unwrap();
        let shared: toml::Table = toml::from_str("[optimizer]\nmax_kl = 0.02\n").unwrap();
        let runs = expand(&grid, &shared).unwrap();
        assert_eq!(runs.len(), 16);
        assert_eq!(runs[0].name, "aeirl-clean-s0-total_steps=1000");
        assert_eq!(runs[1].name, "aeirl-clean-s0-total_steps=2000");
        assert_eq!(runs[15].name, "gail-paper-s1-total_steps=2000");
        let r = &runs[15];
        assert_eq!(r.layers.algo.as_deref(), Some("gail"));
        assert_eq!(r.layers.files, vec![PathBuf::from("noise/paper.toml")]);
        assert_eq!(
            r.layers.sets,
            vec!["optimizer.max_kl=0.02", "seed=1", "train.total_steps=2000"]
        );
        assert!(runs[0].layers.files.is_empty(), "clean adds no layer");
        let names: std::collections::BTreeSet<_> = runs.iter().map(|r| &r.name).collect();
        assert_eq!(names.len(), 16, "names are unique");
    }
    #[test]
    fn a_value_naming_an_axis_in_braces_gets_the_runs_value_of_it() {
        let grid: toml::Table = toml::from_str(
            r#"
            env = ["ant", "ant_disabled"]
            seed = [10, 11]
            "reward.run" = ["runs/src/aeirl-ant-clean-s{seed}"]
            "#,
        )
        .unwrap();
        let shared: toml::Table = toml::from_str("note = \"{env}-{seed}\"").unwrap();
        let runs = expand(&grid, &shared).unwrap();
        assert_eq!(runs.len(), 4);
        assert_eq!(
            runs[3].layers.sets,
            vec![
                "note=ant_disabled-11",
                "seed=11",
                "reward.run=runs/src/aeirl-ant-clean-s11"
            ]
        );
    }

    #[test]
    fn bad_grids_are_refused() {
        let bad: toml::Table = toml::from_str("seed = 3").unwrap();
        assert!(
            expand(&bad, &toml::Table::new())
                .unwrap_err()
                .to_string()
                .contains("list")
        );
        let empty: toml::Table = toml::from_str("seed = []").unwrap();
        assert!(
            expand(&empty, &toml::Table::new())
                .unwrap_err()
                .to_string()
                .contains("no values")
        );
        assert!(expand(&toml::Table::new(), &toml::Table::new()).is_err());
    }
}
