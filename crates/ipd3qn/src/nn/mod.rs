//! The Q-network: an MLP with ReLU hidden layers and either a plain linear head or the
//! dueling head `Q = V + (A - mean(A))` (Eq. 10). Layers of at least [`GEMM_MIN_WEIGHTS`]
//! weights run through a GEMM with runtime SIMD dispatch (`nn/kernels.rs`); the paper's tiny
//! layers, and acting on one observation, run hand-written loops.
//!
//! Why loops for the tiny nets: measured on this machine, one Double-DQN update of the 4-20-2
//! net at batch 32 takes about 4.5 us in tight Rust against about 46 us in candle on one
//! thread; at these sizes a framework's per-op dispatch (or a GEMM's packing) is the whole
//! cost. Parameters live in one flat `Vec<f32>`
//! (weights stored input-major, `w[i * out + o]`, so the inner loop runs over contiguous
//! outputs and vectorizes), which makes the soft update (Eq. 15), the optimizers and
//! save/load single loops over one slice. Forward and backward write into a preallocated
//! [`Workspace`]: no allocation per step.

mod io;
mod kernels;
mod optimizer;

pub use io::{load_safetensors, save_safetensors};
pub use kernels::GEMM_MIN_WEIGHTS;
pub use optimizer::{Optimizer, OptimizerConfig, Step, clip_grad_norm};

use rand::Rng;
use serde::{Deserialize, Serialize};

/// The shape of a Q-network.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct NetSpec {
    pub input: usize,
    pub hidden: Vec<usize>,
    /// The actions.
    pub outputs: usize,
    pub dueling: bool,
    /// Quantiles per action (QR-DQN, Dabney et al. 2018): the head gives `outputs *
    /// quantiles` values, action-major, and an action's Q-value is their mean. 1 is the
    /// ordinary Q-network.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub quantiles: usize,
}

fn one() -> usize {
    1
}

fn is_one(n: &usize) -> bool {
    *n == 1
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Layer {
    input: usize,
    output: usize,
    w: usize,
    b: usize,
}

impl Layer {
    fn weights<'a>(&self, params: &'a [f32]) -> &'a [f32] {
        &params[self.w..self.w + self.input * self.output]
    }
    fn bias<'a>(&self, params: &'a [f32]) -> &'a [f32] {
        &params[self.b..self.b + self.output]
    }
}

/// The layer structure of a [`NetSpec`]: where each layer's weights sit in the flat parameter
/// vector. The parameters themselves are held by the caller (online and target nets share one
/// `QNetwork`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QNetwork {
    spec: NetSpec,
    trunk: Vec<Layer>,
    /// The plain head, or the advantage stream of the dueling head.
    head: Layer,
    /// The value stream of the dueling head.
    value: Option<Layer>,
    num_params: usize,
}

impl QNetwork {
    pub fn new(spec: NetSpec) -> Self {
        let mut offset = 0;
        let mut layer = |input: usize, output: usize| {
            let l = Layer {
                input,
                output,
                w: offset,
                b: offset + input * output,
            };
            offset += input * output + output;
            l
        };
        let mut trunk = Vec::new();
        let mut width = spec.input;
        for &h in &spec.hidden {
            trunk.push(layer(width, h));
            width = h;
        }
        let k = spec.quantiles.max(1);
        let value = spec.dueling.then(|| layer(width, k));
        let head = layer(width, spec.outputs * k);
        QNetwork {
            trunk,
            head,
            value,
            num_params: offset,
            spec,
        }
    }

    pub fn spec(&self) -> &NetSpec {
        &self.spec
    }

    pub fn num_params(&self) -> usize {
        self.num_params
    }

    pub fn num_actions(&self) -> usize {
        self.spec.outputs
    }

    /// Quantiles per action; 1 for an ordinary Q-network.
    pub fn quantiles(&self) -> usize {
        self.spec.quantiles.max(1)
    }

    /// The values [`forward`](Self::forward) gives per observation: actions x quantiles.
    pub fn head_width(&self) -> usize {
        self.spec.outputs * self.quantiles()
    }

    /// The named tensors in parameter order: `(name, offset, shape)`, shapes `[in, out]` for
    /// weights and `[out]` for biases.
    pub fn tensors(&self) -> Vec<(String, usize, Vec<usize>)> {
        let mut out = Vec::new();
        let mut push = |name: String, l: &Layer| {
            out.push((format!("{name}.weight"), l.w, vec![l.input, l.output]));
            out.push((format!("{name}.bias"), l.b, vec![l.output]));
        };
        for (k, l) in self.trunk.iter().enumerate() {
            push(format!("hidden.{k}"), l);
        }
        if let Some(v) = &self.value {
            push("value".into(), v);
            push("advantage".into(), &self.head);
        } else {
            push("q".into(), &self.head);
        }
        out.sort_by_key(|t| t.1);
        out
    }

    /// Fresh parameters, PyTorch's `nn.Linear` default: weights and biases uniform in
    /// `±1/sqrt(fan_in)`.
    pub fn init_params(&self, rng: &mut impl Rng) -> Vec<f32> {
        let mut params = vec![0.0; self.num_params];
        let layers = self
            .trunk
            .iter()
            .chain(self.value.iter())
            .chain(std::iter::once(&self.head));
        for l in layers {
            let bound = 1.0 / (l.input as f32).sqrt();
            for p in &mut params[l.w..l.b + l.output] {
                *p = rng.random_range(-bound..bound);
            }
        }
        params
    }

    /// A workspace for batches of up to `max_batch` observations.
    pub fn workspace(&self, max_batch: usize) -> Workspace {
        let (n, k) = (self.head_width(), self.quantiles());
        Workspace {
            max_batch,
            input: vec![0.0; max_batch * self.spec.input],
            hidden: self.trunk.iter().map(|l| vec![0.0; max_batch * l.output]).collect(),
            d_hidden: self.trunk.iter().map(|l| vec![0.0; max_batch * l.output]).collect(),
            value: vec![0.0; max_batch * k],
            d_value: vec![0.0; max_batch * k],
            advantage: vec![0.0; max_batch * n],
            d_head: vec![0.0; max_batch * n],
            q: vec![0.0; max_batch * n],
            q_mean: if k > 1 {
                vec![0.0; max_batch * self.spec.outputs]
            } else {
                Vec::new()
            },
        }
    }

    /// Q-values of a batch: [`forward`](Self::forward), with each action's quantiles
    /// averaged when the net has more than one (QR-DQN's `Q(s, a) = mean_j theta_j(s, a)`).
    pub fn q_values<'w>(&self, params: &[f32], x: &[f32], batch: usize, ws: &'w mut Workspace) -> &'w [f32] {
        let k = self.quantiles();
        if k == 1 {
            return self.forward(params, x, batch, ws);
        }
        self.forward(params, x, batch, ws);
        let a = self.spec.outputs;
        quantile_means(&ws.q[..batch * a * k], k, &mut ws.q_mean[..batch * a]);
        &ws.q_mean[..batch * a]
    }

    /// The head's values of a batch (`x` is `batch` rows of `input` values); returns `batch`
    /// rows of [`head_width`](Self::head_width) values (the Q-values, or each action's
    /// quantiles in turn), and keeps the activations in `ws` for [`backward`](Self::backward).
    ///
    /// Inside, activations are feature-major (`[unit][sample]`), so every inner loop runs
    /// over the batch: contiguous, as long as the batch, whatever the layer's width (a head
    /// of 2 or 3 outputs vectorizes as well as a hidden layer).
    pub fn forward<'w>(&self, params: &[f32], x: &[f32], batch: usize, ws: &'w mut Workspace) -> &'w [f32] {
        assert!(
            batch <= ws.max_batch,
            "batch {batch} exceeds the workspace's {}",
            ws.max_batch
        );
        let (d, n) = (self.spec.input, self.head_width());
        assert_eq!(x.len(), batch * d, "input size");
        transpose(x, batch, d, &mut ws.input[..batch * d]);
        for k in 0..self.trunk.len() {
            let l = self.trunk[k];
            let (before, rest) = ws.hidden.split_at_mut(k);
            let input: &[f32] = if k == 0 {
                &ws.input[..batch * d]
            } else {
                &before[k - 1][..batch * l.input]
            };
            linear_forward(input, batch, &l, params, &mut rest[0][..batch * l.output], true);
        }
        let features: &[f32] = match ws.hidden.last() {
            Some(h) => &h[..batch * self.head.input],
            None => &ws.input[..batch * d],
        };
        linear_forward(
            features,
            batch,
            &self.head,
            params,
            &mut ws.advantage[..batch * n],
            false,
        );
        match &self.value {
            None => transpose(&ws.advantage[..batch * n], n, batch, &mut ws.q[..batch * n]),
            Some(v) => {
                let (actions, k) = (self.spec.outputs, self.quantiles());
                linear_forward(features, batch, v, params, &mut ws.value[..batch * k], false);
                // Eq. (10): Q = V + (A - mean(A)); with quantiles, per quantile j:
                // theta_j(s, a) = V_j(s) + (A_j(s, a) - mean_a A_j(s, a)).
                for s in 0..batch {
                    for j in 0..k {
                        let mut sum = 0.0;
                        for a in 0..actions {
                            sum += ws.advantage[(a * k + j) * batch + s];
                        }
                        let mean = sum / actions as f32;
                        let value = ws.value[j * batch + s];
                        for a in 0..actions {
                            ws.q[s * n + a * k + j] = value + (ws.advantage[(a * k + j) * batch + s] - mean);
                        }
                    }
                }
            }
        }
        &ws.q[..batch * n]
    }

    /// Adds to `grads` the gradient of the loss whose derivative with respect to the Q-values
    /// of the last [`forward`](Self::forward) is `d_q` (`batch` rows of `outputs`).
    pub fn backward(&self, params: &[f32], batch: usize, d_q: &[f32], ws: &mut Workspace, grads: &mut [f32]) {
        let (d, n) = (self.spec.input, self.head_width());
        let depth = self.trunk.len();
        match &self.value {
            None => transpose(&d_q[..batch * n], batch, n, &mut ws.d_head[..batch * n]),
            Some(_) => {
                // Through Eq. (10), per quantile j: dV_j = sum_a dQ_aj, dA_aj = dQ_aj -
                // mean_a dQ_aj.
                let (actions, k) = (self.spec.outputs, self.quantiles());
                for s in 0..batch {
                    let dq = &d_q[s * n..(s + 1) * n];
                    for j in 0..k {
                        let sum: f32 = (0..actions).map(|a| dq[a * k + j]).sum();
                        ws.d_value[j * batch + s] = sum;
                        let mean = sum / actions as f32;
                        for a in 0..actions {
                            ws.d_head[(a * k + j) * batch + s] = dq[a * k + j] - mean;
                        }
                    }
                }
            }
        }
        {
            let features: &[f32] = if depth == 0 {
                &ws.input[..batch * d]
            } else {
                &ws.hidden[depth - 1][..batch * self.head.input]
            };
            let mut d_features = if depth == 0 {
                None
            } else {
                Some(&mut ws.d_hidden[depth - 1][..batch * self.head.input])
            };
            linear_backward(
                features,
                &ws.d_head[..batch * n],
                batch,
                &self.head,
                params,
                grads,
                d_features.as_deref_mut(),
                false,
            );
            if let Some(v) = &self.value {
                linear_backward(
                    features,
                    &ws.d_value[..batch * self.quantiles()],
                    batch,
                    v,
                    params,
                    grads,
                    d_features,
                    true,
                );
            }
        }
        for k in (0..depth).rev() {
            let l = self.trunk[k];
            // ReLU: the gradient passes where the unit was active.
            let (h, dh) = (
                &ws.hidden[k][..batch * l.output],
                &mut ws.d_hidden[k][..batch * l.output],
            );
            for (g, &a) in dh.iter_mut().zip(h) {
                *g = if a > 0.0 { *g } else { 0.0 };
            }
            let (d_before, d_rest) = ws.d_hidden.split_at_mut(k);
            let input: &[f32] = if k == 0 {
                &ws.input[..batch * d]
            } else {
                &ws.hidden[k - 1][..batch * l.input]
            };
            let d_input = if k == 0 {
                None
            } else {
                Some(&mut d_before[k - 1][..batch * l.input])
            };
            linear_backward(
                input,
                &d_rest[0][..batch * l.output],
                batch,
                &l,
                params,
                grads,
                d_input,
                false,
            );
        }
    }
}

/// Preallocated activations and their gradients for one network and a maximum batch, all
/// feature-major (`[unit * batch + sample]`).
#[derive(Debug, Clone)]
pub struct Workspace {
    max_batch: usize,
    input: Vec<f32>,
    hidden: Vec<Vec<f32>>,
    d_hidden: Vec<Vec<f32>>,
    value: Vec<f32>,
    d_value: Vec<f32>,
    advantage: Vec<f32>,
    d_head: Vec<f32>,
    /// Sample-major, as returned.
    q: Vec<f32>,
    /// Each action's quantile mean, sample-major (empty for an ordinary Q-network).
    q_mean: Vec<f32>,
}

/// `out[s][a] = mean_j q[s][a][j]` over `k` quantiles, summed in order.
pub fn quantile_means(q: &[f32], k: usize, out: &mut [f32]) {
    for (o, row) in out.iter_mut().zip(q.chunks_exact(k)) {
        *o = row.iter().sum::<f32>() / k as f32;
    }
}

/// `out[c][r] = x[r][c]` for `x` of `rows` x `cols`.
///
/// Writes run contiguously and reads stride: the other way round, each store of a batch of 32
/// landed on a new cache line, and this copy took 9% of a 64-128-128-4 update (perf).
fn transpose(x: &[f32], rows: usize, cols: usize, out: &mut [f32]) {
    assert!(x.len() >= rows * cols && out.len() >= rows * cols, "transpose sizes");
    for (c, column) in out.chunks_exact_mut(rows).take(cols).enumerate() {
        for (r, o) in column.iter_mut().enumerate() {
            *o = x[r * cols + c];
        }
    }
}

/// Which kernel a layer runs on: the loops below, or the GEMM of [`kernels`] for layers of
/// at least [`GEMM_MIN_WEIGHTS`] weights on batches of more than one row (measured: the
/// loops win below, the GEMM above; BENCHMARKS.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kernel {
    Loops,
    Gemm,
}

impl Kernel {
    fn for_layer(l: &Layer, batch: usize) -> Kernel {
        if batch > 1 && l.input * l.output >= GEMM_MIN_WEIGHTS {
            Kernel::Gemm
        } else {
            Kernel::Loops
        }
    }
}

/// `y = x W + b` on feature-major activations, optionally followed by ReLU. Each output's sum
/// runs over the inputs in order, as `b + x_0 w_0 + x_1 w_1 + ...`.
fn linear_forward(x: &[f32], batch: usize, l: &Layer, params: &[f32], y: &mut [f32], relu: bool) {
    linear_forward_on(Kernel::for_layer(l, batch), x, batch, l, params, y, relu);
}

fn linear_forward_on(kernel: Kernel, x: &[f32], batch: usize, l: &Layer, params: &[f32], y: &mut [f32], relu: bool) {
    let (w, b) = (l.weights(params), l.bias(params));
    let (n_in, n_out) = (l.input, l.output);
    if kernel == Kernel::Gemm {
        for o in 0..n_out {
            y[o * batch..(o + 1) * batch].fill(b[o]);
        }
        // Y (out x batch) += W^T (out x in) X (in x batch).
        let wt = kernels::Mat {
            data: w,
            rs: 1,
            cs: n_out,
        };
        let xm = kernels::Mat {
            data: x,
            rs: batch,
            cs: 1,
        };
        kernels::gemm(n_out, batch, n_in, wt, xm, y, batch, 1, true);
        if relu {
            for r in y.iter_mut() {
                *r = r.max(0.0);
            }
        }
        return;
    }
    if batch == 1 {
        // One observation (acting): run over the contiguous outputs instead. Each output
        // still sums `b + x_0 w_0 + x_1 w_1 + ...` in the same order, so the values are the
        // same bits as in a batch.
        y.copy_from_slice(b);
        for (i, &xi) in x.iter().enumerate() {
            for (r, &wi) in y.iter_mut().zip(&w[i * n_out..(i + 1) * n_out]) {
                *r += xi * wi;
            }
        }
        if relu {
            for r in y.iter_mut() {
                *r = r.max(0.0);
            }
        }
        return;
    }
    for o in 0..n_out {
        let row = &mut y[o * batch..(o + 1) * batch];
        row.fill(b[o]);
        for i in 0..n_in {
            let wi = w[i * n_out + o];
            for (r, &xi) in row.iter_mut().zip(&x[i * batch..(i + 1) * batch]) {
                *r += xi * wi;
            }
        }
        if relu {
            for r in row.iter_mut() {
                *r = r.max(0.0);
            }
        }
    }
}

/// A dot product with eight partial sums, so that it vectorizes (a fixed order: the result
/// is the same on every run and thread count).
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for j in 0..8 {
            acc[j] += x[j] * y[j];
        }
    }
    let mut sum = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
    for (x, y) in ra.iter().zip(rb) {
        sum += x * y;
    }
    sum
}

/// Accumulates `dW += x^T dy`, `db += sum dy`, and writes (or adds, with `accumulate`)
/// `dx = dy W^T`, all feature-major.
#[allow(clippy::too_many_arguments)]
fn linear_backward(
    x: &[f32],
    dy: &[f32],
    batch: usize,
    l: &Layer,
    params: &[f32],
    grads: &mut [f32],
    dx: Option<&mut [f32]>,
    accumulate: bool,
) {
    linear_backward_on(
        Kernel::for_layer(l, batch),
        x,
        dy,
        batch,
        l,
        params,
        grads,
        dx,
        accumulate,
    );
}

#[allow(clippy::too_many_arguments)]
fn linear_backward_on(
    kernel: Kernel,
    x: &[f32],
    dy: &[f32],
    batch: usize,
    l: &Layer,
    params: &[f32],
    grads: &mut [f32],
    dx: Option<&mut [f32]>,
    accumulate: bool,
) {
    let (n_in, n_out) = (l.input, l.output);
    if kernel == Kernel::Gemm {
        let (dw, db) = grads[l.w..l.b + n_out].split_at_mut(n_in * n_out);
        for o in 0..n_out {
            db[o] += dy[o * batch..(o + 1) * batch].iter().sum::<f32>();
        }
        // dW (in x out) += X (in x batch) dY^T (batch x out).
        let xm = kernels::Mat {
            data: x,
            rs: batch,
            cs: 1,
        };
        let dyt = kernels::Mat {
            data: dy,
            rs: 1,
            cs: batch,
        };
        kernels::gemm(n_in, n_out, batch, xm, dyt, dw, n_out, 1, true);
        if let Some(dx) = dx {
            // dX (in x batch) = W (in x out) dY (out x batch).
            let wm = kernels::Mat {
                data: l.weights(params),
                rs: n_out,
                cs: 1,
            };
            let dym = kernels::Mat {
                data: dy,
                rs: batch,
                cs: 1,
            };
            kernels::gemm(
                n_in,
                batch,
                n_out,
                wm,
                dym,
                &mut dx[..n_in * batch],
                batch,
                1,
                accumulate,
            );
        }
        return;
    }
    {
        let (dw, db) = grads[l.w..l.b + n_out].split_at_mut(n_in * n_out);
        for o in 0..n_out {
            let dyo = &dy[o * batch..(o + 1) * batch];
            db[o] += dyo.iter().sum::<f32>();
            for i in 0..n_in {
                dw[i * n_out + o] += dot(&x[i * batch..(i + 1) * batch], dyo);
            }
        }
    }
    if let Some(dx) = dx {
        let w = l.weights(params);
        for i in 0..n_in {
            let row = &mut dx[i * batch..(i + 1) * batch];
            if !accumulate {
                row.fill(0.0);
            }
            for o in 0..n_out {
                let wio = w[i * n_out + o];
                for (r, &g) in row.iter_mut().zip(&dy[o * batch..(o + 1) * batch]) {
                    *r += wio * g;
                }
            }
        }
    }
}

/// The greedy action of a Q-network, or of an ensemble of them: the argmax of the members'
/// summed Q-values, in member order (the mean's argmax; a quantile head's Q-value is its
/// quantiles' mean, so this is also the argmax of the mean quantiles). `workspaces` holds one
/// workspace of batch 1 per member; `sum` is scratch.
pub fn ensemble_argmax(
    models: &[(QNetwork, Vec<f32>)],
    x: &[f32],
    workspaces: &mut [Workspace],
    sum: &mut Vec<f32>,
) -> usize {
    assert!(!models.is_empty(), "an ensemble has a member");
    if let [(net, params)] = models {
        return argmax(net.q_values(params, x, 1, &mut workspaces[0]));
    }
    sum.clear();
    sum.resize(models[0].0.spec().outputs, 0.0);
    for ((net, params), ws) in models.iter().zip(workspaces.iter_mut()) {
        for (s, q) in sum.iter_mut().zip(net.q_values(params, x, 1, ws)) {
            *s += q;
        }
    }
    argmax(sum)
}

/// Index of the largest value; the first one on ties.
pub fn argmax(values: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate().skip(1) {
        if v > values[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests;
