//! The Gymnasium-v5 MuJoCo tasks as aeirl environments: Hopper, Walker2d, HalfCheetah, Swimmer, Ant,
//! Humanoid, and InvertedPendulum (a fast task for tests). Each registers itself in the `env` plugin
//! family under its Gymnasium id; see `sim.rs` for the shared machinery and `tasks/` for each task.

mod assets;
pub mod bench;
pub mod sim;
pub mod tasks;

pub use tasks::{
    ant::AntConfig, half_cheetah::HalfCheetahConfig, hopper::HopperConfig,
    humanoid::HumanoidConfig, inverted_pendulum::InvertedPendulumConfig, swimmer::SwimmerConfig,
    walker2d::Walker2dConfig,
};

/// The MuJoCo version the tasks are verified against.
pub const MUJOCO_VERSION: &str = "3.17.0";

// `plugin()`: this crate in a program's plugin list.
aeirl_core::plugin!();

/// The text of a bundled Gymnasium model file (`hopper.xml`, `walker2d_v5.xml`, ...), e.g. as a
/// starting point for a modified model given with `xml_file`.
pub fn bundled_xml(name: &str) -> Option<&'static str> {
    assets::xml(name)
}
