//! Progress bars on stderr (indicatif hides them when stderr is not a terminal).

/// A bar of `len` steps named `what`.
pub fn bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg:>12} [{elapsed_precise}] {wide_bar} {pos}/{len} ({eta} left) {prefix}",
        )
        .expect("valid template"),
    );
    bar.set_message(what.to_string());
    bar
}
