//! The multilayer perceptron in f64: forward, backward (hand-written backpropagation), Adam.
//!
//! Activations are stored unit-major (`h[j][s]` for unit j, sample s) so the inner loops run over the samples of a
//! batch and vectorise. The parameter order is the one of `msnet_weights::network`.

use msnet_weights::network::{Architecture, INPUTS, layers};
use rand::RngExt;
use rand_pcg::Pcg64Mcg;

use crate::ChannelData;

/// A network's parameters in f64 plus scratch space for a batch.
#[derive(Debug, Clone)]
pub struct Mlp {
    pub arch: Architecture,
    pub params: Vec<f64>,
}

impl Mlp {
    /// Glorot-uniform weights, zero biases.
    pub fn init(arch: Architecture, rng: &mut Pcg64Mcg) -> Self {
        let mut params = vec![0.0; arch.parameter_count()];
        let (h1, h2) = (arch.hidden1, arch.hidden2);
        let mut fill = |start: usize, fan_in: usize, fan_out: usize| {
            let limit = (6.0 / (fan_in + fan_out) as f64).sqrt();
            for p in &mut params[start..start + fan_in * fan_out] {
                *p = rng.random_range(-limit..limit);
            }
        };
        fill(0, INPUTS, h1);
        fill(INPUTS * h1 + h1, h1, h2);
        fill(INPUTS * h1 + h1 + h1 * h2 + h2, h2, 1);
        Self { arch, params }
    }

    /// Standardised outputs for a batch (`x[i][s]`).
    pub fn forward(&self, x: &[Vec<f64>; INPUTS]) -> Vec<f64> {
        self.forward_cached(x, x[0].len()).2
    }

    fn forward_cached(
        &self,
        x: &[Vec<f64>; INPUTS],
        n: usize,
    ) -> (Vec<Vec<f64>>, Vec<Vec<f64>>, Vec<f64>) {
        let l = layers(self.arch, &self.params);
        let (n1, n2) = (self.arch.hidden1, self.arch.hidden2);
        let mut a1 = vec![vec![0.0; n]; n1];
        for (j, a) in a1.iter_mut().enumerate() {
            a.fill(l.b1[j]);
            for (i, xi) in x.iter().enumerate().take(INPUTS) {
                let w = l.w1[j * INPUTS + i];
                for (av, &xv) in a.iter_mut().zip(&xi[..n]) {
                    *av += w * xv;
                }
            }
            a.iter_mut().for_each(|v| *v = v.tanh());
        }
        let mut a2 = vec![vec![0.0; n]; n2];
        for (k, a) in a2.iter_mut().enumerate() {
            a.fill(l.b2[k]);
            for (j, h) in a1.iter().enumerate() {
                let w = l.w2[k * n1 + j];
                for (av, &hv) in a.iter_mut().zip(h) {
                    *av += w * hv;
                }
            }
            a.iter_mut().for_each(|v| *v = v.tanh());
        }
        let mut y = vec![l.b3; n];
        for (k, h) in a2.iter().enumerate() {
            let w = l.w3[k];
            for (yv, &hv) in y.iter_mut().zip(h) {
                *yv += w * hv;
            }
        }
        (a1, a2, y)
    }

    /// Mean squared error over a batch and its gradient with respect to every parameter (written to `grad`).
    pub fn loss_and_gradient(
        &self,
        x: &[Vec<f64>; INPUTS],
        target: &[f64],
        grad: &mut [f64],
    ) -> f64 {
        let n = target.len();
        let (h1, h2, y) = self.forward_cached(x, n);
        let l = layers(self.arch, &self.params);
        let (n1, n2) = (self.arch.hidden1, self.arch.hidden2);
        let (o_b1, o_w2) = (INPUTS * n1, INPUTS * n1 + n1);
        let (o_b2, o_w3) = (o_w2 + n1 * n2, o_w2 + n1 * n2 + n2);
        let o_b3 = o_w3 + n2;
        grad.fill(0.0);
        // dL/dy for L = mean (y − t)².
        let dy: Vec<f64> = y
            .iter()
            .zip(target)
            .map(|(y, t)| 2.0 * (y - t) / n as f64)
            .collect();
        let loss = y
            .iter()
            .zip(target)
            .map(|(y, t)| (y - t).powi(2))
            .sum::<f64>()
            / n as f64;
        grad[o_b3] = dy.iter().sum();
        // Layer 3 and back through tanh of layer 2: dz2[k][s] = dy[s] w3[k] (1 − h2²).
        let mut dz2 = vec![vec![0.0; n]; n2];
        for k in 0..n2 {
            grad[o_w3 + k] = dy.iter().zip(&h2[k]).map(|(d, h)| d * h).sum();
            let w = l.w3[k];
            for s in 0..n {
                dz2[k][s] = dy[s] * w * (1.0 - h2[k][s] * h2[k][s]);
            }
            grad[o_b2 + k] = dz2[k].iter().sum();
        }
        // Layer 2 weights, and back to layer 1: dz1[j][s] = Σ_k dz2[k][s] w2[k][j] (1 − h1²).
        let mut dz1 = vec![vec![0.0; n]; n1];
        for k in 0..n2 {
            for j in 0..n1 {
                grad[o_w2 + k * n1 + j] = dz2[k].iter().zip(&h1[j]).map(|(d, h)| d * h).sum();
                let w = l.w2[k * n1 + j];
                for (acc, &d) in dz1[j].iter_mut().zip(&dz2[k]) {
                    *acc += d * w;
                }
            }
        }
        for j in 0..n1 {
            for s in 0..n {
                dz1[j][s] *= 1.0 - h1[j][s] * h1[j][s];
            }
            grad[o_b1 + j] = dz1[j].iter().sum();
            for i in 0..INPUTS {
                grad[j * INPUTS + i] = dz1[j].iter().zip(&x[i][..n]).map(|(d, xv)| d * xv).sum();
            }
        }
        loss
    }

    /// Mean squared error (standardised units) over some cells of a channel's data.
    pub fn mean_squared_error(&self, data: &ChannelData, cells: &[usize]) -> f64 {
        if cells.is_empty() {
            return 0.0;
        }
        let mut total = 0.0;
        for chunk in cells.chunks(4096) {
            let x: [Vec<f64>; INPUTS] =
                std::array::from_fn(|i| chunk.iter().map(|&k| data.x[i][k]).collect());
            let y = self.forward(&x);
            total += y
                .iter()
                .zip(chunk)
                .map(|(y, &k)| (y - data.y[k]).powi(2))
                .sum::<f64>();
        }
        total / cells.len() as f64
    }
}

/// Adam (Kingma & Ba 2015) with β₁ = 0.9, β₂ = 0.999, ε = 10⁻⁸, bias-corrected.
#[derive(Debug, Clone)]
pub struct Adam {
    lr: f64,
    m: Vec<f64>,
    v: Vec<f64>,
    t: i32,
}

impl Adam {
    pub fn new(n: usize, lr: f64) -> Self {
        Self {
            lr,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// Change the learning rate (for a schedule).
    pub fn set_learning_rate(&mut self, lr: f64) {
        self.lr = lr;
    }

    pub fn step(&mut self, params: &mut [f64], grad: &[f64]) {
        const B1: f64 = 0.9;
        const B2: f64 = 0.999;
        self.t += 1;
        let (c1, c2) = (1.0 - B1.powi(self.t), 1.0 - B2.powi(self.t));
        for ((p, g), (m, v)) in params
            .iter_mut()
            .zip(grad)
            .zip(self.m.iter_mut().zip(self.v.iter_mut()))
        {
            *m = B1 * *m + (1.0 - B1) * g;
            *v = B2 * *v + (1.0 - B2) * g * g;
            *p -= self.lr * (*m / c1) / ((*v / c2).sqrt() + 1e-8);
        }
    }
}
