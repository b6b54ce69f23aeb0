//! The shipped models generate, pass the checker, and emit code that parses.

use std::path::PathBuf;

fn models_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models")
}

#[test]
fn shipped_models_generate_and_check() {
    let mut names: Vec<String> = std::fs::read_dir(models_dir())
        .expect("models/")
        .filter_map(|e| {
            let p = e.ok()?.path();
            if p.extension()? != "json" {
                return None;
            }
            Some(p.file_stem()?.to_string_lossy().into_owned())
        })
        .collect();
    names.sort();
    for required in [
        "aerobat",
        "double_pendulum",
        "rigid_body",
        "chain12",
        "pendulum",
        "welded",
    ] {
        assert!(
            names.iter().any(|n| n == required),
            "models/{required}.json missing"
        );
    }
    for name in &names {
        let path = models_dir().join(format!("{name}.json"));
        let t0 = std::time::Instant::now();
        let g = codegen::generate_file(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let r = &g.report;
        eprintln!(
            "{name}: dag {} nodes, M+C+G {} ops (fused {}), momentum+observer {} ops (fused {}), {:.0} ms; residual Ṁ=C+Cᵀ {:.1e}; vs §4 trace {:.1e}",
            r.dag_nodes,
            r.ops_mcg,
            r.ops_mcg_fused,
            r.ops_observer,
            r.ops_observer_fused,
            t0.elapsed().as_secs_f64() * 1e3,
            r.check.mdot_c_ct,
            r.cross_check.max_relative
        );
        assert_eq!(r.cross_check.against, "section4_trace", "{name}");
        assert!(r.cross_check.max_relative <= codegen::check::CROSS_CHECK_TOLERANCE);
        for f in &r.functions {
            eprintln!("    {:<16} {:?} lets {}", f.name, f.ops, f.lets);
        }
        assert!(r.check.mdot_c_ct <= codegen::check::TOLERANCE);
        assert!(g.source.contains(&format!("from model '{name}'")));
        syn::parse_file(&g.source).expect("emitted source parses");
    }
}
