//! The compute backend, a config choice: `flex` (default; fast at the small batches of RL) or
//! `ndarray` (deprecated upstream, kept for comparison).

use burn::tensor::Device;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    #[default]
    Flex,
    Ndarray,
}

impl Backend {
    /// The plain (inference) device; call `.autodiff()` on it for training.
    pub fn device(self) -> Device {
        match self {
            Backend::Flex => Device::flex(),
            #[allow(deprecated)]
            Backend::Ndarray => Device::ndarray(),
        }
    }
}
