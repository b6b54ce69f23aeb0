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

#[test]
fn oversized_model_is_refused_at_once_naming_the_limit() {
    let m = codegen::model::chain::floating_chain(200).expect("valid model");
    let t = std::time::Instant::now();
    let e = codegen::generate(&m).expect_err("200 bodies exceed the limit");
    assert!(t.elapsed().as_secs_f64() < 1.0, "refused at once");
    let text = e.to_string();
    assert!(
        text.contains(&codegen::MAX_BODIES.to_string()) && text.contains("200 bodies"),
        "{text}"
    );
}

#[test]
fn large_model_shares_the_coriolis_code_and_is_cross_checked() {
    let n = codegen::SHARED_CORIOLIS_MIN_BODIES;
    let m = codegen::model::chain::floating_chain(n).expect("valid model");
    let g = codegen::generate(&m).expect("generates");
    assert!(g.source.contains("mass_coriolis_gravity(q, v).1"));
    syn::parse_file(&g.source).expect("emitted source parses");
    let r = &g.report;
    assert_eq!(r.cross_check.against, "section4_trace");
    assert!(r.cross_check.max_relative <= codegen::check::CROSS_CHECK_TOLERANCE);
}

/// Generation is byte-reproducible: the same model gives the same source and the same report
/// (which carries no wall-clock times).
#[test]
fn generation_is_byte_reproducible() {
    let path = models_dir().join("aerobat.json");
    let a = codegen::generate_file(&path).expect("generates");
    let b = codegen::generate_file(&path).expect("generates");
    assert_eq!(a.source, b.source);
    let ja = serde_json::to_string_pretty(&a.report).expect("json");
    let jb = serde_json::to_string_pretty(&b.report).expect("json");
    assert_eq!(ja, jb);
    assert!(!ja.contains("_ms"), "no timings in the report");
}

/// Issue #10's target for Aerobat's fused M + C + G, and the leaf identities behind it: the
/// wings' last columns give constant M diagonal entries, so C's vanish outright.
#[test]
fn aerobat_fused_mass_coriolis_gravity_meets_its_operation_target() {
    let g = codegen::generate_file(&models_dir().join("aerobat.json")).expect("generates");
    let fused = g.report.ops_mcg_fused;
    assert!(fused <= 2_400, "fused M + C + G: {fused} operations");
    let m = codegen::model::load(&models_dir().join("aerobat.json")).expect("loads");
    let (t, _) = codegen::recursive::trace(&m);
    // Coordinates f_L, f_R (the wings' last joints) are velocities 9 and 13.
    for j in [9, 13] {
        assert!(t.arena.as_const(t.mass[j][j]).is_some(), "M[{j}][{j}]");
        assert_eq!(t.coriolis[j][j], codegen::expr::ZERO, "C[{j}][{j}]");
    }
}

/// The two wings pair up in two-lane registers (`codegen::lanes`): their angles and velocities
/// are found as mirrors, most one-wing operations of the fused function get a partner, and
/// every pair is a true mirror (its right node's operands are the partners of its left node's,
/// the same shared node, or constants). A chain has no mirrored subtrees and gets no pairs.
#[test]
fn mirrored_wings_share_two_lane_registers() {
    use codegen::expr::Node;
    use codegen::lanes::{mirrored_variables, pair, strip};
    let m = codegen::model::load(&models_dir().join("aerobat.json")).expect("aerobat loads");
    let (t, _) = codegen::recursive::trace(&m);
    let vars = mirrored_variables(&m, &t.vars, t.floating);
    assert_eq!(vars.len(), 8, "four angles and four velocities per wing");
    let roots: Vec<_> = t
        .mass
        .iter()
        .chain(&t.coriolis)
        .flatten()
        .copied()
        .collect();
    let mut arena = t.arena.clone();
    let p = codegen::optimize::optimize(&mut arena, &roots, 1).expect("optimizes");
    let lanes = pair(&arena, &p, &vars);
    // Both lanes of a pair are lets: at least a third of the function is in lanes.
    assert!(
        lanes.pairs.len() * 2 * 3 > p.lets.len(),
        "{} pairs for {} lets",
        lanes.pairs.len(),
        p.lets.len()
    );
    for (k, &[l, r]) in lanes.pairs.iter().enumerate() {
        let Some(slots) = lanes.operands.get(&k) else {
            continue; // a leaf pair: variables or their sines and cosines
        };
        assert_eq!(
            std::mem::discriminant(&arena.node(l)),
            std::mem::discriminant(&arena.node(r))
        );
        let (Node::Add(a, b) | Node::Mul(a, b)) = arena.node(r) else {
            panic!("pair {k}: not an operation");
        };
        let mut right = [slots[0][1], slots[1][1]];
        right.sort_unstable();
        let mut actual = [a, b];
        actual.sort_unstable();
        assert_eq!(
            right, actual,
            "pair {k}: the right operands are the node's own"
        );
        for [lo, ro] in *slots {
            let (lb, rb) = (strip(&arena, lo).0, strip(&arena, ro).0);
            let both_const = arena.as_const(lb).is_some() && arena.as_const(rb).is_some();
            let mirrored = lanes
                .member
                .get(&lb)
                .is_some_and(|&(q, lane)| lane == 0 && lanes.pairs[q][1] == rb);
            assert!(
                both_const || lb == rb || mirrored,
                "pair {k}: operands do not mirror"
            );
        }
    }
    let chain = codegen::model::load(&models_dir().join("chain12.json")).expect("chain loads");
    let (tc, _) = codegen::recursive::trace(&chain);
    assert!(mirrored_variables(&chain, &tc.vars, tc.floating).is_empty());
}
