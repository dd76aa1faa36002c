//! The table in memory and its lookup; its files (`table.npy`, `table_stderr.npy`, `table.json`) in `files.rs`.

use msnet_artifacts::npy;
use msnet_medium::CHANNELS;

use crate::grid::Grid;

mod files;
pub use files::{
    TABLE_BYTES_PER_CELL, check_array_file_length, check_grid_against_data, grids_from_meta,
    read_table_meta, table_dir,
};

pub const TABLE_FILE: &str = "table.npy";
pub const STDERR_FILE: &str = "table_stderr.npy";
pub const META_FILE: &str = "table.json";
/// The name of the table's file set ([`msnet_artifacts::set`]): the folder `.staging-table` stages a write.
pub const SET_NAME: &str = "table";
/// Cells per channel a table may have: 2²⁶ (20 × the paper's 3.3 M; values and standard errors of three
/// channels then take 1.6 GB). A grid from a file or a flag is checked against it, and against the memory
/// the machine can spare, before anything of its size is allocated.
pub const MAX_CELLS_PER_CHANNEL: usize = 1 << 26;
/// Bytes of a `.npy` file beyond its data: the magic, version, length field and the longest header accepted.
const NPY_OVERHEAD: u64 = 12 + npy::MAX_HEADER_LEN as u64;

/// Check a table resolution before allocating it: cells per channel within [`MAX_CELLS_PER_CHANNEL`], and
/// `bytes_per_cell` (per channel) × cells × 3 within [`msnet_artifacts::limits::memory_budget`]. `what` names
/// the source of the resolution in the message (a flag or a file's field).
pub fn check_resolution(
    what: &str,
    shape: [usize; 4],
    bytes_per_cell: f64,
) -> Result<(), ResolutionError> {
    let cells = shape.iter().map(|&n| n as f64).product::<f64>();
    if !(cells <= MAX_CELLS_PER_CHANNEL as f64) {
        return Err(ResolutionError::TooManyCells {
            what: what.to_string(),
            shape,
            cells,
        });
    }
    msnet_artifacts::limits::check_memory(
        &format!("{what}: {cells:.3e} cells per channel"),
        cells * CHANNELS as f64 * bytes_per_cell,
    )?;
    Ok(())
}

/// Why a table resolution is refused before allocation ([`check_resolution`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ResolutionError {
    #[error(
        "{what}: {}x{}x{}x{} = {cells:.3e} cells per channel, more than the limit {MAX_CELLS_PER_CHANNEL}",
        shape[0], shape[1], shape[2], shape[3]
    )]
    TooManyCells {
        what: String,
        shape: [usize; 4],
        cells: f64,
    },
    #[error(transparent)]
    Memory(#[from] msnet_artifacts::limits::OverBudget),
}

/// Why values and grids do not make a table.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TableShapeError {
    #[error("the channels' grids differ in shape")]
    GridsDiffer,
    #[error("expected {expected} values, found {values} and {stderr} standard errors")]
    Length {
        expected: usize,
        values: usize,
        stderr: usize,
    },
}

/// In-scattered radiance of order ≥ 3 (DESIGN.md §3) per channel, as cell averages with their standard errors.
/// Values are stored channel-major, then (ρ, z, θ, φ) in C order, as in `table.npy`.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub grids: [Grid; CHANNELS],
    values: Vec<f32>,
    stderr: Vec<f32>,
}

impl Table {
    /// An all-zero table on these grids (which must share one shape).
    pub fn zeros(grids: [Grid; CHANNELS]) -> Self {
        let n = grids[0].shape().iter().product::<usize>() * CHANNELS;
        Self {
            grids,
            values: vec![0.0; n],
            stderr: vec![0.0; n],
        }
    }

    /// A table from values and standard errors in `table.npy` order.
    pub fn from_parts(
        grids: [Grid; CHANNELS],
        values: Vec<f32>,
        stderr: Vec<f32>,
    ) -> Result<Self, TableShapeError> {
        let n = grids[0].shape().iter().product::<usize>() * CHANNELS;
        if grids.iter().any(|g| g.shape() != grids[0].shape()) {
            return Err(TableShapeError::GridsDiffer);
        }
        if values.len() != n || stderr.len() != n {
            return Err(TableShapeError::Length {
                expected: n,
                values: values.len(),
                stderr: stderr.len(),
            });
        }
        Ok(Self {
            grids,
            values,
            stderr,
        })
    }

    /// `[channels, n_rho, n_z, n_theta, n_phi]`.
    pub fn shape(&self) -> [usize; 5] {
        let [a, b, c, d] = self.grids[0].shape();
        [CHANNELS, a, b, c, d]
    }

    pub fn cells_per_channel(&self) -> usize {
        self.values.len() / CHANNELS
    }

    pub fn values(&self) -> &[f32] {
        &self.values
    }

    pub fn stderr(&self) -> &[f32] {
        &self.stderr
    }

    pub fn channel(&self, c: usize) -> &[f32] {
        let n = self.cells_per_channel();
        &self.values[c * n..(c + 1) * n]
    }

    pub fn channel_stderr(&self, c: usize) -> &[f32] {
        let n = self.cells_per_channel();
        &self.stderr[c * n..(c + 1) * n]
    }

    /// Every value as an (channel, ρ, z, θ, φ) array view, without a copy.
    pub fn view(&self) -> ndarray::ArrayView5<'_, f32> {
        ndarray::ArrayView5::from_shape(self.shape(), &self.values).expect(
            "the values hold exactly the grid's cells (checked when the table is built or read)",
        )
    }

    /// Channel `c`'s values as a (ρ, z, θ, φ) array view.
    pub fn channel_view(&self, c: usize) -> ndarray::ArrayView4<'_, f32> {
        self.view().index_axis_move(ndarray::Axis(0), c)
    }

    /// Channel `c`'s standard errors as a (ρ, z, θ, φ) array view.
    pub fn channel_stderr_view(&self, c: usize) -> ndarray::ArrayView4<'_, f32> {
        let [_, a, b, d, e] = self.shape();
        ndarray::ArrayView4::from_shape([a, b, d, e], self.channel_stderr(c))
            .expect("the standard errors hold exactly the grid's cells")
    }

    pub fn channel_mut(&mut self, c: usize) -> (&mut [f32], &mut [f32]) {
        let n = self.cells_per_channel();
        (
            &mut self.values[c * n..(c + 1) * n],
            &mut self.stderr[c * n..(c + 1) * n],
        )
    }

    /// Flat index of a cell within a channel.
    pub fn cell_index(&self, [ir, iz, it, ip]: [usize; 4]) -> usize {
        let [_, n_z, n_t, n_p] = self.grids[0].shape();
        ((ir * n_z + iz) * n_t + it) * n_p + ip
    }

    /// The cell value (not interpolated).
    pub fn cell(&self, c: usize, cell: [usize; 4]) -> f32 {
        self.channel(c)[self.cell_index(cell)]
    }

    /// Volume × solid angle of each cell of channel `c`, in flat order: the weight of a cell in ∫∫ · dV dω.
    pub fn cell_measures(&self, c: usize) -> Vec<f64> {
        let g = &self.grids[c];
        let [n_r, n_z, n_t, n_p] = g.shape();
        let mut out = Vec::with_capacity(self.cells_per_channel());
        for ir in 0..n_r {
            for iz in 0..n_z {
                let v = g.cell_volume(ir, iz);
                for it in 0..n_t {
                    for ip in 0..n_p {
                        out.push(v * g.solid_angle(it, ip));
                    }
                }
            }
        }
        out
    }

    /// ∫∫ J dV dω over the grid of channel `c`.
    pub fn energy(&self, c: usize) -> f64 {
        self.cell_measures(c)
            .iter()
            .zip(self.channel(c))
            .map(|(m, &v)| m * v as f64)
            .sum()
    }

    /// Relative L2 error of channel `c` against `reference` on the same grid, each cell weighted by its volume ×
    /// solid angle: √(Σ m (J − J_ref)²) / √(Σ m J_ref²) (the compression error of DESIGN.md §4). 0 for an empty reference.
    pub fn relative_l2_error(&self, reference: &Table, c: usize) -> f64 {
        let (num, den) = self.measure_weighted_sums(reference, c, |a, b| ((a - b).powi(2), b * b));
        if den > 0.0 { (num / den).sqrt() } else { 0.0 }
    }

    /// Relative L1 error of channel `c` against `reference`, weighted by cell volume × solid angle:
    /// Σ m |J − J_ref| / Σ m J_ref, the error in the field's energy (what a render integrates), where
    /// [`Table::relative_l2_error`] weights the bright cells next to the source by J². 0 against an empty reference.
    pub fn relative_energy_error(&self, reference: &Table, c: usize) -> f64 {
        let (num, den) = self.measure_weighted_sums(reference, c, |a, b| ((a - b).abs(), b));
        if den > 0.0 { num / den } else { 0.0 }
    }

    /// Σ m f(J, J_ref) over the cells of channel `c`, both parts of f summed in storage order (f64).
    fn measure_weighted_sums(
        &self,
        reference: &Table,
        c: usize,
        f: impl Fn(f64, f64) -> (f64, f64),
    ) -> (f64, f64) {
        let (mut num, mut den) = (0.0, 0.0);
        for ((m, &a), &b) in reference
            .cell_measures(c)
            .iter()
            .zip(self.channel(c))
            .zip(reference.channel(c))
        {
            let (n, d) = f(a as f64, b as f64);
            num += m * n;
            den += m * d;
        }
        (num, den)
    }

    /// J of channel `c` at (ρ, z, θ, φ) (mfp, radians, φ folded into [0, π]), interpolated multilinearly between cell
    /// centres and held constant between the outermost centres and the grid's edges. Zero outside the grid.
    pub fn lookup(&self, c: usize, rho: f64, z: f64, theta: f64, phi: f64) -> f64 {
        self.interpolate(c, rho, z, theta, phi, self.flat_cells(c))
    }

    /// Cell (iρ, iz, iθ, iφ) of channel `c`, read from the flat storage (the lookups' corner reads).
    #[inline(always)]
    fn flat_cells(&self, c: usize) -> impl Fn(usize, usize, usize, usize) -> f64 + '_ {
        let [_, n_z, n_t, n_p] = self.grids[c].shape();
        let data = self.channel(c);
        move |ir, iz, it, ip| data[((ir * n_z + iz) * n_t + it) * n_p + ip] as f64
    }

    /// [`Table::lookup`] with the 16 cells read through [`Table::channel_view`] (bounds-checked ndarray indexing)
    /// instead of the flat index: kept as the baseline of the lookup bench (`msnet-weights --bench eval`,
    /// `table_lookup` against `table_lookup_ndarray`) and tested equal to it.
    #[doc(hidden)]
    pub fn lookup_through_view(&self, c: usize, rho: f64, z: f64, theta: f64, phi: f64) -> f64 {
        let view = self.channel_view(c);
        self.interpolate(c, rho, z, theta, phi, |ir, iz, it, ip| {
            view[[ir, iz, it, ip]] as f64
        })
    }

    /// [`Table::lookup`] at a point known to lie in `cell` (edges included; ρ, z inside the grid), without
    /// locating it: the same value, for callers that draw points inside a given cell (msnet-train's jittered
    /// draws).
    pub fn lookup_in_cell(
        &self,
        c: usize,
        cell: [usize; 4],
        [rho, z, theta, phi]: [f64; 4],
    ) -> f64 {
        let g = &self.grids[c];
        let weights = [
            weights_in_cell(g.rho.edges(), rho, cell[0]),
            weights_in_cell(g.z.edges(), z, cell[1]),
            weights_in_cell(g.theta.edges(), theta, cell[2]),
            weights_in_cell(g.phi.edges(), phi, cell[3]),
        ];
        multilinear(weights, self.flat_cells(c))
    }

    /// The multilinear interpolation of both lookups, reading cell (iρ, iz, iθ, iφ) of channel `c` through `cell`.
    #[inline(always)]
    fn interpolate(
        &self,
        c: usize,
        rho: f64,
        z: f64,
        theta: f64,
        phi: f64,
        cell: impl Fn(usize, usize, usize, usize) -> f64,
    ) -> f64 {
        let g = &self.grids[c];
        if !crate::grid::covers(rho, z, g.rho.max(), g.z.min(), g.z.max()) {
            return 0.0;
        }
        let weights = [
            interpolation_weights(g.rho.edges(), rho),
            interpolation_weights(g.z.edges(), z),
            interpolation_weights(g.theta.edges(), theta),
            interpolation_weights(g.phi.edges(), phi),
        ];
        multilinear(weights, cell)
    }
}

/// Σ over the 16 corners of the weights' product × the corner's value (`cell`), per axis (i₀, i₁, fraction toward i₁).
#[inline(always)]
fn multilinear(
    [(r0, r1, fr), (z0, z1, fz), (t0, t1, ft), (p0, p1, fp)]: [(usize, usize, f64); 4],
    cell: impl Fn(usize, usize, usize, usize) -> f64,
) -> f64 {
    let mut sum = 0.0;
    for (ir, wr) in [(r0, 1.0 - fr), (r1, fr)] {
        for (iz, wz) in [(z0, 1.0 - fz), (z1, fz)] {
            let w_rz = wr * wz;
            if w_rz == 0.0 {
                continue;
            }
            for (it, wt) in [(t0, 1.0 - ft), (t1, ft)] {
                let a = cell(ir, iz, it, p0);
                let b = cell(ir, iz, it, p1);
                sum += w_rz * wt * (a + fp * (b - a));
            }
        }
    }
    sum
}

/// Neighbouring cell indices and the fraction toward the second for multilinear interpolation between cell
/// centres; clamped (constant) beyond the outermost centres.
#[inline]
fn interpolation_weights(edges: &[f64], x: f64) -> (usize, usize, f64) {
    let n = edges.len() - 1;
    // The cell holding x (the last one at the upper edge and beyond).
    let cell = (edges.partition_point(|&e| e <= x).max(1) - 1).min(n - 1);
    weights_in_cell(edges, x, cell)
}

/// [`interpolation_weights`] for an x in cell `cell`: the pair of centres around x is that cell's and the one on
/// x's side of its centre.
#[inline]
fn weights_in_cell(edges: &[f64], x: f64, cell: usize) -> (usize, usize, f64) {
    let n = edges.len() - 1;
    let center = |i: usize| 0.5 * (edges[i] + edges[i + 1]);
    if n == 1 || x <= center(0) {
        return (0, 0, 0.0);
    }
    if x >= center(n - 1) {
        return (n - 1, n - 1, 0.0);
    }
    let i0 = if x >= center(cell) { cell } else { cell - 1 };
    let (c0, c1) = (center(i0), center(i0 + 1));
    (i0, i0 + 1, ((x - c0) / (c1 - c0)).clamp(0.0, 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small table whose cells all differ from their neighbours (values and errors a pattern of the flat index).
    fn patterned_table() -> Table {
        let grids =
            std::array::from_fn(|_| crate::grid::Grid::warped(8.0, -8.0, 8.0, [6, 10, 4, 3]));
        let mut table = Table::zeros(grids);
        for c in 0..CHANNELS {
            let (values, errors) = table.channel_mut(c);
            for (k, (v, e)) in values.iter_mut().zip(errors.iter_mut()).enumerate() {
                *v = ((k * 7 + c * 13) % 17) as f32 + 0.5;
                *e = k as f32 * 0.01;
            }
        }
        table
    }

    /// A lookup told the cell its point lies in is the lookup: every cell, points spread over the cell and on
    /// its edges.
    #[test]
    fn the_lookup_in_a_known_cell_is_the_lookup() {
        let table = patterned_table();
        let g = &table.grids[1];
        let [n_r, n_z, n_t, n_p] = g.shape();
        let mut checked = 0;
        for ir in 0..n_r {
            for iz in 0..n_z {
                for it in 0..n_t {
                    for ip in 0..n_p {
                        let cell = [ir, iz, it, ip];
                        let axes = [&g.rho, &g.z, &g.theta, &g.phi];
                        for f in [0.0, 0.13, 0.5, 0.77, 1.0] {
                            let p: [f64; 4] = std::array::from_fn(|a| {
                                let e = axes[a].edges();
                                // A different fraction per axis, so the corners are not all alike.
                                let f = (f + 0.29 * a as f64) % 1.0;
                                e[cell[a]] + f * (e[cell[a] + 1] - e[cell[a]])
                            });
                            assert_eq!(
                                table.lookup_in_cell(1, cell, p),
                                table.lookup(1, p[0], p[1], p[2], p[3]),
                                "{cell:?} at {p:?}"
                            );
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(checked, 6 * 10 * 4 * 3 * 5);
    }

    /// The array views are the flat storage's cells, and the lookup through them is the lookup.
    #[test]
    fn the_array_views_and_their_lookup_match_the_flat_storage() {
        let table = patterned_table();
        for c in 0..CHANNELS {
            let (view, errors) = (table.channel_view(c), table.channel_stderr_view(c));
            for ((index, &v), &e) in view.indexed_iter().zip(errors.iter()) {
                let cell = [index.0, index.1, index.2, index.3];
                assert_eq!(v, table.cell(c, cell));
                assert_eq!(e, table.channel_stderr(c)[table.cell_index(cell)]);
            }
            for q in 0..200 {
                let f = q as f64 / 200.0;
                let (rho, z, theta, phi) = (8.0 * f, -8.0 + 16.0 * f * f, 3.1 * f, 6.2 * (1.0 - f));
                assert_eq!(
                    table.lookup(c, rho, z, theta, phi),
                    table.lookup_through_view(c, rho, z, theta, phi)
                );
            }
        }
    }

    /// The L2 and energy errors against hand sums: one cell of a uniform field off by a factor, every cell off by
    /// the same factor, and the reference itself.
    #[test]
    fn the_relative_errors_weigh_cells_by_their_measure() {
        let grids =
            std::array::from_fn(|_| crate::grid::Grid::warped(5.0, -5.0, 5.0, [3, 4, 2, 2]));
        let mut reference = Table::zeros(grids);
        for c in 0..CHANNELS {
            reference.channel_mut(c).0.fill(2.0);
        }
        let m = reference.cell_measures(0);
        let total: f64 = m.iter().sum();
        let mut one_off = reference.clone();
        one_off.channel_mut(0).0[5] = 3.0; // ΔJ = 1 in cell 5, J = 2 everywhere
        let expected_l2 = (m[5] / (4.0 * total)).sqrt();
        let expected_l1 = m[5] / (2.0 * total);
        assert!((one_off.relative_l2_error(&reference, 0) - expected_l2).abs() < 1e-12);
        assert!((one_off.relative_energy_error(&reference, 0) - expected_l1).abs() < 1e-12);
        let mut scaled = reference.clone();
        scaled.channel_mut(1).0.fill(2.5);
        assert!((scaled.relative_l2_error(&reference, 1) - 0.25).abs() < 1e-12);
        assert!((scaled.relative_energy_error(&reference, 1) - 0.25).abs() < 1e-12);
        assert_eq!(reference.relative_energy_error(&reference, 2), 0.0);
        // An empty reference has nothing to be relative to.
        let empty = Table::zeros(reference.grids.clone());
        assert_eq!(scaled.relative_energy_error(&empty, 1), 0.0);
    }

    #[test]
    fn interpolation_is_exact_at_centres_and_linear_between() {
        let edges = [0.0, 1.0, 3.0, 4.0];
        assert_eq!(interpolation_weights(&edges, 0.2), (0, 0, 0.0));
        assert_eq!(interpolation_weights(&edges, 0.5), (0, 0, 0.0));
        assert_eq!(interpolation_weights(&edges, 2.0), (1, 2, 0.0));
        let (a, b, f) = interpolation_weights(&edges, 1.25);
        assert_eq!((a, b), (0, 1));
        assert!((f - 0.5).abs() < 1e-12);
        assert_eq!(interpolation_weights(&edges, 3.9), (2, 2, 0.0));
    }
}
