//! Behaviour cloning: maximum likelihood of the expert's actions under the Gaussian policy.
//!
//! Trains `configs/algo/bc.toml` on Hopper-v5's shipped 25-episode dataset for 20,000 Adam steps (the
//! paper's 100k with `--set imitation.bc.iterations=100000`), printing the ground-truth evaluations.
//!
//! ```sh
//! cargo run --release --example bc -- --env halfcheetah --set imitation.bc.loss=mse
//! ```

fn main() -> anyhow::Result<()> {
    aeirl::example::main(
        "bc",
        &[
            "imitation.bc.iterations=20000",
            "imitation.bc.eval_every=5000",
        ],
    )
}
