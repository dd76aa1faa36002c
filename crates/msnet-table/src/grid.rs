//! Table grids: bin edges per axis, the cell measures, and the default extent rule.

use std::f64::consts::PI;

use msnet_artifacts::sidecar::TableAxes;

/// Why a set of bin edges is not a valid axis or grid. Messages name the axis and the offending values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    #[error("an axis needs at least 2 edges, found {0}")]
    TooFewEdges(usize),
    #[error("edges must be finite and strictly increasing ({0} then {1})")]
    NotIncreasing(f64, f64),
    #[error("rho must start at 0, found {0}")]
    RhoStart(f64),
    #[error("z must start below 0 (light goes backwards too), found {0}")]
    ZStart(f64),
    #[error("{axis} must cover [0, pi], found [{min}, {max}]")]
    AngleRange {
        axis: &'static str,
        min: f64,
        max: f64,
    },
    #[error("axis {axis}: {source}")]
    Axis {
        axis: &'static str,
        #[source]
        source: Box<GridError>,
    },
}

/// One axis given by its increasing bin edges.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    edges: Vec<f64>,
}

impl Axis {
    /// An axis from at least two strictly increasing finite edges.
    pub fn new(edges: Vec<f64>) -> Result<Self, GridError> {
        if edges.len() < 2 {
            return Err(GridError::TooFewEdges(edges.len()));
        }
        if let Some(w) = edges
            .windows(2)
            .find(|w| !(w[0].is_finite() && w[1].is_finite() && w[0] < w[1]))
        {
            return Err(GridError::NotIncreasing(w[0], w[1]));
        }
        Ok(Self { edges })
    }

    /// `n` equal bins on [a, b].
    pub fn uniform(a: f64, b: f64, n: usize) -> Self {
        Self {
            edges: (0..=n).map(|i| a + (b - a) * i as f64 / n as f64).collect(),
        }
    }

    pub fn edges(&self) -> &[f64] {
        &self.edges
    }

    pub fn len(&self) -> usize {
        self.edges.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn min(&self) -> f64 {
        self.edges[0]
    }

    pub fn max(&self) -> f64 {
        self.edges[self.edges.len() - 1]
    }

    pub fn center(&self, i: usize) -> f64 {
        0.5 * (self.edges[i] + self.edges[i + 1])
    }

    /// The bin holding `x`, or `None` outside [min, max). The last edge belongs to the last bin.
    #[inline]
    pub fn locate(&self, x: f64) -> Option<usize> {
        let n = self.edges.len();
        if !(x >= self.edges[0] && x <= self.edges[n - 1]) {
            return None;
        }
        let i = self.edges.partition_point(|&e| e <= x);
        Some((i.max(1) - 1).min(n - 2))
    }
}

/// The grid of one channel's table: ρ ∈ [0, ρ_max], z ∈ [z_min, z_max], θ ∈ [0, π], φ ∈ [0, π] (mfp, radians).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub rho: Axis,
    pub z: Axis,
    pub theta: Axis,
    pub phi: Axis,
}

/// The paper-sized default resolution: 64 ρ × 100 z × 32 θ × 16 φ, 39.3 MB for three float32 channels.
pub const DEFAULT_RESOLUTION: [usize; 4] = [64, 100, 32, 16];

impl Grid {
    /// Check the ranges the table's coordinates require.
    pub fn new(rho: Axis, z: Axis, theta: Axis, phi: Axis) -> Result<Self, GridError> {
        if rho.min() != 0.0 {
            return Err(GridError::RhoStart(rho.min()));
        }
        if z.min() >= 0.0 {
            return Err(GridError::ZStart(z.min()));
        }
        for (name, axis) in [("theta", &theta), ("phi", &phi)] {
            if axis.min() != 0.0 || (axis.max() - PI).abs() > 1e-9 {
                return Err(GridError::AngleRange {
                    axis: name,
                    min: axis.min(),
                    max: axis.max(),
                });
            }
        }
        Ok(Self { rho, z, theta, phi })
    }

    /// A default-style grid: ρ edges quadratic in the index (fine near the axis), z edges quadratic away from
    /// z = 0 on both sides (fine near the source, 0 is an edge when `n_z` is even), θ and φ uniform.
    pub fn warped(rho_max: f64, z_min: f64, z_max: f64, resolution: [usize; 4]) -> Self {
        let [n_rho, n_z, n_theta, n_phi] = resolution;
        let rho = (0..=n_rho)
            .map(|i| rho_max * (i as f64 / n_rho as f64).powi(2))
            .collect();
        let n_neg = ((n_z as f64 * -z_min / (z_max - z_min)).round() as usize).clamp(1, n_z - 1);
        let n_pos = n_z - n_neg;
        let mut z: Vec<f64> = (0..n_neg)
            .map(|j| z_min * ((n_neg - j) as f64 / n_neg as f64).powi(2))
            .collect();
        z.extend((0..=n_pos).map(|j| z_max * (j as f64 / n_pos as f64).powi(2)));
        Self {
            rho: Axis { edges: rho },
            z: Axis { edges: z },
            theta: Axis::uniform(0.0, PI, n_theta),
            phi: Axis::uniform(0.0, PI, n_phi),
        }
    }

    pub fn shape(&self) -> [usize; 4] {
        [
            self.rho.len(),
            self.z.len(),
            self.theta.len(),
            self.phi.len(),
        ]
    }

    /// The flat (θ, φ) bin of a direction, θ-major; angles past the last edge (rounding) go to the last bin.
    #[inline]
    pub fn direction_bin(&self, theta: f64, phi: f64) -> usize {
        let it = self.theta.locate(theta).unwrap_or(self.theta.len() - 1);
        let ip = self.phi.locate(phi).unwrap_or(self.phi.len() - 1);
        it * self.phi.len() + ip
    }

    pub fn spatial_cells(&self) -> usize {
        self.rho.len() * self.z.len()
    }

    pub fn direction_cells(&self) -> usize {
        self.theta.len() * self.phi.len()
    }

    /// Volume of the ring cell (i_rho, i_z): π(ρ₁² − ρ₀²)(z₁ − z₀).
    pub fn cell_volume(&self, i_rho: usize, i_z: usize) -> f64 {
        let (r0, r1) = (self.rho.edges[i_rho], self.rho.edges[i_rho + 1]);
        let (z0, z1) = (self.z.edges[i_z], self.z.edges[i_z + 1]);
        PI * (r1 * r1 - r0 * r0) * (z1 - z0)
    }

    /// Solid angle of the direction cell (i_theta, i_phi) *with its mirror image* φ → −φ, which the folding of φ
    /// into [0, π] merges into it: 2 (cos θ₀ − cos θ₁)(φ₁ − φ₀). The cells sum to 4π.
    pub fn solid_angle(&self, i_theta: usize, i_phi: usize) -> f64 {
        let (t0, t1) = (self.theta.edges[i_theta], self.theta.edges[i_theta + 1]);
        let (p0, p1) = (self.phi.edges[i_phi], self.phi.edges[i_phi + 1]);
        2.0 * (t0.cos() - t1.cos()) * (p1 - p0)
    }

    pub fn to_axes(&self) -> TableAxes {
        TableAxes {
            rho: self.rho.edges.clone(),
            z: self.z.edges.clone(),
            theta: self.theta.edges.clone(),
            phi: self.phi.edges.clone(),
        }
    }

    pub fn from_axes(axes: &TableAxes) -> Result<Self, GridError> {
        let axis = |name: &'static str, e: &Vec<f64>| {
            Axis::new(e.clone()).map_err(|source| GridError::Axis {
                axis: name,
                source: Box::new(source),
            })
        };
        Self::new(
            axis("rho", &axes.rho)?,
            axis("z", &axes.z)?,
            axis("theta", &axes.theta)?,
            axis("phi", &axes.phi)?,
        )
    }
}

/// The one "zero outside" rule of a table's domain (DESIGN.md §3): a receiver at (ρ, z) is covered when
/// ρ ≤ ρ_max and z_min ≤ z ≤ z_max (NaN is not covered). The table's lookup and the networks' branch in the
/// renderer both use it, in f64 and f32.
#[inline]
pub fn covers<T: PartialOrd>(rho: T, z: T, rho_max: T, z_min: T, z_max: T) -> bool {
    rho <= rho_max && z >= z_min && z <= z_max
}

/// The decay rate ν₀ (per mfp) of the far field of an isotropic point source with isotropic scattering:
/// the root of α · artanh(ν)/ν = 1 (validation.md §2). It tends to 1 as α → 0 and to √(3(1 − α)) as α → 1.
pub fn asymptotic_decay_rate(albedo: f64) -> f64 {
    if albedo <= 1e-12 {
        return 1.0;
    }
    if albedo >= 1.0 {
        return 0.0;
    }
    let f = |nu: f64| albedo * nu.atanh() / nu - 1.0;
    let (mut lo, mut hi) = (1e-12_f64, 1.0 - 1e-16);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 { hi = mid } else { lo = mid }
    }
    0.5 * (lo + hi)
}

/// The far-field decay rate κ (per mfp) of the order ≥ 3 field by the similarity relation: reduced albedo
/// α′ = α(1 − g)/(1 − αg), reduced extinction 1 − αg, κ = (1 − αg) ν₀(α′). 0 for α = 1.
pub fn similarity_decay_rate(albedo: f64, g: f64) -> f64 {
    let reduced_t = 1.0 - albedo * g;
    let reduced_albedo = if reduced_t > 0.0 {
        albedo * (1.0 - g) / reduced_t
    } else {
        0.0
    };
    reduced_t * asymptotic_decay_rate(reduced_albedo)
}

/// The dynamic range the default extent keeps: J falls by this factor from 1 mfp to the edge of the grid.
pub const EXTENT_DYNAMIC_RANGE: f64 = 1e6;
/// Bounds on the default extent, in mfp.
pub const EXTENT_BOUNDS: (f64, f64) = (8.0, 2000.0);

/// The documented default extent rule: the radius R (mfp) at which the asymptotic field e^{−κ r}/r has fallen by
/// [`EXTENT_DYNAMIC_RANGE`] from its value at 1 mfp, with κ from the similarity relation
/// (reduced albedo α′ = α(1 − g)/(1 − αg), reduced extinction 1 − αg, κ = (1 − αg) ν₀(α′)), clamped to [`EXTENT_BOUNDS`].
/// For α → 1, κ → 0 and the upper bound applies.
pub fn default_extent(albedo: f64, g: f64) -> f64 {
    let kappa = similarity_decay_rate(albedo, g);
    // Solve κ(r − 1) + ln r = ln(range) for r by bisection (the left side increases with r).
    let target = EXTENT_DYNAMIC_RANGE.ln();
    let (mut lo, mut hi) = (1.0_f64, EXTENT_BOUNDS.1);
    if kappa * (hi - 1.0) + hi.ln() < target {
        return EXTENT_BOUNDS.1;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if kappa * (mid - 1.0) + mid.ln() > target {
            hi = mid
        } else {
            lo = mid
        }
    }
    (0.5 * (lo + hi)).max(EXTENT_BOUNDS.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decay_rate_matches_validation_md() {
        // validation.md §2: "At c = 0.9 the exact ν₀ is 0.5254 while diffusion gives 0.5477."
        assert!((asymptotic_decay_rate(0.9) - 0.5254).abs() < 1e-4);
        let a = 0.9999;
        assert!((asymptotic_decay_rate(a) / (3.0 * (1.0 - a)).sqrt() - 1.0).abs() < 1e-3);
    }

    #[test]
    fn locate_and_measures() {
        let g = Grid::warped(10.0, -10.0, 10.0, [8, 10, 4, 3]);
        assert_eq!(g.z.edges()[5], 0.0);
        assert_eq!(g.rho.locate(0.0), Some(0));
        assert_eq!(g.rho.locate(10.0), Some(7));
        assert_eq!(g.rho.locate(10.0001), None);
        assert_eq!(g.z.locate(-1e-9), Some(4));
        assert_eq!(g.z.locate(f64::NAN), None);
        let total: f64 = (0..4)
            .flat_map(|t| (0..3).map(move |p| (t, p)))
            .map(|(t, p)| g.solid_angle(t, p))
            .sum();
        assert!((total - 4.0 * PI).abs() < 1e-12);
        let volume: f64 = (0..8)
            .flat_map(|r| (0..10).map(move |z| (r, z)))
            .map(|(r, z)| g.cell_volume(r, z))
            .sum();
        assert!((volume - PI * 100.0 * 20.0).abs() < 1e-9);
    }

    #[test]
    fn default_extent_grows_with_albedo() {
        let small = default_extent(0.5, 0.0);
        let milk = default_extent(0.9996, 0.0);
        assert!((EXTENT_BOUNDS.0..30.0).contains(&small), "{small}");
        assert!(milk > 150.0 && milk < EXTENT_BOUNDS.1, "{milk}");
        assert_eq!(default_extent(1.0, 0.0), EXTENT_BOUNDS.1);
        assert!(default_extent(0.0, 0.0).is_finite());
        assert!(default_extent(0.999, 0.99).is_finite());
    }
}
