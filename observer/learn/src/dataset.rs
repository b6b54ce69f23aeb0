//! Training data: feature rows and targets of many conditions, built from a directory of logs.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Deserialize;

use super::Error;
use super::features::{FeatureSet, Features, features_from_columns};
use observer::log::Log;

/// Which samples of a log enter the training set.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, Deserialize)]
pub struct Sampling {
    /// Keep every `downsample`-th sample (1 keeps all). Plain decimation without a low-pass:
    /// it selects training points, it does not resample a signal.
    pub downsample: usize,
    /// Skip the samples in the first `warmup_s` seconds of each log (start-up transients of the
    /// tracking controller and of the observer, whose estimate starts at zero).
    pub warmup_s: f64,
}

impl Default for Sampling {
    fn default() -> Self {
        Sampling {
            downsample: 20,
            warmup_s: 0.1,
        }
    }
}

impl Sampling {
    /// Indices of the kept samples of a log with times `t`.
    pub fn indices(&self, t: &[f64]) -> Vec<usize> {
        let Some(&t0) = t.first() else {
            return Vec::new();
        };
        let first = t.partition_point(|&ti| ti - t0 < self.warmup_s);
        (first..t.len()).step_by(self.downsample.max(1)).collect()
    }
}

/// Rows of features with their target forces, each tagged with its condition id.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    /// Feature set of `x`.
    pub features: FeatureSet,
    /// Input names of `x` (log columns; [`crate::features::input_names`]).
    pub inputs: Vec<String>,
    /// Feature rows, `len × features.len()`, row-major.
    pub x: Vec<f64>,
    /// Target forces (N), `len × 3`, row-major.
    pub y: Vec<f64>,
    /// Condition id of each row.
    pub condition: Vec<usize>,
}

impl Dataset {
    /// An empty dataset of feature set `features` with input names `inputs`
    /// ([`crate::features::input_names`]).
    pub fn new(features: FeatureSet, inputs: Vec<String>) -> Self {
        Dataset {
            features,
            inputs,
            x: Vec::new(),
            y: Vec::new(),
            condition: Vec::new(),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.condition.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.condition.is_empty()
    }

    /// Number of inputs per row.
    pub fn n_inputs(&self) -> usize {
        self.features.len()
    }

    /// Feature row `i`.
    pub fn x_row(&self, i: usize) -> &[f64] {
        let n = self.n_inputs();
        &self.x[i * n..(i + 1) * n]
    }

    /// Distinct condition ids, sorted.
    pub fn conditions(&self) -> Vec<usize> {
        let mut ids = self.condition.clone();
        ids.sort_unstable();
        ids.dedup();
        ids
    }

    /// Appends the sampled rows of one log of condition `condition`: its features, `target`
    /// (one force per log sample) and times `t`. Returns the number of rows added.
    pub fn add(
        &mut self,
        condition: usize,
        features: &Features,
        target: &[[f64; 3]],
        t: &[f64],
        sampling: &Sampling,
    ) -> Result<usize, Error> {
        if features.set != self.features {
            return Err(Error::new(format!(
                "feature set '{}' added to a '{}' dataset",
                features.set, self.features
            )));
        }
        let n = features.rows();
        if target.len() != n || t.len() != n {
            return Err(Error::new(format!(
                "condition {condition}: {n} feature rows, {} targets, {} times",
                target.len(),
                t.len()
            )));
        }
        let idx = sampling.indices(t);
        for &i in &idx {
            let f = &target[i];
            if f.iter().any(|v| !v.is_finite()) {
                return Err(Error::new(format!(
                    "condition {condition}: target at sample {i} (t = {}) is not finite",
                    t[i]
                )));
            }
            self.x.extend_from_slice(features.row(i));
            self.y.extend_from_slice(f);
            self.condition.push(condition);
        }
        Ok(idx.len())
    }

    /// Appends the sampled rows of `log` (condition `condition`) with its target forces.
    pub fn add_log(
        &mut self,
        condition: usize,
        log: &Log,
        target: &[[f64; 3]],
        sampling: &Sampling,
    ) -> Result<usize, Error> {
        let feats = features_from_columns(log, self.features, &self.inputs)?;
        let t = log
            .require("t")
            .map_err(|e| Error::new(format!("dataset: {e}")))?;
        self.add(condition, &feats, target, t, sampling)
    }

    /// Appends all rows of `other` (same feature set).
    pub fn extend(&mut self, other: &Dataset) -> Result<(), Error> {
        if other.features != self.features || other.inputs != self.inputs {
            return Err(Error::new("datasets of different feature sets"));
        }
        self.x.extend_from_slice(&other.x);
        self.y.extend_from_slice(&other.y);
        self.condition.extend_from_slice(&other.condition);
        Ok(())
    }

    /// The rows whose condition is in `conditions`.
    pub fn subset(&self, conditions: &[usize]) -> Dataset {
        let mut out = Dataset::new(self.features, self.inputs.clone());
        let n = self.n_inputs();
        for (i, c) in self.condition.iter().enumerate() {
            if conditions.contains(c) {
                out.x.extend_from_slice(&self.x[i * n..(i + 1) * n]);
                out.y.extend_from_slice(&self.y[i * 3..i * 3 + 3]);
                out.condition.push(*c);
            }
        }
        out
    }
}

pub use sim::ManifestEntry;

/// Reads and checks `dir/manifest.json` ([`sim::Manifest::read`]): only each condition's
/// `id` and `file` are needed; ids and files are unique and files stay inside `dir`.
pub fn read_manifest(dir: &Path) -> Result<Vec<ManifestEntry>, Error> {
    let path = dir.join("manifest.json");
    let m = sim::Manifest::read(&path).map_err(|e| Error::new(e.to_string()))?;
    Ok(m.conditions)
}

/// Path of a manifest entry's log.
pub fn log_path(dir: &Path, entry: &ManifestEntry) -> PathBuf {
    dir.join(&entry.file)
}

/// The true aerodynamic force of a synthetic log (`aero_fx`, `aero_fy`, `aero_fz`), for
/// evaluation only ([`sim::truth_force`]).
pub fn truth_target(log: &Log) -> Result<Vec<[f64; 3]>, Error> {
    Ok(sim::truth_force(log)?)
}

/// Reads each listed condition's log (in parallel, one log in memory per worker), computes its
/// target with `target` and keeps the rows chosen by `sampling`. Rows follow the order of
/// `entries`, so the result does not depend on the thread count.
pub fn build_dataset<F>(
    dir: &Path,
    entries: &[ManifestEntry],
    features: FeatureSet,
    inputs: &[String],
    sampling: &Sampling,
    target: F,
) -> Result<Dataset, Error>
where
    F: Fn(&Log) -> Result<Vec<[f64; 3]>, Error> + Sync,
{
    let parts: Vec<Result<Dataset, Error>> = entries
        .par_iter()
        .map(|entry| {
            let path = log_path(dir, entry);
            let log = Log::read(&path).map_err(|e| Error::new(e.to_string()))?;
            let y =
                target(&log).map_err(|e| Error::new(format!("{}: target: {e}", path.display())))?;
            let mut part = Dataset::new(features, inputs.to_vec());
            part.add_log(entry.id, &log, &y, sampling)
                .map_err(|e| Error::new(format!("{}: {e}", path.display())))?;
            Ok(part)
        })
        .collect();
    let mut out = Dataset::new(features, inputs.to_vec());
    for p in parts {
        out.extend(&p?)?;
    }
    Ok(out)
}
