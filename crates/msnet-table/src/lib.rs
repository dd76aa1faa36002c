//! `msnet-table` computes, stores and looks up the order ≥ 3 infinite-medium table of DESIGN.md §3:
//! `J(ρ, z, θ, φ)`, the in-scattered radiance of photons that have already scattered at least twice, per unit length
//! and unit source power, in optical units, for a pencil source at the origin travelling along +z.
//!
//! - [`frame`]: the source-frame map (ρ, z, θ, φ) of a receiver relative to a pencil source, used by every stage;
//! - [`grid`]: bin edges (non-uniform allowed), cell volumes and solid angles, the default extent rule;
//! - [`precompute`](mod@precompute): the random walks (collision estimator, Russian roulette, batch-means standard errors,
//!   deterministic for any thread count);
//! - [`kernel`]: the direction-bin phase kernel that turns incoming-direction histograms into J;
//! - [`table`]: the in-memory table, its three files, validation on read, and multilinear lookup;
//! - [`boundary`]: the image-source boundary model's extrapolation distance, calibrated against an exact half-space
//!   Monte Carlo (`half_space`), the model's reflectance with the renderer's lookup (`model`).
//!
//! It knows nothing of networks, scenes or images. The binary `msnet-precompute` wraps it.
//!
//! ```
//! use msnet_table::grid::Grid;
//! use msnet_table::precompute::{PrecomputeConfig, precompute, exact_energy};
//! let grid = Grid::warped(20.0, -20.0, 20.0, [8, 10, 4, 2]);
//! let config = PrecomputeConfig {
//!     albedo: [0.5; 3], g: [0.0; 3], grids: [grid.clone(), grid.clone(), grid],
//!     kill_radius: [None; 3], photons: 4096, seed: 1,
//! };
//! let result = precompute(&config, &|_| {}).unwrap();
//! let e = result.moments.energy[0];
//! assert!((e - exact_energy(0.5)).abs() < 5.0 * result.moments.energy_stderr[0]);
//! ```

pub mod boundary;
pub mod frame;
pub mod grid;
pub mod kernel;
pub mod precompute;
pub mod table;

pub use frame::SourceCoords;
pub use grid::{Axis, Grid};
pub use precompute::{PrecomputeConfig, PrecomputeError, Precomputed, precompute};
pub use table::Table;
