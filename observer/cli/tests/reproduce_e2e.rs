//! End to end: `aerobat reproduce --quick` writes a report with the documented schema and three
//! valid SVG figures in the paper's colours.

use serde_json::Value;
use std::process::Command;

#[test]
fn reproduce_quick_writes_report_and_figures() {
    let out = std::env::temp_dir().join(format!("aerobat-e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = Command::new(env!("CARGO_BIN_EXE_aerobat"))
        .args(["reproduce", "--quick", "--out"])
        .arg(&out)
        .output()
        .expect("the aerobat binary runs");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "reproduce failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    for name in [
        "observer_loadcell",
        "observer_joints",
        "regression_paper",
        "regression_phase",
        "paper regression",
        "paper observer",
        "vs_truth",
        "vs_measured",
    ] {
        assert!(stdout.contains(name), "table lacks {name}:\n{stdout}");
    }

    let text = std::fs::read_to_string(out.join("report.json")).expect("report.json written");
    let r: Value = serde_json::from_str(&text).expect("report.json is JSON");
    assert_eq!(r["model"], "aerobat");
    let c = &r["conditions"];
    let (total, train, test) = (
        c["total"].as_u64().expect("total"),
        c["train"].as_u64().expect("train"),
        c["test"].as_u64().expect("test"),
    );
    assert_eq!(total, 8);
    assert_eq!(train + test, total);
    assert_eq!(
        c["test_ids"].as_array().expect("test_ids").len() as u64,
        test
    );
    assert_eq!(r["sample_rate_hz"].as_f64(), Some(7000.0));
    for est in [
        "observer_loadcell",
        "observer_joints",
        "regression_paper",
        "regression_phase",
        "hybrid",
        "hybrid_causal",
    ] {
        let e = &r["estimators"][est];
        for key in [
            "rmse_vs_truth",
            "rmse_vs_measured",
            "nrmse_vs_truth",
            "nrmse_vs_measured",
        ] {
            let a = e[key].as_array().unwrap_or_else(|| panic!("{est}.{key}"));
            assert_eq!(a.len(), 3, "{est}.{key} has Fx Fy Fz");
        }
        for x in e["rmse_vs_truth"].as_array().expect("rmse") {
            let x = x.as_f64().expect("rmse is a number");
            assert!(x.is_finite() && x >= 0.0);
        }
    }
    assert_eq!(r["paper"]["regression"][0].as_f64(), Some(0.0401));
    assert_eq!(r["paper"]["observer"][2].as_f64(), Some(0.1322));
    // Every estimator on every off-grid scenario; the ablation on the nominal set too.
    for sc in ["gust", "damaged-wing", "wing-mass"] {
        for est in [
            "observer_joints",
            "regression_phase",
            "hybrid",
            "hybrid_causal",
        ] {
            let a = r["scenarios"][sc][est]["nrmse_vs_truth"].as_array();
            assert_eq!(a.map(Vec::len), Some(3), "scenarios.{sc}.{est}");
        }
    }
    for set in ["nominal", "gust", "damaged-wing", "wing-mass"] {
        for v in ["hybrid", "without_residual", "without_phase"] {
            assert!(
                r["ablation"][set][v]["samples"].as_u64() > Some(0),
                "ablation.{set}.{v}"
            );
        }
    }
    for k in [
        "generate",
        "observe",
        "train",
        "train_hybrid",
        "evaluate",
        "scenarios",
        "total",
    ] {
        assert!(r["timings_s"][k].as_f64().is_some(), "timings_s.{k}");
    }

    let figures: Vec<&str> = r["figures"]
        .as_array()
        .expect("figures")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    assert_eq!(
        figures,
        [
            "fx.svg",
            "fy.svg",
            "fz.svg",
            "gust_fx.svg",
            "gust_fy.svg",
            "gust_fz.svg"
        ]
    );
    for f in figures {
        let svg = std::fs::read_to_string(out.join(f)).expect("figure written");
        let svg = svg.trim();
        assert!(svg.starts_with("<svg") || svg.starts_with("<?xml"), "{f}");
        assert!(svg.ends_with("</svg>"), "{f} is complete");
        for colour in ["#000000", "#00FFFF", "#FF00FF"] {
            assert!(
                svg.contains(&format!("stroke=\"{colour}\"")),
                "{f} lacks a {colour} line"
            );
        }
        assert!(
            svg.contains("% of wingbeat") && svg.contains("(N)"),
            "{f} axis labels"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
