//! Hostile input through the `aerobat` binary: one test per item of the reliability list of
//! issue #12 (numbered as there). Each ran to exit 0 and lost or faked data before the fix.
//!
//! The binary runs as a child process, so that exit codes, stderr and the files left behind
//! are exactly what a user sees. A small synthetic data set is generated once per test binary.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The binary under test; `AEROBAT_UNDER_TEST` points the suite at another build (for
/// example the previous release, to see each test fail there).
fn aerobat() -> Command {
    match std::env::var_os("AEROBAT_UNDER_TEST") {
        Some(p) => Command::new(p),
        None => Command::new(env!("CARGO_BIN_EXE_aerobat")),
    }
}

fn run(args: &[&str]) -> Output {
    aerobat()
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("aerobat runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn tmp(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("aerobat-hostile-{tag}-"))
        .tempdir()
        .expect("tempdir")
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 temp path")
}

/// Two short tethered conditions (0.2 s at 7 kHz), generated once.
fn data() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &DIR.get_or_init(|| {
        let d = tmp("data");
        let out = d.path().join("logs");
        let o = generate(&out, "f=3:wind=1,2:pitch=0", "0.2");
        assert!(o.status.success(), "generate: {}", stderr(&o));
        (d, out)
    })
    .1
}

fn log0() -> PathBuf {
    data().join("cond_000.csv")
}

/// A copy of a log with `edit` applied to its text.
fn edited_log(dir: &Path, name: &str, edit: impl Fn(&str) -> String) -> PathBuf {
    let text = std::fs::read_to_string(log0()).expect("log");
    let p = dir.join(name);
    std::fs::write(&p, edit(&text)).expect("write");
    p
}

/// Replaces column `col` of data row `row` (0-based) by `value`.
fn set_field(text: &str, row: usize, col: &str, value: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let c = lines[0].split(',').position(|h| h == col).expect("column");
    let mut f: Vec<String> = lines[row + 1].split(',').map(str::to_string).collect();
    f[c] = value.to_string();
    lines[row + 1] = f.join(",");
    lines.join("\n") + "\n"
}

/// Waits for a child at most `limit`; kills it and returns None when it overruns.
fn wait_limited(mut child: Child, limit: Duration) -> Option<Output> {
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return Some(child.wait_with_output().expect("output"));
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn run_limited(args: &[&str], limit: Duration) -> Option<Output> {
    let child = aerobat()
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    wait_limited(child, limit)
}

/// `generate --out OUT --grid GRID --seconds SECONDS`.
fn generate(out: &Path, grid: &str, seconds: &str) -> Output {
    run(&[
        "generate",
        "--out",
        s(out),
        "--grid",
        grid,
        "--seconds",
        seconds,
    ])
}

/// `observe --log LOG --mode MODE --out OUT`.
fn observe(log: &Path, mode: &str, out: &Path) -> Output {
    run(&["observe", "--log", s(log), "--mode", mode, "--out", s(out)])
}

/// `train` with a tiny network for one epoch (seconds), plus `extra` flags.
fn train_quick(data: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "train",
        "--data",
        s(data),
        "--out",
        s(out),
        "--epochs",
        "1",
        "--hidden",
        "4",
        "--test-fraction",
        "0.5",
    ];
    args.extend_from_slice(extra);
    run(&args)
}

// 1. `--out` equal to an input.

#[test]
fn item1_out_equal_to_input_is_refused_and_input_kept() {
    let d = tmp("same");
    let log = d.path().join("x.csv");
    std::fs::copy(log0(), &log).expect("copy");
    let before = std::fs::read(&log).expect("read");
    let o = observe(&log, "loadcell", &log);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("is also an input"), "{}", stderr(&o));
    // The same file through `..`.
    std::fs::create_dir(d.path().join("sub")).expect("mkdir");
    let dotted = d.path().join("sub/../x.csv");
    let o = observe(&log, "joints", &dotted);
    assert!(!o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&log).expect("read"), before);

    // predict: a model trained quickly, then --out = --log and --out = --mlp.
    let model = d.path().join("m.json");
    let o = train_quick(data(), &model, &[]);
    assert!(o.status.success(), "train: {}", stderr(&o));
    let model_before = std::fs::read(&model).expect("model");
    let o = run(&[
        "predict",
        "--mlp",
        s(&model),
        "--log",
        s(&log),
        "--out",
        s(&log),
    ]);
    assert!(!o.status.success());
    let o = run(&[
        "predict",
        "--mlp",
        s(&model),
        "--log",
        s(&log),
        "--out",
        s(&model),
    ]);
    assert!(!o.status.success());
    assert_eq!(std::fs::read(&log).expect("read"), before);
    assert_eq!(std::fs::read(&model).expect("read"), model_before);

    // train --out DATA/manifest.json or a log of DATA.
    let data_copy = d.path().join("data");
    std::fs::create_dir(&data_copy).expect("mkdir");
    for f in ["manifest.json", "cond_000.csv", "cond_001.csv"] {
        std::fs::copy(data().join(f), data_copy.join(f)).expect("copy");
    }
    let manifest = std::fs::read(data_copy.join("manifest.json")).expect("read");
    for target in ["manifest.json", "cond_001.csv"] {
        let o = train_quick(&data_copy, &data_copy.join(target), &[]);
        assert!(!o.status.success(), "train --out {target}");
        assert!(stderr(&o).contains("is also an input"), "{}", stderr(&o));
    }
    assert_eq!(
        std::fs::read(data_copy.join("manifest.json")).expect("read"),
        manifest
    );
}

// 2. Temporary files: no fixed names, no writing through links, no replacing non-files.

#[cfg(unix)]
#[test]
fn item2_codegen_does_not_write_through_a_planted_symlink() {
    let d = tmp("symlink");
    let out = d.path().join("out");
    std::fs::create_dir(&out).expect("mkdir");
    let victim = d.path().join("victim.txt");
    std::fs::write(&victim, b"precious").expect("write");
    // The old fixed temporary name of `codegen`, and a guess at any other.
    for planted in [
        "double_pendulum.rs.tmp~",
        "double_pendulum.tmp~",
        "double_pendulum.report.tmp~",
    ] {
        std::os::unix::fs::symlink(&victim, out.join(planted)).expect("symlink");
    }
    let model = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/double_pendulum.json"
    );
    let o = run(&["codegen", "--model", model, "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&victim).expect("victim"), b"precious");
    assert!(out.join("double_pendulum.rs").is_file());
}

#[cfg(unix)]
#[test]
fn item2_outputs_refuse_links_read_only_files_and_dash_is_stdout() {
    use std::os::unix::fs::PermissionsExt;
    let d = tmp("targets");
    let victim = d.path().join("victim.csv");
    std::fs::write(&victim, b"keep\n").expect("write");
    let link = d.path().join("link.csv");
    std::os::unix::fs::symlink(&victim, &link).expect("symlink");
    let o = observe(&log0(), "joints", &link);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("symbolic link"), "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata(&link)
            .expect("link")
            .file_type()
            .is_symlink()
    );
    assert_eq!(std::fs::read(&victim).expect("victim"), b"keep\n");

    let ro = d.path().join("ro.csv");
    std::fs::write(&ro, b"ro\n").expect("write");
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o444)).expect("chmod");
    let o = observe(&log0(), "joints", &ro);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("read-only"), "{}", stderr(&o));
    let m = std::fs::metadata(&ro).expect("meta");
    assert_eq!(m.permissions().mode() & 0o777, 0o444);
    assert_eq!(std::fs::read(&ro).expect("ro"), b"ro\n");

    // A FIFO stands for any non-regular target (/dev/stdout as root was replaced by a file).
    let fifo = d.path().join("fifo");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        let o = observe(&log0(), "joints", &fifo);
        assert!(!o.status.success());
        assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
        assert!(!std::fs::metadata(&fifo).expect("fifo").is_file());
    }

    let o = observe(&log0(), "joints", Path::new("-"));
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.starts_with("t,fx,fy,fz\n"),
        "{}",
        &text[..text.len().min(80)]
    );
    assert!(!Path::new("-").exists());
    // Nothing hidden was left next to the targets.
    for e in std::fs::read_dir(d.path()).expect("dir").flatten() {
        assert!(
            !e.file_name().to_string_lossy().starts_with('.'),
            "{:?}",
            e.file_name()
        );
    }
}

// 3. Rotation columns.

#[test]
fn item3_invalid_rotations_are_rejected_in_every_mode_and_in_predict() {
    let d = tmp("rot");
    let bad: [(&str, [&str; 9]); 3] = [
        ("zero", ["0"; 9]),
        ("twice", ["2", "0", "0", "0", "2", "0", "0", "0", "2"]),
        ("reflection", ["1", "0", "0", "0", "1", "0", "0", "0", "-1"]),
    ];
    let names = [
        "r00", "r01", "r02", "r10", "r11", "r12", "r20", "r21", "r22",
    ];
    let model = d.path().join("m.json");
    let o = train_quick(data(), &model, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    for (tag, r) in bad {
        let p = edited_log(d.path(), &format!("{tag}.csv"), |t| {
            let mut t = t.to_string();
            for (c, v) in names.iter().zip(r) {
                t = set_field(&t, 5, c, v);
            }
            t
        });
        for mode in ["free", "loadcell", "joints"] {
            let out = d.path().join(format!("{tag}-{mode}.csv"));
            let o = observe(&p, mode, &out);
            assert!(!o.status.success(), "{tag} {mode}");
            let e = stderr(&o);
            assert!(
                e.contains("line 7") && e.contains("not a rotation"),
                "{tag} {mode}: {e}"
            );
            assert!(!out.exists());
        }
        let out = d.path().join(format!("{tag}-predict.csv"));
        let o = run(&[
            "predict",
            "--mlp",
            s(&model),
            "--log",
            s(&p),
            "--out",
            s(&out),
        ]);
        assert!(!o.status.success(), "{tag} predict");
        assert!(stderr(&o).contains("not a rotation"), "{}", stderr(&o));
    }
}

// 4. Bounds on time and memory.

#[test]
fn item4_sizes_set_by_flags_and_files_are_bounded() {
    let d = tmp("bounds");
    let limit = Duration::from_secs(30);
    let out = d.path().join("g");
    let o = run_limited(&["generate", "--out", s(&out), "--seconds", "1e300"], limit)
        .expect("generate --seconds 1e300 must stop at once");
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("MAX_SAMPLES_PER_CONDITION"),
        "{}",
        stderr(&o)
    );

    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/aerobat.json"
    ))
    .expect("model");
    let fast = text.replacen("\"sample_rate_hz\": 7000.0", "\"sample_rate_hz\": 1e9", 1);
    assert_ne!(fast, text, "the model file sets sample_rate_hz: 7000.0");
    let mf = d.path().join("fast.json");
    std::fs::write(&mf, fast).expect("write");
    let o = run_limited(
        &["generate", "--out", s(&out), "--model-file", s(&mf)],
        limit,
    )
    .expect("rig.sample_rate_hz 1e9 must stop at once");
    assert!(!o.status.success());
    assert!(stderr(&o).contains("MAX_RATE_HZ"), "{}", stderr(&o));

    let o = run_limited(
        &[
            "train",
            "--data",
            s(data()),
            "--out",
            s(&d.path().join("m.json")),
            "--velocity-window",
            "100",
        ],
        limit,
    )
    .expect("train --velocity-window 100 must stop at once");
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--velocity-window must be in"),
        "{}",
        stderr(&o)
    );

    let o = run_limited(&["bench", "--batch-ms", "1e9"], limit)
        .expect("bench --batch-ms 1e9 must stop at once");
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--batch-ms must be in"),
        "{}",
        stderr(&o)
    );
}

/// Peak resident memory (kB) of a running child, sampled from /proc until it exits.
#[cfg(target_os = "linux")]
fn peak_rss_kb(child: Child) -> (Output, u64) {
    let pid = child.id();
    let mut peak = 0;
    let mut child = child;
    loop {
        if let Ok(status) = std::fs::read_to_string(format!("/proc/{pid}/status"))
            && let Some(line) = status.lines().find(|l| l.starts_with("VmHWM:"))
            && let Some(kb) = line.split_whitespace().nth(1).and_then(|v| v.parse().ok())
        {
            peak = peak.max(kb);
        }
        if child.try_wait().expect("wait").is_some() {
            return (child.wait_with_output().expect("output"), peak);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// `observe` keeps only the columns it needs and streams the file in and out: its peak memory
/// is bounded by 10 MB + 0.9 × the log's size (a 224 MB log then stays under 212 MB; measured
/// 186 MB). It held the whole file, every column and the output text at once before: 40 MB
/// for this test's 22 MB log, 353 MB for a 223 MB one. `predict` holds the log's columns as
/// f64 (8 bytes a value, against about 13 characters of CSV) and the network's features, and
/// streams its output: the same bound (measured 20 MB for this test's 21 MB log, about
/// 0.65 × the size + 6 MB).
#[cfg(target_os = "linux")]
#[test]
fn item4_observe_and_predict_memory_is_bounded_by_the_log_size() {
    let d = tmp("rss");
    let out = d.path().join("big");
    let o = generate(&out, "f=3,4:wind=1:pitch=0", "4");
    assert!(o.status.success(), "{}", stderr(&o));
    let log = out.join("cond_000.csv");
    let (f, p) = (d.path().join("f.csv"), d.path().join("p.csv"));
    let observe = [
        "observe",
        "--log",
        s(&log),
        "--mode",
        "loadcell",
        "--out",
        s(&f),
    ];
    assert_memory_bound(&log, &observe);
    let model = d.path().join("m.json");
    let o = train_quick(&out, &model, &[]);
    assert!(o.status.success(), "train: {}", stderr(&o));
    let predict = [
        "predict",
        "--mlp",
        s(&model),
        "--log",
        s(&log),
        "--out",
        s(&p),
    ];
    assert_memory_bound(&log, &predict);
}

/// Runs `aerobat ARGS` on `log` and checks that it succeeds with a peak resident memory of at
/// most 10 MB + 0.9 × the log's size (the bound the README states for `observe` and `predict`).
#[cfg(target_os = "linux")]
fn assert_memory_bound(log: &Path, args: &[&str]) {
    let size_kb = std::fs::metadata(log).expect("log").len() / 1024;
    let child = aerobat()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let (o, peak) = peak_rss_kb(child);
    assert!(o.status.success(), "{}", stderr(&o));
    let bound = 10 * 1024 + size_kb * 9 / 10;
    assert!(
        peak <= bound,
        "{}: peak RSS {peak} kB for a {size_kb} kB log; bound {bound} kB",
        args[0]
    );
}

// 5. Non-finite dynamics results.

#[test]
fn item5_dynamics_rejects_non_finite_results() {
    let mut child = aerobat()
        .args(["dynamics", "--model", "double_pendulum"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    {
        use std::io::Write;
        let mut stdin = child.stdin.take().expect("stdin");
        writeln!(
            stdin,
            "{{\"theta\": [0.1, 0.2], \"v\": [1.7e308, 1.7e308]}}"
        )
        .expect("write");
    }
    let o = child.wait_with_output().expect("output");
    assert!(!o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(!out.contains("null"), "{out}");
    let e = stderr(&o);
    assert!(
        e.contains("stdin line 1") && e.contains("not finite"),
        "{e}"
    );
}

// 6. Interrupts and stale files.

#[cfg(unix)]
#[test]
fn item6_sigint_and_reruns_leave_no_temporary_or_stale_files() {
    let d = tmp("sigint");
    let out = d.path().join("g");
    let child = aerobat()
        .args([
            "generate",
            "--out",
            s(&out),
            "--grid",
            "f=3,4:wind=1,2:pitch=0,-10",
            "--seconds",
            "3",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    // Interrupt once the first temporary files exist (the logs are being written).
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(20) {
        let busy = std::fs::read_dir(&out)
            .map(|r| {
                r.flatten()
                    .any(|e| e.file_name().to_string_lossy().starts_with('.'))
            })
            .unwrap_or(false);
        if busy {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let pid = child.id().to_string();
    let _ = Command::new("kill").args(["-INT", &pid]).status();
    let _ = wait_limited(child, Duration::from_secs(20)).expect("exits after SIGINT");
    let hidden: Vec<_> = std::fs::read_dir(&out)
        .expect("dir")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "left behind: {hidden:?}");
    let small_grid = |out: &Path| {
        let o = generate(out, "f=3:wind=1,2:pitch=0", "0.05");
        assert!(o.status.success(), "{}", stderr(&o));
    };

    // Leftovers of an earlier killed run (any writer's naming) go on the next run, and a
    // smaller grid removes the larger grid's logs.
    small_grid(&out);
    std::fs::write(out.join(".cond_000.csv.tmp.4242.0"), b"old temp").expect("write");
    std::fs::write(out.join(".cond_001.csv.aerobat-AbC123.tmp"), b"old temp").expect("write");
    std::fs::write(out.join("cond_007.csv"), b"stale").expect("write");
    std::fs::write(out.join("notes.txt"), b"user file").expect("write");
    small_grid(&out);
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .expect("dir")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["cond_000.csv", "cond_001.csv", "manifest.json", "notes.txt"]
    );
}

// 7. Weaker checks.

#[test]
fn item7_time_gap_is_reported_at_its_own_line() {
    let d = tmp("gap");
    // Row 100 (line 102) jumps by 50 samples.
    let p = edited_log(d.path(), "gap.csv", |t| {
        let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
        for line in lines.iter_mut().skip(101) {
            let mut f: Vec<String> = line.split(',').map(str::to_string).collect();
            let tv: f64 = f[0].parse().expect("t");
            f[0] = format!("{}", tv + 50.0 / 7000.0);
            *line = f.join(",");
        }
        lines.join("\n") + "\n"
    });
    let o = observe(&p, "joints", &d.path().join("o.csv"));
    assert!(!o.status.success());
    assert!(stderr(&o).contains(":102: column 't'"), "{}", stderr(&o));
}

#[test]
fn item7_condition_change_and_wrong_mode_are_warned() {
    let d = tmp("warn");
    let p = edited_log(d.path(), "cond.csv", |t| {
        let mut t = t.to_string();
        for row in 50..60 {
            t = set_field(&t, row, "freq_hz", "4");
        }
        t
    });
    let o = observe(&p, "joints", &d.path().join("a.csv"));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("column 'freq_hz' changes at line 52"),
        "{}",
        stderr(&o)
    );
    let o = observe(&log0(), "free", &d.path().join("b.csv"));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--mode free on a log whose base never moves"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn item7_train_arguments_and_manifest_paths_are_validated() {
    let d = tmp("trainargs");
    let out = d.path().join("m.json");
    for (flag, value) in [
        ("--test-fraction", "1.5"),
        ("--test-fraction", "NaN"),
        ("--test-fraction", "-0.1"),
        ("--test-fraction", "1"),
        ("--warmup", "-1"),
    ] {
        let o = run(&[
            "train",
            "--data",
            s(data()),
            "--out",
            s(&out),
            &format!("{flag}={value}"),
        ]);
        assert!(!o.status.success(), "{flag} {value} accepted");
        assert!(!out.exists());
    }
    let dir = d.path().join("m");
    std::fs::create_dir(&dir).expect("mkdir");
    std::fs::copy(log0(), d.path().join("outside.csv")).expect("copy");
    std::fs::copy(log0(), dir.join("a.csv")).expect("copy");
    for (manifest, why) in [
        (
            r#"{"conditions": [{"id": 0, "file": "../outside.csv"}, {"id": 1, "file": "a.csv"}]}"#,
            "plain file name",
        ),
        (
            r#"{"conditions": [{"id": 0, "file": "a.csv"}, {"id": 1, "file": "a.csv"}, {"id": 2, "file": "a.csv"}, {"id": 3, "file": "a.csv"}, {"id": 4, "file": "a.csv"}]}"#,
            "listed twice",
        ),
    ] {
        std::fs::write(dir.join("manifest.json"), manifest).expect("write");
        let o = train_quick(&dir, &out, &[]);
        assert!(!o.status.success());
        assert!(stderr(&o).contains(why), "{}", stderr(&o));
    }
}

#[test]
fn item7_nrmse_of_a_zero_truth_axis_prints_n_a() {
    let d = tmp("na");
    let o = train_quick(data(), &d.path().join("m.json"), &["--target", "truth"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    let line = e
        .lines()
        .find(|l| l.contains("vs target"))
        .expect("score line");
    assert!(line.contains("n/a"), "{line}");
    assert!(!line.contains("e+") && line.len() < 120, "{line}");
}

#[test]
fn item7_generate_rejects_repeated_keys_and_too_short_logs() {
    let d = tmp("gen");
    let out = d.path().join("g");
    let o = run(&["generate", "--out", s(&out), "--grid", "f=3:f=4"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("given twice"), "{}", stderr(&o));
    let o = generate(&out, "f=3:wind=1:pitch=0", "1e-9");
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("fewer than 2 samples"),
        "{}",
        stderr(&o)
    );
    assert!(!out.join("cond_000.csv").exists());
}

// 8. Builds and installs.

#[test]
fn item8_trained_model_files_are_byte_reproducible() {
    let d = tmp("repro");
    let (a, b) = (d.path().join("a.json"), d.path().join("b.json"));
    for out in [&a, &b] {
        let o = run(&[
            "train",
            "--data",
            s(data()),
            "--out",
            s(out),
            "--epochs",
            "2",
            "--hidden",
            "8",
            "--test-fraction",
            "0.5",
            "--seed",
            "3",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert_eq!(std::fs::read(&a).expect("a"), std::fs::read(&b).expect("b"));
}

#[test]
fn item8_bench_runs_without_the_source_tree() {
    // From an empty directory, with no models/ anywhere near: the model files are embedded.
    let d = tmp("bench");
    let o = aerobat()
        .args([
            "bench",
            "--model",
            "double_pendulum",
            "--batches",
            "3",
            "--batch-ms",
            "0.01",
        ])
        .current_dir(d.path())
        .env("CARGO_MANIFEST_DIR", "/nonexistent")
        .output()
        .expect("bench");
    assert!(o.status.success(), "{}", stderr(&o));
}
