//! A policy as plain named arrays and text metadata, for use outside aeirl (`aeirl export` writes it
//! as safetensors; `scripts/load_policy.py` reads it back with numpy alone).

use std::collections::BTreeMap;

/// The arrays and metadata of an exported policy.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PolicyExport {
    pub tensors: Vec<ExportTensor>,
    /// How to use the arrays (format, activation, layer count, ...), as text.
    pub metadata: BTreeMap<String, String>,
}

/// One named array, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportTensor {
    pub name: String,
    pub shape: Vec<usize>,
    pub data: ExportData,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExportData {
    F32(Vec<f32>),
    F64(Vec<f64>),
}

impl PolicyExport {
    pub fn push(&mut self, name: impl Into<String>, shape: Vec<usize>, data: ExportData) {
        self.tensors.push(ExportTensor {
            name: name.into(),
            shape,
            data,
        });
    }

    pub fn meta(&mut self, key: &str, value: impl ToString) {
        self.metadata.insert(key.to_string(), value.to_string());
    }
}
