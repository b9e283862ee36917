//! Q-network weights as safetensors, with the shape in the metadata so that a trained model
//! can be loaded (and checked against a map) to plan paths.

use std::collections::HashMap;
use std::path::Path;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use super::{NetSpec, QNetwork};
use crate::error::{Error, Result};

const FORMAT: &str = "ipd3qn-qnetwork-1";

/// Serializes `params` of `net` with `extra` metadata (e.g. the env and encoding).
pub fn save_safetensors(net: &QNetwork, params: &[f32], extra: &[(&str, String)]) -> Result<Vec<u8>> {
    let spec = net.spec();
    let mut metadata: HashMap<String, String> = HashMap::from([
        ("format".into(), FORMAT.into()),
        ("input".into(), spec.input.to_string()),
        (
            "hidden".into(),
            spec.hidden.iter().map(|h| h.to_string()).collect::<Vec<_>>().join(","),
        ),
        ("outputs".into(), spec.outputs.to_string()),
        ("dueling".into(), spec.dueling.to_string()),
        ("layout".into(), "weights are [in, out], input-major".into()),
    ]);
    for (k, v) in extra {
        metadata.insert((*k).to_string(), v.clone());
    }
    let bytes: Vec<Vec<u8>> = net
        .tensors()
        .iter()
        .map(|(_, offset, shape)| {
            let n: usize = shape.iter().product();
            params[*offset..offset + n]
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect()
        })
        .collect();
    let tensors = net.tensors();
    let views: Vec<(String, TensorView<'_>)> = tensors
        .iter()
        .zip(&bytes)
        .map(|((name, _, shape), data)| Ok((name.clone(), TensorView::new(Dtype::F32, shape.clone(), data)?)))
        .collect::<Result<_, safetensors::SafeTensorError>>()
        .map_err(|e| Error::invalid(format!("cannot serialize the model: {e}"), "report this as a bug"))?;
    safetensors::serialize(views, &Some(metadata))
        .map_err(|e| Error::invalid(format!("cannot serialize the model: {e}"), "report this as a bug"))
}

/// Reads a model written by [`save_safetensors`]: the network, its parameters and the
/// metadata. A truncated file, another format or inconsistent shapes are errors.
pub fn load_safetensors(bytes: &[u8], source: &Path) -> Result<(QNetwork, Vec<f32>, HashMap<String, String>)> {
    let bad = |what: String| {
        Error::invalid(
            format!("{}: {what}", source.display()),
            "give a model.safetensors written by `ipd3qn train` (it may be truncated or another file)",
        )
    };
    let (_, meta) = SafeTensors::read_metadata(bytes).map_err(|e| bad(format!("not a safetensors file ({e})")))?;
    let metadata = meta.metadata().clone().unwrap_or_default();
    if metadata.get("format").map(String::as_str) != Some(FORMAT) {
        return Err(bad(format!(
            "not an ipd3qn Q-network (metadata format is not {FORMAT:?})"
        )));
    }
    let field = |k: &str| metadata.get(k).ok_or_else(|| bad(format!("metadata has no {k:?}")));
    let number = |k: &str| -> Result<usize> {
        field(k)?
            .parse()
            .map_err(|_| bad(format!("metadata {k:?} is not a number")))
    };
    let hidden_text = field("hidden")?;
    let hidden = if hidden_text.is_empty() {
        Vec::new()
    } else {
        hidden_text
            .split(',')
            .map(|h| {
                h.parse()
                    .map_err(|_| bad("metadata \"hidden\" is not a list of numbers".into()))
            })
            .collect::<Result<Vec<usize>>>()?
    };
    let spec = NetSpec {
        input: number("input")?,
        hidden,
        outputs: number("outputs")?,
        dueling: field("dueling")? == "true",
    };
    if spec.input == 0 || spec.outputs == 0 || spec.hidden.contains(&0) || spec.input > 1 << 24 {
        return Err(bad("the metadata describes an empty or absurd network".into()));
    }
    let net = QNetwork::new(spec);
    let tensors = SafeTensors::deserialize(bytes).map_err(|e| bad(format!("not a valid safetensors file ({e})")))?;
    let mut params = vec![0.0f32; net.num_params()];
    for (name, offset, shape) in net.tensors() {
        let t = tensors
            .tensor(&name)
            .map_err(|_| bad(format!("tensor {name:?} is missing")))?;
        if t.dtype() != Dtype::F32 || t.shape() != shape.as_slice() {
            return Err(bad(format!(
                "tensor {name:?} has shape {:?} ({:?}), expected {shape:?} (F32)",
                t.shape(),
                t.dtype()
            )));
        }
        for (p, chunk) in params[offset..].iter_mut().zip(t.data().chunks_exact(4)) {
            *p = f32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
        }
    }
    Ok((net, params, metadata))
}
