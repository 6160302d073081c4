//! `aeirl sweep --emit slurm`: a Slurm job-array script, one array task per run.

use super::{SUMMARY_FILES, Summaries};
use anyhow::Result;
use std::path::{Path, PathBuf};

/// Quotes a word for bash.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

pub(super) fn emit_slurm(
    exe: &Path,
    out: &Path,
    file: &Path,
    runs: &[(String, PathBuf, Vec<String>)],
    summaries: Option<&Summaries>,
) -> Result<()> {
    let cwd = std::env::current_dir()?;
    let name = file.file_stem().unwrap_or_default().to_string_lossy();
    let mut s = String::new();
    s.push_str("#!/usr/bin/env bash\n");
    s.push_str(&format!(
        "# Written by `aeirl sweep --config {} --emit slurm`: one array task per run.\n",
        file.display()
    ));
    s.push_str(&format!("#SBATCH --job-name=aeirl-{name}\n"));
    s.push_str(&format!(
        "#SBATCH --array=0-{}\n",
        runs.len().saturating_sub(1)
    ));
    s.push_str("#SBATCH --cpus-per-task=1\n");
    s.push_str(&format!(
        "#SBATCH --output={}/slurm-%A_%a.out\n",
        out.display()
    ));
    s.push_str("set -euo pipefail\n");
    s.push_str(&format!(
        "AEIRL=${{AEIRL:-{}}}\n",
        quote(&exe.display().to_string())
    ));
    s.push_str(&format!("cd {}\n", quote(&cwd.display().to_string())));
    s.push_str("DIRS=(\n");
    for (_, dir, _) in runs {
        s.push_str(&format!("  {}\n", quote(&dir.display().to_string())));
    }
    s.push_str(")\n");
    s.push_str("i=${SLURM_ARRAY_TASK_ID:?set by Slurm: the run index}\n");
    s.push_str("dir=${DIRS[$i]}\n");
    s.push_str("[ -f \"$dir/done\" ] && { echo \"$dir is done\"; exit 0; }\n");
    if let Some(sum) = summaries {
        s.push_str(&format!(
            "summary={}/\"$(basename \"$dir\")\"\n",
            quote(&sum.dir.display().to_string())
        ));
        s.push_str("[ -f \"$summary/done\" ] && { echo \"$summary is done\"; exit 0; }\n");
    }
    // A resumed run appends to the log of its earlier part.
    // One with no state to resume starts over, whatever a killed first attempt logged.
    s.push_str("resume=(--fresh)\n");
    s.push_str(
        "for s in checkpoint checkpoint.old .last_good .last_good.old; do [ -f \"$dir/$s/trainer.json\" ] && resume=(--resume); done\n[ \"${resume[0]}\" = --resume ] || : > \"$dir/log.txt\"\n",
    );
    // Every run's command has the same shape: its resolved config and its folder.
    let config_dir = runs.first().and_then(|(_, _, a)| {
        a.iter()
            .position(|x| x == "--config-dir")
            .map(|p| a[p + 1].clone())
    });
    let mut cmd =
        String::from("\"$AEIRL\" train --config \"$dir/requested.toml\" --run-dir \"$dir\"");
    if let Some(d) = config_dir {
        cmd.push_str(&format!(" --config-dir {}", quote(&d)));
    }
    cmd.push_str(" \"${resume[@]}\" >> \"$dir/log.txt\" 2>&1");
    s.push_str(&format!("{cmd}\n"));
    s.push_str("touch \"$dir/done\"\n");
    if let Some(sum) = summaries {
        s.push_str("mkdir -p \"$summary\"\n");
        s.push_str(&format!(
            "for f in {} done; do [ -f \"$dir/$f\" ] && cp \"$dir/$f\" \"$summary/\"; done\n",
            SUMMARY_FILES.join(" ")
        ));
        if sum.checkpoint {
            s.push_str("cp -r \"$dir/checkpoint\" \"$summary/\"\n");
        }
    }
    let path = out.join(format!("{name}.slurm"));
    std::fs::write(&path, s)?;
    println!(
        "{} runs; wrote {} (submit with `sbatch {}`)",
        runs.len(),
        path.display(),
        path.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quoting_survives_bash() {
        assert_eq!(quote("a b"), "'a b'");
        assert_eq!(quote("it's"), r"'it'\''s'");
    }
}
