use glam::DVec3;

/// An orthonormal frame `(x, y, z)` built around a unit vector `z`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub x: DVec3,
    pub y: DVec3,
    pub z: DVec3,
}

impl Frame {
    /// The frame of Duff et al. 2017 ("Building an orthonormal basis, revisited"): continuous everywhere except
    /// across `z.z = 0`, branch-free apart from the sign, and exact to rounding for any unit `z`.
    pub fn from_z(z: DVec3) -> Self {
        let sign = 1.0_f64.copysign(z.z);
        let a = -1.0 / (sign + z.z);
        let b = z.x * z.y * a;
        let x = DVec3::new(1.0 + sign * z.x * z.x * a, sign * b, -sign * z.x);
        let y = DVec3::new(b, sign + z.y * z.y * a, -z.y);
        Self { x, y, z }
    }

    /// Local coordinates → world.
    pub fn to_world(&self, local: DVec3) -> DVec3 {
        self.x * local.x + self.y * local.y + self.z * local.z
    }

    /// World → local coordinates.
    pub fn to_local(&self, world: DVec3) -> DVec3 {
        DVec3::new(world.dot(self.x), world.dot(self.y), world.dot(self.z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal_for_awkward_axes() {
        for z in [
            DVec3::Z,
            -DVec3::Z,
            DVec3::X,
            DVec3::new(1e-12, -1e-12, -1.0).normalize(),
            DVec3::new(0.3, -0.4, 0.5).normalize(),
        ] {
            let f = Frame::from_z(z);
            for (a, b) in [(f.x, f.y), (f.y, f.z), (f.x, f.z)] {
                assert!(a.dot(b).abs() < 1e-12);
            }
            for v in [f.x, f.y, f.z] {
                assert!((v.length() - 1.0).abs() < 1e-12);
            }
            assert!((f.x.cross(f.y) - f.z).length() < 1e-12, "right-handed");
            let w = DVec3::new(0.1, 0.7, -0.2);
            assert!((f.to_world(f.to_local(w)) - w).length() < 1e-12);
        }
    }
}
