//! The accumulated render: per-term sums and sums of squares per pixel over frames, per-frame image totals and
//! block sums (the frames are independent; the pixels of one frame are not), and the statistics drawn from them.

use crate::terms::{PerTerm, TERMS, Term};

/// Blocks per image side in [`Accumulated::block_frames`].
pub const BLOCKS: usize = 4;

/// Mean and standard error of the mean of independent samples; the standard error is `None` below two samples.
pub fn mean_and_stderr(values: &[f64]) -> (f64, Option<f64>) {
    let n = values.len() as f64;
    if values.is_empty() {
        return (0.0, None);
    }
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, None);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, Some((var / n).sqrt()))
}

/// Per-term accumulated images: sums and sums of squares over frames (for per-pixel variance).
#[derive(Debug, Clone)]
pub struct Accumulated {
    pub width: usize,
    pub height: usize,
    pub frames: usize,
    pub sum: PerTerm<Vec<f64>>,
    pub sum_sq: PerTerm<Vec<f64>>,
    /// Seconds spent per term (summed over threads, scaled to the wall time of the pixels: the wall time less
    /// `frame_seconds`).
    pub term_seconds: PerTerm<f64>,
    pub wall_time_s: f64,
    /// Wall seconds outside the pixels: each frame's light paths (and their later segments) and the film.
    pub frame_seconds: f64,
    /// Per term, the image sum of every frame: the frames are independent, the pixels of one frame are not
    /// (they share a light-path set), so the error of an image-wide figure comes from these.
    pub frame_totals: PerTerm<Vec<f64>>,
    /// Per term and frame, the sums over [`BLOCKS`] × [`BLOCKS`] image blocks (row-major, channels summed):
    /// the regional counterpart of `frame_totals`, for the regression gate.
    pub block_frames: PerTerm<Vec<[f64; BLOCKS * BLOCKS]>>,
}

impl Accumulated {
    pub fn new(width: usize, height: usize) -> Self {
        let n = width * height * 3;
        Self {
            width,
            height,
            frames: 0,
            sum: PerTerm::from_fn(|_| vec![0.0; n]),
            sum_sq: PerTerm::from_fn(|_| vec![0.0; n]),
            term_seconds: PerTerm::default(),
            wall_time_s: 0.0,
            frame_seconds: 0.0,
            frame_totals: PerTerm::default(),
            block_frames: PerTerm::default(),
        }
    }

    /// Add one frame: per pixel (row-major) the value of every term, RGB.
    pub fn add_frame(&mut self, pixels: impl Iterator<Item = PerTerm<msnet_medium::Rgb>>) {
        let (w, h) = (self.width, self.height);
        let mut totals = PerTerm::<f64>::default();
        let mut blocks = PerTerm([[0.0; BLOCKS * BLOCKS]; 5]);
        for (k, v) in pixels.enumerate() {
            let (x, y) = (k % w, k / w);
            let block = (y * BLOCKS / h) * BLOCKS + x * BLOCKS / w;
            for t in TERMS {
                let pixel_sum = v[t].iter().sum::<f64>();
                totals[t] += pixel_sum;
                blocks[t][block] += pixel_sum;
                for c in 0..3 {
                    let i = k * 3 + c;
                    self.sum[t][i] += v[t][c];
                    self.sum_sq[t][i] += v[t][c] * v[t][c];
                }
            }
        }
        for t in TERMS {
            self.frame_totals[t].push(totals[t]);
            self.block_frames[t].push(blocks[t]);
        }
        self.frames += 1;
    }

    /// Mean image of a term, RGB interleaved, row-major from the top-left.
    pub fn mean(&self, term: Term) -> Vec<f64> {
        let n = self.frames.max(1) as f64;
        self.sum[term].iter().map(|s| s / n).collect()
    }

    /// Variance of the mean per pixel and channel; `None` from a single frame (no spread to measure).
    pub fn variance_of_mean(&self, term: Term) -> Option<Vec<f64>> {
        if self.frames < 2 {
            return None;
        }
        let n = self.frames as f64;
        Some(
            self.sum[term]
                .iter()
                .zip(&self.sum_sq[term])
                .map(|(s, s2)| {
                    let m = s / n;
                    ((s2 / n - m * m) * n / (n - 1.0)).max(0.0) / n
                })
                .collect(),
        )
    }

    /// The image sum of a term and its standard error (from the spread of the frames' sums; `None` from one frame).
    pub fn image_sum(&self, term: Term) -> (f64, Option<f64>) {
        mean_and_stderr(&self.frame_totals[term])
    }

    /// Sum of all terms' means.
    pub fn total(&self) -> Vec<f64> {
        let mut t = vec![0.0; self.width * self.height * 3];
        for term in TERMS {
            for (a, b) in t.iter_mut().zip(self.mean(term)) {
                *a += b;
            }
        }
        t
    }
}
