//! The shipped models generate, pass the checker, and emit code that parses.

use std::path::PathBuf;

fn models_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models")
}

#[test]
fn shipped_models_generate_and_check() {
    for name in ["aerobat", "double_pendulum", "rigid_body", "chain12"] {
        let path = models_dir().join(format!("{name}.json"));
        let g = codegen::generate_file(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let r = &g.report;
        eprintln!(
            "{name}: dag {} nodes, M+C+G {} ops, momentum+observer {} ops, {:.0} ms (trace {:.0}, check {:.0}, emit {:.0}); residual Ṁ=C+Cᵀ {:.1e}",
            r.dag_nodes,
            r.ops_mcg,
            r.ops_observer,
            r.generation_ms,
            r.trace_ms,
            r.check_ms,
            r.emit_ms,
            r.check.mdot_c_ct
        );
        for f in &r.functions {
            eprintln!("    {:<16} {:?} lets {}", f.name, f.ops, f.lets);
        }
        assert!(r.check.mdot_c_ct <= codegen::check::TOLERANCE);
        assert!(g.source.contains(&format!("from model '{name}'")));
        syn::parse_file(&g.source).expect("emitted source parses");
    }
}
