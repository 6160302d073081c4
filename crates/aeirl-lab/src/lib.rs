//! aeirl's lab: what a study does with training runs, as a library.
//!
//! - [`sweep`]: a grid of runs from a sweep file, run by worker processes of the training program
//!   (resumable, a seed role per sweep) or written as a Slurm array;
//! - [`report`]: the paper's tables, scaled scores, rliable's interval estimates, curves, the
//!   README's results block, from folders of runs;
//! - [`analysis`]: the paper's analyses of trained runs (t-SNE of the reward's latent space, reward
//!   denseness, training stability);
//! - [`plot`]: the figures (PNG and SVG); [`provenance`]: what a run records of where it came from.
//!
//! No command line: each command's options are a struct with `Default` (`report::ReportArgs`, ...);
//! the `cli` feature derives clap's parsers on them for `crates/aeirl`. The training program these
//! use is the caller's: a sweep runs `SweepArgs::program` (the running program by default), and a
//! program that reads run folders names its plugin crates first (their configs name their kinds).

pub mod analysis;
pub mod plot;
pub mod provenance;
pub mod report;
pub mod sweep;
