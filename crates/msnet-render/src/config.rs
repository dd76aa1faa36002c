//! What to render and how: the method, where the order ≥ 3 term gets J, the boundary model, the VRL sampler,
//! frames and budgets.

use msnet_table::Table;
use msnet_weights::CompactModel;

use crate::terms::Term;

/// Where the fast method's order ≥ 3 term gets J.
#[derive(Debug, Clone)]
pub enum MsSource {
    /// The term is left out.
    None,
    /// A full or decoded table (both look up the same way).
    Table(Box<Table>),
    /// The networks, evaluated per query batch.
    Network(Box<CompactModel>),
    /// No precomputation: the light paths continue through the medium and every later segment is a VRL too
    /// (Novák et al. 2012, VRLs for all orders). Unbiased for the bounded medium; the method the paper compares with.
    VrlAllOrders,
}

impl MsSource {
    /// Whether J comes from a precomputed infinite-medium solution (table or networks).
    pub fn is_precomputed(&self) -> bool {
        matches!(self, MsSource::Table(_) | MsSource::Network(_))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Brute-force volumetric path tracing, split by order: the reference. It ignores any [`MsSource`].
    PathTrace,
    /// The fast method: single scattering + VRLs + order ≥ 3 from an [`MsSource`].
    Fast,
}

/// How the VRL estimator picks its pair of points (one on the VRL, one on the camera segment).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VrlSampling {
    /// Novák et al. 2012: a point on the VRL ∝ 1/√(h² + v² sin²θ) (mixed with its transmittance), then
    /// equiangular + exponential on the camera segment towards it.
    Joint,
    /// A point uniform on the VRL, then equiangular on the camera segment towards it: unbiased, noisier, the
    /// cross-check of `Joint`. (Both points uniform would be simpler, but 1/d² makes its variance infinite:
    /// E[f²] ∝ ∫ dh / h² over the distance h between the two lines. Measured: its image sum came out 4 standard
    /// errors low against the joint estimator, the mark of a heavy tail.)
    Uniform,
}

#[derive(Debug, Clone)]
pub struct RenderConfig {
    pub method: Method,
    /// Which terms to render (others are skipped and stay zero).
    pub terms: Vec<Term>,
    pub frames: usize,
    pub light_paths: usize,
    pub seed: u64,
    /// Stop after the frame that crosses this many seconds.
    pub time_budget: Option<f64>,
    /// Bounces before the path tracer's Russian roulette starts.
    pub max_depth_before_roulette: u32,
    pub vrl_sampling: VrlSampling,
}

impl RenderConfig {
    pub fn wants(&self, t: Term) -> bool {
        self.terms.contains(&t)
    }
}

impl Default for RenderConfig {
    /// The fast method, every term it computes, 16 frames of 64 light paths per light.
    fn default() -> Self {
        Self {
            method: Method::Fast,
            terms: vec![Term::Surface, Term::Order1, Term::Order2, Term::Order3Plus],
            frames: 16,
            light_paths: 64,
            seed: 1,
            time_budget: None,
            max_depth_before_roulette: 8,
            vrl_sampling: VrlSampling::Joint,
        }
    }
}
