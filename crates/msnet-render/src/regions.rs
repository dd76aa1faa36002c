//! Image regions for reporting bias where it is expected to differ: the **interior** of the medium's image
//! (pixels whose centre ray crosses at least 80 % of the longest chord any pixel sees) and the **silhouette**
//! (a chord of at most 30 % of it: rays that graze the boundary). The infinite-medium order ≥ 3 term is
//! expected to be least wrong in the interior and most wrong at the silhouette, where light leaves the medium.

use crate::geometry::boundary_interval;
use crate::scene::RenderScene;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Region {
    Interior,
    Silhouette,
}

impl Region {
    pub fn name(self) -> &'static str {
        match self {
            Region::Interior => "interior",
            Region::Silhouette => "silhouette",
        }
    }
}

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

/// Mean over the region's pixels and channels of an RGB-interleaved image, and the number of pixels.
pub fn region_mean(image: &[f64], regions: &[Option<Region>], region: Region) -> (f64, usize) {
    let mut sum = 0.0;
    let mut n = 0;
    for (k, r) in regions.iter().enumerate() {
        if *r == Some(region) {
            sum += image[3 * k..3 * k + 3].iter().sum::<f64>();
            n += 1;
        }
    }
    (if n > 0 { sum / (3 * n) as f64 } else { 0.0 }, n)
}
