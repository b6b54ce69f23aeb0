//! Scaling study: floating chains of N bodies (N − 1 revolute joints, axes cycling y, x, z),
//! generated in code (nothing is added to `models/`, where every model is compiled in every
//! build).
//!
//! For each N it reports
//! - generation time and operation counts, from `codegen::generate`'s report;
//! - compile time of the generated code: the source is written into a throw-away crate (a copy
//!   of `generated/src/lib.rs` around the one module) and `cargo build --release --lib` is
//!   timed after its dependencies are built, so it counts only the generated crate;
//! - evaluation time of M, C, G (fused and separate) of the compiled code (a probe binary in the
//!   same crate) against the numeric reference (`rbd::reference`, in process);
//! - growth: the log-log slope between successive N.
//!
//! Run: `cargo run --release -p aerobat-cli --example scaling -- [--sizes 4,8,16,32] [--json FILE]`.
//! The throw-away crate lives under `$CARGO_TARGET_DIR/scaling-probe` (or `target/`), built
//! offline with the workspace's lock file.
#![forbid(unsafe_code)]

use aerobat_cli::bench::{Options, reference_timings};
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

#[derive(Parser, Debug)]
#[command(about = "Scaling study of the generator on floating chains")]
struct Args {
    /// Chain sizes (bodies, including the floating base).
    #[arg(long, value_delimiter = ',', default_value = "4,8,16,32")]
    sizes: Vec<usize>,
    /// Also write the rows as JSON to this file.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Skip compiling and timing the generated code (generation and reference only).
    #[arg(long)]
    no_compile: bool,
}

#[derive(Serialize, Debug, Default, Clone)]
struct Row {
    bodies: usize,
    nv: usize,
    generation_s: f64,
    ops_mass: usize,
    ops_coriolis: usize,
    ops_gravity: usize,
    ops_mcg_separate: usize,
    ops_mcg_fused: usize,
    ops_bias: usize,
    ops_momentum: usize,
    ops_observer_vector: usize,
    ops_observer_fused: usize,
    lets_total: usize,
    source_kib: f64,
    compile_s: Option<f64>,
    ns_mass: Option<f64>,
    ns_coriolis: Option<f64>,
    ns_gravity: Option<f64>,
    ns_mcg_fused: Option<f64>,
    ns_ref_mass: f64,
    ns_ref_coriolis: f64,
    ns_ref_gravity: f64,
    ns_ref_mcg: f64,
}

const PROBE_MAIN: &str = r#"//! Times the chain's compiled M, C, G (median of batches, varying inputs).
use scaling_probe::chain as c;
use std::hint::black_box;
use std::time::Instant;

fn states() -> Vec<(c::Config, scaling_probe::nalgebra::SVector<f64, { c::NV }>)> {
    let mut x: u64 = 0x9E3779B97F4A7C15;
    let mut rnd = move || { x ^= x << 13; x ^= x >> 7; x ^= x << 17; (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0 };
    (0..64).map(|_| {
        let (a, b, cc, d) = (rnd(), rnd(), rnd(), rnd());
        let n = (a * a + b * b + cc * cc + d * d).sqrt();
        let (w, x, y, z) = (a / n, b / n, cc / n, d / n);
        let mut q = vec![
            1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w),
            2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w),
            2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y),
            rnd(), rnd(), rnd()];
        for _ in 0..c::NJ { q.push(3.0 * rnd()); }
        let v: Vec<f64> = (0..c::NV).map(|_| 10.0 * rnd()).collect();
        (c::config_from_slice(&q).unwrap(), c::velocity_from_slice(&v).unwrap())
    }).collect()
}

fn time(pool: &[(c::Config, scaling_probe::nalgebra::SVector<f64, { c::NV }>)], mut f: impl FnMut(&c::Config, &scaling_probe::nalgebra::SVector<f64, { c::NV }>)) -> f64 {
    let mut calls = 1usize;
    let mut i = 0usize;
    loop {
        let t = Instant::now();
        for _ in 0..calls { let (q, v) = black_box(&pool[i % pool.len()]); f(q, v); i += 1; }
        if t.elapsed().as_secs_f64() > 2e-3 || calls > 1 << 22 { break; }
        calls *= 2;
    }
    let mut s: Vec<f64> = (0..51).map(|_| {
        let t = Instant::now();
        for _ in 0..calls { let (q, v) = black_box(&pool[i % pool.len()]); f(q, v); i += 1; }
        t.elapsed().as_secs_f64() * 1e9 / calls as f64
    }).collect();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

fn main() {
    let pool = states();
    let m = time(&pool, |q, _| { black_box(c::mass_matrix(q)); });
    let cc = time(&pool, |q, v| { black_box(c::coriolis_matrix(q, v)); });
    let g = time(&pool, |q, _| { black_box(c::gravity(q)); });
    let f = time(&pool, |q, v| { black_box(c::mass_coriolis_gravity(q, v)); });
    println!("{m} {cc} {g} {f}");
}
"#;

fn write(path: &Path, text: &str) -> Result<(), String> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    if std::fs::read_to_string(path).ok().as_deref() == Some(text) {
        return Ok(());
    }
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Writes the probe crate around `source`; returns its directory.
fn probe_crate(root: &Path, source: &str) -> Result<(), String> {
    let ws = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let lib = std::fs::read_to_string(ws.join("generated/src/lib.rs"))
        .map_err(|e| format!("generated/src/lib.rs: {e}"))?;
    let include = "include!(concat!(env!(\"OUT_DIR\"), \"/models.rs\"));";
    if !lib.contains(include) {
        return Err(
            "generated/src/lib.rs no longer includes OUT_DIR/models.rs; update the scaling probe"
                .into(),
        );
    }
    let lib = lib.replace(
        include,
        "/// The chain under study.\n#[allow(clippy::all, unused, non_snake_case, missing_docs)]\npub mod chain {\n    include!(\"chain.rs\");\n}\nstatic MODELS: [ModelEntry; 1] = [chain::ENTRY];\n\
         // The probe times code only: no embedded files, fingerprints or pipeline models.\n\
         static MODEL_FILES: [(&str, &str); 0] = [];\n\
         static FINGERPRINTS: [(&str, &str); 0] = [];\n\
         static PIPELINE_MODELS: [&str; 0] = [];",
    );
    write(
        &root.join("Cargo.toml"),
        "[package]\nname = \"scaling_probe\"\nversion = \"0.0.0\"\nedition = \"2024\"\npublish = false\n\n\
         [features]\ndefault = [\"std\"]\nstd = [\"nalgebra/std\"]\n\n\
         [dependencies]\nnalgebra = { version = \"0.35\", default-features = false, features = [\"libm\"] }\nlibm = \"0.2\"\nwide = { version = \"1.7\", default-features = false }\n\n\
         [[bin]]\nname = \"probe\"\npath = \"src/main.rs\"\n\n[profile.release]\ndebug = false\n\n[workspace]\n",
    )?;
    let lock = root.join("Cargo.lock");
    if !lock.exists() {
        std::fs::copy(ws.join("Cargo.lock"), &lock).map_err(|e| format!("Cargo.lock: {e}"))?;
    }
    write(&root.join("src/lib.rs"), &lib)?;
    // The same choice of an AVX-512 build as `generated`'s build script makes (its function).
    let build = std::fs::read_to_string(ws.join("generated/build.rs"))
        .map_err(|e| format!("generated/build.rs: {e}"))?;
    let start = build.find("fn avx512_dispatch() {");
    let dispatch = start.and_then(|a| build[a..].find("\n}\n").map(|b| &build[a..a + b + 3]));
    let Some(dispatch) = dispatch else {
        return Err("generated/build.rs has no avx512_dispatch(); update the scaling probe".into());
    };
    write(
        &root.join("build.rs"),
        &format!("fn main() {{\n    avx512_dispatch();\n}}\n\n{dispatch}"),
    )?;
    // Without `#[inline]` the probe binary links the library's code instead of compiling every
    // function a second time, so the timed library build is the whole cost.
    write(
        &root.join("src/chain.rs"),
        &source.replace("#[inline]\n", ""),
    )?;
    write(&root.join("src/main.rs"), PROBE_MAIN)
}

fn cargo(root: &Path, target: &Path, args: &[&str]) -> Result<f64, String> {
    let t = Instant::now();
    let out = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args(args)
        .arg("--release")
        .arg("--offline")
        .arg("--quiet")
        .current_dir(root)
        .env("CARGO_TARGET_DIR", target)
        .output()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "cargo {} failed in {}:\n{}",
            args.join(" "),
            root.display(),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(t.elapsed().as_secs_f64())
}

fn slope(rows: &[Row], f: impl Fn(&Row) -> Option<f64>) -> String {
    let mut parts = Vec::new();
    for w in rows.windows(2) {
        if let (Some(a), Some(b)) = (f(&w[0]), f(&w[1]))
            && a > 0.0
            && b > 0.0
        {
            let e = (b / a).ln() / (w[1].bodies as f64 / w[0].bodies as f64).ln();
            parts.push(format!("{e:.2}"));
        }
    }
    parts.join(", ")
}

fn run() -> Result<(), String> {
    let args = Args::parse();
    let target_root = std::env::var("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|_| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target"));
    let root = target_root.join("scaling-probe/crate");
    let probe_target = target_root.join("scaling-probe/target");
    let pb = ProgressBar::new(args.sizes.len() as u64);
    pb.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}").map_err(|e| e.to_string())?,
    );
    let opts = Options {
        batches: 31,
        ..Options::default()
    };
    let mut rows = Vec::new();
    for &n in &args.sizes {
        if n < 2 {
            return Err(format!("--sizes: a chain needs at least 2 bodies, got {n}"));
        }
        pb.set_message(format!("N = {n}: generating"));
        let model = model::chain::floating_chain(n).map_err(|e| e.to_string())?;
        let t = Instant::now();
        let g = codegen::generate(&model).map_err(|e| e.to_string())?;
        let generation_s = t.elapsed().as_secs_f64();
        let ops = |name: &str| {
            g.report
                .functions
                .iter()
                .find(|f| f.name == name)
                .map(|f| f.ops.total())
                .unwrap_or(0)
        };
        let mut row = Row {
            bodies: n,
            nv: model.nv(),
            generation_s,
            ops_mass: ops("mass_matrix"),
            ops_coriolis: ops("coriolis_matrix"),
            ops_gravity: ops("gravity"),
            ops_mcg_separate: ops("mass_matrix") + ops("coriolis_matrix") + ops("gravity"),
            ops_mcg_fused: ops("mass_coriolis_gravity"),
            ops_bias: ops("bias"),
            ops_momentum: ops("momentum"),
            ops_observer_vector: ops("observer_vector"),
            ops_observer_fused: ops("momentum_observer_vector"),
            lets_total: g.report.functions.iter().map(|f| f.lets).sum(),
            source_kib: g.source.len() as f64 / 1024.0,
            ..Row::default()
        };
        if !args.no_compile {
            pb.set_message(format!("N = {n}: compiling"));
            probe_crate(&root, &g.source)?;
            // Dependencies first (not timed), then only the generated crate.
            cargo(&root, &probe_target, &["build", "--lib", "-p", "nalgebra"])?;
            touch(&root.join("src/lib.rs"))?;
            row.compile_s = Some(cargo(&root, &probe_target, &["build", "--lib"])?);
            pb.set_message(format!("N = {n}: timing compiled code"));
            cargo(&root, &probe_target, &["build", "--bin", "probe"])?;
            let out = Command::new(probe_target.join("release/probe"))
                .output()
                .map_err(|e| format!("probe: {e}"))?;
            let text = String::from_utf8_lossy(&out.stdout);
            let v: Vec<f64> = text
                .split_whitespace()
                .filter_map(|t| t.parse().ok())
                .collect();
            if v.len() != 4 {
                return Err(format!("probe printed {text:?}"));
            }
            (
                row.ns_mass,
                row.ns_coriolis,
                row.ns_gravity,
                row.ns_mcg_fused,
            ) = (Some(v[0]), Some(v[1]), Some(v[2]), Some(v[3]));
        }
        pb.set_message(format!("N = {n}: timing the reference"));
        let r = reference_timings(&model, &opts);
        let get = |name: &str| {
            r.iter()
                .find(|t| t.name == name)
                .map(|t| t.median_ns)
                .unwrap_or(f64::NAN)
        };
        row.ns_ref_mass = get("reference_mass_matrix");
        row.ns_ref_coriolis = get("reference_coriolis_matrix");
        row.ns_ref_gravity = get("reference_gravity");
        row.ns_ref_mcg = get("reference_mcg");
        // One JSON line per finished size on stderr, so a long run's partial results survive.
        pb.suspend(|| eprintln!("{}", serde_json::to_string(&row).unwrap_or_default()));
        rows.push(row);
        pb.inc(1);
    }
    pb.finish_and_clear();
    print_table(&rows);
    if let Some(path) = args.json {
        let text = serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())?;
        observer::output::write_atomic(&path, text.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}

fn touch(path: &Path) -> Result<(), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

fn print_table(rows: &[Row]) {
    let opt =
        |x: Option<f64>, d: usize| x.map(|v| format!("{v:.d$}")).unwrap_or_else(|| "-".into());
    println!(
        "| N | nv | gen (s) | ops M | ops C | ops G | ops M+C+G fused | ops bias | ops momentum | ops observer_vector | source (KiB) | compile (s) | M (ns) | C (ns) | G (ns) | M+C+G fused (ns) | ref M (ns) | ref C (ns) | ref G (ns) | ref M+C+G (ns) | speed-up M+C+G |"
    );
    println!("|{}", "---|".repeat(21));
    for r in rows {
        println!(
            "| {} | {} | {:.2} | {} | {} | {} | {} | {} | {} | {} | {:.0} | {} | {} | {} | {} | {} | {:.0} | {:.0} | {:.0} | {:.0} | {} |",
            r.bodies,
            r.nv,
            r.generation_s,
            r.ops_mass,
            r.ops_coriolis,
            r.ops_gravity,
            r.ops_mcg_fused,
            r.ops_bias,
            r.ops_momentum,
            r.ops_observer_vector,
            r.source_kib,
            opt(r.compile_s, 1),
            opt(r.ns_mass, 0),
            opt(r.ns_coriolis, 0),
            opt(r.ns_gravity, 0),
            opt(r.ns_mcg_fused, 0),
            r.ns_ref_mass,
            r.ns_ref_coriolis,
            r.ns_ref_gravity,
            r.ns_ref_mcg,
            opt(r.ns_mcg_fused.map(|f| r.ns_ref_mcg / f), 1),
        );
    }
    println!();
    println!("growth exponents (log-log slope between successive N):");
    println!(
        "  generation time: {}",
        slope(rows, |r| Some(r.generation_s))
    );
    println!("  ops M: {}", slope(rows, |r| Some(r.ops_mass as f64)));
    println!("  ops C: {}", slope(rows, |r| Some(r.ops_coriolis as f64)));
    println!("  ops G: {}", slope(rows, |r| Some(r.ops_gravity as f64)));
    println!("  ops bias: {}", slope(rows, |r| Some(r.ops_bias as f64)));
    println!(
        "  ops momentum: {}",
        slope(rows, |r| Some(r.ops_momentum as f64))
    );
    println!(
        "  ops observer_vector: {}",
        slope(rows, |r| Some(r.ops_observer_vector as f64))
    );
    println!(
        "  ops momentum_observer_vector (fused): {}",
        slope(rows, |r| Some(r.ops_observer_fused as f64))
    );
    if rows.len() >= 2 {
        let (a, b) = (&rows[0], &rows[rows.len() - 1]);
        let fit = |x: f64, y: f64| (y / x).ln() / (b.bodies as f64 / a.bodies as f64).ln();
        println!(
            "  over N = {}..{}: M {:.2}, C {:.2}, G {:.2}, bias {:.2}, momentum {:.2}, observer_vector {:.2}",
            a.bodies,
            b.bodies,
            fit(a.ops_mass as f64, b.ops_mass as f64),
            fit(a.ops_coriolis as f64, b.ops_coriolis as f64),
            fit(a.ops_gravity as f64, b.ops_gravity as f64),
            fit(a.ops_bias as f64, b.ops_bias as f64),
            fit(a.ops_momentum as f64, b.ops_momentum as f64),
            fit(a.ops_observer_vector as f64, b.ops_observer_vector as f64),
        );
    }
    println!("  compile time: {}", slope(rows, |r| r.compile_s));
    println!("  compiled M time: {}", slope(rows, |r| r.ns_mass));
    println!("  compiled C time: {}", slope(rows, |r| r.ns_coriolis));
    println!(
        "  reference M time: {}",
        slope(rows, |r| Some(r.ns_ref_mass))
    );
    println!(
        "  reference C time: {}",
        slope(rows, |r| Some(r.ns_ref_coriolis))
    );
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
