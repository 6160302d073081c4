//! CSV metrics files: a header from the first row's keys, one line per row, appended to on resume;
//! and reading columns back.

use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

pub struct CsvLog {
    path: PathBuf,
    columns: Option<Vec<String>>,
    file: File,
}

impl CsvLog {
    /// Opens `path`; with `append`, keeps its rows (and its columns), else starts it afresh.
    pub fn open(path: &Path, append: bool) -> Result<Self> {
        let columns = if append && path.is_file() {
            let f = File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
            BufReader::new(f)
                .lines()
                .next()
                .transpose()?
                .map(|header| header.split(',').map(str::to_owned).collect())
        } else {
            None
        };
        let file = OpenOptions::new()
            .create(true)
            .write(true)
            .append(append)
            .truncate(!append)
            .open(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            columns,
            file,
        })
    }

    /// Writes one row; the first row fixes the columns (a later row's unknown keys are dropped,
    /// missing ones left empty).
    pub fn write(&mut self, row: &BTreeMap<String, f64>) -> Result<()> {
        if self.columns.is_none() {
            let columns: Vec<String> = row.keys().cloned().collect();
            writeln!(self.file, "{}", columns.join(","))?;
            self.columns = Some(columns);
        }
        let line: Vec<String> = self
            .columns
            .as_ref()
            .expect("set above")
            .iter()
            .map(|c| row.get(c).map(|v| format!("{v}")).unwrap_or_default())
            .collect();
        writeln!(self.file, "{}", line.join(","))
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        self.file.flush()?;
        Ok(())
    }
}

/// The named columns of a CSV file, row by row, keeping the rows where every one of them parses as a
/// number. A missing column is an error naming the file.
pub fn read_columns(file: &Path, names: &[&str]) -> Result<Vec<Vec<f64>>> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let index: Vec<usize> = names
        .iter()
        .map(|name| {
            header
                .iter()
                .position(|h| h == name)
                .with_context(|| format!("{} has no column {name}", file.display()))
        })
        .collect::<Result<_>>()?;
    Ok(lines
        .filter_map(|line| {
            let fields: Vec<&str> = line.split(',').collect();
            index
                .iter()
                .map(|&i| fields.get(i).and_then(|f| f.parse::<f64>().ok()))
                .collect::<Option<Vec<f64>>>()
        })
        .collect())
}

/// (env_steps, eval/return_mean) of every row of a run's `eval.csv`.
pub fn evaluations(file: &Path) -> Result<Vec<(u64, f64)>> {
    Ok(read_columns(file, &["env_steps", "eval/return_mean"])?
        .into_iter()
        .map(|row| (row[0] as u64, row[1]))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_read_back_and_rows_with_gaps_are_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("m.csv");
        std::fs::write(&file, "a,b,c\n1,2,3\n4,,6\n7,8,9\n").unwrap();
        assert_eq!(
            read_columns(&file, &["c", "b"]).unwrap(),
            vec![vec![3.0, 2.0], vec![9.0, 8.0]]
        );
        let err = read_columns(&file, &["d"]).unwrap_err().to_string();
        assert!(err.contains("no column d"), "{err}");
    }
}
