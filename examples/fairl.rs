//! FAIRL (forward KL): a logistic discriminator, reward -h exp(h), gradient penalty 10.
//!
//! Trains `configs/algo/fairl.toml` on Hopper-v5 from the shipped 25-episode dataset for 153,600 env
//! steps (50 iterations), printing the ground-truth evaluations as it goes. Any layer can be added:
//!
//! ```sh
//! cargo run --release --example fairl -- --env walker2d --set train.total_steps=1000000
//! ```

fn main() -> anyhow::Result<()> {
    aeirl::example::main("fairl", aeirl::example::SHORT)
}
