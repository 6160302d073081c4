//! GAIL: a logistic discriminator D = sigmoid(h), reward -log(1 - D).
//!
//! Trains `configs/algo/gail.toml` on Hopper-v5 from the shipped 25-episode dataset for 153,600 env
//! steps (50 iterations), printing the ground-truth evaluations as it goes. Any layer can be added:
//!
//! ```sh
//! cargo run --release --example gail -- --env walker2d --set train.total_steps=1000000
//! ```

fn main() -> anyhow::Result<()> {
    aeirl::example::main("gail", aeirl::example::SHORT)
}
