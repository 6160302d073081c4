//! `aeirl analyze tsne RUN...`: the paper's Figure 4. For each run, the reward model's first hidden
//! layer on `--samples` policy transitions (the final policy, sampled) and as many expert transitions
//! (the demonstrations the run trained on, noisy for a noisy run), embedded together by t-SNE.
//!
//! Writes `tsne.csv` (every embedded point), `tsne-summary.csv` and `tsne.png` (one panel per run).
//! The summary's `agreement` is the mean fraction of a point's 10 nearest neighbours from its own set,
//! in the embedding and in the latent space itself: 0.5 when policy and expert samples are
//! indistinguishable, 1 when they separate (the figure's claim, as a number).

pub use super::tsne::TsneMethod;
use super::tsne::{TsneConfig, embed, neighbour_agreement};
use super::{TrainedRun, batch_of, episodes, load_run};
use crate::plot::{Points, scatter};
use aeirl_core::Transitions;
use anyhow::{Context, Result, bail, ensure};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use std::path::PathBuf;

#[derive(Debug)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct TsneArgs {
    /// Run folders (with `checkpoint/`) of learned reward models.
    #[cfg_attr(feature = "cli", arg(required = true))]
    pub runs: Vec<PathBuf>,
    /// Policy transitions, and as many expert transitions, per run.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = TsneArgs::default().samples))]
    pub samples: usize,
    #[cfg_attr(feature = "cli", arg(long, default_value_t = TsneArgs::default().perplexity))]
    pub perplexity: f64,
    #[cfg_attr(feature = "cli", arg(long, default_value_t = TsneArgs::default().iterations))]
    pub iterations: usize,
    /// `exact` gradient or the `barnes-hut` approximation (for many thousand samples).
    #[cfg_attr(feature = "cli", arg(long, value_enum, default_value_t = TsneArgs::default().method))]
    pub method: TsneMethod,
    /// Neighbours counted by the agreement score.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = TsneArgs::default().neighbours))]
    pub neighbours: usize,
    /// Seeds the policy's episodes and the choice of rows.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = TsneArgs::default().seed))]
    pub seed: u64,
    /// Panels per row of the figure.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = TsneArgs::default().columns))]
    pub columns: usize,
    #[cfg_attr(feature = "cli", arg(long))]
    pub out: PathBuf,
}

impl Default for TsneArgs {
    fn default() -> Self {
        Self {
            runs: Vec::new(),
            samples: 500,
            perplexity: 30.0,
            iterations: 1000,
            method: TsneMethod::Exact,
            neighbours: 10,
            seed: 0,
            columns: 4,
            out: PathBuf::new(),
        }
    }
}

/// One run's embedding.
pub struct RunEmbedding {
    pub label: String,
    /// (x, y, from the expert) per point.
    pub points: Vec<(f64, f64, bool)>,
    pub kl: f64,
    pub iterations: usize,
    pub agreement_embedding: f64,
    pub agreement_latent: f64,
}

/// `n` rows of a batch, chosen at random.
fn rows_of(b: &Transitions, n: usize, rng: &mut rand_pcg::Pcg64) -> Transitions {
    let mut order: Vec<usize> = (0..b.len()).collect();
    order.shuffle(rng);
    order.truncate(n);
    b.select(order)
}

/// Embeds one run's policy and expert latents.
pub fn embed_run(run: &mut TrainedRun, args: &TsneArgs) -> Result<RunEmbedding> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(args.seed);
    ensure!(
        run.loaded.expert.len() >= args.samples,
        "{}: the demonstrations hold {} transitions, fewer than --samples {}",
        run.dir.display(),
        run.loaded.expert.len(),
        args.samples
    );
    let policy_eps = episodes(
        run.loaded.env.as_mut(),
        run.loaded.learner.policy(),
        args.samples,
        args.seed,
    );
    let policy = rows_of(&batch_of(&policy_eps), args.samples, &mut rng);
    let expert = rows_of(
        &Transitions::from_dataset(&run.loaded.expert, 0..run.loaded.expert.len()),
        args.samples,
        &mut rng,
    );
    let Some(inspect) = run.loaded.reward.inspect() else {
        bail!(
            "the reward model of {} has no latent representation to embed",
            run.dir.display()
        );
    };
    let (hp, width) = inspect.latent(&policy)?;
    let (he, width_e) = inspect.latent(&expert)?;
    ensure!(
        width == width_e && width > 0,
        "the reward model's latent widths differ"
    );
    let x: Vec<f64> = hp.iter().chain(&he).map(|&v| v as f64).collect();
    let n = policy.len() + expert.len();
    let labels: Vec<usize> = (0..n).map(|i| usize::from(i >= policy.len())).collect();
    let config = TsneConfig {
        method: args.method,
        perplexity: args.perplexity,
        iterations: args.iterations,
        ..TsneConfig::default()
    };
    let e = embed(&x, n, width, &config)?;
    Ok(RunEmbedding {
        label: run.label.clone(),
        points: (0..n)
            .map(|i| (e.points[2 * i], e.points[2 * i + 1], labels[i] == 1))
            .collect(),
        kl: e.kl,
        iterations: e.iterations,
        agreement_embedding: neighbour_agreement(&e.points, n, 2, &labels, args.neighbours),
        agreement_latent: neighbour_agreement(&x, n, width, &labels, args.neighbours),
    })
}

pub fn run(args: &TsneArgs) -> Result<()> {
    ensure!(args.samples >= 10, "--samples must be at least 10");
    ensure!(
        args.perplexity > 0.0 && args.perplexity < (2 * args.samples - 1) as f64,
        "--perplexity must lie in (0, 2 x --samples - 1 = {}), not {}",
        2 * args.samples - 1,
        args.perplexity
    );
    ensure!(
        args.neighbours >= 1 && args.iterations >= 1 && args.columns >= 1,
        "--neighbours, --iterations and --columns must be at least 1"
    );
    // Every run is checked before anything is written.
    for dir in &args.runs {
        ensure!(
            aeirl_train::checkpoint::find(&dir.join("checkpoint")).is_ok(),
            "{} holds no run with a checkpoint (a run folder of a learned reward model)",
            dir.display()
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut points = vec!["run,label,source,x,y".to_string()];
    let mut summary = vec![
        "run,label,perplexity,samples,kl,iterations,agreement_embedding,agreement_latent"
            .to_string(),
    ];
    let mut task = String::new();
    for dir in &args.runs {
        let mut run = load_run(dir)?;
        let e = embed_run(&mut run, args)?;
        let name = dir.file_name().unwrap_or_default().to_string_lossy();
        for &(x, y, expert) in &e.points {
            let source = if expert { "expert" } else { "policy" };
            points.push(format!("{name},{},{source},{x},{y}", e.label));
        }
        summary.push(format!(
            "{name},{},{},{},{:.4},{},{:.4},{:.4}",
            e.label,
            args.perplexity,
            args.samples,
            e.kl,
            e.iterations,
            e.agreement_embedding,
            e.agreement_latent
        ));
        tracing::info!(
            run = %name,
            "t-SNE: KL {:.3} after {} iterations; neighbour agreement {:.3} (embedding), {:.3} (latent)",
            e.kl,
            e.iterations,
            e.agreement_embedding,
            e.agreement_latent
        );
        task = run.loaded.spec.id.clone();
    }
    let points = points.join("\n") + "\n";
    std::fs::write(args.out.join("tsne.csv"), &points)?;
    std::fs::write(args.out.join("tsne-summary.csv"), summary.join("\n") + "\n")?;
    figure(&points, &task, args.columns)?.save(&args.out.join("tsne.png"))?;
    println!("{}", summary.join("\n"));
    println!(
        "wrote {}, tsne-summary.csv and tsne.png",
        args.out.join("tsne.csv").display()
    );
    Ok(())
}

/// The figure of a `tsne.csv` (`run,label,source,x,y`): a panel per run, in the file's order,
/// titled by its label and `task`, the policy's points and the expert's; `columns` panels a row.
/// `aeirl analyze tsne` draws its figure from the file it wrote, so `aeirl analyze replot` redraws
/// the same figure from a committed file.
pub fn figure(csv: &str, task: &str, columns: usize) -> Result<crate::plot::Figure> {
    let mut lines = csv.lines();
    ensure!(
        lines.next() == Some("run,label,source,x,y"),
        "not a tsne.csv: its header is not run,label,source,x,y"
    );
    // Each run's panel, in order of first appearance.
    struct Panel {
        run: String,
        label: String,
        policy: Vec<(f64, f64)>,
        expert: Vec<(f64, f64)>,
    }
    let mut runs: Vec<Panel> = Vec::new();
    for (i, line) in lines.enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        let [run, label, source, x, y] = fields[..] else {
            anyhow::bail!("tsne.csv line {}: expected 5 fields: {line}", i + 2);
        };
        let parse = |v: &str| {
            v.parse::<f64>()
                .with_context(|| format!("tsne.csv line {}: `{v}` is not a number", i + 2))
        };
        let point = (parse(x)?, parse(y)?);
        if runs.last().is_none_or(|r| r.run != run) {
            runs.push(Panel {
                run: run.to_string(),
                label: label.to_string(),
                policy: Vec::new(),
                expert: Vec::new(),
            });
        }
        let last = runs.last_mut().expect("pushed above");
        match source {
            "policy" => last.policy.push(point),
            "expert" => last.expert.push(point),
            other => anyhow::bail!("tsne.csv line {}: unknown source `{other}`", i + 2),
        }
    }
    let panels: Vec<_> = runs
        .into_iter()
        .map(
            |Panel {
                 label,
                 policy,
                 expert,
                 ..
             }| {
                let group = |label: &str, points| Points {
                    label: label.into(),
                    points,
                };
                (
                    format!("{label} {task}"),
                    vec![group("policy", policy), group("expert", expert)],
                )
            },
        )
        .collect();
    Ok(scatter(&panels, columns))
}
