//! Bad logs through `aerobat observe` end to end: each is rejected with its line and column.

use aerobat_cli::cli::observe::{Args, run};
use generated::aerobat::Model as A;
use sim::*;
use std::path::{Path, PathBuf};

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("h3_bad_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn good_csv(d: &Path) -> String {
    let model = sim::aerobat_model().unwrap();
    let cond = Condition {
        freq_hz: 3.0,
        wind_mps: 1.0,
        pitch_deg: 0.0,
    };
    let opts = SimOptions {
        seconds: 0.01,
        ..Default::default()
    };
    let sensors = sim::sensors::SensorConfig::noise_free();
    let log = simulate_log::<A, 8, 14>(&model, &cond, &opts, &sensors, 0).unwrap();
    let p = d.join("good.csv");
    log.write_atomic(&p).unwrap();
    std::fs::read_to_string(&p).unwrap()
}

fn observe(d: &Path, name: &str, text: &str) -> Result<(), String> {
    let p = d.join(name);
    std::fs::write(&p, text).unwrap();
    run(Args {
        log: p,
        mode: aerobat_cli::cli::ModeArg::Loadcell,
        estimate: Default::default(),
        out: d.join(format!("{name}.out")),
        model: Default::default(),
    })
    .map_err(|e| e.to_string())
}

/// Replaces field `col` of data row `row` (0-based, after the header).
fn edit(text: &str, row: usize, col: &str, value: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let idx = lines[0].split(',').position(|c| c == col).unwrap();
    let mut f: Vec<String> = lines[row + 1].split(',').map(String::from).collect();
    f[idx] = value.into();
    lines[row + 1] = f.join(",");
    lines.join("\n") + "\n"
}

#[test]
fn bad_logs_are_rejected_with_line_and_column() {
    let d = dir();
    let good = good_csv(&d);
    observe(&d, "ok.csv", &good).unwrap();
    let out = std::fs::read_to_string(d.join("ok.csv.out")).unwrap();
    assert!(out.starts_with("t,fx,fy,fz,tx,ty,tz\n"));
    assert_eq!(out.lines().count(), good.lines().count());

    // Missing required column.
    let mut lines: Vec<&str> = good.lines().collect();
    let header = lines[0].replace("lc_fz", "lc_fz_renamed");
    lines[0] = &header;
    let e = observe(&d, "missing.csv", &(lines.join("\n") + "\n")).unwrap_err();
    println!("{e}");
    assert!(e.contains("lc_fz"), "{e}");

    // NaN on line 5 (data row 3), column q_e_L.
    let e = observe(&d, "nan.csv", &edit(&good, 3, "q_e_L", "NaN")).unwrap_err();
    println!("{e}");
    assert!(e.contains(":5") && e.contains("q_e_L"), "{e}");

    // Time going backwards on line 10.
    let e = observe(&d, "time.csv", &edit(&good, 8, "t", "0.0001")).unwrap_err();
    println!("{e}");
    assert!(e.contains(":10") && e.contains("'t'"), "{e}");

    // Truncated file: the last line cut in the middle.
    let cut = &good[..good.len() - 40];
    let e = observe(&d, "cut.csv", cut).unwrap_err();
    println!("{e}");
    let last_line = good.lines().count();
    assert!(e.contains(&format!(":{last_line}")), "{e}");

    // A non-number.
    let e = observe(&d, "text.csv", &edit(&good, 2, "lc_tx", "abc")).unwrap_err();
    println!("{e}");
    assert!(e.contains(":4") && e.contains("lc_tx"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}
