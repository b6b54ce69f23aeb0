//! The split is by condition: train and test conditions are disjoint, and no sample of a test
//! condition reaches training.

mod regression_common;

use learn::{
    FeatureSet, Preset, Sampling, TrainConfig, build_dataset, read_manifest, split_conditions,
    train, truth_target,
};

#[test]
fn split_is_disjoint_complete_seeded_and_80_20() {
    let ids: Vec<usize> = (0..80).collect();
    let (tr, te) = split_conditions(&ids, 0.2, 7);
    assert_eq!((tr.len(), te.len()), (64, 16));
    assert!(tr.iter().all(|c| !te.contains(c)));
    let mut all: Vec<usize> = tr.iter().chain(&te).copied().collect();
    all.sort_unstable();
    assert_eq!(all, ids);
    assert_eq!(split_conditions(&ids, 0.2, 7), (tr.clone(), te.clone()));
    let (_, te2) = split_conditions(&ids, 0.2, 8);
    assert_ne!(
        te, te2,
        "a different seed should pick different test conditions"
    );
    // Unsorted input with duplicates gives the same split of the distinct ids.
    let mut messy: Vec<usize> = ids.iter().rev().copied().collect();
    messy.extend([3, 3, 9]);
    assert_eq!(split_conditions(&messy, 0.2, 7), (tr, te));
    // Both sides keep a condition.
    assert_eq!(split_conditions(&[4, 5], 0.2, 1).0.len(), 1);
    assert_eq!(split_conditions(&[4, 5], 0.99, 1).1.len(), 1);
}

#[test]
fn no_sample_of_a_test_condition_is_seen_in_training() {
    let dir = regression_common::temp_dir("split");
    // Every condition has a distinct (freq, pitch) pair, so its feature rows are recognizable.
    let conds = regression_common::grid(&[2.5, 3.0, 3.5, 4.0], &[1.0], &[0.0, -5.0, -10.0]);
    regression_common::write_dir(&dir, &conds, 200, 700.0);
    let entries = read_manifest(&dir).expect("manifest");
    assert_eq!(entries.len(), 12);
    let ids: Vec<usize> = entries.iter().map(|e| e.id).collect();
    let (train_ids, test_ids) = split_conditions(&ids, 0.2, 3);
    let sampling = Sampling {
        downsample: 3,
        warmup_s: 0.01,
    };
    let train_entries: Vec<_> = entries
        .iter()
        .filter(|e| train_ids.contains(&e.id))
        .cloned()
        .collect();
    let data = build_dataset(
        &dir,
        &train_entries,
        FeatureSet::Phase,
        &FeatureSet::Phase.default_inputs(),
        &sampling,
        truth_target,
    )
    .expect("dataset");
    assert_eq!(data.conditions(), train_ids);
    // Warm-up skip (0.01 s at 700 Hz = 7 samples), then every third: 193 / 3 rounded up.
    assert_eq!(data.len(), train_ids.len() * 193_usize.div_ceil(3));
    for i in 0..data.len() {
        let row = data.x_row(i);
        let (f, pitch) = (row[4], row[5]);
        let from_test = conds
            .iter()
            .filter(|c| test_ids.contains(&c.id))
            .any(|c| c.freq_hz == f && c.pitch_deg == pitch);
        assert!(!from_test, "row {i} carries a test condition's features");
    }
    let mut cfg = TrainConfig::new(Preset::PaperMethod, FeatureSet::Phase);
    cfg.schedule.epochs = 2;
    cfg.schedule.sampling = sampling;
    let model = train(&data, &cfg, None).expect("train");
    assert_eq!(model.info.train_conditions, train_ids);
    assert!(
        model
            .info
            .train_conditions
            .iter()
            .all(|c| !test_ids.contains(c))
    );
    // The normalization comes from the training rows only.
    let all = build_dataset(
        &dir,
        &entries,
        FeatureSet::Phase,
        &FeatureSet::Phase.default_inputs(),
        &sampling,
        truth_target,
    )
    .expect("dataset");
    let fit_all = learn::Normalization::fit(&all.x, all.n_inputs());
    let fit_train = learn::Normalization::fit(&data.x, data.n_inputs());
    assert_eq!(model.input_norm, fit_train);
    assert_ne!(model.input_norm, fit_all);
    // subset() selects exactly the training rows.
    assert_eq!(all.subset(&train_ids), data);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn manifest_and_log_errors_name_the_file() {
    let dir = regression_common::temp_dir("manifest");
    let err = read_manifest(&dir).expect_err("missing manifest");
    assert!(err.to_string().contains("manifest.json"), "{err}");
    std::fs::write(dir.join("manifest.json"), "{\"conditions\": [{\"id\": 1}]}").expect("write");
    let err = read_manifest(&dir).expect_err("no file field");
    assert!(err.to_string().contains("manifest.json: line 1"), "{err}");
    std::fs::write(
        dir.join("manifest.json"),
        "{\"conditions\": [{\"id\": 1, \"file\": \"a.csv\"}, {\"id\": 1, \"file\": \"b.csv\"}]}",
    )
    .expect("write");
    let err = read_manifest(&dir).expect_err("duplicate id");
    assert!(err.to_string().contains("twice"), "{err}");
    std::fs::write(
        dir.join("manifest.json"),
        "{\"conditions\": [{\"id\": 1, \"file\": \"a.csv\"}]}",
    )
    .expect("write");
    std::fs::write(dir.join("a.csv"), "t,freq_hz,wind_mps,pitch_deg\n0,3,1,0\n").expect("write");
    let entries = read_manifest(&dir).expect("manifest");
    let err = build_dataset(
        &dir,
        &entries,
        FeatureSet::Paper,
        &FeatureSet::Paper.default_inputs(),
        &Sampling::default(),
        |_| Ok(vec![[0.0; 3]]),
    )
    .expect_err("no plunge columns");
    assert!(
        err.to_string().contains("a.csv") && err.to_string().contains("q_p_L"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
