//! The camera ray's segments through the medium: what every estimator of the fast method integrates along. A
//! convex boundary gives a ray one segment; a mesh may give it several (a torus up to two), each with the
//! transmittance of the ones before it.

use glam::DVec3;

use crate::geometry::{Shape, boundary_interval};
use crate::scene::{RenderScene, Rgb};

/// A part [t0, t1] of the camera ray o + t d inside the medium (and before the first surface).
#[derive(Debug, Clone, Copy)]
pub(crate) struct CameraSegment {
    pub o: DVec3,
    pub d: DVec3,
    pub t0: f64,
    pub t1: f64,
    /// Transmittance per channel through the ray's earlier segments (1 for the first).
    pub before: Rgb,
}

impl CameraSegment {
    /// Transmittance per channel from the ray's origin to the point at ray parameter t of this segment.
    #[inline]
    pub fn transmittance(&self, scene: &RenderScene, t: f64) -> Rgb {
        self.before * scene.sigma_t.transmittance(t - self.t0)
    }
}

/// Every segment of the ray o + t d in the medium before `t_max`, in order.
pub(crate) fn camera_segments(
    scene: &RenderScene,
    o: DVec3,
    d: DVec3,
    t_max: f64,
) -> Vec<CameraSegment> {
    let mut segments = Vec::new();
    let mut from = 0.0;
    let mut before = Rgb::ONE;
    while let Some((a, b)) = boundary_interval(&scene.boundary, o + d * from, d) {
        let (t0, t1) = (from + a, (from + b).min(t_max));
        if t0 >= t_max {
            break;
        }
        segments.push(CameraSegment {
            o,
            d,
            t0,
            t1,
            before,
        });
        // Only a mesh can hold more than one interval.
        if !matches!(scene.boundary, Shape::Mesh(_)) || t1 >= t_max {
            break;
        }
        before *= scene.sigma_t.transmittance(t1 - t0);
        from += b;
    }
    segments
}
