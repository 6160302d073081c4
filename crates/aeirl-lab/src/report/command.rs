//! The report's command line as its README quotes it: run folders picked one by one (a shell glob's
//! expansion, such as `docs/results/runs/humanoid/gail-humanoid-*`) are written back in shell brace
//! form, so the line stays short and still runs as it is.

/// The arguments, with each stretch of consecutive paths in one parent folder written as
/// `parent/{a,b}`, and inside that each stretch of names that differ only in their trailing digits
/// as `stem{0,1,2}`: bash expands the result to the same arguments in the same order.
pub fn braced(args: &[String]) -> Vec<String> {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    factor(&args, split_path, |names| {
        factor(names, split_digits, |tails| {
            tails.iter().map(|t| t.to_string()).collect()
        })
    })
}

/// Each stretch of consecutive items that `split` cuts into the same head, as `head{t1,t2}` (or
/// `head t1` for a stretch of one), the tails written by `inner`; items `split` leaves whole stay
/// as they are.
fn factor<'a>(
    items: &[&'a str],
    split: fn(&'a str) -> Option<(&'a str, &'a str)>,
    inner: impl Fn(&[&'a str]) -> Vec<String>,
) -> Vec<String> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < items.len() {
        let Some((head, _)) = split(items[i]) else {
            out.push(items[i].to_string());
            i += 1;
            continue;
        };
        let mut tails = Vec::new();
        while let Some((h, tail)) = items.get(i).and_then(|item| split(item)) {
            if h != head {
                break;
            }
            tails.push(tail);
            i += 1;
        }
        match inner(&tails).as_slice() {
            [one] => out.push(format!("{head}{one}")),
            many => out.push(format!("{head}{{{}}}", many.join(","))),
        }
    }
    out
}

/// `("parent/", name)` for a path that brace form can carry: an argument that is no option and
/// whose parent and name have no shell-special characters.
fn split_path(arg: &str) -> Option<(&str, &str)> {
    let cut = arg.rfind('/')?;
    let (parent, name) = (&arg[..cut], &arg[cut + 1..]);
    let plain = |s: &str| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.=/".contains(c))
    };
    (!arg.starts_with('-') && plain(parent) && plain(name)).then(|| arg.split_at(cut + 1))
}

/// `(stem, trailing digits)` for a name that ends in digits.
fn split_digits(name: &str) -> Option<(&str, &str)> {
    let digits = name.len() - name.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    (digits > 0).then(|| name.split_at(name.len() - digits))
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
        // One stem in one folder needs no outer braces (bash would keep `{a-s{0,1}}`'s outer pair).
        let args = strings(&["r/a-s0", "r/a-s1"]);
        assert_eq!(braced(&args), strings(&["r/a-s{0,1}"]));
    }
}
