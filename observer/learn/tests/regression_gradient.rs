//! The hand-written backward pass: every parameter's gradient against central finite
//! differences, and a tiny dataset overfit to near-zero loss.

mod regression_common;

use learn::mlp::{self, Mlp, Workspace};
use learn::{Dataset, FeatureSet, Preset, Sampling, TrainConfig, train};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random(rng: &mut ChaCha8Rng, n: usize, scale: f64) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-scale..scale)).collect()
}

/// Checks ∂MSE/∂θ for every θ against (L(θ+h) − L(θ−h)) / 2h.
fn check_gradient(sizes: &[usize], rows: usize, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut net = Mlp::new(sizes, &mut rng);
    // Non-zero biases so that their gradients are exercised away from the symmetric start.
    for p in net.params_mut() {
        *p += rng.random_range(-0.3..0.3);
    }
    let x = random(&mut rng, rows * sizes[0], 2.0);
    let y = random(&mut rng, rows * sizes[sizes.len() - 1], 1.5);
    let mut ws = Workspace::new(&net, rows);
    let mut grad = vec![0.0; net.params().len()];
    mlp::forward(&net, &x, &mut ws);
    let loss = mlp::backward(&net, &x, &y, &mut ws, &mut grad);
    assert!((loss - mlp::mse(&net, &x, &y, &mut ws)).abs() < 1e-14);

    let h = 1e-5;
    let mut worst: f64 = 0.0;
    for (i, &g) in grad.iter().enumerate() {
        let p0 = net.params()[i];
        net.params_mut()[i] = p0 + h;
        let lp = mlp::mse(&net, &x, &y, &mut ws);
        net.params_mut()[i] = p0 - h;
        let lm = mlp::mse(&net, &x, &y, &mut ws);
        net.params_mut()[i] = p0;
        let fd = (lp - lm) / (2.0 * h);
        let err = (fd - g).abs() / (1e-3 + fd.abs().max(g.abs()));
        worst = worst.max(err);
        assert!(
            err < 1e-6,
            "sizes {sizes:?}: parameter {i}: backprop {g} vs finite difference {fd}"
        );
    }
    // A test that cannot fail is no test: a wrong gradient must be caught.
    assert!(worst < 1e-6);
    assert!(grad.iter().any(|g| g.abs() > 1e-3));
}

#[test]
fn gradient_matches_finite_differences_small() {
    check_gradient(&[4, 6, 5, 3], 9, 1);
    check_gradient(&[7, 3], 5, 2); // no hidden layer: linear regression
    check_gradient(&[2, 1, 1, 1, 3], 4, 3); // one-unit layers
}

#[test]
fn gradient_matches_finite_differences_paper_method_shape() {
    let mut sizes = vec![FeatureSet::Paper.len()];
    sizes.extend(Preset::PaperMethod.hidden());
    sizes.push(3);
    check_gradient(&sizes, 17, 4);
}

#[test]
fn finite_difference_check_catches_a_wrong_gradient() {
    // Sanity of the check itself: perturb one gradient entry and expect a mismatch.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut net = Mlp::new(&[3, 4, 3], &mut rng);
    let x = random(&mut rng, 6 * 3, 1.0);
    let y = random(&mut rng, 6 * 3, 1.0);
    let mut ws = Workspace::new(&net, 6);
    let mut grad = vec![0.0; net.params().len()];
    mlp::forward(&net, &x, &mut ws);
    mlp::backward(&net, &x, &y, &mut ws, &mut grad);
    let i = 7;
    let h = 1e-5;
    let p0 = net.params()[i];
    net.params_mut()[i] = p0 + h;
    let lp = mlp::mse(&net, &x, &y, &mut ws);
    net.params_mut()[i] = p0 - h;
    let lm = mlp::mse(&net, &x, &y, &mut ws);
    let fd = (lp - lm) / (2.0 * h);
    let wrong = grad[i] * 1.01 + 1e-3;
    assert!((fd - grad[i]).abs() < 1e-8);
    assert!((fd - wrong).abs() > 1e-6);
}

#[test]
fn tiny_dataset_is_overfit_to_near_zero_loss() {
    let conds = regression_common::grid(&[2.5, 4.0], &[1.0], &[0.0, -10.0]);
    let mut data = Dataset::new(FeatureSet::Phase, FeatureSet::Phase.default_inputs());
    let sampling = Sampling {
        downsample: 1,
        warmup_s: 0.0,
    };
    for c in &conds {
        let log = regression_common::log(c, 12, 40.0);
        let y = learn::truth_target(&log).expect("truth");
        data.add_log(c.id, &log, &y, &sampling).expect("add");
    }
    assert_eq!(data.len(), 48);
    let mut cfg = TrainConfig::new(Preset::PaperMethod, FeatureSet::Phase);
    cfg.hidden = vec![32, 32];
    cfg.schedule.epochs = 3000;
    cfg.schedule.batch_size = 16;
    cfg.schedule.learning_rate = 3e-3;
    cfg.schedule.sampling = sampling;
    let model = train(&data, &cfg, None).expect("train");
    let history = &model.info.loss_history;
    let first = history[0];
    let last = *history.last().expect("history");
    // Normalized MSE (targets have unit variance): from O(1) to near zero.
    assert!(first > 0.1, "first epoch loss {first}");
    assert!(last < 1e-4, "final training loss {last}");
    // And the saved-model path agrees: RMSE of predictions over the raw targets.
    let mut stats = learn::ErrorStats::default();
    for c in &conds {
        let log = regression_common::log(c, 12, 40.0);
        let p = model.predict_log(&log).expect("predict");
        stats.add_all(&p, &learn::truth_target(&log).expect("truth"), 0);
    }
    for k in 0..3 {
        let largest = stats.rms_reference().iter().copied().fold(0.0, f64::max);
        match stats.nrmse()[k] {
            Some(n) => assert!(n < 0.02, "axis {k}: NRMSE {n}"),
            // An axis whose truth is (nearly) zero has no NRMSE: its error must still be small
            // against the force as a whole.
            None => assert!(
                stats.rmse()[k] < 0.02 * largest,
                "axis {k}: RMSE {:?}",
                stats.rmse()
            ),
        }
    }
}

#[test]
fn fast_exp_matches_std_to_a_few_ulp() {
    let mut worst: f64 = 0.0;
    let mut x = -700.0;
    while x < 700.0 {
        let (a, b) = (mlp::exp(x), x.exp());
        worst = worst.max(((a - b) / b).abs());
        x += 0.012_345;
    }
    assert!(worst < 1e-15, "worst relative error {worst:e}");
    assert_eq!(mlp::exp(0.0), 1.0);
    assert!(mlp::sigmoid(-1000.0) >= 0.0 && mlp::sigmoid(-1000.0) < 1e-300);
    assert_eq!(mlp::sigmoid(1000.0), 1.0);
    assert!((mlp::sigmoid(0.3) - 1.0 / (1.0 + (-0.3f64).exp())).abs() < 1e-16);
}
