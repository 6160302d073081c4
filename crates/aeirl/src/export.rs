//! `aeirl export --policy RUN/checkpoint --out policy.safetensors`: a trained policy's mode for use
//! outside aeirl. The file holds the learner's arrays (normaliser, mean network, log-std; see
//! `PolicyOptimizer::export_policy`), the task's action bounds (`action_low`, `action_high`) and
//! text metadata (format, activation, sizes, task); `scripts/load_policy.py` reads it with numpy
//! alone and returns the actions `aeirl` takes (its evaluation's: the mode, clipped to the bounds).

use aeirl_core::export::ExportData;
use anyhow::{Context, Result};
use clap::Args;
use safetensors::tensor::{Dtype, TensorView};
use std::collections::HashMap;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// A checkpoint folder (a run's `checkpoint/` or `best/`, or a snapshot).
    #[arg(long)]
    pub policy: PathBuf,
    /// The file to write (`.safetensors`).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: &ExportArgs) -> Result<()> {
    let (config, learner) = aeirl_train::load_policy(&args.policy)?;
    let spec = config.env.build()?.spec().clone();
    let mut export = learner.export_policy().with_context(|| {
        format!(
            "the learner of {} cannot export its policy",
            args.policy.display()
        )
    })?;
    let bounds = |v: &[f64]| ExportData::F32(v.iter().map(|&x| x as f32).collect());
    let act_dim = spec.action_space.dim();
    export.push("action_low", vec![act_dim], bounds(&spec.action_space.low));
    export.push(
        "action_high",
        vec![act_dim],
        bounds(&spec.action_space.high),
    );
    export.meta("task", &spec.id);
    export.meta("source", args.policy.display());
    let bytes: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = export
        .tensors
        .iter()
        .map(|t| {
            let (dtype, raw) = match &t.data {
                ExportData::F32(v) => {
                    (Dtype::F32, v.iter().flat_map(|x| x.to_le_bytes()).collect())
                }
                ExportData::F64(v) => {
                    (Dtype::F64, v.iter().flat_map(|x| x.to_le_bytes()).collect())
                }
            };
            (t.name.clone(), dtype, t.shape.clone(), raw)
        })
        .collect();
    let views = bytes
        .iter()
        .map(|(name, dtype, shape, raw)| {
            Ok((name.clone(), TensorView::new(*dtype, shape.clone(), raw)?))
        })
        .collect::<Result<Vec<_>, safetensors::SafeTensorError>>()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let metadata: HashMap<String, String> = export.metadata.into_iter().collect();
    safetensors::tensor::serialize_to_file(views, Some(metadata), &args.out)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    println!(
        "{}: {} arrays of the policy of {} ({})",
        args.out.display(),
        bytes.len(),
        args.policy.display(),
        spec.id
    );
    Ok(())
}
