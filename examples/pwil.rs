//! PWIL: the offline primal Wasserstein reward, with TRPO.
//!
//! Trains `configs/algo/pwil.toml` on Hopper-v5 from the shipped 25-episode dataset for 153,600 env
//! steps (50 iterations), printing the ground-truth evaluations as it goes. Any layer can be added:
//!
//! ```sh
//! cargo run --release --example pwil -- --env walker2d --set train.total_steps=1000000
//! ```

fn main() -> anyhow::Result<()> {
    aeirl::example::main("pwil", aeirl::example::SHORT)
}
