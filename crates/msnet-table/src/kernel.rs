//! The direction-bin scattering kernel that turns the histogram of *incoming* directions into in-scattered radiance.
//!
//! `K[i][o]` is the phase function averaged over the incoming bin `i` (directions uniform in solid angle inside it)
//! and over the outgoing bin `o`: `K[i][o] = (1/ΔΩ_i)(1/ΔΩ_o) ∫_i ∫_o p(ω_i · ω) dω dω_i`, with φ folded. Every row
//! satisfies `Σ_o K[i][o] ΔΩ_o = 1` exactly (it is built from a stratified sample of the phase function), so the
//! kernel conserves energy and the moment identities hold however coarse the bins are. Its one approximation is to
//! treat the incoming radiance as constant within an incoming bin.

use std::f64::consts::PI;

use glam::DVec3;
use msnet_medium::HenyeyGreenstein;

use crate::grid::Grid;

/// Sub-directions per incoming bin along cos θ and φ.
const IN_STRATA: usize = 4;
/// Stratified phase-function samples per sub-direction, per dimension.
const OUT_STRATA: usize = 24;

/// How scattered light is spread over the outgoing direction bins.
#[derive(Debug, Clone)]
pub enum ScatterKernel {
    /// g = 0: every outgoing bin receives 1/(4π), whatever the incoming direction; no direction histogram is kept.
    Isotropic,
    /// Row-major `n_dir × n_dir` matrix, per steradian of the outgoing bin.
    Matrix(Vec<f64>),
}

impl ScatterKernel {
    pub fn new(g: f64, grid: &Grid) -> Self {
        if g == 0.0 {
            return ScatterKernel::Isotropic;
        }
        let hg = HenyeyGreenstein::new(g).expect("g validated by the medium");
        let (n_theta, n_phi) = (grid.theta.len(), grid.phi.len());
        let n_dir = n_theta * n_phi;
        let mut k = vec![0.0; n_dir * n_dir];
        let locate_dir = |w: DVec3| {
            let (theta, phi) = crate::frame::folded_angles(w.x, w.y, w.z);
            grid.direction_bin(theta, phi)
        };
        for it in 0..n_theta {
            let (c0, c1) = (
                grid.theta.edges()[it].cos(),
                grid.theta.edges()[it + 1].cos(),
            );
            for ip in 0..n_phi {
                let (p0, p1) = (grid.phi.edges()[ip], grid.phi.edges()[ip + 1]);
                let row = &mut k[(it * n_phi + ip) * n_dir..(it * n_phi + ip + 1) * n_dir];
                let weight = 1.0 / (IN_STRATA * IN_STRATA * OUT_STRATA * OUT_STRATA) as f64;
                for a in 0..IN_STRATA {
                    let cos_i = c0 + (c1 - c0) * (a as f64 + 0.5) / IN_STRATA as f64;
                    let sin_i = (1.0 - cos_i * cos_i).max(0.0).sqrt();
                    for b in 0..IN_STRATA {
                        let phi_i = p0 + (p1 - p0) * (b as f64 + 0.5) / IN_STRATA as f64;
                        let w_in = DVec3::new(sin_i * phi_i.cos(), sin_i * phi_i.sin(), cos_i);
                        for u in 0..OUT_STRATA {
                            for v in 0..OUT_STRATA {
                                let uv = [
                                    (u as f64 + 0.5) / OUT_STRATA as f64,
                                    (v as f64 + 0.5) / OUT_STRATA as f64,
                                ];
                                row[locate_dir(hg.sample(w_in, uv).w_out)] += weight;
                            }
                        }
                    }
                }
                for to in 0..n_theta {
                    for po in 0..n_phi {
                        row[to * n_phi + po] /= grid.solid_angle(to, po);
                    }
                }
            }
        }
        ScatterKernel::Matrix(k)
    }

    /// Direction bins kept per spatial cell, for the incoming histogram and the outgoing sums alike:
    /// 1 for the isotropic kernel (its J holds for every direction), θ × φ for a matrix.
    pub fn direction_bins(&self, grid: &Grid) -> usize {
        match self {
            ScatterKernel::Isotropic => 1,
            ScatterKernel::Matrix(_) => grid.direction_cells(),
        }
    }

    /// In-scattered radiance per steradian into every outgoing bin, from the incoming histogram `h` of one
    /// spatial cell (already divided by photons and volume) and the albedo: `out[o] = α Σ_i h[i] K[i][o]`.
    /// The isotropic kernel writes one value (it holds for every direction).
    pub fn apply(&self, albedo: f64, h: &[f64], out: &mut [f64]) {
        match self {
            ScatterKernel::Isotropic => out[0] = albedo * h[0] / (4.0 * PI),
            ScatterKernel::Matrix(k) => {
                let n = out.len();
                out.fill(0.0);
                for (i, &hi) in h.iter().enumerate() {
                    if hi != 0.0 {
                        let row = &k[i * n..(i + 1) * n];
                        for (o, &kv) in out.iter_mut().zip(row) {
                            *o += hi * kv;
                        }
                    }
                }
                out.iter_mut().for_each(|o| *o *= albedo);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_conserve_energy_and_forward_scattering_stays_forward() {
        let grid = Grid::warped(10.0, -10.0, 10.0, [2, 2, 8, 5]);
        let ScatterKernel::Matrix(k) = ScatterKernel::new(0.8, &grid) else {
            panic!("g ≠ 0 gives a matrix")
        };
        let n = grid.direction_cells();
        for i in 0..n {
            let total: f64 = (0..n)
                .map(|o| k[i * n + o] * grid.solid_angle(o / 5, o % 5))
                .sum();
            assert!((total - 1.0).abs() < 1e-12, "row {i}: {total}");
        }
        // Light arriving along +z (θ bin 0) scatters mostly into θ bin 0 or 1.
        let forward: f64 = (0..10).map(|o| k[o] * grid.solid_angle(o / 5, o % 5)).sum();
        assert!(forward > 0.6, "{forward}");
    }
}
