//! A small fully connected network (one softsign hidden layer) with hand-written
//! backpropagation and an Adam optimiser, on ndarray.
//!
//! The learned layer scores a handful of candidate actions per decision from about twenty
//! features, so a network of this size is enough and keeps 10,000 training episodes within a
//! minute on two cores. Inputs are rows of a matrix `x` (one row per state-action pair);
//! outputs are rows of `y`.
//!
//! The hidden activation is softsign, `h = z / (1 + |z|)`: tanh-shaped and bounded, but
//! without the exponential that made tanh most of the training time. Its derivative is
//! `(1 − |h|)²`, so the backward pass needs only `h`.

use ndarray::{Array1, Array2, ArrayView2, Axis};
use rand::RngExt;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

/// Weights of `x -> softsign(x W1ᵀ + b1) W2ᵀ + b2`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mlp {
    /// Hidden weights, `hidden × inputs`.
    pub w1: Array2<f64>,
    /// Hidden biases, `hidden`.
    pub b1: Array1<f64>,
    /// Output weights, `outputs × hidden`.
    pub w2: Array2<f64>,
    /// Output biases, `outputs`.
    pub b2: Array1<f64>,
}

/// Up to this many rows, [`Mlp::forward`] uses plain loops instead of a matrix product.
const SMALL_ROWS: usize = 16;

/// `out[j] = bias[j] + Σ_i x[i]·w[j][i]` for the rows `w[j]` of a row-major matrix, the sum
/// taken in index order from −0.0 (as `Iterator::sum` does), so the result is bit for bit that
/// of one dot product per row. Four rows are accumulated side by side: each sum is a chain of
/// dependent additions, and interleaving four chains keeps the adder busy.
fn dot_rows(w: &[f64], bias: &[f64], x: &[f64], out: &mut [f64]) {
    let n = x.len();
    let mut j = 0;
    while j + 4 <= out.len() {
        let (w0, w1, w2, w3) = (
            &w[j * n..(j + 1) * n],
            &w[(j + 1) * n..(j + 2) * n],
            &w[(j + 2) * n..(j + 3) * n],
            &w[(j + 3) * n..(j + 4) * n],
        );
        let mut acc = [-0.0f64; 4];
        for i in 0..n {
            let xi = x[i];
            acc[0] += xi * w0[i];
            acc[1] += xi * w1[i];
            acc[2] += xi * w2[i];
            acc[3] += xi * w3[i];
        }
        for k in 0..4 {
            out[j + k] = bias[j + k] + acc[k];
        }
        j += 4;
    }
    for (k, o) in out.iter_mut().enumerate().skip(j) {
        let wk = &w[k * n..(k + 1) * n];
        *o = bias[k] + x.iter().zip(wk).map(|(a, b)| a * b).sum::<f64>();
    }
}

/// Gradients with the same shapes as an [`Mlp`].
pub type Gradient = Mlp;

/// What [`Mlp::forward`] keeps for the backward pass.
#[derive(Clone, Debug)]
pub struct Activations {
    /// Hidden activations after softsign, `rows × hidden`.
    pub hidden: Array2<f64>,
    /// Outputs, `rows × outputs`.
    pub output: Array2<f64>,
}

impl Mlp {
    /// A network with Xavier-uniform weights drawn from `rng` and zero biases.
    pub fn new(inputs: usize, hidden: usize, outputs: usize, rng: &mut Pcg64Mcg) -> Mlp {
        let mut init = |rows: usize, cols: usize| {
            let limit = (6.0 / (rows + cols) as f64).sqrt();
            Array2::from_shape_fn((rows, cols), |_| (rng.random::<f64>() * 2.0 - 1.0) * limit)
        };
        Mlp {
            w1: init(hidden, inputs),
            b1: Array1::zeros(hidden),
            w2: init(outputs, hidden),
            b2: Array1::zeros(outputs),
        }
    }

    /// A network of the same shape with every weight zero (a gradient accumulator).
    pub fn zeros_like(&self) -> Mlp {
        Mlp {
            w1: Array2::zeros(self.w1.raw_dim()),
            b1: Array1::zeros(self.b1.raw_dim()),
            w2: Array2::zeros(self.w2.raw_dim()),
            b2: Array1::zeros(self.b2.raw_dim()),
        }
    }

    /// Number of input features.
    pub fn inputs(&self) -> usize {
        self.w1.ncols()
    }

    /// Number of outputs.
    pub fn outputs(&self) -> usize {
        self.w2.nrows()
    }

    fn forward_gemm(&self, x: ArrayView2<'_, f64>) -> Activations {
        let mut hidden = x.dot(&self.w1.t());
        hidden += &self.b1;
        hidden.mapv_inplace(|z| z / (1.0 + z.abs()));
        let mut output = hidden.dot(&self.w2.t());
        output += &self.b2;
        Activations { hidden, output }
    }

    /// Runs the network on every row of `x`.
    ///
    /// Written as plain loops over contiguous rows: for the few rows of one decision this is
    /// several times faster than a general matrix product with its packing.
    pub fn forward(&self, x: ArrayView2<'_, f64>) -> Activations {
        if x.nrows() > SMALL_ROWS {
            return self.forward_gemm(x);
        }
        let (rows, inputs) = x.dim();
        let hidden_n = self.w1.nrows();
        let outputs = self.w2.nrows();
        let mut hidden = Array2::zeros((rows, hidden_n));
        let mut output = Array2::zeros((rows, outputs));
        let x = x.as_standard_layout();
        let (Some(xs), Some(w1), Some(w2), Some(b1), Some(b2)) = (
            x.as_slice(),
            self.w1.as_slice(),
            self.w2.as_slice(),
            self.b1.as_slice(),
            self.b2.as_slice(),
        ) else {
            return Activations { hidden, output };
        };
        let (Some(hs), Some(ys)) = (hidden.as_slice_mut(), output.as_slice_mut()) else {
            return Activations {
                hidden: Array2::zeros((rows, hidden_n)),
                output: Array2::zeros((rows, outputs)),
            };
        };
        for r in 0..rows {
            let xr = &xs[r * inputs..(r + 1) * inputs];
            let hr = &mut hs[r * hidden_n..(r + 1) * hidden_n];
            dot_rows(w1, b1, xr, hr);
            for h in hr.iter_mut() {
                *h /= 1.0 + h.abs();
            }
            let yr = &mut ys[r * outputs..(r + 1) * outputs];
            dot_rows(w2, b2, hr, yr);
        }
        Activations { hidden, output }
    }

    /// The outputs only.
    pub fn predict(&self, x: ArrayView2<'_, f64>) -> Array2<f64> {
        self.forward(x).output
    }

    /// The gradient of `Σ d_output ⊙ output` with respect to the weights, for the rows of `x`
    /// whose forward pass is `act`.
    pub fn backward(
        &self,
        x: ArrayView2<'_, f64>,
        act: &Activations,
        d_output: ArrayView2<'_, f64>,
    ) -> Gradient {
        let w2 = d_output.t().dot(&act.hidden);
        let b2 = d_output.sum_axis(Axis(0));
        let mut d_hidden = d_output.dot(&self.w2);
        d_hidden.zip_mut_with(&act.hidden, |g, &h| {
            let s = 1.0 - h.abs();
            *g *= s * s;
        });
        let w1 = d_hidden.t().dot(&x);
        let b1 = d_hidden.sum_axis(Axis(0));
        Mlp { w1, b1, w2, b2 }
    }

    /// Adds `scale × other` to every weight.
    pub fn add_scaled(&mut self, other: &Mlp, scale: f64) {
        self.w1.scaled_add(scale, &other.w1);
        self.b1.scaled_add(scale, &other.b1);
        self.w2.scaled_add(scale, &other.w2);
        self.b2.scaled_add(scale, &other.b2);
    }

    /// Moves every weight a fraction `tau` of the way towards `source` (Polyak averaging).
    pub fn track(&mut self, source: &Mlp, tau: f64) {
        self.add_scaled(&self.diff(source), tau);
    }

    fn diff(&self, source: &Mlp) -> Mlp {
        Mlp {
            w1: &source.w1 - &self.w1,
            b1: &source.b1 - &self.b1,
            w2: &source.w2 - &self.w2,
            b2: &source.b2 - &self.b2,
        }
    }

    /// Euclidean norm over every weight.
    pub fn norm(&self) -> f64 {
        let sq = |a: f64, b: &f64| a + b * b;
        (self.w1.iter().fold(0.0, sq)
            + self.b1.iter().fold(0.0, sq)
            + self.w2.iter().fold(0.0, sq)
            + self.b2.iter().fold(0.0, sq))
        .sqrt()
    }

    /// Whether every weight is finite.
    pub fn is_finite(&self) -> bool {
        self.w1.iter().all(|v| v.is_finite())
            && self.b1.iter().all(|v| v.is_finite())
            && self.w2.iter().all(|v| v.is_finite())
            && self.b2.iter().all(|v| v.is_finite())
    }

    /// Every weight in a fixed order (w1, b1, w2, b2), for tests and hashing.
    pub fn flat(&self) -> Vec<f64> {
        self.w1
            .iter()
            .chain(self.b1.iter())
            .chain(self.w2.iter())
            .chain(self.b2.iter())
            .copied()
            .collect()
    }

    /// Mutable references to every weight, in the order of [`Mlp::flat`].
    pub fn flat_mut(&mut self) -> Vec<&mut f64> {
        self.w1
            .iter_mut()
            .chain(self.b1.iter_mut())
            .chain(self.w2.iter_mut())
            .chain(self.b2.iter_mut())
            .collect()
    }
}

/// Adam (Kingma and Ba, 2015) with gradient-norm clipping.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Adam {
    /// Step size.
    pub learning_rate: f64,
    /// Gradients with a larger Euclidean norm are scaled down to this norm.
    pub clip_norm: f64,
    m: Mlp,
    v: Mlp,
    steps: u64,
}

const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;
const EPSILON: f64 = 1e-8;

impl Adam {
    /// An optimiser for networks shaped like `net`.
    pub fn new(net: &Mlp, learning_rate: f64, clip_norm: f64) -> Adam {
        Adam {
            learning_rate,
            clip_norm,
            m: net.zeros_like(),
            v: net.zeros_like(),
            steps: 0,
        }
    }

    /// One descent step on `net` along `grad` (the gradient of a loss to minimise).
    pub fn step(&mut self, net: &mut Mlp, grad: &Gradient) {
        let norm = grad.norm();
        let scale = if norm > self.clip_norm && norm > 0.0 {
            self.clip_norm / norm
        } else {
            1.0
        };
        self.steps += 1;
        let t = self.steps as f64;
        let lr = self.learning_rate * (1.0 - BETA2.powf(t)).sqrt() / (1.0 - BETA1.powf(t));
        let g = grad.flat();
        let params = net.flat_mut();
        let ms = self.m.flat_mut();
        let vs = self.v.flat_mut();
        for (((p, m), v), g) in params.into_iter().zip(ms).zip(vs).zip(g) {
            let g = g * scale;
            *m = BETA1 * *m + (1.0 - BETA1) * g;
            *v = BETA2 * *v + (1.0 - BETA2) * g * g;
            *p -= lr * *m / (v.sqrt() + EPSILON);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn naive(w: &[f64], bias: &[f64], x: &[f64]) -> Vec<f64> {
        bias.iter()
            .enumerate()
            .map(|(k, b)| {
                let wk = &w[k * x.len()..(k + 1) * x.len()];
                b + x.iter().zip(wk).map(|(a, c)| a * c).sum::<f64>()
            })
            .collect()
    }

    #[test]
    fn interleaved_dot_products_match_one_at_a_time_bit_for_bit() {
        let mut rng = Pcg64Mcg::seed_from_u64(7);
        for (rows, n) in [(1, 3), (4, 22), (7, 22), (16, 22), (3, 16), (9, 1)] {
            let w: Vec<f64> = (0..rows * n)
                .map(|_| rng.random::<f64>() * 2.0 - 1.0)
                .collect();
            let x: Vec<f64> = (0..n).map(|_| rng.random::<f64>() * 1e3 - 5e2).collect();
            let mut bias: Vec<f64> = (0..rows).map(|_| rng.random::<f64>()).collect();
            bias[0] = -0.0;
            let mut out = vec![0.0; rows];
            dot_rows(&w, &bias, &x, &mut out);
            let want = naive(&w, &bias, &x);
            let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&out), bits(&want), "{rows}x{n}");
        }
        // Signed zeros: all-zero inputs with a −0.0 bias stay −0.0, as the plain sum gives.
        let mut out = vec![1.0; 5];
        dot_rows(&[0.0; 10], &[-0.0; 5], &[-0.0, 0.0], &mut out);
        let want = naive(&[0.0; 10], &[-0.0; 5], &[-0.0, 0.0]);
        assert_eq!(
            out.iter().map(|f| f.to_bits()).collect::<Vec<_>>(),
            want.iter().map(|f| f.to_bits()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn small_and_matrix_paths_agree() {
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let net = Mlp::new(22, 16, 3, &mut rng);
        let x = Array2::from_shape_fn((SMALL_ROWS + 4, 22), |_| rng.random::<f64>() - 0.5);
        let big = net.forward(x.view());
        let small = net.forward(x.slice(ndarray::s![..SMALL_ROWS, ..]));
        for r in 0..SMALL_ROWS {
            for k in 0..3 {
                let (a, b) = (big.output[[r, k]], small.output[[r, k]]);
                assert!((a - b).abs() < 1e-12, "row {r} output {k}: {a} vs {b}");
            }
        }
    }
}
