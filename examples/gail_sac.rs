//! DAC: GAIL's discriminator (gradient penalty 10) with SAC, every replay minibatch relabelled by
//! the current discriminator, with absorbing states.
//!
//! Trains `configs/algo/gail-sac.toml` on Hopper-v5 from the shipped 25-episode dataset for 100,000 env
//! steps (10k of them random warm-up), printing the ground-truth evaluations as it goes:
//!
//! ```sh
//! cargo run --release --example gail_sac -- --env walker2d --set train.total_steps=300000
//! ```

fn main() -> anyhow::Result<()> {
    aeirl::example::main("gail-sac", aeirl::example::OFF_POLICY)
}
