//! A policy or a learned reward as plain named arrays and text metadata, for use outside aeirl
//! (`aeirl export` writes it as safetensors; `scripts/load_policy.py` and `scripts/load_reward.py`
//! read it back with numpy alone).

use std::collections::BTreeMap;

/// The arrays and metadata of an exported policy or reward.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ArrayExport {
    /// The named arrays.
    pub tensors: Vec<ExportTensor>,
    /// How to use the arrays (format, activation, layer count, ...), as text.
    pub metadata: BTreeMap<String, String>,
}

/// One named array, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportTensor {
    /// The array's name, e.g. `mean.0.weight`.
    pub name: String,
    /// Its dimensions.
    pub shape: Vec<usize>,
    /// Its elements, row-major.
    pub data: ExportData,
}

/// An exported array's elements.
#[derive(Clone, Debug, PartialEq)]
pub enum ExportData {
    /// float32 elements.
    F32(Vec<f32>),
    /// float64 elements.
    F64(Vec<f64>),
}

impl ArrayExport {
    /// Adds the array `name` of `shape` holding `data` (the element count is not checked).
    pub fn push(&mut self, name: impl Into<String>, shape: Vec<usize>, data: ExportData) {
        self.tensors.push(ExportTensor {
            name: name.into(),
            shape,
            data,
        });
    }

    /// Sets the metadata entry `key` to `value` as text, replacing any earlier value.
    pub fn meta(&mut self, key: &str, value: impl ToString) {
        self.metadata.insert(key.to_string(), value.to_string());
    }
}
