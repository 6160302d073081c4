//! The seven Gymnasium-v5 tasks. Each config struct carries Gymnasium's `gym.make` keyword options
//! (same names, same defaults) and implements [`Task`](crate::sim::Task).

pub mod ant;
pub mod half_cheetah;
pub mod hopper;
pub mod humanoid;
pub mod inverted_pendulum;
pub mod swimmer;
pub mod walker2d;

/// Strictly inside (lo, hi), as Gymnasium's `lo < x < hi`.
pub(crate) fn inside(x: f64, range: (f64, f64)) -> bool {
    range.0 < x && x < range.1
}

/// The default time limit of every task (`max_episode_steps` in Gymnasium's registry).
pub(crate) fn default_max_episode_steps() -> usize {
    1000
}

/// The `Task` methods every task config answers from its fields of the same names.
macro_rules! common_options {
    () => {
        fn frame_skip(&self) -> usize {
            self.frame_skip
        }
        fn reset_noise_scale(&self) -> f64 {
            self.reset_noise_scale
        }
        fn xml_file(&self) -> Option<&std::path::PathBuf> {
            self.xml_file.as_ref()
        }
        fn bundled(&self) -> Self {
            Self {
                xml_file: None,
                ..self.clone()
            }
        }
    };
}
pub(crate) use common_options;

/// Implements the env plugin family for a task config: builds the env with its time limit, and
/// registers the kind.
macro_rules! task_plugin {
    ($config:ty, $id:literal, $summary:literal) => {
        #[aeirl_core::typetag::serde(name = $id)]
        impl aeirl_core::EnvConfig for $config {
            fn validate(&self) -> anyhow::Result<()> {
                use aeirl_core::check;
                check::count("env.frame_skip", self.frame_skip as u64)?;
                check::non_negative("env.reset_noise_scale", self.reset_noise_scale)?;
                check::count("env.max_episode_steps", self.max_episode_steps as u64)?;
                Ok(())
            }

            fn build(&self) -> anyhow::Result<Box<dyn aeirl_core::Environment>> {
                aeirl_core::EnvConfig::validate(self)?;
                anyhow::ensure!(
                    self.max_episode_steps >= 1,
                    "{}: max_episode_steps must be at least 1",
                    $id
                );
                let env = crate::sim::MujocoEnv::new(self.clone())?;
                Ok(Box::new(aeirl_core::TimeLimit::new(
                    env,
                    self.max_episode_steps,
                )))
            }
        }
        aeirl_core::register_plugin!(dyn aeirl_core::EnvConfig, $config, $summary);
    };
}
pub(crate) use task_plugin;
