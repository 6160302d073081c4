//! The results block a README quotes (`aeirl report ... --readme README.md`): one row per method,
//! its seeds, its tasks, the IQM of its scaled score clean and noisy with 95% intervals, and on Hopper
//! (clean) how many seeds reach the time-to-score target and the median env steps they take. It is
//! written between two marker lines, the first naming the command that wrote it, so that a test can
//! run that command again over the committed summaries and compare.

use super::intervals::Iqm;
use super::speed::Reach;
use super::tables::{PaperTable, paper_scaled};
use anyhow::{Result, bail};
use std::collections::BTreeMap;

/// The first line of a block starts with this, then the command, then [`BEGIN_TAIL`].
pub const BEGIN: &str = "<!-- results block: written by `";
pub const BEGIN_TAIL: &str = "`; do not edit by hand -->";
pub const END: &str = "<!-- end of results block -->";

/// The command recorded in a block's first line (`aeirl report ...`), if `text` has a block.
pub fn recorded_command(text: &str) -> Option<&str> {
    let start = text.find(BEGIN)? + BEGIN.len();
    let end = text[start..].find(BEGIN_TAIL)? + start;
    Some(&text[start..end])
}

fn interval(iqm: Option<&Iqm>) -> String {
    iqm.map_or("-".to_string(), |i| {
        format!(
            "{:.3} [{:.3}, {:.3}]",
            i.estimate.point, i.estimate.low, i.estimate.high
        )
    })
}

/// What a results block is made from.
pub struct Inputs<'a> {
    /// The command that writes it.
    pub command: &'a str,
    pub iqms: &'a [Iqm],
    /// The task group the IQMs are taken over (None: each method's own tasks).
    pub group: Option<usize>,
    /// Each method's seed label.
    pub seeds: &'a BTreeMap<String, String>,
    /// The clean time-to-score cells.
    pub hopper: &'a BTreeMap<(String, String), Reach>,
    pub target: f64,
    /// The paper's tables, for a line with its methods' mean scaled scores over the same tasks.
    pub paper: Option<&'a PaperTable>,
}

/// The block's text, first marker to last.
pub fn block(inputs: &Inputs) -> String {
    let Inputs {
        command,
        iqms,
        group,
        seeds,
        hopper,
        target,
        paper,
    } = *inputs;
    let pick = |noisy: bool, method: &str| {
        iqms.iter()
            .find(|i| i.noisy == noisy && i.group == group && i.method == method)
    };
    let mut methods: Vec<&str> = iqms
        .iter()
        .filter(|i| i.group == group)
        .map(|i| i.method.as_str())
        .collect();
    methods.sort_unstable();
    methods.dedup();
    let mut s = format!(
        "{BEGIN}{command}{BEGIN_TAIL}\n| method | seeds | tasks | runs clean / noisy | IQM clean [95% CI] | IQM noisy [95% CI] | Hopper clean: seeds reaching {target} of the expert, median env steps |\n|---|---|---|---|---|---|---|\n"
    );
    for m in methods {
        let (clean, noisy) = (pick(false, m), pick(true, m));
        let tasks = clean
            .or(noisy)
            .map(|i| i.tasks.join(", "))
            .unwrap_or_default();
        let reach =
            hopper
                .get(&(m.to_string(), "hopper".to_string()))
                .map_or("-".to_string(), |r| match r.median_steps {
                    Some(steps) => format!("{} of {}, {steps:.0}", r.reached, r.seeds),
                    None => format!("{} of {}", r.reached, r.seeds),
                });
        let runs = |i: Option<&Iqm>| i.map_or("-".to_string(), |i| i.runs.to_string());
        s.push_str(&format!(
            "| {m} | {} | {tasks} | {} / {} | {} | {} | {reach} |\n",
            seeds.get(m).map_or("-", String::as_str),
            runs(clean),
            runs(noisy),
            interval(clean),
            interval(noisy),
        ));
    }
    // The paper's own numbers for the methods it has, over each method's tasks here.
    if let Some(paper) = paper {
        let mut lines = Vec::new();
        for i in iqms.iter().filter(|i| i.group == group && !i.noisy) {
            let (Some(clean), Some(noisy)) = (
                paper_scaled(paper, "clean", &i.method, &i.tasks),
                paper_scaled(paper, "noisy", &i.method, &i.tasks),
            ) else {
                continue;
            };
            lines.push(format!(
                "{}: {clean:.3} clean, {noisy:.3} noisy over {}",
                i.method,
                i.tasks.join(", ")
            ));
        }
        if !lines.is_empty() {
            s.push_str(&format!(
                "\nThe paper's mean scaled scores (its Tables 1 and 2; a mean over tasks, not an IQM): {}.\n",
                lines.join("; ")
            ));
        }
    }
    s.push_str(END);
    s
}

/// `text` with its block replaced by `block`; an error if `text` has no (whole) block.
pub fn replace(text: &str, block: &str) -> Result<String> {
    let (Some(start), Some(end)) = (text.find(BEGIN), text.find(END)) else {
        bail!(
            "no results block to replace: put two lines, `{BEGIN}{BEGIN_TAIL}` and `{END}`, where it goes"
        );
    };
    if end < start {
        bail!("the results block's end marker comes before its start");
    }
    Ok(format!(
        "{}{block}{}",
        &text[..start],
        &text[end + END.len()..]
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::aggregate::Estimate;

    #[test]
    fn the_block_holds_each_methods_iqms_and_hopper_reach_and_replaces_itself() {
        let iqm = |noisy: bool, method: &str, point: f64| Iqm {
            noisy,
            group: Some(0),
            method: method.into(),
            tasks: vec!["hopper".into(), "ant".into()],
            runs: 20,
            estimate: Estimate {
                point,
                low: point - 0.05,
                high: point + 0.01,
            },
        };
        let iqms = [
            iqm(false, "aeirl", 0.95),
            iqm(true, "aeirl", 0.8),
            iqm(false, "gail", 0.9),
        ];
        let seeds = BTreeMap::from([("aeirl".to_string(), "evaluation seeds 10-19".to_string())]);
        let hopper = BTreeMap::from([(
            ("aeirl".to_string(), "hopper".to_string()),
            Reach {
                seeds: 10,
                reached: 9,
                median_steps: Some(227328.0),
                median_seconds: Some(56.0),
            },
        )]);
        let mut paper = PaperTable::new();
        for (setting, task, ret) in [
            ("clean", "hopper", 2000.0),
            ("noisy", "hopper", 1000.0),
            ("clean", "ant", 2000.0),
            ("noisy", "ant", 1000.0),
        ] {
            paper.insert((setting.into(), "aeirl".into(), task.into()), ret);
            paper.insert(("clean".into(), "Random".into(), task.into()), 0.0);
            paper.insert(("clean".into(), "Expert".into(), task.into()), 2000.0);
        }
        let inputs = Inputs {
            command: "aeirl report runs",
            iqms: &iqms,
            group: Some(0),
            seeds: &seeds,
            hopper: &hopper,
            target: 0.9,
            paper: Some(&paper),
        };
        let b = block(&inputs);
        assert!(
            b.starts_with("<!-- results block: written by `aeirl report runs`"),
            "{b}"
        );
        assert!(
            b.contains("| aeirl | evaluation seeds 10-19 | hopper, ant | 20 / 20 | 0.950 [0.900, 0.960] | 0.800 [0.750, 0.810] | 9 of 10, 227328 |"),
            "{b}"
        );
        assert!(
            b.contains("| gail | - | hopper, ant | 20 / - | 0.900 [0.850, 0.910] | - | - |"),
            "{b}"
        );
        assert!(
            b.contains("(its Tables 1 and 2; a mean over tasks, not an IQM): aeirl: 1.000 clean, 0.500 noisy over hopper, ant.\n"),
            "{b}"
        );
        assert!(b.ends_with(END));
        assert_eq!(recorded_command(&b), Some("aeirl report runs"));
        // Another group has no rows here.
        let other_group = Inputs {
            group: None,
            ..inputs
        };
        assert!(!block(&other_group).contains("| aeirl |"));
        let readme = format!("# x\n\nbefore\n{BEGIN}old{BEGIN_TAIL}\nold table\n{END}\nafter\n");
        let new = replace(&readme, &b).unwrap();
        assert_eq!(new, format!("# x\n\nbefore\n{b}\nafter\n"));
        assert_eq!(
            replace(&new, &b).unwrap(),
            new,
            "replacing again changes nothing"
        );
        assert!(
            replace("# no block\n", &b)
                .unwrap_err()
                .to_string()
                .contains("no results block")
        );
    }
}
