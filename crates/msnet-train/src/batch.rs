//! One training batch, assembled in two passes: every random number it needs is drawn first, in the order one
//! sample after the other would draw them, then the drawn cells are found and their samples computed, in parallel
//! chunks where a core is free. No draw depends on which cell an earlier draw found, so the batch is the same bits
//! as drawing and resolving sample by sample; the second pass can run while the previous batch's gradient is
//! computed ([`crate::train_channel_with_progress`]), which keeps both cores busy while three channels train on two.

use msnet_weights::network::{ChannelNet, INPUTS};
use rand::RngExt;
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use crate::draws::{Cumulative, emphasis_weights, prefetch};
use crate::{ChannelData, TrainConfig};

/// Samples per parallel task of the second pass (a batch of 256 is four tasks).
const RESOLVE_CHUNK: usize = 64;

/// How one sample's cell is chosen: a uniform draw into one of the two weighted sums, or a training cell drawn
/// uniformly.
#[derive(Debug, Clone, Copy)]
enum Pick {
    Energy(f64),
    Emphasis(f64),
    Cell(usize),
}

/// One sample's random numbers: its pick, and the position inside the cell (four uniforms) when it is jittered.
#[derive(Debug, Clone, Copy)]
struct Draw {
    pick: Pick,
    jitter: Option<[f64; INPUTS]>,
}

/// A batch's inputs (`x[i][s]`, input i of sample s) and standardised targets.
#[derive(Debug, Clone)]
pub struct Batch {
    pub x: [Vec<f64>; INPUTS],
    pub y: Vec<f64>,
    draws: Vec<Draw>,
    rows: Vec<([f64; INPUTS], f64)>,
}

impl Batch {
    pub fn new(size: usize) -> Self {
        Self {
            x: std::array::from_fn(|_| vec![0.0; size]),
            y: vec![0.0; size],
            draws: Vec::with_capacity(size),
            rows: vec![([0.0; INPUTS], 0.0); size],
        }
    }
}

/// What a channel's batches are drawn from: the weighted sums of the training cells and the batch's shares.
#[derive(Debug, Clone)]
pub struct Sampler<'d, 't> {
    data: &'d ChannelData<'t>,
    batch: usize,
    jitter: f64,
    emphasis: Cumulative,
    energy: Cumulative,
    /// Samples of each batch drawn ∝ measure × J (the first `by_energy`) and ∝ measure × J² (up to `emphasised`);
    /// the rest uniformly.
    by_energy: usize,
    emphasised: usize,
}

impl<'d, 't> Sampler<'d, 't> {
    /// The sums without a network (measure × J² and, when `config.energy` > 0, measure × J).
    pub fn new(data: &'d ChannelData<'t>, config: &TrainConfig) -> Self {
        let emphasis = Cumulative::new(emphasis_weights(data, None, 2).into_iter());
        // The energy draws' sums only when asked for (a pass over every training cell, millions on a far-reaching grid).
        let energy = if config.energy > 0.0 {
            Cumulative::new(emphasis_weights(data, None, 1).into_iter())
        } else {
            Cumulative::new(std::iter::empty())
        };
        let emphasised = if usable(&emphasis) {
            ((config.emphasis.clamp(0.0, 1.0) * config.batch as f64).round() as usize)
                .min(config.batch)
        } else {
            0
        };
        let by_energy = if usable(&energy) {
            ((config.energy.clamp(0.0, 1.0) * config.batch as f64).round() as usize).min(emphasised)
        } else {
            0
        };
        Self {
            data,
            batch: config.batch,
            jitter: config.jitter,
            emphasis,
            energy,
            by_energy,
            emphasised,
        }
    }

    /// Re-weight the sums with the network's current values ([`emphasis_weights`]); a sum that would come out
    /// empty or not finite is kept as it was.
    pub fn refresh(&mut self, net: &ChannelNet) {
        let refreshed = Cumulative::new(emphasis_weights(self.data, Some(net), 2).into_iter());
        if usable(&refreshed) {
            self.emphasis = refreshed;
        }
        if self.by_energy > 0 {
            let refreshed = Cumulative::new(emphasis_weights(self.data, Some(net), 1).into_iter());
            if usable(&refreshed) {
                self.energy = refreshed;
            }
        }
    }

    /// Draw the next batch from `rng` into `batch`.
    pub fn fill(&self, rng: &mut Pcg64Mcg, batch: &mut Batch) {
        let data = self.data;
        let (energy_total, emphasis_total) = (self.energy.total(), self.emphasis.total());
        batch.draws.clear();
        for s in 0..self.batch {
            let pick = if s < self.by_energy {
                Pick::Energy(rng.random::<f64>() * energy_total)
            } else if s < self.emphasised {
                Pick::Emphasis(rng.random::<f64>() * emphasis_total)
            } else {
                Pick::Cell(data.train[rng.random_range(0..data.train.len())])
            };
            let jitter = (self.jitter > 0.0 && rng.random::<f64>() < self.jitter)
                .then(|| std::array::from_fn(|_| rng.random::<f64>()));
            batch.draws.push(Draw { pick, jitter });
        }
        batch
            .rows
            .par_chunks_mut(RESOLVE_CHUNK)
            .zip(batch.draws.par_chunks(RESOLVE_CHUNK))
            .for_each(|(rows, draws)| self.resolve(draws, rows));
        for (s, (row, y)) in batch.rows.iter().enumerate() {
            for (column, &v) in batch.x.iter_mut().zip(row) {
                column[s] = v;
            }
            batch.y[s] = *y;
        }
    }

    /// The drawn samples' inputs and targets, in passes that first ask the cache for what the next pass reads
    /// (the guide entries, the sums, each found cell's row), so that the chunk's cache misses overlap.
    fn resolve(&self, draws: &[Draw], rows: &mut [([f64; INPUTS], f64)]) {
        let data = self.data;
        let sums = |pick: Pick| match pick {
            Pick::Energy(u) => Some((&self.energy, u)),
            Pick::Emphasis(u) => Some((&self.emphasis, u)),
            Pick::Cell(_) => None,
        };
        for d in draws {
            if let Some((c, u)) = sums(d.pick) {
                c.prefetch_guide(u);
            }
        }
        for d in draws {
            if let Some((c, u)) = sums(d.pick) {
                c.prefetch_sums(u);
            }
        }
        let last = data.train.len() - 1;
        let mut cells = [0usize; RESOLVE_CHUNK];
        for (k, d) in cells.iter_mut().zip(draws) {
            *k = match d.pick {
                Pick::Energy(u) => data.train[self.energy.find(u).min(last)],
                Pick::Emphasis(u) => data.train[self.emphasis.find(u).min(last)],
                Pick::Cell(k) => k,
            };
            if d.jitter.is_some() {
                prefetch(&data.cells[*k]);
            } else {
                prefetch(&data.x[*k]);
                prefetch(&data.y[*k]);
            }
        }
        for ((row, d), &k) in rows.iter_mut().zip(draws).zip(&cells) {
            *row = match d.jitter {
                Some(u) => jittered_sample_at(data, k, u),
                None => (data.x[k], data.y[k]),
            };
        }
    }
}

/// Whether draws can be made from a sum: its total positive and finite.
fn usable(sums: &Cumulative) -> bool {
    sums.total() > 0.0 && sums.total().is_finite()
}

/// A training sample at a uniform point of usable cell `k` (each coordinate uniform between the cell's edges): its
/// network inputs and its standardised target, ln of the table's multilinear interpolation there
/// ([`msnet_table::Table::lookup_in_cell`], floored as the cells are). All four axes are jittered: along ρ alone
/// (the axis between whose centres the networks trained at the centres were dark, z, θ and φ kept at the centre)
/// the networks came out 1–3 % bright instead ([`crate::NEAR_JITTER`]).
pub fn jittered_sample(data: &ChannelData, k: usize, rng: &mut Pcg64Mcg) -> ([f64; INPUTS], f64) {
    jittered_sample_at(data, k, std::array::from_fn(|_| rng.random::<f64>()))
}

/// [`jittered_sample`] at the cell's point with fractions `u` of its extent along ρ, z, θ and φ.
fn jittered_sample_at(data: &ChannelData, k: usize, u: [f64; INPUTS]) -> ([f64; INPUTS], f64) {
    let g = &data.table.grids[data.channel];
    let cell = data.cells[k];
    let [ir, iz, it, ip] = cell;
    let mut raw = [0.0; INPUTS];
    for ((value, u), (edges, i)) in raw.iter_mut().zip(u).zip([
        (g.rho.edges(), ir),
        (g.z.edges(), iz),
        (g.theta.edges(), it),
        (g.phi.edges(), ip),
    ]) {
        *value = edges[i] + (edges[i + 1] - edges[i]) * u;
    }
    let j = data.table.lookup_in_cell(data.channel, cell, raw);
    let y = (j.max(data.floor).ln() - data.ln_mean) / data.ln_std;
    (data.norm.inputs_f64(raw), y)
}
