//! The camera ray's segment through the medium: what every estimator of the fast method integrates along.

use glam::DVec3;

use crate::scene::{RenderScene, Rgb};

/// The part [t0, t1] of the camera ray o + t d inside the medium (and before the first surface).
#[derive(Debug, Clone, Copy)]
pub(crate) struct CameraSegment {
    pub o: DVec3,
    pub d: DVec3,
    pub t0: f64,
    pub t1: f64,
}

impl CameraSegment {
    /// Transmittance per channel from the segment's entry to the point at ray parameter t.
    #[inline]
    pub fn transmittance(&self, scene: &RenderScene, t: f64) -> Rgb {
        scene.sigma_t.transmittance(t - self.t0)
    }
}
