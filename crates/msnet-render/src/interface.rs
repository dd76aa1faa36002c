//! The boundary as a smooth dielectric interface (`"interface": {"dielectric": n}`): Fresnel's reflectance of
//! unpolarised light, total internal reflection included, and the mirror and refracted directions. Radiance is
//! carried across unscaled by n²: every path the renderer follows starts and ends outside, where the factors
//! cancel.

use glam::DVec3;

pub use msnet_medium::fresnel::{diffusion_boundary_factor, fresnel_reflectance};

use crate::geometry::Shape;
use crate::mesh::MeshShape;

/// The mirror direction of `d` about the normal `n` (either side).
pub fn reflect(d: DVec3, n: DVec3) -> DVec3 {
    d - n * (2.0 * d.dot(n))
}

/// The refracted direction of `d` through a surface of normal `n` facing the incident side (d · n < 0) onto a
/// relative index `eta`; `None` beyond the critical angle.
pub fn refract(d: DVec3, n: DVec3, eta: f64) -> Option<DVec3> {
    let cos_i = -d.dot(n);
    let sin_t2 = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
    if sin_t2 >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin_t2).sqrt();
    Some((d / eta + n * (cos_i / eta - cos_t)).normalize())
}

/// What a ray travelling along `d` does where it meets the interface at a point of outward normal `n_out`
/// (medium index `ior` inside, 1 outside), chosen with the uniform `u`: reflected with probability F, refracted
/// otherwise (the estimator's weight F/F = 1). Returns the new direction and whether it is on the side it came
/// from.
pub fn cross_interface(d: DVec3, n_out: DVec3, ior: f64, u: f64) -> (DVec3, bool) {
    let entering = d.dot(n_out) < 0.0;
    let (n, eta) = if entering {
        (n_out, ior)
    } else {
        (-n_out, 1.0 / ior)
    };
    let f = fresnel_reflectance(-d.dot(n), eta);
    match refract(d, n, eta) {
        Some(t) if u >= f => (t, false),
        _ => (reflect(d, n), true),
    }
}

/// One way light from a point `y` outside a dielectric sphere reaches a point `x` inside it, refracted once at
/// `p`: the direction from x toward p, the distance inside, Fresnel's transmittance, and the beam's spread
/// dω_x/dA⊥_y (the solid angle at x over the area it covers across the ray at y), which replaces 1/d² of a
/// straight connection.
#[derive(Debug, Clone, Copy)]
pub struct RefractedPath {
    pub p: DVec3,
    pub to_p: DVec3,
    pub inside: f64,
    pub transmittance: f64,
    pub spread: f64,
}

/// Angles scanned along the arc of the sphere that y sees, for the stationary points of the optical path.
const ARC_SAMPLES: usize = 24;

/// Every refracted path from `y` (outside) to `x` (inside) through the sphere (`center`, `radius`) of index
/// `ior`, at most `N`: by Fermat's principle the refraction points are the stationary points of the optical path
/// n|p − x| + |y − p| on the great circle through the plane of c, x and y, on the arc that y sees; each is found
/// between the arc samples where the path's derivative changes sign, by regula falsi, and its spread by central
/// differences of the beam traced from x (Walter et al. 2009 find the same connection for triangle meshes).
pub fn refracted_paths<const N: usize>(
    (center, radius): (DVec3, f64),
    ior: f64,
    x: DVec3,
    y: DVec3,
) -> [Option<RefractedPath>; N] {
    let mut out = [None; N];
    let cy = y - center;
    let dist_y = cy.length();
    if !(dist_y > radius) || (x - center).length() >= radius {
        return out;
    }
    let e1 = cy / dist_y;
    let cx = x - center;
    let e2 = (cx - e1 * cx.dot(e1))
        .try_normalize()
        .unwrap_or_else(|| msnet_medium::Frame::from_z(e1).x);
    let point = |phi: f64| center + (e1 * phi.cos() + e2 * phi.sin()) * radius;
    let slope = |phi: f64| {
        let p = point(phi);
        let tangent = (e2 * phi.cos() - e1 * phi.sin()) * radius;
        ior * (p - x).normalize().dot(tangent) + (p - y).normalize().dot(tangent)
    };
    // The arc whose points y sees: cos φ > r / |y − c|.
    let phi_max = (radius / dist_y).acos();
    let at = |k: usize| -phi_max + 2.0 * phi_max * k as f64 / ARC_SAMPLES as f64;
    let mut found = 0;
    for k in 0..ARC_SAMPLES {
        let (a, b) = (at(k), at(k + 1));
        let (fa, fb) = (slope(a), slope(b));
        if fa == 0.0 || fa.signum() == fb.signum() {
            continue;
        }
        let m = illinois_root(slope, (a, fa), (b, fb), 40, 1e-13);
        let p = point(m);
        if let Some(path) = refracted_path((center, radius), ior, x, y, p)
            && found < N
        {
            out[found] = Some(path);
            found += 1;
        }
    }
    out
}

/// The refracted path from x through the refraction point `p` to y (`None` if the ray from x toward p does not
/// leave toward y): its Fresnel transmittance and spread. [`refracted_paths`] finds p; a path tracer's ray that
/// left through p and met a light at y asks it for the spread its weight needs.
pub fn refracted_path(
    (center, radius): (DVec3, f64),
    ior: f64,
    x: DVec3,
    y: DVec3,
    p: DVec3,
) -> Option<RefractedPath> {
    let to_p = (p - x).try_normalize()?;
    let n = (p - center) / radius;
    let (q0, w0) = leave_sphere((center, radius), ior, x, to_p)?;
    // The light leaves toward y: the direction of the refracted ray must point at it.
    if (y - q0).normalize().dot(w0) < 1.0 - 1e-6 || (y - p).dot(n) <= 0.0 {
        return None;
    }
    let frame = msnet_medium::Frame::from_z(to_p);
    let delta = 1e-4;
    // Where the beam's edge rays cross the plane through y across w0.
    let across = |w: DVec3| -> Option<DVec3> {
        let (q, v) = leave_sphere((center, radius), ior, x, w.normalize())?;
        let t = (y - q).dot(w0) / v.dot(w0);
        Some(q + v * t)
    };
    let du = (across(to_p + frame.x * delta)? - across(to_p - frame.x * delta)?) * 0.5;
    let dv = (across(to_p + frame.y * delta)? - across(to_p - frame.y * delta)?) * 0.5;
    let area = du.cross(dv).length();
    if !(area > 0.0) {
        return None;
    }
    let cos_inside = to_p.dot(n);
    Some(RefractedPath {
        p,
        to_p,
        inside: (p - x).length(),
        transmittance: 1.0 - fresnel_reflectance(cos_inside, 1.0 / ior),
        spread: delta * delta / area,
    })
}

/// From `x` inside the sphere along `w`: where the ray leaves it and its refracted direction (`None` on total
/// internal reflection).
fn leave_sphere(
    (center, radius): (DVec3, f64),
    ior: f64,
    x: DVec3,
    w: DVec3,
) -> Option<(DVec3, DVec3)> {
    let oc = x - center;
    let b = oc.dot(w);
    let c = oc.length_squared() - radius * radius;
    let t = -b + (b * b - c).max(0.0).sqrt();
    let q = x + w * t;
    let n = (q - center) / radius;
    refract(w, -n, 1.0 / ior).map(|v| (q, v))
}

/// Every refracted path from `y` (outside) to `x` (inside) through the faces of the box (`min`, `max`) of index
/// `ior`, at most `N`: one per face that y sees, where the optical path's stationary point lies on the face.
pub fn refracted_box_paths<const N: usize>(
    (min, max): (DVec3, DVec3),
    ior: f64,
    x: DVec3,
    y: DVec3,
) -> [Option<RefractedPath>; N] {
    let mut out = [None; N];
    let mut found = 0;
    for axis in 0..3 {
        for (plane, sign) in [(min[axis], -1.0), (max[axis], 1.0)] {
            if found < N
                && let Some(path) = refracted_face_path((axis, plane, sign), ior, x, y)
                && (0..3).all(|k| k == axis || (min[k]..=max[k]).contains(&path.p[k]))
            {
                out[found] = Some(path);
                found += 1;
            }
        }
    }
    out
}

/// The refracted path from `x` to `y` through the plane `p[axis] = plane` whose outward side is `sign`
/// ([`refracted_plane_path`]).
pub fn refracted_face_path(
    (axis, plane, sign): (usize, f64, f64),
    ior: f64,
    x: DVec3,
    y: DVec3,
) -> Option<RefractedPath> {
    let (mut point, mut normal) = (DVec3::ZERO, DVec3::ZERO);
    point[axis] = plane;
    normal[axis] = sign;
    refracted_plane_path((point, normal), ior, x, y)
}

/// The refracted path from `x` to `y` through the plane through `point` of outward unit normal `normal`, if y is
/// on the outward side and x on the other: Fermat's stationary point of n √(d² + s²) + √(h² + (D − s)²) along
/// the line from x's foot toward y's (unique: the path is convex in s), by regula falsi, and the flat
/// interface's spread in closed form, dω_x/dA⊥_y = sin θₜ / (D (d cos θᵢ / cos² θₜ + h n cos θₜ / cos² θᵢ)),
/// from the meridional and sagittal widths of the beam (1/(d + n h)² at normal incidence).
pub fn refracted_plane_path(
    (point, normal): (DVec3, DVec3),
    ior: f64,
    x: DVec3,
    y: DVec3,
) -> Option<RefractedPath> {
    let (d, h) = (normal.dot(point - x), normal.dot(y - point));
    if !(d > 0.0 && h > 0.0) {
        return None;
    }
    let (xf, yf) = (x + normal * d, y - normal * h);
    let lateral = yf - xf;
    let big_d = lateral.length();
    let slope = |s: f64| {
        ior * s / (d * d + s * s).sqrt() - (big_d - s) / (h * h + (big_d - s).powi(2)).sqrt()
    };
    let s = if big_d > 1e-12 * (d + h) {
        illinois_root(
            slope,
            (0.0, slope(0.0)),
            (big_d, slope(big_d)),
            60,
            1e-14 * big_d,
        )
    } else {
        0.0
    };
    let p = if big_d > 0.0 {
        xf + lateral * (s / big_d)
    } else {
        xf
    };
    let to_p = (p - x).normalize();
    // The angles from the path's legs (s across, d and h deep), not from the unit vectors: near normal incidence
    // 1 − cos² would leave sin θₜ at the rounding's 1.5e−8 over a lateral distance of 0.
    let (leg_in, leg_out) = ((d * d + s * s).sqrt(), (h * h + (big_d - s).powi(2)).sqrt());
    let (cos_t, sin_t, cos_i) = (d / leg_in, s / leg_in, h / leg_out);
    let spread = if big_d > 1e-12 * (d + h) && sin_t > 0.0 {
        sin_t / (big_d * (d * cos_i / (cos_t * cos_t) + h * ior * cos_t / (cos_i * cos_i)))
    } else {
        1.0 / (d + ior * h).powi(2)
    };
    Some(RefractedPath {
        p,
        to_p,
        inside: (p - x).length(),
        transmittance: 1.0 - fresnel_reflectance(cos_t, 1.0 / ior),
        spread,
    })
}

/// The root of `f` between `a` and `b`, where it changes sign (`fa`, `fb` its values there): regula falsi with the
/// Illinois step (Dowell and Jarratt 1971), bracketed like bisection and superlinear, for at most `iterations`
/// steps or until the bracket is narrower than `tolerance`.
fn illinois_root(
    f: impl Fn(f64) -> f64,
    (mut a, mut fa): (f64, f64),
    (mut b, mut fb): (f64, f64),
    iterations: usize,
    tolerance: f64,
) -> f64 {
    let mut last = 0i8;
    let mut m = 0.5 * (a + b);
    for _ in 0..iterations {
        m = (a * fb - b * fa) / (fb - fa);
        let fm = f(m);
        if fm == 0.0 || (b - a).abs() < tolerance {
            break;
        }
        if fm.signum() == fb.signum() {
            (b, fb) = (m, fm);
            if last == -1 {
                fa *= 0.5;
            }
            last = -1;
        } else {
            (a, fa) = (m, fm);
            if last == 1 {
                fb *= 0.5;
            }
            last = 1;
        }
    }
    m
}

/// A boundary whose refracted connections light samples find: a sphere's, a box's and a mesh's (through each of
/// its facets, [`mesh_paths`]).
#[derive(Debug, Clone, Copy)]
pub enum Refractor<'a> {
    Sphere { center: DVec3, radius: f64 },
    Box { min: DVec3, max: DVec3 },
    Mesh(&'a MeshShape),
}

impl<'a> Refractor<'a> {
    pub fn of(boundary: &'a Shape) -> Option<Self> {
        match boundary {
            &Shape::Sphere { center, radius } => Some(Refractor::Sphere {
                center: center.into(),
                radius,
            }),
            &Shape::Box { min, max } => Some(Refractor::Box {
                min: min.into(),
                max: max.into(),
            }),
            Shape::Mesh(mesh) => Some(Refractor::Mesh(mesh)),
        }
    }

    /// Every refracted path from `y` outside to `x` inside, at most `N`.
    pub fn paths<const N: usize>(
        &self,
        ior: f64,
        x: DVec3,
        y: DVec3,
    ) -> [Option<RefractedPath>; N] {
        match *self {
            Refractor::Sphere { center, radius } => refracted_paths((center, radius), ior, x, y),
            Refractor::Box { min, max } => refracted_box_paths((min, max), ior, x, y),
            Refractor::Mesh(mesh) => refracted_mesh_paths(mesh, ior, x, y),
        }
    }

    /// The refracted path from `x` that leaves through the boundary point `q` toward `y`.
    pub fn path_through(&self, ior: f64, x: DVec3, y: DVec3, q: DVec3) -> Option<RefractedPath> {
        match *self {
            Refractor::Sphere { center, radius } => refracted_path((center, radius), ior, x, y, q),
            Refractor::Box { min, max } => {
                // The face q lies on: the nearest of the six planes.
                let (axis, plane, sign) = (0..3)
                    .flat_map(|k| [(k, min[k], -1.0), (k, max[k], 1.0)])
                    .min_by(|a, b| (q[a.0] - a.1).abs().total_cmp(&(q[b.0] - b.1).abs()))?;
                refracted_face_path((axis, plane, sign), ior, x, y)
            }
            Refractor::Mesh(mesh) => refracted_mesh_path_through(mesh, ior, x, y, q),
        }
    }
}

mod mesh_paths;
pub use mesh_paths::{MAX_MESH_PATHS, refracted_mesh_path_through, refracted_mesh_paths};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_matches_its_known_values() {
        // Normal incidence: ((n − 1)/(n + 1))²; water 0.0200 at n = 1.333, glass 0.0400 at 1.5.
        for n in [1.333_f64, 1.5, 2.4] {
            let exact = ((n - 1.0) / (n + 1.0)).powi(2);
            assert!(
                (fresnel_reflectance(1.0, n) - exact).abs() < 1e-12,
                "n = {n}"
            );
            // The same from inside (reciprocity at normal incidence).
            assert!((fresnel_reflectance(1.0, 1.0 / n) - exact).abs() < 1e-12);
        }
        // Brewster's angle: the parallel part vanishes, R = R_perp / 2 = ½ ((n² − 1)/(n² + 1))².
        let n: f64 = 1.5;
        let brewster = n.atan();
        let r = fresnel_reflectance(brewster.cos(), n);
        let exact = 0.5 * ((n * n - 1.0) / (n * n + 1.0)).powi(2);
        assert!((r - exact).abs() < 1e-12, "{r} against {exact}");
        // Grazing incidence reflects everything; beyond the critical angle inside, total internal reflection.
        assert!((fresnel_reflectance(0.0, n) - 1.0).abs() < 1e-12);
        let critical = (1.0 / n).asin();
        assert_eq!(fresnel_reflectance((critical + 1e-3).cos(), 1.0 / n), 1.0);
        assert!(fresnel_reflectance((critical - 1e-3).cos(), 1.0 / n) < 1.0);
    }

    /// The refracted connection obeys Snell's law, and its spread has the flat interface's paraxial value
    /// 1/(d + n h)² (depth d, height h) on a huge sphere, and the straight line's 1/|x − y|² at n = 1.
    #[test]
    fn the_refracted_connection_obeys_snell_and_spreads_as_known() {
        let (c, r) = (DVec3::ZERO, 1.0);
        let (x, y) = (DVec3::new(0.2, -0.3, 0.1), DVec3::new(2.0, 3.0, 2.0));
        let [path, _] = refracted_paths::<2>((c, r), 1.35, x, y);
        let path = path.expect("a connection");
        let n = path.p / r;
        let out = (y - path.p).normalize();
        let sin_in = path.to_p.cross(n).length();
        let sin_out = out.cross(n).length();
        assert!((1.35 * sin_in - sin_out).abs() < 1e-9, "{sin_in} {sin_out}");
        assert!(path.to_p.cross(n).normalize().dot(out.cross(n).normalize()) > 1.0 - 1e-9);
        // Flat limit: a sphere of radius 1e4, x at depth 1 straight below y at height 2.
        let big = 1e4;
        let (x, y) = (
            DVec3::new(0.0, 0.0, big - 1.0),
            DVec3::new(0.0, 0.0, big + 2.0),
        );
        let [path, _] = refracted_paths::<2>((c, big), 1.5, x, y);
        let spread = path.unwrap().spread;
        let exact = 1.0 / (1.0 + 1.5 * 2.0_f64).powi(2);
        assert!(
            (spread / exact - 1.0).abs() < 1e-3,
            "{spread} against {exact}"
        );
        // Index 1: the straight line.
        let (x, y) = (DVec3::new(0.1, 0.2, -0.3), DVec3::new(-1.0, 2.5, 1.5));
        let [path, _] = refracted_paths::<2>((c, r), 1.0, x, y);
        let path = path.unwrap();
        assert!((path.spread * (y - x).length_squared() - 1.0).abs() < 1e-6);
        assert!((path.to_p - (y - x).normalize()).length() < 1e-6);
    }

    /// Through a flat face: Snell's law at the connection, and the closed-form spread against central
    /// differences of the beam refracted by the plane, at several incidence angles.
    #[test]
    fn the_flat_face_connection_obeys_snell_and_its_spread_matches_the_traced_beam() {
        let (plane, ior) = (1.0, 1.4);
        let x = DVec3::new(0.1, -0.2, 0.4);
        for y in [
            DVec3::new(0.1, -0.2, 3.0),
            DVec3::new(1.5, 0.3, 2.2),
            DVec3::new(-4.0, 2.0, 1.5),
        ] {
            let path = refracted_face_path((2, plane, 1.0), ior, x, y).unwrap();
            let out = (y - path.p).normalize();
            let sin_in = (1.0 - path.to_p.z * path.to_p.z).sqrt();
            let sin_out = (1.0 - out.z * out.z).sqrt();
            assert!(
                (ior * sin_in - sin_out).abs() < 1e-9,
                "{y}: {sin_in} {sin_out}"
            );
            // The beam from x through the plane, crossing the plane through y across the central ray.
            let across = |w: DVec3| {
                let w = w.normalize();
                let q = x + w * ((plane - x.z) / w.z);
                let v = refract(w, -DVec3::Z, 1.0 / ior).unwrap();
                q + v * ((y - q).dot(out) / v.dot(out))
            };
            let f = msnet_medium::Frame::from_z(path.to_p);
            let delta = 1e-5;
            let du = (across(path.to_p + f.x * delta) - across(path.to_p - f.x * delta)) * 0.5;
            let dv = (across(path.to_p + f.y * delta) - across(path.to_p - f.y * delta)) * 0.5;
            let traced = delta * delta / du.cross(dv).length();
            assert!(
                (path.spread / traced - 1.0).abs() < 1e-5,
                "{y}: {} against {traced}",
                path.spread
            );
        }
    }

    #[test]
    fn refraction_obeys_snell_and_reverses() {
        let n = DVec3::Z;
        let eta = 1.35;
        for deg in [0.0_f64, 10.0, 45.0, 80.0] {
            let th = deg.to_radians();
            let d = DVec3::new(th.sin(), 0.0, -th.cos());
            let t = refract(d, n, eta).unwrap();
            // sin θᵢ = η sin θₜ, in the plane of incidence, on the far side.
            assert!((th.sin() - eta * t.x).abs() < 1e-12 && t.y.abs() < 1e-15 && t.z < 0.0);
            // Back out through the same surface: the incident direction again.
            let back = refract(-t, -n, 1.0 / eta).unwrap();
            assert!((back + d).length() < 1e-12, "{deg}°");
        }
        assert!(refract(DVec3::new(0.9, 0.0, -(0.19f64).sqrt()), n, 1.0 / eta).is_none());
        let r = reflect(DVec3::new(0.6, 0.0, -0.8), n);
        assert!((r - DVec3::new(0.6, 0.0, 0.8)).length() < 1e-15);
    }
}
