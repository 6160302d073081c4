//! `aeirl analyze replot`: an analysis's figure drawn again from the table it wrote (`tsne.csv` or
//! `denseness.csv`), without the runs, the simulator or the policy levels: after a change to the
//! plotting, the committed figures are redrawn from their committed data.

use anyhow::{Context, Result, bail};
use std::path::PathBuf;

#[derive(Debug)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct ReplotArgs {
    /// An analysis's output folder (with `tsne.csv` or `denseness.csv`); the figure (PNG and SVG)
    /// is written there again.
    pub dir: PathBuf,
    /// The task's id for the panel titles (`Hopper-v5`): the tables do not record it.
    #[cfg_attr(feature = "cli", arg(long))]
    pub task: String,
    /// Panels per row of a t-SNE figure.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = ReplotArgs::default().columns))]
    pub columns: usize,
}

impl Default for ReplotArgs {
    fn default() -> Self {
        Self {
            dir: PathBuf::new(),
            task: String::new(),
            columns: super::latent::TsneArgs::default().columns,
        }
    }
}

/// Redraws the figure of `args.dir`'s table.
pub fn run(args: &ReplotArgs) -> Result<()> {
    let read = |name: &str| {
        let path = args.dir.join(name);
        path.is_file()
            .then(|| std::fs::read_to_string(&path).with_context(|| format!("{}", path.display())))
            .transpose()
    };
    let (figure, png) = if let Some(csv) = read("tsne.csv")? {
        let figure = super::latent::figure(&csv, &args.task, args.columns.max(1))?;
        (figure, "tsne.png")
    } else if let Some(csv) = read("denseness.csv")? {
        (super::denseness::figure(&csv, &args.task)?, "denseness.png")
    } else {
        bail!(
            "{} holds neither tsne.csv nor denseness.csv (the folder of `aeirl analyze tsne` or `denseness`)",
            args.dir.display()
        );
    };
    let png = args.dir.join(png);
    figure.save(&png)?;
    println!("wrote {} and its SVG", png.display());
    Ok(())
}
