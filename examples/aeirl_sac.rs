//! AEIRL with SAC: the auto-encoder reward 1 / (1 + e) learned off-policy, every replay minibatch
//! relabelled by the current auto-encoder, with absorbing states.
//!
//! Trains `configs/algo/aeirl-sac.toml` on Hopper-v5 from the shipped 25-episode dataset for 100,000 env
//! steps (10k of them random warm-up), printing the ground-truth evaluations as it goes:
//!
//! ```sh
//! cargo run --release --example aeirl_sac -- --env walker2d --set train.total_steps=300000
//! ```

fn main() -> anyhow::Result<()> {
    aeirl::example::main("aeirl-sac", aeirl::example::OFF_POLICY)
}
