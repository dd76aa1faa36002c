//! Image regions for reporting bias where it is expected to differ: the **interior** of the medium's image
//! (pixels whose centre ray crosses at least 80 % of the longest chord any pixel sees) and the **silhouette**
//! (a chord of at most 30 % of it: rays that graze the boundary). The infinite-medium order ≥ 3 term is
//! expected to be least wrong in the interior and most wrong at the silhouette, where light leaves the medium.
//! Where the medium sees itself (a mesh that is not convex) the **concave** region is a third, overlapping
//! the others: pixels whose centre ray enters the medium where the boundary sees the medium over at least
//! [`CONCAVE_MIN_SELF_VIEW`] of its outer hemisphere (cosine-weighted), where light comes back to it.

use glam::DVec3;

use crate::geometry::{boundary_interval, boundary_normal};
use crate::scene::RenderScene;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Region {
    Interior,
    Silhouette,
    Concave,
}

/// Every region, in report order.
pub const REGIONS: [Region; 3] = [Region::Interior, Region::Silhouette, Region::Concave];

impl Region {
    pub fn name(self) -> &'static str {
        match self {
            Region::Interior => "interior",
            Region::Silhouette => "silhouette",
            Region::Concave => "concave",
        }
    }
}

/// The share of the cosine-weighted outer hemisphere at a boundary point that must see the medium for the point
/// to be concave.
pub const CONCAVE_MIN_SELF_VIEW: f64 = 0.1;
/// Directions per side of the stratified grid over the hemisphere that measures it.
const SELF_VIEW_GRID: usize = 8;

/// Chord fractions that bound the regions.
pub const INTERIOR_MIN_CHORD: f64 = 0.8;
pub const SILHOUETTE_MAX_CHORD: f64 = 0.3;

/// The region of every pixel (row-major from the top-left), `None` for pixels in neither.
pub fn classify_pixels(scene: &RenderScene) -> Vec<Option<Region>> {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let chords: Vec<f64> = (0..w * h)
        .map(|k| {
            let d = scene
                .camera
                .direction((k % w) as f64 + 0.5, (k / w) as f64 + 0.5);
            boundary_interval(&scene.boundary, scene.camera.origin, d)
                .map_or(0.0, |(t0, t1)| t1 - t0.max(0.0))
        })
        .collect();
    let longest = chords.iter().cloned().fold(0.0, f64::max);
    chords
        .iter()
        .map(|&c| {
            if !(c > 0.0) {
                None
            } else if c >= INTERIOR_MIN_CHORD * longest {
                Some(Region::Interior)
            } else if c <= SILHOUETTE_MAX_CHORD * longest {
                Some(Region::Silhouette)
            } else {
                None
            }
        })
        .collect()
}

/// Whether each pixel is in the concave region (all `false` where the medium does not see itself).
pub fn concave_pixels(scene: &RenderScene) -> Vec<bool> {
    let (w, h) = (scene.camera.width, scene.camera.height);
    if !scene.self_visible {
        return vec![false; w * h];
    }
    (0..w * h)
        .map(|k| {
            let (o, d) = (
                scene.camera.origin,
                scene
                    .camera
                    .direction((k % w) as f64 + 0.5, (k / w) as f64 + 0.5),
            );
            boundary_interval(&scene.boundary, o, d).is_some_and(|(t0, _)| {
                let p = o + d * t0;
                self_view(scene, p, boundary_normal(&scene.boundary, p)) >= CONCAVE_MIN_SELF_VIEW
            })
        })
        .collect()
}

/// The share of the cosine-weighted hemisphere about the outward normal `n` at the boundary point `p` whose rays
/// meet the medium: the centres of a stratified grid of directions.
fn self_view(scene: &RenderScene, p: DVec3, n: DVec3) -> f64 {
    let start = p + n * scene.ray_offset;
    let (t, b) = n.any_orthonormal_pair();
    let mut seen = 0;
    for i in 0..SELF_VIEW_GRID {
        for j in 0..SELF_VIEW_GRID {
            let (u, v) = (
                (i as f64 + 0.5) / SELF_VIEW_GRID as f64,
                (j as f64 + 0.5) / SELF_VIEW_GRID as f64,
            );
            // Cosine-weighted: a uniform disk point lifted onto the hemisphere.
            let (r, phi) = (u.sqrt(), std::f64::consts::TAU * v);
            let w = t * (r * phi.cos()) + b * (r * phi.sin()) + n * (1.0 - u).max(0.0).sqrt();
            if boundary_interval(&scene.boundary, start, w).is_some_and(|(t0, _)| t0 > 0.0) {
                seen += 1;
            }
        }
    }
    seen as f64 / (SELF_VIEW_GRID * SELF_VIEW_GRID) as f64
}

/// Every region's pixels as a mask (row-major from the top-left); the concave region only where the medium sees
/// itself.
pub fn region_masks(scene: &RenderScene) -> Vec<(Region, Vec<bool>)> {
    let split = classify_pixels(scene);
    let mut masks: Vec<(Region, Vec<bool>)> = [Region::Interior, Region::Silhouette]
        .into_iter()
        .map(|region| (region, split.iter().map(|r| *r == Some(region)).collect()))
        .collect();
    if scene.self_visible {
        masks.push((Region::Concave, concave_pixels(scene)));
    }
    masks
}

/// Mean over the masked pixels and channels of an RGB-interleaved image, and the number of pixels.
pub fn region_mean(image: &[f64], mask: &[bool]) -> (f64, usize) {
    let mut sum = 0.0;
    let mut n = 0;
    for (k, &inside) in mask.iter().enumerate() {
        if inside {
            sum += image[3 * k..3 * k + 3].iter().sum::<f64>();
            n += 1;
        }
    }
    (if n > 0 { sum / (3 * n) as f64 } else { 0.0 }, n)
}
