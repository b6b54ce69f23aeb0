//! The runtime registry: every model is listed, slice functions agree with the typed ones,
//! and wrong slice lengths are refused without writing.

use generated::{Dynamics, model, models};

#[test]
fn registry_lists_all_models() {
    let names: Vec<&str> = models().iter().map(|m| m.name).collect();
    for n in ["aerobat", "chain12", "double_pendulum", "rigid_body"] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
    let a = model("aerobat").expect("aerobat");
    assert!(a.floating);
    assert_eq!((a.nj, a.nv, a.nq()), (8, 14, 20));
    assert_eq!(
        a.coordinates,
        &["p_L", "m_L", "e_L", "f_L", "p_R", "m_R", "e_R", "f_R"]
    );
    assert!(model("nope").is_none());
}

#[test]
fn slices_match_typed_functions() {
    use generated::aerobat as m;
    let q: Vec<f64> = {
        let (s, c) = (0.3f64.sin(), 0.3f64.cos());
        let mut q = vec![c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c, 0.1, 0.2, 0.3];
        q.extend([0.1, -0.2, 0.3, 0.4, -0.5, 0.6, 0.7, -0.8]);
        q
    };
    let v: Vec<f64> = (0..14).map(|i| 0.1 * i as f64 - 0.5).collect();
    let cfg = m::config_from_slice(&q).expect("length");
    let vel = m::velocity_from_slice(&v).expect("length");
    let e = model("aerobat").expect("aerobat");
    let mut out = vec![0.0; 196];
    assert!((e.mass_matrix)(&q, &mut out));
    let mm = m::mass_matrix(&cfg);
    for i in 0..14 {
        for j in 0..14 {
            assert_eq!(out[i * 14 + j], mm[(i, j)]);
        }
    }
    assert!((e.coriolis_matrix)(&q, &v, &mut out));
    let cm = <m::Model as Dynamics<14>>::coriolis_matrix(&cfg, &vel);
    assert_eq!(out[14 + 3], cm[(1, 3)]);
    let mut o = vec![0.0; 14];
    assert!((e.bias)(&q, &v, &mut o));
    let b = m::bias(&cfg, &vel);
    assert_eq!(o.as_slice(), b.as_slice());
    // Wrong lengths: nothing written, false returned.
    let mut guard = vec![7.0; 14];
    assert!(!(e.gravity)(&q[..19], &mut guard));
    assert!(!(e.momentum)(&q, &v[..13], &mut guard));
    assert!(!(e.observer_vector)(&q, &v, &mut guard[..13]));
    assert!(!(e.mass_matrix)(&q, &mut guard));
    assert!(guard.iter().all(|&x| x == 7.0));
}

#[test]
fn sin_cos_is_accurate() {
    let mut x = -400.0f64;
    let mut worst = 0.0f64;
    while x < 400.0 {
        let (s, c) = generated::sin_cos(x);
        worst = worst.max((s - x.sin()).abs()).max((c - x.cos()).abs());
        x += 0.000_913;
    }
    assert!(worst <= 2.3e-16, "max abs error {worst:e}");
    for x in [1e6, -3e7, f64::INFINITY, f64::NAN, 0.0, -0.0, 1e-300] {
        let (s, c) = generated::sin_cos(x);
        assert!(s.to_bits() == x.sin().to_bits() || (s - x.sin()).abs() < 1e-16 || s.is_nan());
        assert!(c.to_bits() == x.cos().to_bits() || (c - x.cos()).abs() < 1e-16 || c.is_nan());
    }
}

/// The lane-wise `sin_cos_n` is the scalar `sin_cos` bit for bit, in every quadrant, at the
/// quadrant boundaries, for ±0, and on the scalar fallback (out of range, NaN, infinity).
#[test]
fn sin_cos_n_equals_sin_cos_bit_for_bit() {
    let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
    let mut xs = Vec::new();
    let mut x = -400.0f64;
    while x < 400.0 {
        xs.push(x);
        x += 0.000_913 * 7.0;
    }
    for k in -40..=40 {
        let b = k as f64 * core::f64::consts::FRAC_PI_2;
        xs.extend([b, b.next_up(), b.next_down(), -b]);
    }
    xs.extend([0.0, -0.0, 1e-300, -1e-300, 99_999.9, -99_999.9]);
    for chunk in xs.chunks_exact(8) {
        let x: [f64; 8] = chunk.try_into().expect("chunk of 8");
        let (s, c) = generated::sin_cos_n(x);
        for i in 0..8 {
            let (s1, c1) = generated::sin_cos(x[i]);
            assert!(same(s[i], s1) && same(c[i], c1), "x = {:e}", x[i]);
        }
    }
    for bad in [1e6, -3e7, f64::INFINITY, f64::NAN] {
        let x = [0.3, bad, -1.2];
        let (s, c) = generated::sin_cos_n(x);
        for i in 0..3 {
            let (s1, c1) = generated::sin_cos(x[i]);
            assert!(same(s[i], s1) && same(c[i], c1), "x = {:e}", x[i]);
        }
    }
}

/// Each compiled model carries the file it was compiled from, byte for byte: the models
/// directory is read here independently of the build script.
#[test]
fn every_model_embeds_its_source_file() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).expect("models/ is readable") {
        let path = entry.expect("directory entry").path();
        if path.extension().is_none_or(|x| x != "json") {
            continue;
        }
        let text = std::fs::read_to_string(&path).expect("model file is readable");
        let value: serde_json::Value = serde_json::from_str(&text).expect("model file is JSON");
        let name = value["name"].as_str().expect("model has a name");
        assert_eq!(
            generated::model_file(name),
            Some(text.as_str()),
            "{}",
            path.display()
        );
        seen += 1;
    }
    assert_eq!(seen, models().len());
    assert_eq!(generated::model_file("nope"), None);
    assert_eq!(
        generated::aerobat::MODEL_JSON,
        generated::model_file("aerobat").unwrap_or("")
    );
}
