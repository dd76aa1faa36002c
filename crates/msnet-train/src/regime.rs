//! The training regime a table calls for: far tables ([`far_regime`]: grids that reach far, weakly absorbing media,
//! or whose J² weight is peaked in a sliver of the grid, forward-scattering media) get refreshed emphasis weights, a
//! share of energy draws, the image-pair and Huber losses and 40 000 steps of the full batch; the others 40 000
//! steps of a quarter of it (the paper's 10 000 × 1024 cells in smaller steps), drawn at uniform points of their
//! cells against the table's interpolation; every grid gets the polar input map. msnet-train's defaults
//! come from here.

use msnet_table::Table;
use msnet_weights::network::InputWarp;

use crate::draws::{DEFAULT_ENERGY, EMPHASIS_REFRESH};

/// Grids reaching beyond this (mfp) are far-reaching ([`far_reaching`]), one of the two ways to the far [`Regime`]
/// ([`far_regime`]).
pub const FAR_EXTENT: f64 = 200.0;

/// Whether any channel's grid reaches beyond [`FAR_EXTENT`] mfp: a weakly absorbing medium whose peak next to the
/// source (the first few mfp) is a sliver of the grid. There the square root maps the first mean free path to under
/// 7 % of the input range (13 % at whole milk's 60 mfp, 3 % at lowfat milk's 1030), and the J² weights leave
/// the network's overshoot next to the peak undrawn (lowfat milk: cells of weight share 0.001 fitted e^4–e^5 too
/// bright, carrying half the error).
pub fn far_reaching(table: &Table) -> bool {
    let reach = table
        .grids
        .iter()
        .map(|g| g.rho.max().max(g.z.max()).max(-g.z.min()))
        .fold(0.0, f64::max);
    reach > FAR_EXTENT
}

/// A table is [`peaked`] when, in some channel, the cells holding this share of the J² weight (Σ measure × J²,
/// the linear-domain L2 error's weight) are fewer than [`PEAKED_CELLS`] of the grid.
pub const PEAKED_WEIGHT: f64 = 0.9;

/// The share of the grid's cells below which a table is [`peaked`]: 2 %. Measured on the 32 × 50 × 16 × 8 grid
/// (R / G / B, the share of cells holding [`PEAKED_WEIGHT`] of measure × J²): whole milk's pipeline table (isotropic
/// reduced coefficients, 41 mfp) 31.2 / 26.6 / 12.4 %; lowfat milk's (g 0.93 / 0.90 / 0.86) pipeline table (210 mfp)
/// 0.021 / 0.040 / 0.47 %, and its table for a sphere 2 mm across (26 mfp, the grid reaching as far) 0.12 / 0.19 /
/// 0.40 %; the fixtures' scene tables (1e8 events) milk sphere (g 0, 7.6 mfp) 36–39 %,
/// thin slab (g 0.3) 16–18 %, thick box (g 0) 10–30 %, forward box (g 0.9, 49 mfp) 0.12–0.16 %. The threshold sits
/// in the gap between the broad fields (10 % and more) and the forward lobes (0.5 % and less).
pub const PEAKED_CELLS: f64 = 0.02;

/// Whether some channel's J² weight lies in a sliver of the grid ([`PEAKED_CELLS`]): a forward-scattering medium's
/// lobe along the beam. There the near regime's jittered L2 fit, chosen on whole milk's broad field, leaves the
/// networks far from the table even on a grid that does not reach far: lowfat milk's table for that 2-mm sphere
/// (seeds 1 / 2), decoded-table L2 R / G / B 15.5 / 14.4 / 13.0 and 15.5 / 14.1 / 12.1 %, energy L1 up to
/// 21 %, with the near regime; 4.9 / 5.0 / 5.0 and 5.1 / 4.9 / 4.6 %, energy L1 2.7–5.6 %, with the far one. The
/// order-3+ render of that sphere (the pipeline's scene at 1 mm a unit, 64², 16 384 frames, render seed 3) against
/// the table's, relative RMSE R / G / B: 0.216 / 0.319 / 0.114 and 0.408 / 0.069 / 0.068 with the near regime (R
/// levels 0.938 and 1.184), **0.028 / 0.014 / 0.015 and 0.025 / 0.014 / 0.010** with the far one (levels within
/// 1 %; the table's two render seeds differ by 0.037 / 0.034 / 0.031). Lit from behind, the levels 1.015 / 1.058 /
/// 0.994 and 1.075 / 0.988 / 1.017 against 0.980 / 1.003 / 1.002 and 0.986 / 1.008 / 0.989 (there the renders'
/// noise, 0.07–0.14, hides the rest). The forward-box fixture's table (g 0.9, 49 mfp, seed 1; 64², 4096 frames):
/// L2 15.1–16.9 % and the render 0.33–0.35 from the table's with the near regime, 4.8–5.6 % and 0.016–0.027 with
/// the far one. An all-zero channel is not peaked.
pub fn peaked(table: &Table) -> bool {
    (0..table.grids.len()).any(|c| {
        let measures = table.cell_measures(c);
        let mut w: Vec<f64> = table
            .channel_view(c)
            .iter()
            .zip(&measures)
            .map(|(&j, &m)| m * (j as f64).powi(2))
            .filter(|w| w.is_finite() && *w > 0.0)
            .collect();
        let total: f64 = w.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return false;
        }
        // Fewer than PEAKED_CELLS · n cells hold PEAKED_WEIGHT of it exactly when the largest `most` of them do,
        // `most` the largest whole number below PEAKED_CELLS · n: a partial selection, not a sort.
        let most = ((PEAKED_CELLS * measures.len() as f64).ceil() as usize).saturating_sub(1);
        if most == 0 {
            return false;
        }
        if most >= w.len() {
            return true;
        }
        w.select_nth_unstable_by(most - 1, |a, b| b.total_cmp(a));
        w[..most].iter().sum::<f64>() >= PEAKED_WEIGHT * total
    })
}

/// Whether a table gets the far [`Regime`]: it is [`far_reaching`] or [`peaked`].
pub fn far_regime(table: &Table) -> bool {
    far_reaching(table) || peaked(table)
}

/// Adam steps on far tables ([`Regime::iterations`]): 40 000. lowfatmilk's default table (1030 mfp, seeds
/// 1 / 2 / 3, decoded-table L2 R / G / B) at 10 000: 11.9 / 9.7 / 9.5, 17.2 / 10.8 / 10.4, 12.8 / 8.8 / 9.8 %; at
/// 20 000 (without energy draws): 6.9 / 6.2 / 7.2, 6.9 / 7.1 / 7.1, 6.3 / 6.3 / 6.4 % (82 s of training on 2 cores
/// against 41 s). With the energy draws ([`FAR_ENERGY`]) at 20 000: 7.3 / 7.5 / 6.8, 6.3 / 6.2 / 7.2,
/// 5.6 / 9.6 / 6.7 %, energy L1 5.7 / 6.2 / 4.6, 5.4 / 4.8 / 5.7, 5.4 / 5.9 / 5.1 %; at 40 000: L2
/// 4.4 / 5.1 / 5.5, 4.7 / 4.8 / 5.5, 4.0 / 5.0 / 5.1 %, energy L1 4.5 / 4.5 / 4.1, 4.4 / 4.0 / 4.4,
/// 4.5 / 4.3 / 3.6 % (127 s uncontended). On the thick sphere's 210-mfp lowfat table, the order-3+ render against the full table's (64²,
/// 512 frames): 0.251 / 0.201 / 0.210 at 20 000, 0.151 / 0.194 / 0.204 at 40 000, with L2 (worst channel)
/// 16.1 / 9.7 / 10.3 % -> 9.2 / 7.3 / 8.0 % (`docs/measurements/lowfat.sh`). Refreshing every 2000 or 700 instead
/// of 1000 moved which seed was worst, not the spread (R 13.2 / 11.7 / 16.2 %; seed 2 at 700: 13.4 %), and
/// training the same time on two seeds per channel cannot beat one seed trained twice as long. (These figures are
/// with the signed fourth root, before the polar input map.)
pub const FAR_ITERATIONS: usize = 40_000;

/// Adam steps on the tables that are not far ([`Regime::iterations`]): 40 000 of [`NEAR_BATCH`] cells, the same
/// cells as the paper's 10 000 steps of [`crate::DEFAULT_BATCH`] ([`crate::DEFAULT_ITERATIONS`]) in four times the
/// steps. Whole milk's 60-mfp table (the thick sphere's, the polar map, seeds 1–5; order-3+ render against a
/// converged 64×100×32×16 table with `docs/measurements/fine-reference.sh`'s fixed boundary parameters; decoded-table
/// L2; training on two cores): 10 000 × 1024 0.062 / 0.043 / 0.040 / 0.045 / 0.061 (mean 0.050), L2 1.7–3.2 %,
/// 10.4 s; 20 000 × 1024 0.048 / 0.046 / 0.049 / 0.057 / 0.045 (0.049), L2 1.5–1.7 %, 23–28 s; 20 000 × 512
/// 0.033 / 0.047 / 0.042 / 0.046 / 0.048 (0.043), L2 1.5–2.1 %, 11–14 s; **40 000 × 256 0.041 / 0.035 / 0.031 /
/// 0.046 / 0.049 (0.040), L2 1.5–2.0 %, 14–16 s**; 80 000 × 128 0.058 / 0.034 / 0.058 (seeds 1–3), 16–18 s. The
/// full tables the networks learnt are 0.038 / 0.047 from the converged one. At equal time on the pipeline's scene
/// (16 s, seed 1, one after the other in the same minutes, three repeats) 0.0268 / 0.0281 / 0.0293 against
/// 0.0284 / 0.0308 / 0.0307 for the signed-square-root networks in the same minutes. With the signed square root
/// 20 000 and 40 000 steps of 1024 had lowered the L2 (to 2 %) but not the render (0.074 / 0.055 / 0.052 and
/// 0.075 / 0.050 / 0.059 against 0.065 / 0.073 / 0.052).
pub const NEAR_ITERATIONS: usize = 40_000;

/// Cells per Adam step on far tables ([`FAR_ITERATIONS`]): [`crate::DEFAULT_BATCH`], 1024. Measured
/// (order-3+ render against the full table's, 64², 512 frames, seed 3; training seeds 1 / 2 / 3), 2048
/// against 1024: on lowfat milk's 400 000-photon scene table (64 × 100 × 32 × 16, 210–287 mfp) 0.0565 / 0.0872 /
/// 0.0707 against 0.0807 / 0.1107 / 0.0850, decoded-table L2 (R) 5.0 / 5.8 / 5.0 % against 6.2 / 6.1 / 5.4 %; on
/// the lowfat pipeline's own table (32 × 50 × 16 × 8, 57 632 photons) 0.0887 / 0.1067 / 0.0662 against 0.0793 /
/// 0.0795 / 0.0904. Not a gain beyond the seeds' spread (seeds 4 / 5 with 1024 on the first table: 0.1256 /
/// 0.0618), for 1.44× the time (193 s against 134 s on the 50 000-photon lowfat scene table), so the batch stays.
/// The same cells in twice the steps of 1024: 0.0570 / 0.0792 / 0.1120 on the first table; four times (seed 1):
/// 0.0574.
pub const FAR_BATCH: usize = crate::DEFAULT_BATCH;

/// Cells per Adam step on the tables that are not far ([`NEAR_ITERATIONS`]): 256.
pub const NEAR_BATCH: usize = 256;

/// The share of energy draws (∝ measure × J) on far tables ([`Regime::energy`]): 0.5. There the field's
/// energy lies far from the J² draws (on the thick sphere's 210-mfp lowfat table 90 % of measure × J is beyond
/// 30 mfp), and the J²-trained networks miss it. Chosen among 0 / 0.3 / 0.6 by the decoded tables' worse of two
/// figures per channel, the linear L2 (J²-weighted) and the energy L1 (measure × J-weighted), at 20 000
/// iterations, seed 1 (`docs/measurements/lowfat.sh`): lowfatmilk's default table (1030 mfp) L2 / energy L1
/// R 6.3 / 20.5 % at 0 (seed 3), 7.3 / 5.7 % at 0.3, 13.7 / 5.2 % at 0.6 (0.3 on seeds 2 / 3: R 6.3 / 5.4,
/// 5.6 / 5.4 %, G 9.6 % the worst figure); the 210-mfp scene table R 7.7 / 54.1 %, 16.1 / 11.5 %, 17.7 / 10.3 %.
/// The order-3+ render on that scene table, against the full table's: 0.54 / 0.25 / 0.29 (0.3 on seeds 2 / 3:
/// 0.20 / 0.21, L2 R 9.7 / 10.3 %). Re-measured with the polar inputs and 40 000 iterations (seeds
/// 1 / 2 / 3, the render): 0.5 gives 0.102 / 0.087 / 0.108 where 0.3 gave 0.132 / 0.127 / 0.110 (0 on seed 1:
/// 0.310), at a decoded-table L2 of 5.2–6.6 % against 4.9–6.1 %; on the default table (1030 mfp, seed 1) L2
/// 4.4 / 5.5 / 5.0 % and energy L1 3.4 / 3.5 / 3.0 % against 4.4 / 4.7 / 4.6 and 3.8 / 3.7 / 3.3 %.
pub const FAR_ENERGY: f64 = 0.5;

/// The share of draws trained at a uniform point of their cell against the table's multilinear interpolation
/// ([`crate::TrainConfig::jitter`]) on the tables that are not far: 1. Trained at the cell centres only, the
/// networks were 1–2 % darker than their table in the image model's order-3+ render while right at the centres
/// (decoded on the table's grid 0.998 / 0.993 / 1.000 of the table's render) and in the infinite model: decoded
/// on grids twice as fine in ρ they were as dark as evaluated directly (0.987 / 0.980 / 0.984; twice as fine in
/// z 0.2–0.7 % brighter, in θ or φ no change), so between the centres in ρ they fall below the field the table renders, which a
/// converged 64×100×32×16 table shows to be right (0.998 / 0.996 / 0.996 of the table's). Measured on the
/// thick sphere's pipeline table (364 352 photons), 64², 1024 frames, render seed 3, the table's boundary k with
/// no tilt blend or incidence scale, order-3+ rel. RMSE against the table's render, training seeds 1 / 2 / 3:
/// jitter 0 0.0445 / 0.0246 / 0.0391 (networks / table 0.980–0.996), **1: 0.0292 / 0.0230 / 0.0154**
/// (0.995–1.011), 0.5: 0.0201 / 0.0392 / 0.0301. The decoded tables move the other way (0.013 / 0.022 / 0.027 at
/// 0, 0.055 / 0.047 / 0.041 at 1, 1–3 % bright; decoded-table L2 0.6–1.3 % at 0, 1.2–2.1 % at 1): a smooth fit of
/// the piecewise-multilinear field passes above its kinks at the centres. Far-reaching grids keep 0: on the
/// thick sphere's lowfat scene table (seed 1) jitter 1 gave a render 0.117 from the table's (0.102 at 0) and a
/// decoded-table L2 of 19.8 / 18.5 / 15.3 % (6.6 / 6.2 / 6.3 % at 0); with the pair loss and the averaging
/// (the lowfat pipeline's table, seeds 1 / 2) 0.3 gave 0.0345 / 0.0278 against 0.0264 / 0.0243.
/// Jittered along ρ alone (z, θ, φ at the centre) the networks came out bright instead: 0.053 / 0.047 / 0.061,
/// 1.00–1.03 of the table. The cost was whole milk's training 27.3 s on two cores against 21.5 s without (the
/// same minutes), from the 16-cell lookups; with the two-pass batches of [`crate::batch`] it is
/// 15.5–19.9 s with them.
pub const NEAR_JITTER: f64 = 1.0;

/// The image-pair loss's weight on far tables ([`Regime::pair_weight`], [`crate::pairs`]): 1. Lowfat
/// milk's order-3+ render with the networks against the full table's (512 frames, training seeds 1 / 2 / 3):
/// with the first pair loss (offsets ∝ e^{−s/ℓ}, errors relative to T(x)), on the lowfat pipeline's
/// table (32 × 50 × 16 × 8, 57 632 photons) 0.0563 / 0.0299 / 0.0475 against 0.0793 / 0.0795 / 0.0904 with the
/// ln-J loss alone, on the thick sphere's 400 000-photon scene table (64 × 100 × 32 × 16) 0.0402 / 0.0362 /
/// 0.0509 against 0.0807 / 0.1107 / 0.0850; with today's loss and [`AVERAGE`], the pipeline's table:
/// weight 1 0.0264 / 0.0243 / 0.0326, weight 2 0.0243 / 0.0265 / 0.0327 (the same on average), 1024 pairs per
/// step (seed 1) 0.0327 in 1.8× the training time; weight 0 (the ln-J loss alone, averaged) 0.0832 / 0.0902 /
/// 0.0855.
pub const FAR_PAIR_WEIGHT: f64 = 1.0;

/// The fraction of the last iterations whose parameters are averaged into the networks, on every grid
/// ([`Regime::average`], [`crate::TrainConfig::average`], stochastic weight averaging): 0.2. The last step's
/// parameters are one draw of where the noisy steps leave them, and the seeds' spread in the render was most of
/// the networks' error. Order-3+ render with the networks against the full table's (64², 512 frames, render seed
/// 3, training seeds 1 / 2 / 3, the pair loss of [`crate::pairs`] on lowfat milk):
///
/// | table | last step | **average of the last 20 %** | of the last 50 % |
/// |---|---|---|---|
/// | lowfat pipeline's (32 × 50 × 16 × 8, 57 632 photons) | 0.0349 / 0.0387 / 0.0438 | **0.0264 / 0.0243 / 0.0326** | 0.0330 / 0.0216 / 0.0349 |
/// | lowfat, thick sphere's 400 000-photon scene table (64 × 100 × 32 × 16) | 0.0402 / 0.0362 / 0.0509 (the previous pair loss) | **0.0362 / 0.0234 / 0.0273** | |
/// | whole milk's pipeline table | 0.0301 / 0.0230 / 0.0155 | **0.0170 / 0.0157 / 0.0202** | |
///
/// The channels' levels come within 1 % of the table's (lowfat pipeline table: 0.994–1.007). Whole milk's
/// training took 17–21 s on two cores, as before.
pub const AVERAGE: f64 = 0.2;

/// Where the ln-J loss turns linear on far tables ([`Regime::huber`], [`crate::TrainConfig::huber`]): a
/// quarter of the targets' standard deviation (lowfat milk's pipeline table: ln J spreads by 4.5 / 4.7 / 4.9, so a
/// factor e^1.1–e^1.2 in J). On lowfat milk's pipeline table the largest squared residuals of a step come from
/// cells the table left empty or saw one photon in, at the grid's far corners and on its axis (J = 0, floored to
/// the channel's smallest value, or one photon's deposit, against the network's 10⁻¹³–10⁻⁶ there: ln-residuals of
/// 2–17): with the L2 loss the 0.1 % largest of 32 768 draws held 31 / 29 / 65 % of the squared ln-J loss (R / G /
/// B, seed 1's networks, `examples/residual_shares.rs`), so a step's gradient followed a handful of cells no render
/// sees. Beyond the threshold such a residual now pulls with a constant force.
/// Lowfat milk's order-3+ render with the networks against the full table's (64², 512 frames, render seed 3),
/// training seeds 1–18: mean 0.0276 against 0.0303 with the L2 loss, 14 of 18 within 3 % against 7, better on 11
/// seeds of 18 (seeds 13–18, run after the choice: 0.0281 against 0.0313); the worst seed 0.0374 against 0.0341.
/// At 1 in ln J (0.20–0.22 standard deviations) seeds 1–8 gave the L2 loss's mean, 0.0287: only means over many
/// seeds tell these settings apart (`docs/measurements/pipeline-seeds.sh`).
pub const FAR_HUBER: f64 = 0.25;

/// msnet-train's defaults for a table, decided once by whether it is [`far_reaching`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Regime {
    /// [`InputWarp::Polar`] on every grid (its measurements are in its docs: on whole milk and lowfat milk it
    /// beats the warps before it, the signed square root near and the signed fourth root far). Before it: far
    /// grids the signed fourth root, which gives the first mean free path 18 % of the input range at 1030 mfp
    /// (lowfatmilk's default table, 10 000 iterations, decoded-table L2 R / G / B seed 1: square root 16.7 / 16.3 /
    /// 13.3 %, fourth root 11.9 / 9.7 / 9.5 %), near grids the signed square root (whole milk's 60-mfp table with
    /// the fourth root: 3.65 / 3.34 / 2.78 %, render 0.097 against the table's, seed 1).
    pub warp: InputWarp,
    /// Iterations between refreshes of the emphasised draws: [`EMPHASIS_REFRESH`] on far tables, 0
    /// (never) otherwise.
    pub emphasis_refresh: usize,
    /// The share of energy draws: [`FAR_ENERGY`] on far tables, [`DEFAULT_ENERGY`] (none) otherwise: on
    /// whole milk's 60-mfp table the J² draws already reach the field's energy (the networks' energy within 1.2 %
    /// of the table's with none), and 0.3 made the networks' order-3+ render worse against a table of ten times
    /// the photons (0.094 / 0.102 against 0.059 / 0.074, seeds 1 / 2), though both decoded-table figures improved
    /// (`DEFAULT_ENERGY`'s docs).
    pub energy: f64,
    /// Adam steps: [`FAR_ITERATIONS`] on far tables, [`NEAR_ITERATIONS`] otherwise.
    pub iterations: usize,
    /// Cells per step: [`FAR_BATCH`] on far tables, [`NEAR_BATCH`] otherwise.
    pub batch: usize,
    /// The share of jittered draws: [`NEAR_JITTER`] on the tables that are not far, 0 on far tables.
    pub jitter: f64,
    /// The image-pair loss's weight ([`crate::pairs`]): [`FAR_PAIR_WEIGHT`] on far tables, 0 (none) on
    /// the others, where the networks' render is already within 3 % of the table's and the pairs would double
    /// the steps of 256 cells.
    pub pair_weight: f64,
    /// The fraction of the last iterations whose parameters are averaged into the networks: [`AVERAGE`] on
    /// every grid.
    pub average: f64,
    /// Where the ln-J loss turns linear (standard deviations of the targets): [`FAR_HUBER`] on far tables,
    /// infinity (the squared error throughout) on the others.
    pub huber: f64,
}

impl Regime {
    pub fn for_table(table: &Table) -> Self {
        if far_regime(table) {
            Self {
                warp: InputWarp::Polar,
                emphasis_refresh: EMPHASIS_REFRESH,
                energy: FAR_ENERGY,
                iterations: FAR_ITERATIONS,
                batch: FAR_BATCH,
                jitter: 0.0,
                pair_weight: FAR_PAIR_WEIGHT,
                average: AVERAGE,
                huber: FAR_HUBER,
            }
        } else {
            Self {
                warp: InputWarp::Polar,
                emphasis_refresh: 0,
                energy: DEFAULT_ENERGY,
                iterations: NEAR_ITERATIONS,
                batch: NEAR_BATCH,
                jitter: NEAR_JITTER,
                pair_weight: 0.0,
                average: AVERAGE,
                huber: f64::INFINITY,
            }
        }
    }
}
