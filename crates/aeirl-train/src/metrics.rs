//! CSV metrics files: a header from the rows' keys (growing when a later row brings a new one), one
//! line per row, appended to on resume (after cutting the rows a resumed run redoes); and reading
//! columns back.

use crate::tensorboard::SharedEvents;
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

#[derive(Debug)]
pub struct CsvLog {
    path: PathBuf,
    columns: Option<Vec<String>>,
    file: File,
    /// Where every row also goes as TensorBoard scalars, and the column that is their step.
    mirror: Option<(SharedEvents, &'static str)>,
}

/// Columns that say where a row is, not what was measured: not sent to TensorBoard as scalars.
const POSITION_COLUMNS: [&str; 4] = ["env_steps", "iteration", "counted_steps", "bc/iteration"];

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
            mirror: None,
        })
    }

    /// Also writes every row into `events` as scalars at the step the row's `step` column holds.
    pub fn mirrored(mut self, events: Option<SharedEvents>, step: &'static str) -> Self {
        self.mirror = events.map(|e| (e, step));
        self
    }

    /// Opens the log of a resumed run for appending, after cutting it back to the checkpoint: only
    /// the rows whose `column` is at most `up_to` are kept (the rows after it are of the part the run
    /// redoes), and so is nothing of a partial last line (a run killed mid-write) or of a row whose
    /// field count is not the header's. Rewritten atomically; a missing file starts afresh.
    pub fn resume(path: &Path, column: &str, up_to: f64) -> Result<Self> {
        if path.is_file() {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            let kept = rows_up_to(&text, column, up_to)
                .with_context(|| format!("cannot resume {}", path.display()))?;
            let tmp = path.with_extension("csv.tmp");
            std::fs::write(&tmp, kept)
                .with_context(|| format!("cannot write {}", tmp.display()))?;
            std::fs::rename(&tmp, path)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        Self::open(path, true)
    }

    /// Writes one row. The first row sets the columns; a later row's new keys become new columns at
    /// the end (the file is rewritten once, earlier rows left empty there); missing keys are left
    /// empty.
    pub fn write(&mut self, row: &BTreeMap<String, f64>) -> Result<()> {
        match &self.columns {
            None => {
                let columns: Vec<String> = row.keys().cloned().collect();
                write_records(&mut self.file, std::iter::once(&columns))
                    .with_context(|| format!("cannot write {}", self.path.display()))?;
                self.columns = Some(columns);
            }
            Some(columns) => {
                let new: Vec<String> = row
                    .keys()
                    .filter(|k| !columns.contains(k))
                    .cloned()
                    .collect();
                if !new.is_empty() {
                    self.grow(new)?;
                }
            }
        }
        let line: Vec<String> = self
            .columns
            .as_ref()
            .expect("set above")
            .iter()
            .map(|c| row.get(c).map(|v| format!("{v}")).unwrap_or_default())
            .collect();
        write_records(&mut self.file, std::iter::once(&line))
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        if let Some((events, step)) = &self.mirror
            && let Some(&at) = row.get(*step)
        {
            let scalars = row
                .iter()
                .filter(|(k, _)| !POSITION_COLUMNS.contains(&k.as_str()))
                .map(|(k, v)| (k.as_str(), *v));
            events
                .lock()
                .expect("no panic while holding the event file")
                .scalars(at as u64, scalars)?;
        }
        Ok(())
    }

    /// Adds columns at the end: rewrites the file (atomically) with the wider header and every
    /// earlier row padded, then appends to it.
    fn grow(&mut self, new: Vec<String>) -> Result<()> {
        self.file.flush()?;
        let (_, rows) = read_records(&self.path)?;
        let columns = self.columns.as_mut().expect("grown after the header");
        columns.extend(new.iter().cloned());
        let width = columns.len();
        let padded = rows.into_iter().map(|mut r| {
            r.resize(width, String::new());
            r
        });
        let tmp = self.path.with_extension("csv.tmp");
        let mut out =
            File::create(&tmp).with_context(|| format!("cannot write {}", tmp.display()))?;
        write_records(&mut out, std::iter::once(columns.clone()).chain(padded))
            .with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, &self.path)
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        self.file = OpenOptions::new()
            .append(true)
            .open(&self.path)
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        Ok(())
    }
}

/// Writes `records` as CSV lines (quoted where a field needs it) and flushes them.
fn write_records<R: AsRef<[String]>>(
    out: &mut File,
    records: impl IntoIterator<Item = R>,
) -> Result<()> {
    let mut w = csv::WriterBuilder::new().flexible(true).from_writer(out);
    for r in records {
        w.write_record(r.as_ref())?;
    }
    w.flush()?;
    Ok(())
}

/// The header and the rows of a CSV file (rows of any width).
fn read_records(file: &Path) -> Result<(Vec<String>, Vec<Vec<String>>)> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    parse(&text).with_context(|| format!("{} is not CSV", file.display()))
}

fn parse(text: &str) -> Result<(Vec<String>, Vec<Vec<String>>)> {
    let mut r = csv::ReaderBuilder::new()
        .flexible(true)
        .has_headers(false)
        .from_reader(text.as_bytes());
    let mut records = r.records();
    let header = match records.next() {
        Some(h) => h?.iter().map(str::to_owned).collect(),
        None => Vec::new(),
    };
    let rows = records
        .map(|rec| Ok(rec?.iter().map(str::to_owned).collect()))
        .collect::<Result<Vec<Vec<String>>>>()?;
    Ok((header, rows))
}

/// The header and the complete rows of a CSV text whose `column` is at most `up_to`, as text.
fn rows_up_to(text: &str, column: &str, up_to: f64) -> Result<String> {
    // Only lines that end in a newline were written whole.
    let whole = &text[..text.rfind('\n').map_or(0, |i| i + 1)];
    let (names, rows) = parse(whole)?;
    if names.is_empty() {
        return Ok(String::new());
    }
    let index = names
        .iter()
        .position(|h| h == column)
        .with_context(|| format!("it has no column {column}"))?;
    let kept = rows.into_iter().filter(|fields| {
        let at = fields.get(index).and_then(|f| f.parse::<f64>().ok());
        fields.len() == names.len() && at.is_some_and(|x| x <= up_to)
    });
    let mut w = csv::WriterBuilder::new()
        .flexible(true)
        .from_writer(Vec::new());
    for r in std::iter::once(names.clone()).chain(kept) {
        w.write_record(&r)?;
    }
    Ok(String::from_utf8(
        w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?,
    )?)
}

/// The named columns of a CSV file, row by row, keeping the rows where every one of them parses as a
/// number. A missing column is an error naming the file.
pub fn read_columns(file: &Path, names: &[&str]) -> Result<Vec<Vec<f64>>> {
    let (header, rows) = read_records(file)?;
    let index: Vec<usize> = names
        .iter()
        .map(|name| {
            header
                .iter()
                .position(|h| h == name)
                .with_context(|| format!("{} has no column {name}", file.display()))
        })
        .collect::<Result<_>>()?;
    Ok(rows
        .iter()
        .filter_map(|fields| {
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

    #[test]
    fn a_column_that_first_appears_later_is_added_not_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("m.csv");
        let mut log = CsvLog::open(&file, false).unwrap();
        log.write(&BTreeMap::from([("a".into(), 1.0)])).unwrap();
        log.write(&BTreeMap::from([("a".into(), 2.0), ("b".into(), 3.0)]))
            .unwrap();
        log.write(&BTreeMap::from([("b".into(), 4.0)])).unwrap();
        drop(log);
        assert_eq!(
            std::fs::read_to_string(&file).unwrap(),
            "a,b\n1,\n2,3\n,4\n"
        );
        assert_eq!(
            read_columns(&file, &["b"]).unwrap(),
            vec![vec![3.0], vec![4.0]]
        );
    }

    #[test]
    fn resume_keeps_the_rows_up_to_the_checkpoint_and_drops_a_partial_line() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("metrics.csv");
        // Iterations 1-4 written, the run checkpointed at 2, killed while writing the fifth row.
        std::fs::write(&file, "iteration,x\n1,10\n2,20\n3,30\n4,40\n5,5").unwrap();
        let mut log = CsvLog::resume(&file, "iteration", 2.0).unwrap();
        log.write(&BTreeMap::from([
            ("iteration".into(), 3.0),
            ("x".into(), 31.0),
        ]))
        .unwrap();
        drop(log);
        let text = std::fs::read_to_string(&file).unwrap();
        assert_eq!(text, "iteration,x\n1,10\n2,20\n3,31\n");
        // A row with the wrong number of fields (glued to a partial one) is dropped too.
        std::fs::write(&file, "iteration,x\n1,10\n2,202,20\n").unwrap();
        drop(CsvLog::resume(&file, "iteration", 9.0).unwrap());
        assert_eq!(
            std::fs::read_to_string(&file).unwrap(),
            "iteration,x\n1,10\n"
        );
        let err = CsvLog::resume(&file, "step", 1.0).unwrap_err();
        assert!(format!("{err:#}").contains("no column step"), "{err:#}");
        // No file yet: a fresh log.
        let fresh = dir.path().join("new.csv");
        drop(CsvLog::resume(&fresh, "iteration", 1.0).unwrap());
        assert!(fresh.is_file());
    }
}
