//! Random mutations of valid files through the two readers of user files: the log reader
//! (`Log::read`, `Log::read_with`, `Log::read_only`) and the model reader (`model::parse`).
//! Truncations, byte flips, inserted and deleted bytes, swapped and duplicated rows, huge and
//! non-finite numbers. Every case must return `Ok` or an error, never panic, and no reader may
//! write or change any file (the directory is compared byte for byte after all cases).
//!
//! Cases per reader: `FUZZ_CASES` (default 10,000; CI runs the default).

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn cases() -> u32 {
    std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000)
}

/// A valid log of the estimator's format: 12 rows, the Aerobat's columns.
fn valid_log() -> String {
    let model = observer::aerobat_model().expect("model");
    let coords: Vec<&str> = model.coordinates.iter().map(String::as_str).collect();
    let cols = observer::log::required_columns(&coords, true, true);
    let mut text = cols.join(",");
    text.push('\n');
    for r in 0..12 {
        let row: Vec<String> = cols
            .iter()
            .map(|c| match c.as_str() {
                "t" => format!("{}", r as f64 / 7000.0),
                "r00" | "r11" | "r22" => "1".into(),
                c if c.starts_with('r') && c.len() == 3 => "0".into(),
                _ => format!("{}", 0.001 * (r as f64 + 1.0)),
            })
            .collect();
        text.push_str(&row.join(","));
        text.push('\n');
    }
    text
}

/// One mutation of a text file.
#[derive(Clone, Debug)]
enum Mutation {
    Truncate(usize),
    FlipByte(usize, u8),
    Insert(usize, u8),
    Delete(usize),
    SwapLines(usize, usize),
    DuplicateLine(usize),
    HugeNumber(usize, &'static str),
}

const HUGE: [&str; 8] = [
    "1e308",
    "-1.7976931348623157e308",
    "1e309",
    "NaN",
    "inf",
    "-0",
    "4e-324",
    "123456789012345678901234567890",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::FlipByte(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Insert(i, b)),
        any::<usize>().prop_map(Mutation::Delete),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        (any::<usize>(), 0..HUGE.len()).prop_map(|(i, k)| Mutation::HugeNumber(i, HUGE[k])),
    ]
}

fn apply(text: &[u8], muts: &[Mutation]) -> Vec<u8> {
    let mut b = text.to_vec();
    for m in muts {
        let n = b.len().max(1);
        match *m {
            Mutation::Truncate(i) => b.truncate(i % n),
            Mutation::FlipByte(i, x) => {
                if !b.is_empty() {
                    b[i % n] ^= x | 1;
                }
            }
            Mutation::Insert(i, x) => b.insert(i % (b.len() + 1), x),
            Mutation::Delete(i) => {
                if !b.is_empty() {
                    b.remove(i % n);
                }
            }
            Mutation::SwapLines(x, y) => {
                let mut lines: Vec<Vec<u8>> =
                    b.split(|&c| c == b'\n').map(<[u8]>::to_vec).collect();
                let l = lines.len();
                lines.swap(x % l, y % l);
                b = lines.join(&b'\n');
            }
            Mutation::DuplicateLine(x) => {
                let mut lines: Vec<Vec<u8>> =
                    b.split(|&c| c == b'\n').map(<[u8]>::to_vec).collect();
                let l = lines.len();
                let line = lines[x % l].clone();
                lines.insert(x % l, line);
                b = lines.join(&b'\n');
            }
            Mutation::HugeNumber(i, s) => {
                // Replace the number (or token) around byte i.
                let i = i % n;
                let is_num = |c: u8| c.is_ascii_digit() || b".-+eE".contains(&c);
                let (mut lo, mut hi) = (i.min(b.len()), i.min(b.len()));
                while lo > 0 && is_num(b[lo - 1]) {
                    lo -= 1;
                }
                while hi < b.len() && is_num(b[hi]) {
                    hi += 1;
                }
                b.splice(lo..hi, s.bytes());
            }
        }
    }
    b
}

/// Every file under `dir` with its content.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(dir).expect("dir").flatten() {
        out.insert(e.path(), std::fs::read(e.path()).expect("read"));
    }
    out
}

/// A scratch directory, in memory where the system has one (the cases are I/O-bound).
fn scratch(prefix: &str) -> tempfile::TempDir {
    let mut b = tempfile::Builder::new();
    b.prefix(prefix);
    let shm = Path::new("/dev/shm");
    if shm.is_dir()
        && let Ok(d) = b.tempdir_in(shm)
    {
        return d;
    }
    b.tempdir().expect("tempdir")
}

#[test]
fn log_reader_survives_random_mutations_and_writes_nothing() {
    let dir = scratch("observer-fuzz-log-");
    let valid = valid_log();
    let model = observer::aerobat_model().expect("model");
    let coords: Vec<&str> = model.coordinates.iter().map(String::as_str).collect();
    let required = observer::log::required_columns(&coords, true, true);
    let sentinel = dir.path().join("sentinel.csv");
    std::fs::write(&sentinel, &valid).expect("write");
    let input = dir.path().join("case.csv");
    let mut runner = TestRunner::new(Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    });
    let accepted = std::cell::Cell::new(0usize);
    runner
        .run(&prop::collection::vec(mutation(), 1..4), |muts| {
            let bytes = apply(valid.as_bytes(), &muts);
            std::fs::write(&input, &bytes).expect("write case");
            let a = observer::log::Log::read(&input);
            let b = observer::log::Log::read_with(&input, &required);
            let c = observer::log::Log::read_only(&input, &required);
            if let Ok(log) = &c {
                // What the estimator does next must not panic either.
                accepted.set(accepted.get() + 1);
                let _ = observer::estimate::check_rotations(log);
                let _ = observer::estimate::sample_interval(log);
            }
            // Reading fewer columns never fails where reading more succeeded.
            prop_assert!(
                b.is_err() || c.is_ok(),
                "read_with accepted what read_only refused"
            );
            prop_assert!(a.is_err() || b.is_err() || c.is_ok());
            // The case file is unchanged and nothing was added next to it.
            prop_assert_eq!(&std::fs::read(&input).expect("case"), &bytes);
            prop_assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 2);
            Ok(())
        })
        .expect("no case fails");
    assert_eq!(std::fs::read_to_string(&sentinel).expect("sentinel"), valid);
    let after = snapshot(dir.path());
    assert_eq!(after.len(), 2, "{:?}", after.keys());
    // The mutations are not all fatal: some cases still read (a weak check that the
    // generator exercises both paths).
    assert!(accepted.get() > 0, "no mutated log was accepted");
}

#[test]
fn model_reader_survives_random_mutations_and_writes_nothing() {
    let dir = scratch("observer-fuzz-model-");
    let valid = observer::AEROBAT_JSON;
    let sentinel = dir.path().join("model.json");
    std::fs::write(&sentinel, valid).expect("write");
    let before = snapshot(dir.path());
    let mut runner = TestRunner::new(Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&prop::collection::vec(mutation(), 1..4), |muts| {
            let bytes = apply(valid.as_bytes(), &muts);
            let text = String::from_utf8_lossy(&bytes);
            if let Ok(m) = model::parse(&text, "fuzz.json") {
                // The readers of the model's other sections must not panic either.
                let _ = model::plates::Plates::from_model(&m);
                let _ = rbd::kinematics::Kinematics::new(&m);
            }
            Ok(())
        })
        .expect("no case fails");
    assert_eq!(snapshot(dir.path()), before, "a reader changed a file");
}
