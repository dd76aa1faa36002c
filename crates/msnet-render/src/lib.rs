//! `msnet-render` renders a scene with a homogeneous medium (DESIGN.md §6).
//!
//! - [`terms`]: the image terms and the order bookkeeping, [`PerTerm`];
//! - [`config`]: the method, where order ≥ 3 comes from, the VRL sampler, frames and budgets;
//! - [`film`]: the accumulated per-term images, frame totals, block sums and their statistics;
//! - [`integrator`]: the frame loop and one file per estimator (path tracer, light paths, the fast method's
//!   surface, single-scattering, VRL and order ≥ 3 terms);
//! - [`geometry`]: the boundary (sphere, box, mesh), planes, the pinhole camera;
//! - [`interface`]: the boundary as a smooth dielectric: Fresnel, reflection, refraction;
//! - [`lights`]: point, spot, directional, sphere, quad and environment lights: samples, pdfs, hits;
//! - [`mesh`]: a triangle-mesh boundary's hierarchy and its watertight ray queries;
//! - [`scene`]: the renderer's scene and the queries all estimators share (transmittance, light at a point);
//! - [`sampling`]: distance samplers (exponential, equiangular, mixture) and direction/disk samplers;
//! - [`image`]: EXR and PNG output and the relative RMSE of DESIGN.md §7;
//! - [`regions`]: interior and silhouette pixels, for bias reported per region;
//! - [`analysis`]: a render against a reference (relative RMSE per image and term, means per region).
//!
//! It reads tables through `msnet-table` and networks through `msnet-weights`; it knows nothing of how they were made.

pub mod analysis;
pub mod config;
pub mod film;
pub mod geometry;
pub mod image;
pub mod integrator;
pub mod interface;
pub mod lights;
pub mod mesh;
pub mod regions;
pub mod sampler;
pub mod sampling;
pub mod scene;
pub mod terms;

pub use config::{
    BoundaryModel, FirstFlight, IndirectEstimator, LowOrders, MAX_EXACT_BOUNCES, Method, MsSource,
    RenderConfig, SourceSampling, VrlSampling,
};
pub use film::{Accumulated, BLOCKS};
pub use integrator::render;
pub use scene::RenderScene;
pub use terms::{PerTerm, TERMS, Term};
