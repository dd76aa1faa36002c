//! `msnet-medium` describes homogeneous participating media and their phase functions.
//!
//! It holds the physics every other stage shares: the coefficients σs, σa per RGB channel (and what follows from
//! them: σt, the single-scattering albedo, the mean free path, the conversion to optical units), the
//! Henyey–Greenstein and isotropic phase functions, an orthonormal frame helper, Fresnel's reflectance of a smooth
//! dielectric boundary with diffusion theory's boundary factor ([`fresnel`]), and the measured material
//! presets of `fixtures/materials/`, embedded at compile time, and the seed mixer that keys every random stream
//! of msnet by work item ([`stream_seed`]).
//!
//! **Direction convention.** A direction is always a unit vector *of travel*. The phase function is evaluated at
//! `cos θ = w_in · w_out` with both directions of travel, so `g > 0` scatters forward. This is the convention of
//! DESIGN.md §2 and is never flipped anywhere in msnet.
//!
//! The crate does no IO and knows nothing of tables, networks or scenes: a material file is parsed from a
//! string, and the caller (who owns the path) adds the file name to the error.
//!
//! ```
//! use msnet_medium::{HenyeyGreenstein, Material};
//! let milk = Material::preset("wholemilk").unwrap();
//! let medium = milk.medium_per_mm().unwrap();
//! assert!(medium.albedo()[0] > 0.999);
//! let hg = HenyeyGreenstein::new(0.9).unwrap();
//! assert!(hg.eval(1.0) > hg.eval(-1.0));
//! ```

mod frame;
pub mod fresnel;
mod material;
mod medium;
mod phase;
mod random;
mod rgb;

pub use frame::Frame;
pub use material::{GValue, Material, MaterialError, PRESET_NAMES};
pub use medium::{Medium, MediumError, OpticalMedium};
pub use phase::{HenyeyGreenstein, PhaseSample, isotropic_pdf, sample_uniform_sphere};
pub use random::stream_seed;
pub use rgb::{CHANNEL_NAMES, CHANNELS, Rgb};
