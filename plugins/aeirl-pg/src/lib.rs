//! Policy-gradient optimisers: TRPO (the paper's) and PPO.

pub mod cg;
pub mod gae;
