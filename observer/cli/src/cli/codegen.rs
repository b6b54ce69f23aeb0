//! `aerobat codegen --model FILE --out DIR`: run the generator on any model file.
//!
//! Writes `DIR/<name>.rs` (the generated module source, for `include!` inside a `mod`) and
//! `DIR/<name>.report.json` (operation counts per function, check residuals and the
//! cross-check; no wall-clock times, so the file is reproducible; the schema is `codegen::Report`). A rejected model, or one whose identities
//! fail the checker, writes nothing into DIR and exits non-zero. Files are written atomically
//! (temporary file, then rename).

use super::CliResult;
use std::path::{Path, PathBuf};

/// Arguments of `aerobat codegen`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Model file (JSON, observer/doc/DESIGN.md §3).
    #[arg(long)]
    pub model: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
}

fn write_atomic(path: &Path, content: &str) -> Result<(), String> {
    observer::output::write_atomic(path, content.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Runs `aerobat codegen`.
pub fn run(args: Args) -> CliResult {
    // Generate (and check) fully before touching the output directory.
    let t0 = std::time::Instant::now();
    let g = codegen::generate_file(&args.model)?;
    let generation_ms = t0.elapsed().as_secs_f64() * 1e3;
    for w in &g.report.warnings {
        eprintln!("warning: {w}");
    }
    let report = serde_json::to_string_pretty(&g.report)?;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let name = &g.report.model;
    let src = args.out.join(format!("{name}.rs"));
    let rep = args.out.join(format!("{name}.report.json"));
    for out in [&src, &rep] {
        observer::output::ensure_not_input(out, &[&args.model])?;
    }
    write_atomic(&src, &g.source)?;
    write_atomic(&rep, &report)?;
    let r = &g.report;
    // Written through `write!` so that a closed pipe (`| head`) is not a panic.
    let mut text = format!(
        "{name}: nv = {}, M+C+G {} ops (fused {}), momentum+observer_vector {} ops (fused {}), generated in {:.0} ms; Ṁ = C + Cᵀ residual {:.1e}\n",
        r.nv,
        r.ops_mcg,
        r.ops_mcg_fused,
        r.ops_observer,
        r.ops_observer_fused,
        generation_ms,
        r.check.mdot_c_ct
    );
    for f in &r.functions {
        text.push_str(&format!(
            "  {:<26} {:>6} adds {:>6} muls {:>4} negs {:>3} sin_cos\n",
            f.name, f.ops.adds, f.ops.muls, f.ops.negs, f.ops.trig
        ));
    }
    text.push_str(&format!("wrote {} and {}\n", src.display(), rep.display()));
    let _ = std::io::Write::write_all(&mut std::io::stdout(), text.as_bytes());
    Ok(())
}
