//! CSV metrics files: a header from the first row's keys, one line per row, appended to on resume.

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
