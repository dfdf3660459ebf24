//! Safetensors plumbing shared by models and checkpoints ([`crate::checkpoint`] holds the
//! checkpoint format): atomic writes (tsd-sim's writer),
//! flat `f32`/`u32` tensors to and from bytes, and
//! reading one JSON string from the header's `__metadata__`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;

use crate::{DqnError, Result};

/// A tensor to write: its name, shape and little-endian bytes.
pub(crate) struct OwnedTensor {
    pub name: String,
    pub dtype: Dtype,
    pub shape: Vec<usize>,
    pub bytes: Vec<u8>,
}

impl OwnedTensor {
    /// An `f32` tensor.
    pub fn f32(name: impl Into<String>, shape: Vec<usize>, data: &[f32]) -> Self {
        OwnedTensor {
            name: name.into(),
            dtype: Dtype::F32,
            shape,
            bytes: data.iter().flat_map(|x| x.to_le_bytes()).collect(),
        }
    }

    /// A `u32` tensor.
    pub fn u32(name: impl Into<String>, shape: Vec<usize>, data: &[u32]) -> Self {
        OwnedTensor {
            name: name.into(),
            dtype: Dtype::U32,
            shape,
            bytes: data.iter().flat_map(|x| x.to_le_bytes()).collect(),
        }
    }
}

/// Write `bytes` to `path` with the workspace's atomic writer ([`tsd_sim::fsio::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    tsd_sim::fsio::write_atomic(path, bytes).map_err(|e| DqnError::io(path, e))
}

/// Serialise tensors and a metadata map into safetensors bytes and write them atomically.
pub(crate) fn save_safetensors(
    path: &Path,
    tensors: &[OwnedTensor],
    metadata: HashMap<String, String>,
) -> Result<()> {
    let st_err = |e: safetensors::SafeTensorError| DqnError::Safetensors {
        path: path.to_path_buf(),
        problem: e.to_string(),
    };
    let mut views = Vec::with_capacity(tensors.len());
    for t in tensors {
        views.push((
            t.name.clone(),
            TensorView::new(t.dtype, t.shape.clone(), &t.bytes).map_err(st_err)?,
        ));
    }
    let bytes = safetensors::serialize(views, Some(metadata)).map_err(st_err)?;
    write_atomic(path, &bytes)
}

/// A safetensors file read into memory.
pub(crate) struct LoadedFile {
    pub path: PathBuf,
    pub bytes: Vec<u8>,
}

impl LoadedFile {
    /// Read `path`.
    pub fn read(path: &Path) -> Result<Self> {
        let bytes = tsd_sim::fsio::read_regular(path).map_err(|e| DqnError::io(path, e))?;
        Ok(LoadedFile {
            path: path.to_path_buf(),
            bytes,
        })
    }

    /// The parsed file.
    pub fn tensors(&self) -> Result<SafeTensors<'_>> {
        SafeTensors::deserialize(&self.bytes).map_err(|e| DqnError::Safetensors {
            path: self.path.clone(),
            problem: e.to_string(),
        })
    }

    /// The string stored under `key` in the header's `__metadata__`.
    pub fn metadata_string(&self, key: &str) -> Result<String> {
        let (_, meta) =
            SafeTensors::read_metadata(&self.bytes).map_err(|e| DqnError::Safetensors {
                path: self.path.clone(),
                problem: e.to_string(),
            })?;
        meta.metadata()
            .as_ref()
            .and_then(|m| m.get(key))
            .cloned()
            .ok_or_else(|| {
                DqnError::bad_model(&self.path, key, "missing from the safetensors __metadata__")
            })
    }

    /// The `f32` tensor `name`, flattened, checked to have `expected` elements.
    pub fn f32_tensor(
        &self,
        st: &SafeTensors<'_>,
        name: &str,
        expected: usize,
    ) -> Result<Vec<f32>> {
        self.tensor_4byte(st, name, expected, Dtype::F32, f32::from_le_bytes)
    }

    /// The `u32` tensor `name`, flattened, checked to have `expected` elements.
    pub fn u32_tensor(
        &self,
        st: &SafeTensors<'_>,
        name: &str,
        expected: usize,
    ) -> Result<Vec<u32>> {
        self.tensor_4byte(st, name, expected, Dtype::U32, u32::from_le_bytes)
    }

    /// A tensor of 4-byte little-endian elements of `dtype`, decoded by `decode`.
    fn tensor_4byte<T>(
        &self,
        st: &SafeTensors<'_>,
        name: &str,
        expected: usize,
        dtype: Dtype,
        decode: fn([u8; 4]) -> T,
    ) -> Result<Vec<T>> {
        let view = st
            .tensor(name)
            .map_err(|_| DqnError::bad_model(&self.path, name, "tensor missing"))?;
        if view.dtype() != dtype {
            return Err(DqnError::bad_model(
                &self.path,
                name,
                format!("expected dtype {dtype:?}, found {:?}", view.dtype()),
            ));
        }
        let data: Vec<T> = view
            .data()
            .chunks_exact(4)
            .map(|c| decode([c[0], c[1], c[2], c[3]]))
            .collect();
        if data.len() != expected {
            return Err(DqnError::bad_model(
                &self.path,
                name,
                format!("expected {expected} values, found {}", data.len()),
            ));
        }
        Ok(data)
    }
}
