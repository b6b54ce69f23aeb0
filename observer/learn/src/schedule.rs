//! The training settings every network of this crate shares: the hidden layers' bounds and the
//! optimizer's schedule (epochs, batch, Adam's cosine-decayed rate, seed, sampled rows), with
//! their defaults and their validation, in one place.
//!
//! [`crate::TrainConfig`] (the force regression) and [`crate::hybrid::HybridConfig`] (the hybrid
//! estimator) each embed a [`Schedule`]; the regression's model file stores it flattened into
//! its `training.config` object, so the file format is the one it always was.

use observer::progress::Progress;
use serde::{Deserialize, Serialize};

use super::{Error, Sampling};

/// Most training epochs.
pub const MAX_EPOCHS: usize = 100_000;
/// Largest mini-batch.
pub const MAX_BATCH_SIZE: usize = 1 << 20;
/// Most hidden layers.
pub const MAX_LAYERS: usize = 16;
/// Widest hidden layer.
pub const MAX_WIDTH: usize = 4096;
/// Largest downsampling factor (one sample in a million).
pub const MAX_DOWNSAMPLE: usize = 1_000_000;

/// Default number of epochs of the default protocol (see the README's regression section).
pub const DEFAULT_EPOCHS: usize = 40;

/// How a network is optimized: mini-batch Adam with a cosine-decayed rate over seeded,
/// shuffled rows. Same schedule and data → same weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    /// Passes over the training rows.
    pub epochs: usize,
    /// Rows per Adam step.
    pub batch_size: usize,
    /// Initial Adam learning rate (on normalized data).
    pub learning_rate: f64,
    /// The rate decays along a cosine to `learning_rate · final_lr_fraction` at the last step.
    pub final_lr_fraction: f64,
    /// Seed of the initialization and of the shuffling (ChaCha8) (and of the regression's
    /// split).
    pub seed: u64,
    /// Which samples of each log are used for training.
    pub sampling: Sampling,
}

impl Default for Schedule {
    /// The default protocol: 40 epochs, batch 256, Adam 2e-3 decayed to 2 %, seed 0, every
    /// 20th sample after 0.1 s.
    fn default() -> Self {
        Schedule {
            epochs: DEFAULT_EPOCHS,
            batch_size: 256,
            learning_rate: 2e-3,
            final_lr_fraction: 0.02,
            seed: 0,
            sampling: Sampling::default(),
        }
    }
}

impl Schedule {
    /// Rejects schedules that cannot train or that exceed the stated bounds.
    pub fn validate(&self) -> Result<(), Error> {
        if self.epochs == 0 || self.batch_size == 0 {
            return Err(Error::new("epochs and batch size must be at least 1"));
        }
        if self.epochs > MAX_EPOCHS || self.batch_size > MAX_BATCH_SIZE {
            return Err(Error::new(format!(
                "epochs must be at most {MAX_EPOCHS} and batch size at most {MAX_BATCH_SIZE}"
            )));
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return Err(Error::new(format!(
                "learning rate must be positive, got {}",
                self.learning_rate
            )));
        }
        if !(0.0..=1.0).contains(&self.final_lr_fraction) {
            return Err(Error::new(format!(
                "final_lr_fraction must be in [0, 1], got {}",
                self.final_lr_fraction
            )));
        }
        if self.sampling.downsample == 0 || self.sampling.downsample > MAX_DOWNSAMPLE {
            return Err(Error::new(format!(
                "downsample must be in 1..={MAX_DOWNSAMPLE}, got {}",
                self.sampling.downsample
            )));
        }
        if !(self.sampling.warmup_s.is_finite() && self.sampling.warmup_s >= 0.0) {
            return Err(Error::new(format!(
                "warm-up must be a finite number of seconds ≥ 0, got {}",
                self.sampling.warmup_s
            )));
        }
        Ok(())
    }

    /// The learning rate at optimizer step `step` of `total_steps`.
    pub fn learning_rate_at(&self, step: usize, total_steps: usize) -> f64 {
        super::adam::cosine_lr(
            self.learning_rate,
            self.final_lr_fraction,
            step as f64 / total_steps.max(1) as f64,
        )
    }
}

/// Closes one epoch of a training loop: a non-finite mean loss is an error (the run
/// diverged), otherwise it joins `history` and `progress` advances.
pub(crate) fn finish_epoch(
    mean_loss: f64,
    history: &mut Vec<f64>,
    progress: Option<&dyn Progress>,
) -> Result<(), Error> {
    if !mean_loss.is_finite() {
        return Err(Error::new(format!(
            "training diverged (loss {mean_loss}); lower the learning rate"
        )));
    }
    history.push(mean_loss);
    if let Some(pb) = progress {
        pb.message(&format!("loss {mean_loss:.4e}"));
        pb.advance(1);
    }
    Ok(())
}

/// Rejects hidden layer widths that cannot train or that exceed [`MAX_LAYERS`] and
/// [`MAX_WIDTH`].
pub fn validate_hidden(hidden: &[usize]) -> Result<(), Error> {
    if hidden.is_empty() || hidden.contains(&0) {
        return Err(Error::new(format!(
            "hidden layers must be non-empty and non-zero, got {hidden:?}"
        )));
    }
    if hidden.len() > MAX_LAYERS || hidden.iter().any(|&w| w > MAX_WIDTH) {
        return Err(Error::new(format!(
            "at most {MAX_LAYERS} hidden layers of at most {MAX_WIDTH} units, got {hidden:?}"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_every_bound_is_enforced() {
        assert!(Schedule::default().validate().is_ok());
        let bad: [fn(&mut Schedule); 9] = [
            |s| s.epochs = 0,
            |s| s.batch_size = 0,
            |s| s.epochs = MAX_EPOCHS + 1,
            |s| s.batch_size = MAX_BATCH_SIZE + 1,
            |s| s.learning_rate = f64::NAN,
            |s| s.learning_rate = -1e-3,
            |s| s.final_lr_fraction = 1.5,
            |s| s.sampling.downsample = MAX_DOWNSAMPLE + 1,
            |s| s.sampling.warmup_s = -1.0,
        ];
        for f in bad {
            let mut s = Schedule::default();
            f(&mut s);
            assert!(s.validate().is_err(), "{s:?} accepted");
        }
        assert!(validate_hidden(&[64, 64]).is_ok());
        for h in [
            vec![],
            vec![64, 0],
            vec![MAX_WIDTH + 1],
            vec![8; MAX_LAYERS + 1],
        ] {
            assert!(validate_hidden(&h).is_err(), "{h:?} accepted");
        }
    }

    #[test]
    fn the_schedule_flattens_into_its_parent_object() {
        #[derive(Serialize, Deserialize, PartialEq, Debug)]
        struct Parent {
            a: u8,
            #[serde(flatten)]
            s: Schedule,
            b: u8,
        }
        let p = Parent {
            a: 1,
            s: Schedule::default(),
            b: 2,
        };
        let text = serde_json::to_string(&p).expect("serialize");
        assert_eq!(
            text,
            r#"{"a":1,"epochs":40,"batch_size":256,"learning_rate":0.002,"final_lr_fraction":0.02,"seed":0,"sampling":{"downsample":20,"warmup_s":0.1},"b":2}"#
        );
        assert_eq!(serde_json::from_str::<Parent>(&text).expect("parse"), p);
    }
}
