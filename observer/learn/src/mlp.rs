//! Multilayer perceptron with SiLU hidden layers and a linear output: hand-written batched
//! forward and backward passes on `matrixmultiply`'s dgemm (through nalgebra's safe strided
//! views, since the crate forbids `unsafe`).
//!
//! Everything is `f64`. The single-sample inference must equal the training forward pass to
//! 1e-12 and the gradients are checked against central finite differences; both need the
//! double-precision arithmetic (f32 rounding alone is ~1e-7). The epoch cost is dominated by
//! the element-wise SiLU and `exp`, not by the matrix products, so f32 would buy little here.

use nalgebra::{Dyn, MatrixView, MatrixViewMut};
pub use pulp::Arch;
use pulp::{Simd, WithSimd};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// `c = a · b + beta · c` for strided `m×k` and `k×n` operands (see [`Gemm`]).
fn gemm(g: Gemm<'_>) {
    // nalgebra sends products with every dimension above 5 to matrixmultiply. Its own
    // fallback for smaller ones mis-sizes strided views (it indexes past the vector with the
    // raw storage length, nalgebra 0.35 `axcpy_uninit`), so small products use this loop.
    let (m, k, n) = g.dims;
    if m <= 5 || n <= 5 || k <= 5 {
        // Through the SIMD dispatch so that its loops vectorize at full width.
        Arch::new().dispatch(g);
        return;
    }
    let Gemm {
        a: (a, (rsa, csa)),
        b: (b, (rsb, csb)),
        beta,
        c: (c, (rsc, csc)),
        ..
    } = g;
    let av = MatrixView::<f64, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides_generic(
        a,
        Dyn(m),
        Dyn(k),
        Dyn(rsa),
        Dyn(csa),
    );
    let bv = MatrixView::<f64, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides_generic(
        b,
        Dyn(k),
        Dyn(n),
        Dyn(rsb),
        Dyn(csb),
    );
    let mut cv = MatrixViewMut::<f64, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides_generic(
        c,
        Dyn(m),
        Dyn(n),
        Dyn(rsc),
        Dyn(csc),
    );
    // All dimensions > 5 and dynamic: nalgebra calls matrixmultiply::dgemm with these strides.
    cv.gemm(1.0, &av, &bv, beta);
}

/// The operands of [`gemm`] and [`small_gemm`]: `dims` = (m, k, n), then each matrix with its
/// (row, column) strides; a small product goes through [`Arch::dispatch`] with them.
struct Gemm<'a> {
    dims: (usize, usize, usize),
    a: (&'a [f64], (usize, usize)),
    b: (&'a [f64], (usize, usize)),
    beta: f64,
    c: (&'a mut [f64], (usize, usize)),
}

impl WithSimd for Gemm<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        small_gemm(self);
    }
}

/// `c = a · b + beta · c` for products with a dimension ≤ 5 (the input and output layers).
/// The loop order keeps the innermost access contiguous for the layouts the MLP uses.
#[inline(always)]
fn small_gemm(g: Gemm<'_>) {
    let Gemm {
        dims: (m, k, n),
        a: (a, (rsa, csa)),
        b: (b, (rsb, csb)),
        beta,
        c: (c, (rsc, csc)),
    } = g;
    let store = |c: &mut [f64], i: usize, j: usize, s: f64| {
        let cij = &mut c[i * rsc + j * csc];
        *cij = if beta == 0.0 { s } else { s + beta * *cij };
    };
    if n <= 5 && rsa == 1 {
        // Narrow output, columns of a contiguous (dW of the output layer, Aᵀ·δ): accumulate
        // cᵀ[j, :] += b[p, j] · a[:, p] over p, each an axpy over a contiguous column of a.
        let mut ct = vec![0.0; n * m];
        for p in 0..k {
            let ap = &a[p * csa..p * csa + m];
            for j in 0..n {
                let bpj = b[p * rsb + j * csb];
                for (t, x) in ct[j * m..(j + 1) * m].iter_mut().zip(ap) {
                    *t += bpj * x;
                }
            }
        }
        for i in 0..m {
            for j in 0..n {
                store(c, i, j, ct[j * m + i]);
            }
        }
    } else if n <= 5 && csa == 1 {
        // Narrow output, rows of a contiguous (forward of the output layer): dot products
        // against a transposed copy of b.
        let mut bt = vec![0.0; n * k];
        for p in 0..k {
            for j in 0..n {
                bt[j * k + p] = b[p * rsb + j * csb];
            }
        }
        for i in 0..m {
            let ai = &a[i * rsa..i * rsa + k];
            for j in 0..n {
                let s: f64 = ai
                    .iter()
                    .zip(&bt[j * k..(j + 1) * k])
                    .map(|(x, y)| x * y)
                    .sum();
                store(c, i, j, s);
            }
        }
    } else if csc == 1 {
        // Rows of c contiguous: c[i, :] = beta c[i, :] + Σ_p a[i, p] b[p, :], with b copied to
        // row-major first if needed (δ·Wᵀ of the output layer, where b is only 3 × width).
        let packed;
        let (b, rsb) = if csb == 1 {
            (b, rsb)
        } else {
            let mut t = vec![0.0; k * n];
            for p in 0..k {
                for j in 0..n {
                    t[p * n + j] = b[p * rsb + j * csb];
                }
            }
            packed = t;
            (&packed[..], n)
        };
        for i in 0..m {
            let ci = &mut c[i * rsc..i * rsc + n];
            if beta == 0.0 {
                ci.fill(0.0);
            } else {
                ci.iter_mut().for_each(|x| *x *= beta);
            }
            for p in 0..k {
                let aip = a[i * rsa + p * csa];
                let bp = &b[p * rsb..p * rsb + n];
                for (cij, bpj) in ci.iter_mut().zip(bp) {
                    *cij += aip * bpj;
                }
            }
        }
    } else {
        for i in 0..m {
            for j in 0..n {
                let mut s = 0.0;
                for p in 0..k {
                    s += a[i * rsa + p * csa] * b[p * rsb + j * csb];
                }
                store(c, i, j, s);
            }
        }
    }
}

/// `e^x` to within about 2 ulp, branch-free so that loops over it vectorize (std's `exp` is a
/// libm call per element; it was ~10 % of a training epoch). Range reduction
/// `x = k ln 2 + r`, |r| ≤ ln 2 / 2, then the degree-12 Taylor polynomial of `e^r` (truncation
/// error < 2e-16 relative) and `2^k` built from its bits. Inputs are clamped to ±708 (the
/// sigmoid saturates long before).
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    // fdlibm's split of ln 2: the high part has trailing zero bits, so k · LN2_HI is exact.
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    // 1.5 · 2^52: adding it rounds to an integer held in the low mantissa bits.
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let x = x.clamp(-708.0, 708.0);
    let kf = x * std::f64::consts::LOG2_E + SHIFT;
    let k = kf.to_bits().wrapping_sub(SHIFT.to_bits()) as i64;
    let kr = kf - SHIFT;
    let r = (x - kr * LN2_HI) - kr * LN2_LO;
    const C: [f64; 13] = [
        1.0,
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5040.0,
        1.0 / 40320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
    ];
    let mut p = C[12];
    for c in C[..12].iter().rev() {
        p = p * r + c;
    }
    let scale = f64::from_bits(((k + 1023) as u64) << 52);
    p * scale
}

/// Logistic sigmoid, through [`exp`].
#[inline(always)]
pub fn sigmoid(z: f64) -> f64 {
    1.0 / (1.0 + exp(-z))
}

/// The network's parameters: layer sizes and one flat parameter vector.
///
/// Layer `l` maps `sizes[l]` inputs to `sizes[l + 1]` outputs with a weight matrix stored
/// row-major as `sizes[l] × sizes[l + 1]` (so a batch is `Z = A · W + b`), followed by its
/// bias. Every layer but the last applies SiLU, `z · σ(z)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    sizes: Vec<usize>,
    params: Vec<f64>,
    /// Offsets of each layer's weights and bias in `params`.
    offsets: Vec<(usize, usize)>,
}

fn layout(sizes: &[usize]) -> (Vec<(usize, usize)>, usize) {
    let mut offsets = Vec::with_capacity(sizes.len().saturating_sub(1));
    let mut at = 0;
    for w in sizes.windows(2) {
        let wo = at;
        at += w[0] * w[1];
        offsets.push((wo, at));
        at += w[1];
    }
    (offsets, at)
}

impl Mlp {
    /// A network with Glorot-uniform weights (limit `sqrt(6 / (fan_in + fan_out))`) and zero
    /// biases, drawn from `rng`. `sizes` = inputs, hidden widths…, outputs; at least two
    /// entries, all non-zero (checked by the caller's configuration).
    pub fn new(sizes: &[usize], rng: &mut ChaCha8Rng) -> Self {
        let (offsets, n) = layout(sizes);
        let mut params = vec![0.0; n];
        for (l, w) in sizes.windows(2).enumerate() {
            let limit = (6.0 / (w[0] + w[1]) as f64).sqrt();
            let (wo, bo) = offsets[l];
            for p in &mut params[wo..bo] {
                *p = rng.random_range(-limit..limit);
            }
        }
        Self {
            sizes: sizes.to_vec(),
            params,
            offsets,
        }
    }

    /// Rebuilds a network from its sizes and flat parameters; `None` if the count mismatches.
    pub fn from_params(sizes: &[usize], params: Vec<f64>) -> Option<Self> {
        if sizes.len() < 2 || sizes.contains(&0) {
            return None;
        }
        let (offsets, n) = layout(sizes);
        (params.len() == n).then(|| Self {
            sizes: sizes.to_vec(),
            params,
            offsets,
        })
    }

    /// Layer sizes: inputs, hidden widths…, outputs.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// Number of layers with weights.
    pub fn n_layers(&self) -> usize {
        self.offsets.len()
    }

    /// All parameters, layer by layer (weights row-major, then bias).
    pub fn params(&self) -> &[f64] {
        &self.params
    }

    /// Mutable access to all parameters (for the optimizer and the gradient check).
    pub fn params_mut(&mut self) -> &mut [f64] {
        &mut self.params
    }

    /// Weights (`sizes[l] × sizes[l+1]`, row-major) and bias of layer `l`.
    pub fn layer(&self, l: usize) -> (&[f64], &[f64]) {
        let (wo, bo) = self.offsets[l];
        (
            &self.params[wo..bo],
            &self.params[bo..bo + self.sizes[l + 1]],
        )
    }

    /// Number of inputs.
    pub fn n_inputs(&self) -> usize {
        self.sizes[0]
    }

    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }
}

/// Buffers of the batched forward and backward passes for batches of up to `capacity` rows.
#[derive(Clone, Debug)]
pub struct Workspace {
    capacity: usize,
    /// Pre-activations of each layer (`rows × sizes[l+1]`); the last is the output.
    z: Vec<Vec<f64>>,
    /// σ(z) of each hidden layer.
    s: Vec<Vec<f64>>,
    /// SiLU activations of each hidden layer.
    a: Vec<Vec<f64>>,
    /// Back-propagated error, one buffer per layer.
    delta: Vec<Vec<f64>>,
    rows: usize,
}

impl Workspace {
    /// Buffers for `mlp` and batches of at most `capacity` rows.
    pub fn new(mlp: &Mlp, capacity: usize) -> Self {
        let per_layer = |hidden_only: bool| -> Vec<Vec<f64>> {
            let n = mlp.n_layers() - usize::from(hidden_only);
            (0..n)
                .map(|l| vec![0.0; capacity * mlp.sizes[l + 1]])
                .collect()
        };
        Self {
            capacity,
            z: per_layer(false),
            s: per_layer(true),
            a: per_layer(true),
            delta: per_layer(false),
            rows: 0,
        }
    }

    /// Output of the last forward pass, `rows × n_outputs`, row-major.
    pub fn output(&self, mlp: &Mlp) -> &[f64] {
        let l = self.z.len() - 1;
        &self.z[l][..self.rows * mlp.n_outputs()]
    }
}

/// Batched forward pass over `x` (`rows × n_inputs`, row-major), keeping what the backward
/// pass needs. Returns the output, `rows × n_outputs`.
///
/// Panics if `rows` exceeds the workspace capacity (a programming error, not user input).
pub fn forward<'w>(mlp: &Mlp, x: &[f64], ws: &'w mut Workspace) -> &'w [f64] {
    let n0 = mlp.n_inputs();
    let rows = x.len() / n0;
    assert!(rows <= ws.capacity && rows * n0 == x.len());
    ws.rows = rows;
    let last = mlp.n_layers() - 1;
    let arch = Arch::new();
    for l in 0..=last {
        let (nin, nout) = (mlp.sizes[l], mlp.sizes[l + 1]);
        let (w, b) = mlp.layer(l);
        // Split borrows: the input of layer l is x or a[l-1]; write z[l].
        let (a_prev, z): (&[f64], &mut [f64]) = if l == 0 {
            (x, &mut ws.z[0][..rows * nout])
        } else {
            (&ws.a[l - 1][..rows * nin], &mut ws.z[l][..rows * nout])
        };
        for row in z.chunks_exact_mut(nout) {
            row.copy_from_slice(b);
        }
        gemm(Gemm {
            dims: (rows, nin, nout),
            a: (a_prev, (nin, 1)),
            b: (w, (nout, 1)),
            beta: 1.0,
            c: (z, (nout, 1)),
        });
        if l < last {
            arch.dispatch(Silu {
                z,
                s: &mut ws.s[l][..rows * nout],
                a: &mut ws.a[l][..rows * nout],
            });
        }
    }
    ws.output(mlp)
}

/// Mean squared error over all `rows × n_outputs` entries of the last forward pass against
/// `y`, and its gradient with respect to every parameter, written to `grad` (same layout as
/// [`Mlp::params`]). Must follow [`forward`] on the same `x`.
pub fn backward(mlp: &Mlp, x: &[f64], y: &[f64], ws: &mut Workspace, grad: &mut [f64]) -> f64 {
    let rows = ws.rows;
    let last = mlp.n_layers() - 1;
    let nout = mlp.n_outputs();
    assert!(y.len() == rows * nout && grad.len() == mlp.params.len());
    let scale = 1.0 / (rows * nout) as f64;
    let arch = Arch::new();
    let mut loss = 0.0;
    {
        let out = &ws.z[last][..rows * nout];
        let d = &mut ws.delta[last][..rows * nout];
        for ((di, oi), yi) in d.iter_mut().zip(out).zip(y) {
            let e = oi - yi;
            loss += e * e;
            *di = 2.0 * scale * e;
        }
    }
    for l in (0..=last).rev() {
        let (nin, nout) = (mlp.sizes[l], mlp.sizes[l + 1]);
        let (wo, bo) = mlp.offsets[l];
        let (delta_lo, delta_hi) = ws.delta.split_at_mut(l);
        let d = &delta_hi[0][..rows * nout];
        let a_prev: &[f64] = if l == 0 {
            x
        } else {
            &ws.a[l - 1][..rows * nin]
        };
        // dW = A_prevᵀ · δ  (nin × nout)
        gemm(Gemm {
            dims: (nin, rows, nout),
            a: (a_prev, (1, nin)),
            b: (d, (nout, 1)),
            beta: 0.0,
            c: (&mut grad[wo..bo], (nout, 1)),
        });
        // db = column sums of δ
        let gb = &mut grad[bo..bo + nout];
        gb.fill(0.0);
        for row in d.chunks_exact(nout) {
            for (g, di) in gb.iter_mut().zip(row) {
                *g += di;
            }
        }
        if l > 0 {
            // δ_prev = (δ · Wᵀ) ⊙ silu'(z_prev),  silu'(z) = σ(z) (1 + z (1 − σ(z)))
            let w = &mlp.params[wo..bo];
            let dp = &mut delta_lo[l - 1][..rows * nin];
            gemm(Gemm {
                dims: (rows, nout, nin),
                a: (d, (nout, 1)),
                b: (w, (1, nout)),
                beta: 0.0,
                c: (dp, (nin, 1)),
            });
            arch.dispatch(SiluBackward {
                delta: dp,
                z: &ws.z[l - 1][..rows * nin],
                s: &ws.s[l - 1][..rows * nin],
            });
        }
    }
    loss * scale
}

/// Mean squared error of the network on `x`, `y` (for tests and evaluation).
pub fn mse(mlp: &Mlp, x: &[f64], y: &[f64], ws: &mut Workspace) -> f64 {
    let out = forward(mlp, x, ws);
    out.iter()
        .zip(y)
        .map(|(o, t)| (o - t) * (o - t))
        .sum::<f64>()
        / y.len() as f64
}

// The element-wise loops and the single-sample pass run through `pulp`'s dispatch: the same
// plain Rust code is compiled once per instruction set (SSE2, AVX2+FMA, AVX-512) and the best
// one the CPU has is picked at run time, so the loops vectorize at full width without
// `unsafe` here. Element-wise results are bit-identical on every path: the code has no
// `mul_add`, and Rust never fuses `a * b + c` on its own.

/// `s = σ(z)`, `a = z · s` (the SiLU forward of a batch).
struct Silu<'a> {
    z: &'a [f64],
    s: &'a mut [f64],
    a: &'a mut [f64],
}

impl WithSimd for Silu<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        for ((zi, si), ai) in self.z.iter().zip(self.s.iter_mut()).zip(self.a.iter_mut()) {
            *si = sigmoid(*zi);
            *ai = zi * *si;
        }
    }
}

/// `δ ⊙= silu'(z)`, with `silu'(z) = σ(z) (1 + z (1 − σ(z)))`.
struct SiluBackward<'a> {
    delta: &'a mut [f64],
    z: &'a [f64],
    s: &'a [f64],
}

impl WithSimd for SiluBackward<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        for ((di, zi), si) in self.delta.iter_mut().zip(self.z).zip(self.s) {
            *di *= si * (1.0 + zi * (1.0 - si));
        }
    }
}

/// Independent accumulators of the single-sample kernel: 8 vectors hide the FMA latency
/// (4 cycles, 2 per cycle) and fit the 16 registers of AVX2 with room for the broadcast.
const ACC: usize = 8;

/// One layer for one sample: `z = b + x · W` (`W` row-major `x.len() × b.len()`), then SiLU if
/// `act` (the same [`sigmoid`] as the batched pass, so the activations agree bit for bit).
///
/// Blocks of `ACC` vectors of outputs are accumulated in registers over all inputs (one load
/// of W per multiply-add, no load/store of z in the loop); the W rows are read as contiguous
/// segments. Outputs left over (the 3 of the last layer) are dot products with four partial
/// sums each.
#[inline(always)]
fn layer_one<S: Simd>(simd: S, x: &[f64], w: &[f64], b: &[f64], z: &mut [f64], act: bool) {
    let nout = b.len();
    let lanes = core::mem::size_of::<S::f64s>() / core::mem::size_of::<f64>();
    let block = ACC * lanes;
    let mut j0 = 0;
    while j0 + block <= nout {
        let (bv, _) = S::as_simd_f64s(&b[j0..j0 + block]);
        let mut acc: [S::f64s; ACC] = core::array::from_fn(|k| bv[k]);
        for (&xi, row) in x.iter().zip(w.chunks_exact(nout)) {
            let xv = simd.splat_f64s(xi);
            let (wv, _) = S::as_simd_f64s(&row[j0..j0 + block]);
            for (a, wk) in acc.iter_mut().zip(wv) {
                *a = simd.mul_add_e_f64s(xv, *wk, *a);
            }
        }
        let (zv, _) = S::as_mut_simd_f64s(&mut z[j0..j0 + block]);
        zv.copy_from_slice(&acc);
        j0 += block;
    }
    for j in j0..nout {
        let mut part = [0.0; 4];
        let rows = x.len() / 4 * 4;
        for (i4, x4) in x[..rows].chunks_exact(4).enumerate() {
            for (k, (p, xi)) in part.iter_mut().zip(x4).enumerate() {
                *p += xi * w[(4 * i4 + k) * nout + j];
            }
        }
        let mut s = b[j] + ((part[0] + part[1]) + (part[2] + part[3]));
        for (i, xi) in x.iter().enumerate().skip(rows) {
            s += xi * w[i * nout + j];
        }
        z[j] = s;
    }
    if act {
        for zj in z.iter_mut() {
            *zj *= sigmoid(*zj);
        }
    }
}

/// The single-sample forward pass (see [`forward_one`]).
struct ForwardOne<'m, 'b> {
    mlp: &'m Mlp,
    a: &'b mut [f64],
    b: &'b mut [f64],
}

impl<'b> WithSimd for ForwardOne<'_, 'b> {
    type Output = &'b [f64];
    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> &'b [f64] {
        let ForwardOne { mlp, a, b } = self;
        let last = mlp.n_layers() - 1;
        let (mut cur, mut next) = (a, b);
        for l in 0..=last {
            let (nin, nout) = (mlp.sizes[l], mlp.sizes[l + 1]);
            let (w, bias) = mlp.layer(l);
            layer_one(simd, &cur[..nin], w, bias, &mut next[..nout], l < last);
            std::mem::swap(&mut cur, &mut next);
        }
        &cur[..mlp.n_outputs()]
    }
}

/// Forward pass of one sample without allocating: `a[..n_inputs]` holds the (normalized)
/// input; `a` and `b` are scratch buffers of at least the widest layer. Returns the output,
/// which lives in `a` or `b`. `arch` is the SIMD level to use ([`Arch::new`] detects the best).
///
/// Panics if a buffer is shorter than the widest layer (a programming error).
pub fn forward_one<'b>(mlp: &Mlp, arch: Arch, a: &'b mut [f64], b: &'b mut [f64]) -> &'b [f64] {
    let widest = mlp.sizes.iter().copied().max().unwrap_or(0);
    assert!(a.len() >= widest && b.len() >= widest);
    arch.dispatch(ForwardOne { mlp, a, b })
}
