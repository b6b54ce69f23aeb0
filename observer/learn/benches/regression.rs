//! MLP inference per preset and feature set: single-sample latency (the allocation-free path),
//! the previous scalar single-sample loop for comparison (`mlp_predict_before`, re-implemented
//! here on the public weights), and batched throughput through `predict_batch` (GEMM; criterion
//! reports it per sample as elements/s).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use learn::{FeatureSet, Features, Preset, TrainConfig, Trained, mlp};
use std::hint::black_box;

fn model(preset: Preset, set: FeatureSet) -> Trained {
    Trained::untrained(TrainConfig::new(preset, set), 1).expect("model")
}

/// The single-sample loop before the SIMD kernel (SSE2 only: four W rows per pass over z).
fn predict_before(m: &Trained, features: &[f64], a: &mut Vec<f64>, b: &mut Vec<f64>) -> [f64; 3] {
    for (i, x) in features.iter().enumerate() {
        a[i] = (x - m.input_norm.mean[i]) / m.input_norm.std[i];
    }
    let sizes = m.mlp.sizes();
    let last = m.mlp.n_layers() - 1;
    let (mut cur, mut next) = (a, b);
    for l in 0..=last {
        let (nin, nout) = (sizes[l], sizes[l + 1]);
        let (w, bias) = m.mlp.layer(l);
        let z = &mut next[..nout];
        z.copy_from_slice(bias);
        let x = &cur[..nin];
        let blocks = nin / 4;
        for (x4, w4) in x.chunks_exact(4).zip(w.chunks_exact(4 * nout)) {
            let (w0, rest) = w4.split_at(nout);
            let (w1, rest) = rest.split_at(nout);
            let (w2, w3) = rest.split_at(nout);
            let (x0, x1, x2, x3) = (x4[0], x4[1], x4[2], x4[3]);
            for ((((zj, a), b), c), d) in z.iter_mut().zip(w0).zip(w1).zip(w2).zip(w3) {
                *zj += x0 * a + x1 * b + x2 * c + x3 * d;
            }
        }
        for (xi, wrow) in x[4 * blocks..]
            .iter()
            .zip(w[4 * blocks * nout..].chunks_exact(nout))
        {
            for (zj, wij) in z.iter_mut().zip(wrow) {
                *zj += xi * wij;
            }
        }
        if l < last {
            for zj in z.iter_mut() {
                *zj *= mlp::sigmoid(*zj);
            }
        }
        std::mem::swap(&mut cur, &mut next);
    }
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        *o = cur[k] * m.output_norm.std[k] + m.output_norm.mean[k];
    }
    out
}

/// Rows of the batched benchmark (a 0.6 s log at 7 kHz).
const BATCH_ROWS: usize = 4096;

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
            let (mut a, mut b) = (vec![0.0; 128], vec![0.0; 128]);
            c.bench_function(
                &format!("mlp_predict_before/{}/{}", preset.name(), set.name()),
                |bch| bch.iter(|| black_box(predict_before(&m, black_box(&x), &mut a, &mut b))),
            );
            let feats = Features {
                set,
                data: (0..BATCH_ROWS * set.len())
                    .map(|i| ((i as f64) * 0.618).sin())
                    .collect(),
            };
            let mut g = c.benchmark_group(format!("mlp_predict_batch/{}", preset.name()));
            g.throughput(Throughput::Elements(BATCH_ROWS as u64));
            g.bench_function(set.name(), |bch| {
                bch.iter(|| black_box(m.predict_batch(black_box(&feats)).expect("batch")))
            });
            g.finish();
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
