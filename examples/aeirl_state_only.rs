//! AEIRL from states alone: the auto-encoder reconstructs (s, s'), so the demonstrations need no
//! actions (a dataset without `actions` loads as it is; here the shipped dataset's are dropped).
//!
//! Trains `configs/algo/aeirl-state-only.toml` on Hopper-v5 from the shipped 25-episode dataset for
//! 153,600 env steps (50 iterations), printing the ground-truth evaluations as it goes. Any layer can
//! be added:
//!
//! ```sh
//! cargo run --release --example aeirl_state_only -- --env walker2d --set train.total_steps=1000000
//! ```

fn main() -> anyhow::Result<()> {
    aeirl::example::main("aeirl-state-only", aeirl::example::SHORT)
}
