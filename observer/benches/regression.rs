//! Single-sample MLP inference (the allocation-free path), per preset and feature set.

use criterion::{Criterion, criterion_group, criterion_main};
use observer::regression::{
    FeatureSet, Mlp, Normalization, Preset, TrainConfig, TrainInfo, Trained,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn model(preset: Preset, set: FeatureSet) -> Trained {
    let cfg = TrainConfig::new(preset, set);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mlp = Mlp::new(&cfg.sizes(), &mut rng);
    let unit = |n: usize| Normalization {
        mean: vec![0.1; n],
        std: vec![0.7; n],
    };
    let info = TrainInfo {
        config: cfg,
        samples: 0,
        train_conditions: vec![],
        test_conditions: vec![],
        loss_history: vec![],
        seconds: 0.0,
    };
    Trained::from_parts(set, mlp, unit(set.len()), unit(3), info).expect("model")
}

fn bench(c: &mut Criterion) {
    for preset in [Preset::PaperResults, Preset::PaperMethod] {
        for set in FeatureSet::ALL {
            let mut m = model(preset, set);
            let x: Vec<f64> = (0..set.len()).map(|i| 0.3 * i as f64 - 0.5).collect();
            let mut out = [0.0; 3];
            c.bench_function(
                &format!("mlp_predict/{}/{}", preset.name(), set.name()),
                |b| {
                    b.iter(|| {
                        m.predict(black_box(&x), &mut out);
                        black_box(out)
                    })
                },
            );
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
