//! The Rust side of the package without Python: the typed kernels against `generated`'s
//! registry (an independent path: function pointers over slices), batches against single
//! states, and the validator's messages.

use aerobat::check::{self, Input, Shape};
use aerobat::kernels::{Batch, Function, kernels};

const FUNCTIONS: [Function; 7] = [
    Function::MassMatrix,
    Function::CoriolisMatrix,
    Function::Gravity,
    Function::Momentum,
    Function::ObserverVector,
    Function::Bias,
    Function::MassCoriolisGravity,
];

/// One state's (R row-major, p, theta, v); R and p empty for a fixed base.
type State = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

/// A deterministic pseudo-random state of model `e` (R from a unit quaternion).
fn state(e: &generated::ModelEntry, seed: u64) -> State {
    let mut x = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = move || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let (mut r, mut p) = (Vec::new(), Vec::new());
    if e.floating {
        let q = [next(), next(), next(), next()];
        let n = q.iter().map(|a| a * a).sum::<f64>().sqrt();
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q[0] / n,
            q[1] / n,
            q[2] / n,
            q[3] / n,
        ));
        let m = q.to_rotation_matrix().into_inner();
        for i in 0..3 {
            for j in 0..3 {
                r.push(m[(i, j)]);
            }
        }
        p = vec![next(), next(), next()];
    }
    let theta = (0..e.nj).map(|_| next()).collect();
    let v = (0..e.nv).map(|_| 3.0 * next()).collect();
    (r, p, theta, v)
}

fn registry(e: &generated::ModelEntry, f: Function, s: &State) -> Vec<Vec<f64>> {
    let q: Vec<f64> = s.0.iter().chain(&s.1).chain(&s.2).copied().collect();
    let (nv, v) = (e.nv, &s.3);
    let mut mat = vec![0.0; nv * nv];
    let mut vec_ = vec![0.0; nv];
    match f {
        Function::MassMatrix => {
            assert!((e.mass_matrix)(&q, &mut mat));
            vec![mat]
        }
        Function::CoriolisMatrix => {
            assert!((e.coriolis_matrix)(&q, v, &mut mat));
            vec![mat]
        }
        Function::Gravity => {
            assert!((e.gravity)(&q, &mut vec_));
            vec![vec_]
        }
        Function::Momentum => {
            assert!((e.momentum)(&q, v, &mut vec_));
            vec![vec_]
        }
        Function::ObserverVector => {
            assert!((e.observer_vector)(&q, v, &mut vec_));
            vec![vec_]
        }
        Function::Bias => {
            assert!((e.bias)(&q, v, &mut vec_));
            vec![vec_]
        }
        Function::MassCoriolisGravity => {
            let mut c = vec![0.0; nv * nv];
            assert!((e.mass_matrix)(&q, &mut mat));
            assert!((e.coriolis_matrix)(&q, v, &mut c));
            assert!((e.gravity)(&q, &mut vec_));
            vec![mat, c, vec_]
        }
    }
}

fn eval(e: &generated::ModelEntry, f: Function, states: &[State]) -> Vec<Vec<f64>> {
    let k = kernels(e.name).expect("every compiled model has typed kernels");
    let cat = |pick: fn(&State) -> &Vec<f64>| -> Vec<f64> {
        states
            .iter()
            .flat_map(|s| pick(s).iter().copied())
            .collect()
    };
    let (r, p, th, v) = (cat(|s| &s.0), cat(|s| &s.1), cat(|s| &s.2), cat(|s| &s.3));
    let batch = Batch {
        n: states.len(),
        rotation: &r,
        position: &p,
        theta: &th,
        velocity: if f.needs_velocity() { &v } else { &[] },
    };
    let mut outs = vec![vec![f64::NAN]; f.outputs().len()];
    assert!(k.eval(f, &batch, &mut outs));
    let nv = e.nv;
    for (o, &m) in outs.iter_mut().zip(f.outputs()) {
        // Appended after what was there.
        assert!(o[0].is_nan());
        o.remove(0);
        assert_eq!(o.len(), states.len() * if m { nv * nv } else { nv });
    }
    outs
}

#[test]
fn typed_kernels_match_the_registry_and_batches_match_single_states() {
    assert!(!generated::models().is_empty());
    for e in generated::models() {
        let states: Vec<_> = (0..5).map(|i| state(e, i)).collect();
        for f in FUNCTIONS {
            let batch = eval(e, f, &states);
            for (i, s) in states.iter().enumerate() {
                let single = eval(e, f, std::slice::from_ref(s));
                let reference = registry(e, f, s);
                for ((b, one), refv) in batch.iter().zip(&single).zip(&reference) {
                    let size = one.len();
                    // Batched and single evaluation run the same code: bit for bit.
                    assert_eq!(
                        &b[i * size..(i + 1) * size],
                        one.as_slice(),
                        "{} {f:?}",
                        e.name
                    );
                    // The fused function and the registry's separate ones are different code:
                    // they agree to rounding.
                    let scale = refv.iter().fold(1.0f64, |a, x| a.max(x.abs()));
                    for (x, y) in one.iter().zip(refv) {
                        assert!(
                            (x - y).abs() <= 1e-12 * scale,
                            "{} {f:?}: {x} vs {y}",
                            e.name
                        );
                    }
                    if f != Function::MassCoriolisGravity {
                        assert_eq!(one, refv, "{} {f:?}: same generated function", e.name);
                    }
                }
            }
        }
    }
}

#[test]
fn wrong_buffer_sizes_are_refused_without_panicking() {
    let e = generated::model("double_pendulum").expect("model");
    let k = kernels(e.name).expect("kernels");
    let th = [0.1, 0.2];
    let batch = Batch {
        n: 1,
        rotation: &[],
        position: &[],
        theta: &th,
        velocity: &[],
    };
    // A velocity given to a function that takes none, a missing output, a short theta.
    let v = [1.0, 2.0];
    let with_v = Batch {
        velocity: &v,
        ..batch
    };
    let mut one = vec![Vec::new()];
    assert!(!k.eval(Function::MassMatrix, &with_v, &mut one));
    assert!(one[0].is_empty());
    assert!(!k.eval(Function::MassCoriolisGravity, &with_v, &mut one));
    let batch2 = Batch { n: 2, ..batch };
    assert!(!k.eval(Function::MassMatrix, &batch2, &mut one));
    assert!(one[0].is_empty());
    assert!(k.eval(Function::MassMatrix, &batch, &mut one));
    assert_eq!(one[0].len(), 4);
    assert!(kernels("no_such_model").is_none());
}

fn aerobat_shape() -> Shape {
    Shape {
        name: "aerobat",
        floating: true,
        nj: 8,
        nv: 14,
    }
}

#[test]
fn validation_messages() {
    let m = aerobat_shape();
    let eye = [1., 0., 0., 0., 1., 0., 0., 0., 1.];
    let p = [0.0; 3];
    let th = [0.1; 8];
    let v = [0.2; 14];
    let inp = |shape: &[usize], data: &[f64]| -> (Vec<usize>, Vec<f64>) {
        (shape.to_vec(), data.to_vec())
    };
    let run = |arrays: &[(Vec<usize>, Vec<f64>)]| -> Result<Option<usize>, String> {
        let inputs: Vec<Input<'_>> = arrays
            .iter()
            .map(|(s, d)| Input { shape: s, data: d })
            .collect();
        check::validate(&m, Function::MassCoriolisGravity, &inputs).map(|(_, n)| n)
    };
    let good = vec![
        inp(&[3, 3], &eye),
        inp(&[3], &p),
        inp(&[8], &th),
        inp(&[14], &v),
    ];
    assert_eq!(run(&good), Ok(None));
    let mut bad = good.clone();
    bad[2] = inp(&[7], &th[..7]);
    assert_eq!(
        run(&bad),
        Err("field 'theta': expected 8 numbers, got 7".into())
    );
    let mut bad = good.clone();
    bad[3].1[5] = f64::NAN;
    assert_eq!(
        run(&bad),
        Err("field 'v': entry 5 is not finite (NaN)".into())
    );
    let mut bad = good.clone();
    bad[0].1[0] = 2.0;
    let e = run(&bad).expect_err("not a rotation");
    assert!(
        e.starts_with("field 'R': not a rotation matrix (max |RᵀR − I| = 3e0, det = 2;"),
        "{e}"
    );
    let mut bad = good.clone();
    bad[0] = inp(&[9], &eye);
    assert_eq!(
        run(&bad),
        Err("field 'R': expected shape (3, 3) (one state) or (N, 3, 3) (a batch), got (9,)".into())
    );
    // A batch of two, the second state's R scaled.
    let mut r2 = eye.to_vec();
    r2.extend(eye.iter().map(|x| x * 1.1));
    let batch = vec![
        inp(&[2, 3, 3], &r2),
        inp(&[2, 3], &[0.0; 6]),
        inp(&[2, 8], &[0.1; 16]),
        inp(&[2, 14], &[0.2; 28]),
    ];
    let e = run(&batch).expect_err("state 1");
    assert!(
        e.starts_with("state 1: field 'R': not a rotation matrix"),
        "{e}"
    );
    let mut b = batch.clone();
    b[0] = inp(&[2, 3, 3], &[eye, eye].concat());
    assert_eq!(run(&b), Ok(Some(2)));
    b[3] = inp(&[14], &v);
    assert_eq!(
        run(&b),
        Err("field 'v': expected shape (2, 14) (a batch of 2 states, as R is), got (14,)".into())
    );
    b[3] = inp(&[2, 14], &[0.2; 28]);
    b[1].1[4] = f64::INFINITY;
    assert_eq!(
        run(&b),
        Err("state 1: field 'p': entry 1 is not finite (inf)".into())
    );
    assert_eq!(
        check::count(&m, Function::MassCoriolisGravity, 2),
        Err("field 'R': missing (floating-base model needs R, p, theta, v)".into())
    );
    let fixed = Shape {
        name: "double_pendulum",
        floating: false,
        nj: 2,
        nv: 2,
    };
    assert_eq!(
        check::count(&fixed, Function::Bias, 4),
        Err("fields 'R'/'p' given for a fixed-base model (it takes theta and v only)".into())
    );
    assert_eq!(
        check::count(&fixed, Function::Bias, 1),
        Err("bias() of fixed-base model 'double_pendulum' takes (theta, v), got 1 arrays".into())
    );
}
