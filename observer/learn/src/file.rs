//! The model file: one JSON document with the architecture, the feature set, the
//! normalization, the weights and a format version.
//!
//! ```json
//! { "format": "aerobat-mlp", "version": 1, "feature_set": "phase",
//!   "inputs": ["sin_phi", …], "outputs": ["fx", "fy", "fz"], "activation": "silu",
//!   "layers": [7, 128, 128, 128, 3],
//!   "input_norm": {"mean": […], "std": […]}, "output_norm": {…},
//!   "weights": [[…layer 0, row-major inputs × outputs…], …], "biases": [[…], …],
//!   "training": {…} }
//! ```
//! Floats are written with shortest round-trip formatting and parsed exactly
//! (`serde_json/float_roundtrip`), so a saved model reloads bit for bit.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Error, FeatureSet, Mlp, Normalization, OUTPUTS, TrainInfo, Trained};

/// The `format` field of every model file.
pub const FORMAT: &str = "aerobat-mlp";
/// The version this build writes and reads.
pub const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
struct ModelFile {
    format: String,
    version: u32,
    feature_set: FeatureSet,
    inputs: Vec<String>,
    outputs: Vec<String>,
    activation: String,
    layers: Vec<usize>,
    input_norm: Normalization,
    output_norm: Normalization,
    weights: Vec<Vec<f64>>,
    biases: Vec<Vec<f64>>,
    training: TrainInfo,
}

/// Read first, so a different version or format fails clearly before the full parse.
#[derive(Deserialize)]
struct Header {
    format: Option<String>,
    version: Option<serde_json::Value>,
    feature_set: Option<serde_json::Value>,
}

impl Trained {
    /// The model as a JSON document.
    pub fn to_json(&self) -> String {
        let m = &self.mlp;
        let file = ModelFile {
            format: FORMAT.into(),
            version: VERSION,
            feature_set: self.features,
            inputs: self.inputs.clone(),
            outputs: OUTPUTS.iter().map(|s| s.to_string()).collect(),
            activation: "silu".into(),
            layers: m.sizes().to_vec(),
            input_norm: self.input_norm.clone(),
            output_norm: self.output_norm.clone(),
            weights: (0..m.n_layers()).map(|l| m.layer(l).0.to_vec()).collect(),
            biases: (0..m.n_layers()).map(|l| m.layer(l).1.to_vec()).collect(),
            training: self.info.clone(),
        };
        // Serializing plain data with finite floats cannot fail.
        serde_json::to_string(&file).unwrap_or_default()
    }

    /// Parses a model document; `source` names it in errors (e.g. the file path).
    pub fn from_json(text: &str, source: &str) -> Result<Self, Error> {
        let at =
            |e: serde_json::Error| Error::new(format!("{source}:{}:{}: {e}", e.line(), e.column()));
        let h: Header = serde_json::from_str(text).map_err(at)?;
        if h.format.as_deref() != Some(FORMAT) {
            return Err(Error::new(format!(
                "{source}: not an aerobat MLP model (field 'format' is {:?}, expected \"{FORMAT}\")",
                h.format
            )));
        }
        match h.version.as_ref().and_then(|v| v.as_u64()) {
            Some(v) if v == u64::from(VERSION) => {}
            other => {
                return Err(Error::new(format!(
                    "{source}: field 'version' is {}, this build reads model format version {VERSION}",
                    other.map_or_else(|| format!("{:?}", h.version), |v| v.to_string())
                )));
            }
        }
        let set_name = h
            .feature_set
            .as_ref()
            .and_then(|v| v.as_str())
            .unwrap_or("");
        let set: FeatureSet = set_name
            .parse()
            .map_err(|e: Error| Error::new(format!("{source}: field 'feature_set': {e}")))?;
        let f: ModelFile = serde_json::from_str(text).map_err(at)?;
        super::features::check_inputs(set, &f.inputs).map_err(|e| {
            Error::new(format!(
                "{source}: feature set '{set}' mismatch: field 'inputs': {e}"
            ))
        })?;
        if f.outputs != OUTPUTS {
            return Err(Error::new(format!(
                "{source}: field 'outputs' is {:?}, expected {:?}",
                f.outputs, OUTPUTS
            )));
        }
        if f.activation != "silu" {
            return Err(Error::new(format!(
                "{source}: field 'activation' is '{}', only 'silu' is supported",
                f.activation
            )));
        }
        let nl = f.layers.len().saturating_sub(1);
        if f.layers.len() < 2 || f.weights.len() != nl || f.biases.len() != nl {
            return Err(Error::new(format!(
                "{source}: {} layer sizes need {nl} weight and bias arrays, found {} and {}",
                f.layers.len(),
                f.weights.len(),
                f.biases.len()
            )));
        }
        let mut params = Vec::new();
        for (l, (w, b)) in f.weights.iter().zip(&f.biases).enumerate() {
            let (nin, nout) = (f.layers[l], f.layers[l + 1]);
            if w.len() != nin * nout || b.len() != nout {
                return Err(Error::new(format!(
                    "{source}: layer {l} ({nin} → {nout}) needs {} weights and {nout} biases, \
                     found {} and {}",
                    nin * nout,
                    w.len(),
                    b.len()
                )));
            }
            params.extend_from_slice(w);
            params.extend_from_slice(b);
        }
        let mlp = Mlp::from_params(&f.layers, params)
            .ok_or_else(|| Error::new(format!("{source}: invalid layer sizes {:?}", f.layers)))?;
        if f.training.config.features != set {
            return Err(Error::new(format!(
                "{source}: field 'feature_set' is '{set}' but 'training.config.features' is '{}'",
                f.training.config.features
            )));
        }
        Trained::from_parts(set, f.inputs, mlp, f.input_norm, f.output_norm, f.training)
            .map_err(|e| Error::new(format!("{source}: {e}")))
    }

    /// Writes the model atomically (temp file + rename).
    pub fn save(&self, path: &Path) -> Result<(), Error> {
        observer::log::write_atomic(path, self.to_json().as_bytes())
            .map_err(|e| Error::new(format!("{}: {e}", path.display())))
    }

    /// Reads a model file.
    pub fn load(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::new(format!("{}: {e}", path.display())))?;
        Self::from_json(&text, &path.display().to_string())
    }

    /// Reads a model file that must use feature set `expected`.
    pub fn load_expecting(path: &Path, expected: FeatureSet) -> Result<Self, Error> {
        let m = Self::load(path)?;
        if m.features != expected {
            return Err(Error::new(format!(
                "{}: the model was trained on feature set '{}', expected '{expected}'",
                path.display(),
                m.features
            )));
        }
        Ok(m)
    }
}
