//! AIRL: D = exp(f) / (exp(f) + pi(a|s)) with a potentially shaped f; the reward is f - log pi(a|s).
//!
//! Trains `configs/algo/airl.toml` on Hopper-v5 from the shipped 25-episode dataset for 153,600 env
//! steps (50 iterations), printing the ground-truth evaluations as it goes. Any layer can be added:
//!
//! ```sh
//! cargo run --release --example airl -- --env walker2d --set train.total_steps=1000000
//! ```

fn main() -> anyhow::Result<()> {
    aeirl::example::main("airl", aeirl::example::SHORT)
}
