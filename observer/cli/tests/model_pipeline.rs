//! The model is the single source of truth through every command (issue 11, item 4):
//!
//! - a `--model-file` whose dynamics no compiled model has (the re-weighed Aerobat) is refused,
//!   by every pipeline command, with a message naming the model and saying how to compile it;
//!   the same file with only its gait changed runs Aerobat's compiled code with that gait;
//! - the known-input observer modes refuse a log whose joint columns are not the model's,
//!   naming the missing and the extra columns;
//! - the whole pipeline (generate → observe in all three modes → train → predict) runs with
//!   `--model flapper`, a second floating model that is not Aerobat.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn aerobat(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aerobat"))
        .args(args)
        .output()
        .expect("the aerobat binary runs")
}

fn ok(args: &[&str]) -> String {
    let out = aerobat(args);
    assert!(
        out.status.success(),
        "aerobat {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn fails(args: &[&str]) -> String {
    let out = aerobat(args);
    assert!(!out.status.success(), "aerobat {args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("aerobat-models-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// The shipped Aerobat file as JSON, edited by `edit`, written to `dir/name`.
fn edited_aerobat(dir: &Path, name: &str, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/aerobat.json");
    let text = std::fs::read_to_string(path).expect("models/aerobat.json");
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    edit(&mut v);
    let out = dir.join(name);
    std::fs::write(&out, serde_json::to_string_pretty(&v).expect("JSON")).expect("write");
    out
}

/// A small CSV reader: the header and the columns by name.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).expect("csv");
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    let mut cols = vec![Vec::new(); header.len()];
    for line in lines {
        for (c, x) in cols.iter_mut().zip(line.split(',')) {
            c.push(x.parse::<f64>().expect("number"));
        }
    }
    (header, cols)
}

fn column<'a>(csv: &'a (Vec<String>, Vec<Vec<f64>>), name: &str) -> &'a [f64] {
    let i = csv
        .0
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    &csv.1[i]
}

/// RMS of a − b over samples `range`, over the RMS of b.
fn nrmse(a: &[f64], b: &[f64], range: std::ops::Range<usize>) -> f64 {
    let (mut e, mut r) = (0.0, 0.0);
    for (x, y) in a[range.clone()].iter().zip(&b[range]) {
        e += (x - y) * (x - y);
        r += y * y;
    }
    (e / r).sqrt()
}

#[test]
fn a_reweighed_aerobat_is_refused_and_a_new_gait_runs() {
    let d = temp("reweighed");
    // The case: the body's mass 0.02 → 0.5 kg.
    let heavy = edited_aerobat(&d, "heavy.json", |v| v["bodies"][0]["mass"] = 0.5.into());
    let logs = d.join("logs");
    let err = fails(&[
        "generate",
        "--model-file",
        s(&heavy),
        "--out",
        s(&logs),
        "--grid",
        "f=3:wind=1:pitch=0",
        "--seconds",
        "0.3",
    ]);
    assert!(err.contains("heavy.json"), "{err}");
    assert!(err.contains("model 'aerobat'"), "{err}");
    assert!(
        err.contains("body 'body' field 'mass' (0.5 vs 0.02)"),
        "{err}"
    );
    assert!(
        err.contains("copy it into models/") && err.contains("cargo build --release"),
        "{err}"
    );
    assert!(!logs.join("manifest.json").exists(), "nothing is written");

    // The same refusal in the other pipeline commands that take a model file.
    let nominal = d.join("nominal");
    ok(&[
        "generate",
        "--out",
        s(&nominal),
        "--grid",
        "f=3:wind=1:pitch=0",
        "--seconds",
        "0.3",
    ]);
    let log = nominal.join("cond_000.csv");
    for args in [
        vec!["observe", "--log", s(&log), "--mode", "loadcell"],
        vec!["train", "--data", s(&nominal), "--epochs", "1"],
    ] {
        let mut args = args.clone();
        let out = d.join("out.csv");
        args.extend(["--out", s(&out), "--model-file", s(&heavy)]);
        let err = fails(&args);
        assert!(
            err.contains("dynamics match no compiled model"),
            "{args:?}: {err}"
        );
    }

    // Only the gait changed: the fingerprint is Aerobat's, the run uses the file's gait.
    let slow = edited_aerobat(&d, "slow.json", |v| {
        v["gait"]["angles"]["p_L"]["amplitude"] = 0.5.into()
    });
    let slow_logs = d.join("slow");
    ok(&[
        "generate",
        "--model-file",
        s(&slow),
        "--out",
        s(&slow_logs),
        "--grid",
        "f=3:wind=1:pitch=0",
        "--seconds",
        "0.3",
    ]);
    let a = read_csv(&log);
    let b = read_csv(&slow_logs.join("cond_000.csv"));
    let span = |c: &[f64]| {
        c.iter().copied().fold(f64::MIN, f64::max) - c.iter().copied().fold(f64::MAX, f64::min)
    };
    let (pa, pb) = (span(column(&a, "q_p_L")), span(column(&b, "q_p_L")));
    // Stroke 2 × 0.94 rad nominally, 2 × 0.5 rad with the file's gait.
    assert!(
        (pa - 1.88).abs() < 0.1 && (pb - 1.0).abs() < 0.1,
        "{pa} {pb}"
    );
    assert_ne!(column(&a, "lc_fz"), column(&b, "lc_fz"));
    // And its log runs through the observer with the same file.
    ok(&[
        "observe",
        "--model-file",
        s(&slow),
        "--log",
        s(&slow_logs.join("cond_000.csv")),
        "--mode",
        "loadcell",
        "--out",
        s(&d.join("slow.csv")),
    ]);
    // --model and a file of another model's dynamics contradict each other.
    let err = fails(&[
        "generate",
        "--model",
        "flapper",
        "--model-file",
        s(&slow),
        "--out",
        s(&d.join("x")),
    ]);
    assert!(
        err.contains("--model flapper") && err.contains("'aerobat'"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn models_that_cannot_run_the_pipeline_are_named() {
    let d = temp("unfit");
    let out = d.join("o");
    let err = fails(&["generate", "--model", "pendulum", "--out", s(&out)]);
    assert!(err.contains("'pendulum' has a fixed base"), "{err}");
    let err = fails(&["generate", "--model", "chain12", "--out", s(&out)]);
    assert!(
        err.contains("'chain12'") && err.contains("no gait"),
        "{err}"
    );
    let err = fails(&["generate", "--model", "nosuch", "--out", s(&out)]);
    assert!(
        err.contains("no compiled model 'nosuch'") && err.contains("flapper"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn known_input_modes_need_the_models_joint_columns() {
    let d = temp("columns");
    let logs = d.join("logs");
    ok(&[
        "generate",
        "--model",
        "flapper",
        "--out",
        s(&logs),
        "--grid",
        "f=5:wind=1:pitch=0",
        "--seconds",
        "0.3",
    ]);
    let log = logs.join("cond_000.csv");
    // A flapper log read as Aerobat's: every Aerobat joint column is missing, every flapper
    // one is extra.
    for mode in ["loadcell", "joints"] {
        let err = fails(&[
            "observe",
            "--model",
            "aerobat",
            "--log",
            s(&log),
            "--mode",
            mode,
            "--out",
            s(&d.join("o.csv")),
        ]);
        assert!(err.contains(&format!("--mode {mode}")), "{err}");
        assert!(err.contains("missing q_p_L, q_m_L"), "{err}");
        assert!(
            err.contains("extra q_s_L, q_w_L, q_s_R, q_w_R, qd_s_L"),
            "{err}"
        );
    }
    // One renamed joint: exactly its three columns are missing and three are extra.
    let text = std::fs::read_to_string(&log).expect("log");
    let renamed = text.replacen("_w_R,", "_sweep_R,", 3);
    let bad = d.join("renamed.csv");
    std::fs::write(&bad, renamed).expect("write");
    let err = fails(&[
        "observe",
        "--model",
        "flapper",
        "--log",
        s(&bad),
        "--mode",
        "loadcell",
        "--out",
        s(&d.join("o.csv")),
    ]);
    assert!(
        err.contains("missing q_w_R, qd_w_R, tau_w_R; extra q_sweep_R, qd_sweep_R, tau_sweep_R"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_whole_pipeline_runs_on_a_second_floating_model() {
    let d = temp("flapper");
    let logs = d.join("logs");
    ok(&[
        "generate",
        "--model",
        "flapper",
        "--out",
        s(&logs),
        "--grid",
        "f=5,6:wind=1:pitch=0,-10",
        "--seconds",
        "0.6",
    ]);
    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(logs.join("manifest.json")).expect("manifest"),
    )
    .expect("JSON");
    assert_eq!(manifest["model"], "flapper");
    assert_eq!(manifest["conditions"].as_array().map(Vec::len), Some(4));
    let log = logs.join("cond_001.csv");
    let truth = read_csv(&log);
    for c in ["s_L", "w_L", "s_R", "w_R"] {
        for p in ["q_", "qd_", "tau_"] {
            assert!(truth.0.contains(&format!("{p}{c}")), "{p}{c}");
        }
    }
    assert!(!truth.0.iter().any(|h| h == "q_p_L"));
    // Scored after the controller's and observer's start-up (0.15 s) and before the last
    // 30 ms, where the offline smoothing's backward pass starts.
    let n = truth.1[0].len();
    let scored = n / 4..n - 150;
    for (mode, columns) in [("free", 7), ("loadcell", 7), ("joints", 4)] {
        let out = d.join(format!("{mode}.csv"));
        ok(&[
            "observe",
            "--model",
            "flapper",
            "--log",
            s(&log),
            "--mode",
            mode,
            "--out",
            s(&out),
        ]);
        let est = read_csv(&out);
        assert_eq!(est.0.len(), columns, "{mode}: {:?}", est.0);
        for c in ["fx", "fy", "fz"] {
            assert!(column(&est, c).iter().all(|x| x.is_finite()), "{mode} {c}");
        }
        let (ex, ez) = (
            nrmse(
                column(&est, "fx"),
                column(&truth, "aero_fx"),
                scored.clone(),
            ),
            nrmse(
                column(&est, "fz"),
                column(&truth, "aero_fz"),
                scored.clone(),
            ),
        );
        match mode {
            // The inertia-compensated load cell tracks the true aerodynamic force.
            // Measured: 11 % and 3 % (Fx is small, 25 mN RMS, against 2 mN of noise).
            "loadcell" => assert!(ex < 0.15 && ez < 0.06, "{mode}: {ex} {ez}"),
            // One plate per wing, its two force components fitted to its two joint torques.
            // Measured: 11 % and 5 %.
            "joints" => assert!(ex < 0.2 && ez < 0.1, "{mode}: {ex} {ez}"),
            // A clamped body's rows hold the clamp's wrench: not the aerodynamic force.
            _ => assert!(ez > 1.0, "{mode}: {ez}"),
        }
    }
    let mlp = d.join("mlp.json");
    for features in ["phase", "paper"] {
        ok(&[
            "train",
            "--model",
            "flapper",
            "--data",
            s(&logs),
            "--out",
            s(&mlp),
            "--features",
            features,
            "--preset",
            "paper-method",
            "--epochs",
            "2",
            "--downsample",
            "50",
        ]);
        let net: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&mlp).expect("mlp")).expect("JSON");
        if features == "paper" {
            // The paper's plunge angles are the flapper's stroke angles.
            assert_eq!(net["inputs"][0], "q_s_L");
            assert_eq!(net["inputs"][1], "q_s_R");
        }
        let pred = d.join("pred.csv");
        ok(&[
            "predict",
            "--model",
            "flapper",
            "--mlp",
            s(&mlp),
            "--log",
            s(&log),
            "--out",
            s(&pred),
        ]);
        let p = read_csv(&pred);
        assert_eq!(p.0, ["t", "fx", "fy", "fz"]);
        assert_eq!(p.1[0].len(), truth.1[0].len());
        assert!(p.1.iter().flatten().all(|x| x.is_finite()));
    }
    // The flapper's network does not read an Aerobat log.
    let err = fails(&[
        "predict",
        "--model",
        "aerobat",
        "--mlp",
        s(&mlp),
        "--log",
        s(&log),
        "--out",
        s(&d.join("p.csv")),
    ]);
    assert!(err.contains("'aerobat'"), "{err}");
    // Training on the flapper's logs as Aerobat's is refused by the manifest's model name.
    let err = fails(&[
        "train",
        "--data",
        s(&logs),
        "--out",
        s(&d.join("m.json")),
        "--epochs",
        "1",
    ]);
    assert!(
        err.contains("'flapper'") && err.contains("--model flapper"),
        "{err}"
    );

    // The whole study, shortened (the figures need two wingbeats of the quick grid's 3 Hz,
    // from a downstroke, after the 0.25 s warm-up): the report names the model.
    let study = d.join("study");
    ok(&[
        "reproduce",
        "--model",
        "flapper",
        "--quick",
        "--seconds",
        "1.2",
        "--epochs",
        "2",
        "--out",
        s(&study),
    ]);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(study.join("report.json")).expect("report"))
            .expect("JSON");
    assert_eq!(report["model"], "flapper");
    let lc = &report["estimators"]["observer_loadcell"]["nrmse_vs_truth"];
    let (x, z) = (lc[0].as_f64(), lc[2].as_f64());
    assert!(
        x.is_some_and(|x| x < 0.2) && z.is_some_and(|z| z < 0.1),
        "{lc}"
    );
    let _ = std::fs::remove_dir_all(&d);
}
