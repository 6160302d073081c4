//! The report README's generated parts: summary tables as Markdown, the analyses' figures.

use anyhow::Result;
use std::path::{Path, PathBuf};

/// A CSV file as a Markdown table.
fn csv_table(file: &Path) -> Result<String> {
    let text = std::fs::read_to_string(file)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let mut s = format!(
        "| {} |\n|{}\n",
        header.join(" | "),
        "---|".repeat(header.len())
    );
    for l in lines {
        s.push_str(&format!(
            "| {} |\n",
            l.split(',').map(readable).collect::<Vec<_>>().join(" | ")
        ));
    }
    Ok(s)
}

/// A table cell for reading: a fractional number to four significant digits, anything else as it is.
fn readable(cell: &str) -> String {
    let Ok(x) = cell.parse::<f64>() else {
        return cell.to_owned();
    };
    if cell.parse::<i64>().is_ok() || !x.is_finite() || x == 0.0 {
        return cell.to_owned();
    }
    significant(x, 4)
}

/// `x` to `digits` significant digits: fixed-point from 1e-3 up to 1e6, scientific outside; zero and
/// non-finite values as they print.
pub(super) fn significant(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor();
    let decimals = digits.saturating_sub(1);
    if !(-3.0..6.0).contains(&magnitude) {
        return format!("{x:.decimals$e}");
    }
    format!("{x:.*}", (decimals as f64 - magnitude).max(0.0) as usize)
}

/// The figures (`*.png`) and summary tables (`*-summary.csv`) of each folder under `analysis`, with
/// links relative to `out`.
pub(super) fn analyses(out: &Path) -> Result<String> {
    let dir = out.join("analysis");
    if !dir.is_dir() {
        return Ok(String::new());
    }
    let mut folders: Vec<PathBuf> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    folders.sort();
    let mut s = String::new();
    for f in folders {
        let name = f
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        s.push_str(&format!("### {name}\n\n"));
        let mut files: Vec<PathBuf> = std::fs::read_dir(&f)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        files.sort();
        for file in &files {
            let fname = file.file_name().unwrap_or_default().to_string_lossy();
            if fname.ends_with("-summary.csv") {
                s.push_str(&csv_table(file)?);
                s.push('\n');
            }
        }
        for file in &files {
            let fname = file.file_name().unwrap_or_default().to_string_lossy();
            if fname.ends_with(".png") {
                s.push_str(&format!("![{name} {fname}](analysis/{name}/{fname})\n\n"));
            }
        }
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_cells_read_to_four_significant_digits() {
        assert_eq!(readable("0.01713192098507924"), "0.01713");
        assert_eq!(readable("1.1443e0"), "1.144");
        assert_eq!(readable("-13.595870932098919"), "-13.60");
        assert_eq!(readable("3654.35"), "3654");
        assert_eq!(readable("0.00001234"), "1.234e-5");
        assert_eq!(readable("500"), "500");
        assert_eq!(readable("hopper clean"), "hopper clean");
        assert_eq!(
            readable("docs/results/runs/analysis/gail-hopper-clean-s0"),
            "docs/results/runs/analysis/gail-hopper-clean-s0"
        );
    }
}
