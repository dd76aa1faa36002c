//! `msnet-render` renders a scene with a homogeneous medium (DESIGN.md §6).
//!
//! - [`geometry`]: the boundary (sphere, box), planes, the pinhole camera;
//! - [`scene`]: the renderer's scene and the queries all estimators share (transmittance, light at a point);
//! - [`sampling`]: exponential, equiangular and mixture distance samplers;
//! - [`render`]: the reference path tracer split by order, and the fast method: single scattering, Virtual Ray
//!   Lights for order 2, and order ≥ 3 from a table, a decoded table or the networks;
//! - [`image`]: EXR and PNG output and the relative RMSE of DESIGN.md §7;
//! - [`regions`]: interior and silhouette pixels, for bias reported per region.
//!
//! It reads tables through `msnet-table` and networks through `msnet-weights`; it knows nothing of how they were made.

pub mod geometry;
pub mod image;
pub mod regions;
pub mod render;
pub mod sampling;
pub mod scene;

pub use render::{Accumulated, Method, MsSource, RenderConfig, TERMS, Term, VrlSampling, render};
pub use scene::RenderScene;
