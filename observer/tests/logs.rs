//! The log format of observer/doc/DESIGN.md §6 on an Aerobat-shaped log: bit-exact round trip, columns found by
//! name in any order, and each kind of bad log rejected with its line and column.

use observer::log::{Log, LogError, TRUTH_COLUMNS, required_columns};
use std::path::PathBuf;

const COORDS: [&str; 8] = ["p_L", "m_L", "e_L", "f_L", "p_R", "m_R", "e_R", "f_R"];

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("observer-logs-it-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn required() -> Vec<String> {
    required_columns(&COORDS, true, true)
}

/// A 50-row log with every required column plus the truth, values of assorted magnitudes.
fn sample() -> Log {
    let mut cols = required();
    cols.extend(TRUTH_COLUMNS.iter().map(|s| s.to_string()));
    let n = cols.len();
    let mut log = Log::new(cols);
    let mut row = vec![0.0; n];
    for k in 0..50 {
        row[0] = k as f64 / 7000.0;
        for (i, v) in row.iter_mut().enumerate().skip(1) {
            *v = ((k * 31 + i * 7) as f64).sin() * 10f64.powi(i as i32 % 9 - 5);
        }
        log.push_row(&row).expect("valid row");
    }
    log
}

fn write_text(name: &str, text: &str) -> PathBuf {
    let p = dir().join(name);
    std::fs::write(&p, text).expect("write");
    p
}

fn reject(name: &str, text: &str) -> LogError {
    match Log::read_with(&write_text(name, text), &required()) {
        Ok(_) => panic!("{name} should be rejected"),
        Err(e) => e,
    }
}

/// Replaces the field of `col` on data row `row` (0-based).
fn edit(text: &str, row: usize, col: &str, value: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let idx = lines[0].split(',').position(|c| c == col).expect("column");
    let mut f: Vec<String> = lines[row + 1].split(',').map(String::from).collect();
    f[idx] = value.into();
    lines[row + 1] = f.join(",");
    lines.join("\n") + "\n"
}

#[test]
fn aerobat_log_round_trips_bit_exactly_in_any_column_order() {
    let log = sample();
    let p = dir().join("good.csv");
    log.write_atomic(&p).expect("write");
    let back = Log::read_with(&p, &required()).expect("read");
    assert_eq!(back, log);

    // Reverse the column order and add a text column: still read by name.
    let text = std::fs::read_to_string(&p).expect("read text");
    let reordered: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let mut f: Vec<&str> = l.split(',').rev().collect();
            f.push(if i == 0 { "operator" } else { "jane" });
            f.join(",") + "\n"
        })
        .collect();
    let back =
        Log::read_with(&write_text("reordered.csv", &reordered), &required()).expect("reordered");
    for c in log.columns() {
        let (a, b) = (log.column(c).expect("col"), back.column(c).expect("col"));
        assert!(
            a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
            "{c}"
        );
    }
    assert_eq!(back.ignored().len(), 1);
}

#[test]
fn bad_aerobat_logs_name_line_and_column() {
    let log = sample();
    let p = dir().join("base.csv");
    log.write_atomic(&p).expect("write");
    let good = std::fs::read_to_string(&p).expect("text");

    let e = reject("missing.csv", &good.replacen("qd_e_R", "qd_e_X", 1));
    assert_eq!(
        (e.line, e.column.as_deref()),
        (Some(1), Some("qd_e_R")),
        "{e}"
    );

    let e = reject("nan.csv", &edit(&good, 3, "tau_f_L", "NaN"));
    assert_eq!(
        (e.line, e.column.as_deref()),
        (Some(5), Some("tau_f_L")),
        "{e}"
    );

    let e = reject("inf.csv", &edit(&good, 0, "lc_fz", "-inf"));
    assert_eq!(
        (e.line, e.column.as_deref()),
        (Some(2), Some("lc_fz")),
        "{e}"
    );

    let e = reject("text.csv", &edit(&good, 10, "r12", "1,2"));
    assert_eq!(e.line, Some(12), "{e}");

    let e = reject("time.csv", &edit(&good, 20, "t", "0.001"));
    assert_eq!((e.line, e.column.as_deref()), (Some(22), Some("t")), "{e}");

    let last = good.lines().count();
    for cut in [1, 5, 40, 300] {
        let e = reject("cut.csv", &good[..good.len() - cut]);
        assert_eq!(e.line, Some(last), "cut {cut}: {e}");
        assert!(e.column.is_some(), "cut {cut}: {e}");
    }

    let e = reject("empty.csv", "");
    assert_eq!(e.line, Some(1));
    let e = reject("dup.csv", &good.replacen("px", "py", 1));
    assert_eq!((e.line, e.column.as_deref()), (Some(1), Some("py")), "{e}");
    // Display: "file:line: column 'name': message".
    let shown = reject("nan2.csv", &edit(&good, 3, "q_p_L", "nan")).to_string();
    assert!(shown.contains("nan2.csv:5: column 'q_p_L': "), "{shown}");
}
