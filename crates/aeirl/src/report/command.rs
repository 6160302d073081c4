//! The report's command line as its README quotes it: run folders picked one by one (a shell glob's
//! expansion, such as `docs/results/runs/humanoid/gail-humanoid-*`) are written back in shell brace
//! form, so the line stays short and still runs as it is.

/// The arguments, with each stretch of consecutive paths in one parent folder written as
/// `parent/{a,b}`, and inside that each stretch of names that differ only in their trailing digits
/// as `stem{0,1,2}`: bash expands the result to the same arguments in the same order.
pub fn braced(args: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < args.len() {
        let Some((parent, _)) = split_path(&args[i]) else {
            out.push(args[i].clone());
            i += 1;
            continue;
        };
        let mut names = Vec::new();
        while let Some((p, name)) = args.get(i).and_then(|a| split_path(a)) {
            if p != parent {
                break;
            }
            names.push(name);
            i += 1;
        }
        if names.len() == 1 {
            out.push(format!("{parent}/{}", names[0]));
        } else {
            out.push(format!("{parent}/{{{}}}", by_stem(&names).join(",")));
        }
    }
    out
}

/// `(parent, name)` for a path that brace form can carry: an argument that is no option and whose
/// name has no shell-special characters.
fn split_path(arg: &str) -> Option<(&str, &str)> {
    let (parent, name) = arg.rsplit_once('/')?;
    let plain = |s: &str| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.=/".contains(c))
    };
    (!arg.starts_with('-') && plain(parent) && plain(name)).then_some((parent, name))
}

/// `(stem, trailing digits)` for a name that ends in digits.
fn stem(name: &str) -> Option<(&str, &str)> {
    let digits = name.len() - name.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    (digits > 0).then(|| name.split_at(name.len() - digits))
}

/// Consecutive names sharing a stem and ending in digits become `stem{d1,d2}`.
fn by_stem(names: &[&str]) -> Vec<String> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < names.len() {
        let Some((s, _)) = stem(names[i]) else {
            out.push(names[i].to_string());
            i += 1;
            continue;
        };
        let mut tails = Vec::new();
        while let Some((t_stem, tail)) = names.get(i).and_then(|n| stem(n)) {
            if t_stem != s {
                break;
            }
            tails.push(tail);
            i += 1;
        }
        if tails.len() == 1 {
            out.push(format!("{s}{}", tails[0]));
        } else {
            out.push(format!("{s}{{{}}}", tails.join(",")));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::braced;

    fn strings(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn a_globs_expansion_is_written_back_in_brace_form() {
        let args = strings(&[
            "report",
            "docs/results/runs/core",
            "docs/results/runs/humanoid/gail-humanoid-clean-s0",
            "docs/results/runs/humanoid/gail-humanoid-clean-s1",
            "docs/results/runs/humanoid/gail-humanoid-paper-s0",
            "docs/results/runs/humanoid/pwil-humanoid-clean-s3",
            "--rename",
            "aeirl-paper=aeirl",
            "--out",
            "docs/results",
        ]);
        assert_eq!(
            braced(&args),
            strings(&[
                "report",
                "docs/results/runs/core",
                "docs/results/runs/humanoid/{gail-humanoid-clean-s{0,1},gail-humanoid-paper-s0,pwil-humanoid-clean-s3}",
                "--rename",
                "aeirl-paper=aeirl",
                "--out",
                "docs/results",
            ])
        );
    }

    #[test]
    fn paths_brace_form_cannot_carry_stay_as_they_are() {
        let args = strings(&["runs/a b/x", "runs/a b/y", "runs/{x}", "runs/{y}", "/abs"]);
        assert_eq!(braced(&args), args);
        // Different parents are not merged; names without digits are not stemmed.
        let args = strings(&["a/x1", "b/x2", "a/run", "a/run"]);
        assert_eq!(braced(&args), strings(&["a/x1", "b/x2", "a/{run,run}"]));
    }
}
