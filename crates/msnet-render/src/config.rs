//! What to render and how: the method, where the order ≥ 3 term gets J, the boundary model, the VRL sampler,
//! frames and budgets.

use msnet_table::Table;
use msnet_table::boundary::{ExtrapolationProfile, INCIDENCE_COSINES};
use msnet_weights::CompactModel;

use crate::sampler::Sequence;
use crate::scene::RenderScene;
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

/// How the order ≥ 3 term from a precomputed infinite-medium solution accounts for the medium's boundary.
///
/// The image models subtract the field of a mirrored source (Eason et al. 1978 / Jensen et al. 2001 applied to the
/// full transport table): `J ≈ max(0, J∞(x; p, ω) − J∞(x; p′, ω′))` with p′ = p + 2 z_b n̂ and ω′ = ω mirrored
/// about the plane, where p is the light path's entry point, z_b = k/σt′ the extrapolation distance
/// (σt′ = σs(1 − g) + σa) and k calibrated per channel by the precompute stage against an exact half-space
/// simulation (table.json `boundary-calibration`: a half-space, or on a sphere the sphere itself, which also fits
/// the tilt blend). They differ in the plane's normal n̂.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BoundaryModel {
    /// The paper's model: the infinite medium, no boundary (2–10× too bright in finite media).
    Infinite,
    /// The image about the (extrapolated) tangent plane at the entry point: n̂ = the boundary's normal there.
    TangentImage { k: [f64; 3] },
    /// The image about a plane through the entry point tilted so that the receiver sits at its true distance to
    /// the boundary (after the modified tangent plane of Frisvad et al. 2014): equal to the tangent plane on a flat
    /// boundary, better on curved ones. `blend` per channel takes part of the tilt back toward the entry point's
    /// normal (`msnet_table::boundary::blended_plane_normal`; fitted with k by the sphere's calibration, else 0).
    TiltedImage { k: [f64; 3], blend: [f64; 3] },
    /// The default: the tilted image on a sphere; on a box, images about every face and every pair of adjacent
    /// faces (inclusion–exclusion, exact for a right-angle wedge in diffusion theory), for edges and corners.
    Images { k: [f64; 3], blend: [f64; 3] },
}

impl BoundaryModel {
    /// The name used on the command line and in image.json.
    pub fn name(&self) -> &'static str {
        match self {
            BoundaryModel::Infinite => "infinite",
            BoundaryModel::TangentImage { .. } => "tangent-image",
            BoundaryModel::TiltedImage { .. } => "tilted-image",
            BoundaryModel::Images { .. } => "images",
        }
    }

    /// The calibrated constants k per channel of an image model.
    pub fn k(&self) -> Option<[f64; 3]> {
        match *self {
            BoundaryModel::Infinite => None,
            BoundaryModel::TangentImage { k }
            | BoundaryModel::TiltedImage { k, .. }
            | BoundaryModel::Images { k, .. } => Some(k),
        }
    }

    /// The tilt blend per channel of a model with a tilted plane (zeros for the others).
    pub fn blend(&self) -> [f64; 3] {
        match *self {
            BoundaryModel::TiltedImage { blend, .. } | BoundaryModel::Images { blend, .. } => blend,
            BoundaryModel::Infinite | BoundaryModel::TangentImage { .. } => [0.0; 3],
        }
    }
}

/// How the image models treat a dirac source's uncollided beam (the infinite model always keeps the table's).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FirstFlight {
    /// The default: the beam is cut where it leaves the medium. By memorylessness, the part of J∞ from photons
    /// that would first collide beyond the exit point q = p + L ω is the field of a fresh source at q weighted
    /// by e^{−σt L}; it is subtracted for the real source and for each image (whose beam is the mirror of the
    /// real one). Exact for the first collision; it matters where chords are short (grazing entry, small
    /// objects, edges): measured on the 1 mm milk sphere's canonical case at cos θᵢ = 0.1, model / exact
    /// 2.76 → 1.26.
    Exact,
    /// The table's: the beam runs on through an unbounded medium (what the image models did before).
    Infinite,
}

/// Where the order ≥ 3 term from a table or the networks takes its dirac sources.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceSampling {
    /// The entry points of the frame's light paths (the paper's method): every pixel sums the same few hundred
    /// sources, most of them far from it.
    LightPaths,
    /// Entry points sampled around each camera segment with a density that follows J's fall-off, connected to
    /// the lights (BSSRDF-style importance sampling): this many (distance, entry point) pairs per pixel and frame.
    Camera { samples: usize },
}

/// How the fast method computes orders 1 and 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LowOrders {
    /// The paper's: single scattering with next-event estimation (equiangular + exponential toward the light) and
    /// the first segments of the light paths as Virtual Ray Lights for order 2.
    Vrl,
    /// Camera paths cut after their second scattering, next-event estimation at both (the path tracer's estimator
    /// restricted to orders 1 and 2): in an optically thick medium a pixel sees only the few VRLs that pass within
    /// a mean free path of it, while this estimator's cost and noise do not depend on the light paths.
    Path,
}

impl LowOrders {
    /// The estimator with the lower full-image error at equal time for a scene: camera paths in a medium of one
    /// mean free path or more (optical size σ̄t × mean chord, 4V/S), and in a thinner one seen with planes; VRLs
    /// only in a thin medium without planes. Measured (relative RMSE, two seeds): thick sphere (≈ 35 mfp),
    /// orders 1 + 2 at 2 s, 0.044 paths vs 0.89 VRLs; 1 mm milk sphere (4.3 mfp), 0.074 vs 0.30 at 1 s; thin
    /// slab (0.33 mfp) on its floor, the full image at 4 s, 0.022 / 0.019 paths vs 0.031 / 0.026 VRLs (path tracer
    /// 0.024 / 0.021): the floor and the light between it and the medium are most of that image, and VRLs cost one
    /// evaluation per light path per camera ray, so paths render 2.3× the frames; the same slab without its floor,
    /// 0.117 / 0.118 paths vs 0.048 / 0.045 VRLs (path tracer 0.060 / 0.065): there orders 1 and 2 are the image.
    /// Behind a dielectric boundary always camera paths: the path tracer's walk refracts, the VRLs do not.
    pub fn for_scene(scene: &RenderScene) -> Self {
        if scene.mean_sigma_t() * scene.mean_chord >= 1.0
            || !scene.planes.is_empty()
            || scene.ior.is_some()
        {
            LowOrders::Path
        } else {
            LowOrders::Vrl
        }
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
    /// The path tracer's cap on interactions (scatterings, surface bounces, dielectric reflections and
    /// refractions; a matched boundary is none), as Mitsuba's `max_depth`: the light of the k-th interaction counts
    /// while k < max_depth (1: lights seen directly; 2: direct lighting). `None`: unbounded.
    pub max_depth: Option<u32>,
    pub vrl_sampling: VrlSampling,
    /// The boundary model of the order ≥ 3 term from a table or the networks.
    pub boundary: BoundaryModel,
    /// How its image models treat a source's uncollided beam.
    pub first_flight: FirstFlight,
    /// How its image models' extrapolation distance depends on the receiver's depth: the profile the
    /// calibration fitted k for (table.json / weights.json `extrapolation-profile`).
    pub extrapolation: ExtrapolationProfile,
    /// Per channel, k at each incidence cosine of `msnet_table::boundary::INCIDENCE_COSINES` over k (the
    /// calibration's `incidence-scale`), interpolated in each source's incidence cosine; `None`: 1 everywhere.
    pub incidence_scale: Option<[[f64; INCIDENCE_COSINES.len()]; 3]>,
    /// Its dirac sources.
    pub sources: SourceSampling,
    /// How the fast method computes orders 1 and 2.
    pub low_orders: LowOrders,
    /// K, the light paths' bounces traced exactly before a table or the networks take over (issue 12's
    /// candidate 3): the VRLs of segments 2…K give orders 3…K + 1, and the K-th segment's start (the (K − 1)-th
    /// scattering vertex, its outgoing direction) is the dirac source of orders ≥ K + 2. 1 is the paper's method.
    /// Above 1 the sources are the light paths' (there is no camera-driven sampling of scattering vertices).
    pub exact_bounces: u32,
    /// How the fast method computes the indirect term.
    pub indirect: IndirectEstimator,
    /// The share q ∈ (0, 1] of the fast method's camera rays that take the indirect term in a frame, each weighted
    /// 1/q: unbiased, q times the term's cost and about 1/q times its variance (1: every ray).
    pub indirect_rate: f64,
    /// Where each pixel's draws come from ([`crate::sampler`]).
    pub sequence: Sequence,
    /// Whether the fast method estimates the light that leaves the medium and comes back to it without meeting
    /// a surface (where it can: [`crate::scene::RenderScene::self_visible`]; `crate::integrator::returning`).
    pub returning_light: bool,
}

/// How the fast method computes the indirect term (the light between the planes and the medium).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IndirectEstimator {
    /// The fast method's own ([`crate::integrator::indirect`]): a plane seen by the camera reflects a recursive
    /// fast-method ray; in the medium, a camera walk for one or two scatterings and entry points lit by the
    /// planes, with J and the boundary model, for three or more.
    Fast,
    /// The path tracer's own estimator restricted to the indirect term: a camera path that bounces off the
    /// planes, next-event estimation at every event (unbiased; no J).
    Path,
}

/// The transport optical size (σ̄t′ × mean chord) from which the fast method's own indirect estimator beats the
/// path tracer's ([`IndirectEstimator::for_scene`]).
pub const INDIRECT_FAST_FROM_TRANSPORT_SIZE: f64 = 20.0;

impl IndirectEstimator {
    /// The estimator with the lower full-image error at equal time, by the medium's transport optical size
    /// σ̄t′ × mean chord (σt′ = σt − g σs, the mean chord 4V/S): in a medium that light crosses in a few transport
    /// mean free paths a camera path through it is short, and the path tracer's estimator is both cheaper and
    /// unbiased; in a thick one its walks grow long, and J's shortcut pays. Measured, full-image relative RMSE at
    /// 4 s against a 40-s reference, two seeds, fast / path: thick sphere (σ̄t′ × chord 34) 0.075 / 0.083 against
    /// 0.084 / 0.088; thick box (24) 0.068 / 0.067 against 0.067 / 0.066; 1 mm milk sphere (4.3) 0.090 / 0.094
    /// against 0.076 / 0.078; forward box (1.0) 0.86 / 0.69 against 0.42 / 0.40; thin slab (0.3) 0.024 / 0.025
    /// against 0.019 / 0.019.
    pub fn for_scene(scene: &RenderScene) -> Self {
        let reduced = (0..3)
            .map(|c| scene.sigma_t[c] - scene.phase[c].g() * scene.sigma_s[c])
            .sum::<f64>()
            / 3.0;
        // Behind a dielectric boundary the path tracer's: its walk refracts, the fast estimator's rays do not.
        if reduced * scene.mean_chord >= INDIRECT_FAST_FROM_TRANSPORT_SIZE && scene.ior.is_none() {
            IndirectEstimator::Fast
        } else {
            IndirectEstimator::Path
        }
    }
}

/// The largest K of [`RenderConfig::exact_bounces`].
pub const MAX_EXACT_BOUNCES: u32 = 8;

impl RenderConfig {
    pub fn wants(&self, t: Term) -> bool {
        self.terms.contains(&t)
    }

    /// The source sampling used in `scene`: camera-driven entry points need all light to enter through the
    /// boundary, so a light inside the medium falls back to the light paths (which start at the light).
    /// With exact first bounces (K > 1) the sources are scattering vertices of the light paths, so those too.
    pub fn sources_for(&self, scene: &RenderScene) -> SourceSampling {
        match self.sources {
            SourceSampling::Camera { .. }
                if !scene.lights_outside_medium() || self.exact_bounces > 1 =>
            {
                SourceSampling::LightPaths
            }
            s => s,
        }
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
            max_depth: None,
            vrl_sampling: VrlSampling::Joint,
            boundary: BoundaryModel::Infinite,
            first_flight: FirstFlight::Exact,
            extrapolation: ExtrapolationProfile::Constant,
            incidence_scale: None,
            sources: SourceSampling::LightPaths,
            low_orders: LowOrders::Vrl,
            exact_bounces: 1,
            indirect: IndirectEstimator::Fast,
            indirect_rate: 1.0,
            sequence: Sequence::Independent,
            returning_light: true,
        }
    }
}
