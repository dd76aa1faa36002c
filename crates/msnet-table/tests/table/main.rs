//! The table's integration tests, one binary (rust-analyzer's layout): exact moment identities, the exact
//! Green's function, error bars, symmetry, determinism and the extreme cases.

mod boundary;
mod common;
mod dielectric;
mod files;
mod green;
mod moments;
mod properties;
