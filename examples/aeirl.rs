//! AEIRL, the paper's method: an auto-encoder's reconstruction error e gives the reward 1 / (1 + e).
//!
//! Trains `configs/algo/aeirl.toml` on Hopper-v5 from the shipped 25-episode dataset for 153,600 env
//! steps (50 iterations), printing the ground-truth evaluations as it goes. Any layer can be added:
//!
//! ```sh
//! cargo run --release --example aeirl -- --env walker2d --set train.total_steps=1000000
//! ```

fn main() -> anyhow::Result<()> {
    aeirl::example::main("aeirl", aeirl::example::SHORT)
}
