//! Q-network weights as safetensors, with the shape in the metadata so that a trained model
//! can be loaded (and checked against a map) to plan paths.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use safetensors::tensor::{Dtype, SafeTensors};

use super::{NetSpec, QNetwork};
use crate::error::{Error, Result};

const FORMAT: &str = "ipd3qn-qnetwork-1";

/// Serializes `params` of `net` with `extra` metadata (e.g. the env and encoding).
///
/// The header is written here rather than by `safetensors::serialize`, whose metadata is a
/// `HashMap` and so comes out in a different order in every process: a model file must be
/// bit-identical for the same plan and seed. The layout is the safetensors format (an 8-byte
/// little-endian header length, a JSON header padded with spaces to a multiple of 8, then the
/// tensors' bytes), and [`load_safetensors`] reads it back through the `safetensors` crate.
pub fn save_safetensors(net: &QNetwork, params: &[f32], extra: &[(&str, String)]) -> Result<Vec<u8>> {
    let spec = net.spec();
    let mut metadata: BTreeMap<String, String> = BTreeMap::from([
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
    if net.quantiles() > 1 {
        // Only then, so that every model of an ordinary Q-network keeps its bytes.
        metadata.insert("quantiles".into(), net.quantiles().to_string());
    }
    for (k, v) in extra {
        metadata.insert((*k).to_string(), v.clone());
    }
    let mut tensors = net.tensors();
    tensors.sort_by(|a, b| a.0.cmp(&b.0));
    let mut header = serde_json::Map::new();
    header.insert(
        "__metadata__".into(),
        serde_json::to_value(&metadata).expect("strings serialize"),
    );
    let mut data = Vec::with_capacity(params.len() * 4);
    for (name, offset, shape) in &tensors {
        let n: usize = shape.iter().product();
        let start = data.len();
        for v in &params[*offset..offset + n] {
            data.extend_from_slice(&v.to_le_bytes());
        }
        header.insert(
            name.clone(),
            serde_json::json!({ "dtype": "F32", "shape": shape, "data_offsets": [start, data.len()] }),
        );
    }
    let mut json = serde_json::to_vec(&serde_json::Value::Object(header)).expect("a header serializes");
    while !json.len().is_multiple_of(8) {
        json.push(b' ');
    }
    let mut out = Vec::with_capacity(8 + json.len() + data.len());
    out.extend_from_slice(&(json.len() as u64).to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&data);
    Ok(out)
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
        quantiles: if metadata.contains_key("quantiles") {
            number("quantiles")?
        } else {
            1
        },
    };
    if spec.input == 0
        || spec.outputs == 0
        || spec.hidden.contains(&0)
        || spec.input > 1 << 24
        || spec.quantiles == 0
        || spec.quantiles > 1 << 12
    {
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
