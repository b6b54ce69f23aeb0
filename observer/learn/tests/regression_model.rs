//! Model files, inference and determinism.

mod regression_common;

use learn::{
    Dataset, FeatureSet, Preset, Sampling, TrainConfig, Trained, features_from_log, train,
    truth_target,
};

fn small_data(set: FeatureSet) -> Dataset {
    let conds = regression_common::grid(&[2.5, 3.5], &[0.5, 2.0], &[0.0, -15.0]);
    let mut data = Dataset::new(set, set.default_inputs());
    let sampling = Sampling {
        downsample: 5,
        warmup_s: 0.0,
    };
    for c in &conds {
        let log = regression_common::log(c, 300, 700.0);
        let y = truth_target(&log).expect("truth");
        data.add_log(c.id, &log, &y, &sampling).expect("add");
    }
    data
}

fn quick(preset: Preset, set: FeatureSet, seed: u64) -> Trained {
    let mut cfg = TrainConfig::new(preset, set);
    cfg.schedule.epochs = 3;
    cfg.schedule.batch_size = 32;
    cfg.schedule.seed = seed;
    train(&small_data(set), &cfg, None).expect("train")
}

#[test]
fn same_seed_gives_identical_weights() {
    for set in FeatureSet::ALL {
        let a = quick(Preset::PaperMethod, set, 11);
        let b = quick(Preset::PaperMethod, set, 11);
        assert_eq!(a.mlp.params(), b.mlp.params(), "{set}");
        assert_eq!(a.info.loss_history, b.info.loss_history);
        let c = quick(Preset::PaperMethod, set, 12);
        assert_ne!(
            a.mlp.params(),
            c.mlp.params(),
            "{set}: another seed, other weights"
        );
    }
}

#[test]
fn weights_do_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| quick(Preset::PaperMethod, FeatureSet::Phase, 21))
    };
    assert_eq!(run(1).mlp.params(), run(2).mlp.params());
}

#[test]
fn single_sample_inference_equals_training_forward_pass() {
    for (preset, set) in [
        (Preset::PaperResults, FeatureSet::Phase),
        (Preset::PaperMethod, FeatureSet::Paper),
    ] {
        let mut model = quick(preset, set, 1);
        assert_eq!(
            model.mlp.sizes()[1..model.mlp.sizes().len() - 1],
            preset.hidden()[..]
        );
        let c = regression_common::Cond {
            id: 99,
            freq_hz: 3.2,
            wind_mps: 1.2,
            pitch_deg: -7.0,
        };
        let log = regression_common::log(&c, 500, 7000.0);
        let feats = features_from_log(&log, set, &sim::aerobat_model().unwrap()).expect("features");
        let batch = model.predict_batch(&feats).expect("batch");
        let mut worst: f64 = 0.0;
        for (i, b) in batch.iter().enumerate() {
            let mut out = [0.0; 3];
            model.predict(feats.row(i), &mut out);
            for k in 0..3 {
                worst = worst.max((out[k] - b[k]).abs());
            }
        }
        assert!(worst <= 1e-12, "{set}: max |single − batch| = {worst:e}");
        assert!(
            batch.iter().any(|b| b[0].abs() > 1e-3),
            "non-trivial outputs"
        );
    }
}

#[test]
fn save_load_round_trip_is_bit_exact() {
    let dir = regression_common::temp_dir("model");
    let path = dir.join("model.json");
    let mut model = quick(Preset::PaperMethod, FeatureSet::Phase, 5);
    model.info.test_conditions = vec![1, 4];
    model.save(&path).expect("save");
    let mut back = Trained::load(&path).expect("load");
    // The wall-clock time is not saved (model files are byte-reproducible).
    assert_eq!(back.info.seconds, 0.0);
    model.info.seconds = 0.0;
    assert_eq!(back, model);
    let x = [0.3, -0.2, 0.5, 0.9, 3.0, -5.0, 1.0];
    let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
    model.predict(&x, &mut a);
    back.predict(&x, &mut b);
    assert_eq!(a, b);
    assert!(Trained::load_expecting(&path, FeatureSet::Phase).is_ok());
    let err = Trained::load_expecting(&path, FeatureSet::Paper).expect_err("wrong set");
    assert!(err.to_string().contains("feature set 'phase'"), "{err}");
    // No temp file is left behind by the atomic write.
    let names: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .map(|e| e.expect("e").file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mismatched_version_or_feature_set_is_a_clear_error() {
    let model = quick(Preset::PaperMethod, FeatureSet::Paper, 2);
    let json = model.to_json();
    assert!(Trained::from_json(&json, "m.json").is_ok());

    let v2 = json.replacen("\"version\":1", "\"version\":2", 1);
    let err = Trained::from_json(&v2, "m.json").expect_err("version");
    assert!(
        err.to_string().contains("m.json") && err.to_string().contains("version"),
        "{err}"
    );

    // The file says 'phase' but its inputs and layers are the paper set's.
    let wrong = json.replacen("\"feature_set\":\"paper\"", "\"feature_set\":\"phase\"", 1);
    assert_ne!(wrong, json);
    let err = Trained::from_json(&wrong, "m.json").expect_err("feature set");
    assert!(
        err.to_string().contains("feature set 'phase' mismatch"),
        "{err}"
    );

    let unknown = json.replacen("\"feature_set\":\"paper\"", "\"feature_set\":\"magic\"", 1);
    let err = Trained::from_json(&unknown, "m.json").expect_err("unknown set");
    assert!(
        err.to_string().contains("unknown feature set 'magic'"),
        "{err}"
    );

    let other = json.replacen("\"format\":\"aerobat-mlp\"", "\"format\":\"onnx\"", 1);
    assert!(Trained::from_json(&other, "m.json").is_err());

    let truncated = &json[..json.len() / 2];
    let err = Trained::from_json(truncated, "m.json").expect_err("truncated");
    assert!(err.to_string().starts_with("m.json:1:"), "{err}");

    let nan = json.replacen("\"std\":[", "\"std\":[-1.0,", 1);
    assert!(Trained::from_json(&nan, "m.json").is_err());
}

#[test]
fn predicting_a_log_with_missing_columns_names_the_column() {
    let model = quick(Preset::PaperMethod, FeatureSet::Paper, 2);
    let log = observer::log::Log::from_columns(vec![
        ("t".into(), vec![0.0, 0.1]),
        ("freq_hz".into(), vec![3.0, 3.0]),
        ("pitch_deg".into(), vec![0.0, 0.0]),
        ("wind_mps".into(), vec![1.0, 1.0]),
        ("q_p_L".into(), vec![0.0, 0.1]),
    ])
    .expect("log");
    let err = model.predict_log(&log).expect_err("missing q_p_R");
    assert!(err.to_string().contains("q_p_R"), "{err}");
}

#[test]
fn phase_features_follow_the_crank_phase() {
    let c = regression_common::Cond {
        id: 0,
        freq_hz: 4.0,
        wind_mps: 1.5,
        pitch_deg: -10.0,
    };
    let log = regression_common::log(&c, 100, 1000.0);
    let f =
        features_from_log(&log, FeatureSet::Phase, &sim::aerobat_model().unwrap()).expect("phase");
    let t = 0.037;
    let phi = std::f64::consts::TAU * 4.0 * t;
    let row = f.row(37);
    let expect = [
        phi.sin(),
        phi.cos(),
        (2.0 * phi).sin(),
        (2.0 * phi).cos(),
        4.0,
        -10.0,
        1.5,
    ];
    for (a, b) in row.iter().zip(expect) {
        assert!((a - b).abs() < 1e-14, "{row:?} vs {expect:?}");
    }
    let p =
        features_from_log(&log, FeatureSet::Paper, &sim::aerobat_model().unwrap()).expect("paper");
    let q = log.require("q_p_L").expect("q");
    assert_eq!(p.row(37), &[q[37], q[37], 4.0, -10.0, 1.5]);
}
