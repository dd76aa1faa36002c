//! The boundary models' image sources (see [`BoundaryModel`]): for a dirac source entering the medium at p along
//! ω through a boundary of outward normal n, and a receiver x, the signed mirrored sources whose fields are added
//! to the real one: `J ≈ max(0, J∞(x; p, ω) + Σ_i s_i J∞(x; p_i, ω_i))`, clamped per point and channel. Every
//! mirror plane lies at the extrapolated boundary, z_b = k/σt′ outside the real one, k calibrated by the
//! precompute stage (`msnet_table::boundary`).
//!
//! - **tangent image**: one image about the tangent plane at p (normal n);
//! - **tilted image**: one image about the plane through p that contains the direction t ⟂ R̂ nearest to n and
//!   puts the receiver at its true distance h_x to the boundary (after the modified tangent plane of Frisvad et
//!   al. 2014): with R = x − p, s = clamp(h_x/|R|, 0, 1), n̂ = normalize(√(1 − s²) t − s R̂),
//!   t = normalize(n − (n·R̂)R̂). On a flat boundary (h_x = −R·n) this is n itself, so the half-space calibration
//!   holds for it. Falls back to n only when R ∥ n; a beam that does not enter across the tilted plane
//!   (ω·n̂ > 0) is mirrored about it all the same (`msnet_table::boundary`'s module docs: the old fallback to the
//!   tangent plane left the far field of oblique beams 3.5× too bright).
//!   With a tilt blend b (per channel, fitted with k by the sphere's calibration), n̂ becomes
//!   normalize(n̂ + b (n − n̂)): part of the tilt taken back, which moves the image away from receivers far from
//!   the entry point. The geometry is `msnet_table::boundary`'s, so the calibration integrates the same model;
//! - **images** (the default): the tilted image on a sphere; on a box, the images about all six faces (sign −) and
//!   about every pair of adjacent faces (sign +): inclusion–exclusion, which is the exact method of images of a
//!   right-angle wedge in diffusion theory and the first terms of the series for the whole box. Far from every
//!   edge only the entry face's own image matters (the tangent image); near an edge or a corner the receiver's
//!   faces are accounted for without a switch between them.

use glam::DVec3;

use msnet_table::boundary::{
    ExtrapolationProfile, INCIDENCE_COSINES, NEGLIGIBLE_SURVIVAL, blended_plane_normal,
    incidence_scale, mirror, tilted_plane_normal,
};

use crate::config::{BoundaryModel, FirstFlight};
use crate::geometry::{Shape, boundary_normal, distance_to_boundary};
use crate::scene::{RenderScene, Rgb};

/// How the mirror images of a source are placed (from the [`BoundaryModel`] and the boundary's shape).
#[derive(Debug, Clone, Copy, PartialEq)]
enum ImageRule {
    Tangent,
    Tilted,
    BoxFaces { min: DVec3, max: DVec3 },
}

/// Signed image sources of one source, per channel: (sign, [(position, direction); 3]).
pub(crate) type SignedImages = Vec<(f64, [(DVec3, DVec3); 3])>;

/// The boundary model resolved for a scene: the rule and the extrapolation distances in scene units.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ImagePlanes {
    z_b: Rgb,
    /// Per channel: the tilted plane's blend back toward the entry normal (0: the tilted plane itself).
    blend: [f64; 3],
    rule: ImageRule,
    /// Whether a source's uncollided beam is cut where it leaves the medium ([`FirstFlight`]).
    first_flight: FirstFlight,
    /// How z_b depends on the receiver's depth, and σt′ per channel (scene units) for its reduced depth.
    profile: ExtrapolationProfile,
    reduced: Rgb,
    /// Per channel, k(μᵢ)/k at the calibration's incidence cosines (`None`: 1).
    incidence: Option<[[f64; INCIDENCE_COSINES.len()]; 3]>,
}

/// The unit vector along `axis` with sign `sign`.
fn axis_vector(axis: usize, sign: f64) -> DVec3 {
    let mut v = DVec3::ZERO;
    v[axis] = sign;
    v
}

impl ImagePlanes {
    /// `None` for the infinite model. z_b = k/σt′ with σt′ = σt − g σs (scene units); behind a dielectric
    /// boundary k is the one for it (`msnet_table::boundary::dielectric`).
    pub fn new(scene: &RenderScene, model: &BoundaryModel) -> Option<Self> {
        let k = model.k()?;
        let reduced: [f64; 3] =
            std::array::from_fn(|c| scene.sigma_t[c] - scene.phase[c].g() * scene.sigma_s[c]);
        let z_b = std::array::from_fn(|c| {
            if reduced[c] > 0.0 {
                k[c] / reduced[c]
            } else {
                0.0
            }
        });
        let rule = match (model, &scene.boundary) {
            (BoundaryModel::TangentImage { .. }, _) => ImageRule::Tangent,
            (BoundaryModel::Images { .. }, &Shape::Box { min, max }) => ImageRule::BoxFaces {
                min: min.into(),
                max: max.into(),
            },
            _ => ImageRule::Tilted,
        };
        Some(Self {
            z_b: Rgb(z_b),
            blend: model.blend(),
            rule,
            first_flight: FirstFlight::Exact,
            profile: ExtrapolationProfile::Constant,
            reduced: Rgb(reduced),
            incidence: None,
        })
    }

    /// The same images with k scaled per channel by the calibration's k(μᵢ)/k, μᵢ the source's incidence cosine.
    pub fn with_incidence_scale(
        self,
        incidence: Option<[[f64; INCIDENCE_COSINES.len()]; 3]>,
    ) -> Self {
        Self { incidence, ..self }
    }

    /// The same images with z_b following `profile` in the receiver's depth.
    pub fn with_extrapolation(self, profile: ExtrapolationProfile) -> Self {
        Self { profile, ..self }
    }

    /// Per channel, the extrapolation distance for a receiver at `depth` below the mirror plane (scene units), of a
    /// source whose z_b is `z_b` ([`Self::source_z_b`]).
    fn z_b_at(&self, z_b: Rgb, depth: f64) -> Rgb {
        match self.profile {
            ExtrapolationProfile::Constant => z_b,
            profile => Rgb::from_fn(|c| z_b[c] * profile.factor(self.reduced[c] * depth.max(0.0))),
        }
    }

    /// Per channel, z_b for a source entering along `dir` through a boundary of outward normal `n`: k scaled by
    /// the calibration's ratio at its incidence cosine.
    fn source_z_b(&self, dir: DVec3, n: DVec3) -> Rgb {
        match &self.incidence {
            None => self.z_b,
            Some(scales) => {
                let mu = (-dir.dot(n)).clamp(0.0, 1.0);
                Rgb::from_fn(|c| self.z_b[c] * incidence_scale(&scales[c], mu))
            }
        }
    }

    /// The same images with the beam's first flight treated as `first_flight`.
    pub fn with_first_flight(self, first_flight: FirstFlight) -> Self {
        Self {
            first_flight,
            ..self
        }
    }

    /// Per channel, the weight e^{−σt L} of the fresh source that replaces the part of a source's beam beyond
    /// its exit from the medium after `chord` (scene units), or `None` where the beam is not cut (the table's
    /// infinite first flight, a source without an exit, or a weight below [`NEGLIGIBLE_SURVIVAL`] in every
    /// channel).
    pub fn beam_survival(&self, scene: &RenderScene, chord: f64) -> Option<Rgb> {
        if self.first_flight == FirstFlight::Infinite || !chord.is_finite() {
            return None;
        }
        let survive = Rgb::from_fn(|c| (-scene.sigma_t[c] * chord.max(0.0)).exp());
        survive
            .iter()
            .any(|&s| s > NEGLIGIBLE_SURVIVAL)
            .then_some(survive)
    }

    /// The channels' mean extrapolation distance (scene units).
    pub fn mean_z_b(&self) -> f64 {
        self.z_b.iter().sum::<f64>() / 3.0
    }

    /// The signed images of a source entering at `p` along `dir` through a boundary of outward normal `n`, seen
    /// from the receiver `x`, into `out` (cleared first).
    pub fn images(
        &self,
        scene: &RenderScene,
        (p, dir, n): (DVec3, DVec3, DVec3),
        x: DVec3,
        out: &mut SignedImages,
    ) {
        out.clear();
        let source_z_b = self.source_z_b(dir, n);
        match self.rule {
            ImageRule::Tangent => {
                let z_b = self.z_b_at(source_z_b, -(x - p).dot(n));
                self.push_plane_image(p, dir, n, z_b, out)
            }
            ImageRule::Tilted => {
                // The tilted plane puts the receiver at its true depth h_x below it.
                let h_x = distance_to_boundary(&scene.boundary, x);
                let tilted = tilted_plane_normal(p, n, x, h_x);
                let z_b = self.z_b_at(source_z_b, h_x);
                if self.blend == [0.0; 3] {
                    self.push_plane_image(p, dir, tilted, z_b, out);
                } else {
                    let normals = self.blend.map(|b| blended_plane_normal(tilted, n, b));
                    out.push((
                        -1.0,
                        std::array::from_fn(|c| {
                            (p + normals[c] * (2.0 * z_b[c]), mirror(dir, normals[c]))
                        }),
                    ));
                }
            }
            ImageRule::BoxFaces { min, max } => {
                self.push_box_images(min, max, (p, dir, source_z_b), x, out)
            }
        }
    }

    /// The signed images of a source inside the medium at `p` (a scattering vertex of the exact first bounces)
    /// travelling along `dir`, seen from the receiver `x`, into `out` (cleared first): on a box the faces' images
    /// as for an entering source; on a sphere one image about the extrapolated tangent plane at the boundary
    /// point nearest to p (the tilted plane needs an entry point). k is not scaled by an incidence angle (the
    /// calibration's angles are those of beams entering through the boundary), and it is the k calibrated for
    /// sources at the boundary: the extrapolation distance is a property of the boundary, not of the source.
    pub fn interior_images(
        &self,
        scene: &RenderScene,
        (p, dir): (DVec3, DVec3),
        x: DVec3,
        out: &mut SignedImages,
    ) {
        out.clear();
        match self.rule {
            ImageRule::Tangent | ImageRule::Tilted => {
                let n = boundary_normal(&scene.boundary, p);
                let depth = distance_to_boundary(&scene.boundary, p);
                let z_b = self.z_b_at(self.z_b, distance_to_boundary(&scene.boundary, x));
                // The plane at the boundary point nearest to p, then z_b beyond it: p + 2 (depth + z_b) n.
                let w = mirror(dir, n);
                out.push((
                    -1.0,
                    std::array::from_fn(|c| (p + n * (2.0 * (depth + z_b[c])), w)),
                ));
            }
            ImageRule::BoxFaces { min, max } => {
                self.push_box_images(min, max, (p, dir, self.z_b), x, out)
            }
        }
    }

    fn push_plane_image(
        &self,
        p: DVec3,
        dir: DVec3,
        normal: DVec3,
        z_b: Rgb,
        out: &mut SignedImages,
    ) {
        let w = mirror(dir, normal);
        out.push((
            -1.0,
            std::array::from_fn(|c| (p + normal * (2.0 * z_b[c]), w)),
        ));
    }

    fn push_box_images(
        &self,
        min: DVec3,
        max: DVec3,
        (p, dir, source_z_b): (DVec3, DVec3, Rgb),
        x: DVec3,
        out: &mut SignedImages,
    ) {
        // Faces: outward normal and the distances of p and of x inside the face's plane.
        let faces: [(DVec3, f64, f64); 6] = std::array::from_fn(|f| {
            let (axis, upper) = (f / 2, f % 2 == 1);
            let depth = |q: DVec3| {
                if upper {
                    max[axis] - q[axis]
                } else {
                    q[axis] - min[axis]
                }
                .max(0.0)
            };
            (
                axis_vector(axis, if upper { 1.0 } else { -1.0 }),
                depth(p),
                depth(x),
            )
        });
        let face_z_b: [Rgb; 6] = std::array::from_fn(|f| self.z_b_at(source_z_b, faces[f].2));
        // The set of faces that bound the light here: the source's face and the receiver's two nearest faces.
        let by = |of: fn(&(DVec3, f64, f64)) -> f64| {
            let mut order: [usize; 6] = [0, 1, 2, 3, 4, 5];
            order.sort_by(|&a, &b| of(&faces[a]).total_cmp(&of(&faces[b])));
            order
        };
        let (source_order, receiver_order) = (by(|f| f.1), by(|f| f.2));
        let mut set: Vec<usize> = Vec::with_capacity(3);
        for f in [source_order[0], receiver_order[0], receiver_order[1]] {
            if !set.contains(&f) {
                set.push(f);
            }
        }
        // Inclusion–exclusion over the subsets of mutually perpendicular faces (a parallel pair is not a wedge):
        // sign (−1)^|subset|, the source mirrored about each face of the subset in turn.
        for mask in 1u32..(1 << set.len()) {
            let subset: Vec<usize> = (0..set.len())
                .filter(|i| mask & (1 << i) != 0)
                .map(|i| set[i])
                .collect();
            let perpendicular = subset.iter().enumerate().all(|(i, &f)| {
                subset[i + 1..]
                    .iter()
                    .all(|&g| faces[f].0.dot(faces[g].0) == 0.0)
            });
            if !perpendicular {
                continue;
            }
            let sign = if subset.len() % 2 == 1 { -1.0 } else { 1.0 };
            let w = subset.iter().fold(dir, |w, &f| mirror(w, faces[f].0));
            out.push((
                sign,
                std::array::from_fn(|c| {
                    // Each face's z_b at the receiver's depth below that face.
                    let shift = subset.iter().fold(DVec3::ZERO, |acc, &f| {
                        let z = face_z_b[f][c];
                        acc + faces[f].0 * (2.0 * (z + faces[f].1))
                    });
                    (p + shift, w)
                }),
            ));
        }
    }
}

/// The tilted plane's unit normal for a source entering at `p` along `dir` through a boundary of outward normal
/// `n`, seen from the receiver `x` (module docs): `msnet_table::boundary::tilted_plane_normal` with the receiver's
/// distance to this scene's boundary.
#[cfg(test)]
fn tilted_normal(scene: &RenderScene, p: DVec3, n: DVec3, x: DVec3) -> DVec3 {
    tilted_plane_normal(p, n, x, distance_to_boundary(&scene.boundary, x))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(boundary: &str) -> RenderScene {
        let json = format!(
            r#"{{"camera": {{"origin": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 40, "width": 4, "height": 4}},
            "medium": {{"sigma_s": [2.0, 3.0, 4.0], "sigma_a": [0.5, 0.5, 0.5], "g": 0.5, "boundary": {boundary}, "interface": "index_matched"}},
            "lights": [{{"type": "point", "position": [2, 3, 2], "intensity": [1, 1, 1]}}]}}"#
        );
        RenderScene::new(&msnet_artifacts::scene::parse_scene(&json).unwrap())
    }

    #[test]
    fn the_tilted_plane_is_the_tangent_plane_on_a_flat_face_and_tilts_on_a_sphere() {
        let slab = scene(r#"{"shape": "box", "min": [-5, -1, -5], "max": [5, 1, 5]}"#);
        let (p, n) = (DVec3::new(0.0, 1.0, 0.0), DVec3::Y);
        for x in [
            DVec3::new(0.5, 0.7, 0.2),
            DVec3::new(-2.0, 0.2, 1.0),
            DVec3::new(0.0, 0.0, 0.0),
        ] {
            assert!((tilted_normal(&slab, p, n, x) - n).length() < 1e-12, "{x}");
        }
        let sphere = scene(r#"{"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}"#);
        let p = DVec3::Y;
        let x = DVec3::new(0.7, 0.6, 0.0);
        let t = tilted_normal(&sphere, p, p, x);
        assert!((t.length() - 1.0).abs() < 1e-12);
        // The receiver sits at its true depth below the tilted plane through p.
        let depth = -(x - p).dot(t);
        assert!(
            (depth - distance_to_boundary(&sphere.boundary, x)).abs() < 1e-12,
            "{depth}"
        );
        // A receiver on the normal (R ∥ n): the tilted plane is undefined and n is used.
        assert_eq!(tilted_normal(&sphere, p, p, DVec3::new(0.0, 0.2, 0.0)), p);
    }

    #[test]
    fn the_tilt_blend_moves_the_sphere_image_from_the_tilted_plane_to_the_tangent_plane() {
        let sphere = scene(r#"{"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}"#);
        let (p, dir, x) = (DVec3::Y, -DVec3::Y, DVec3::new(0.7, 0.6, 0.0));
        let image_for = |blend: f64| {
            let model = BoundaryModel::Images {
                k: [0.5; 3],
                blend: [blend; 3],
            };
            let planes = ImagePlanes::new(&sphere, &model).unwrap();
            let mut out = SignedImages::new();
            planes.images(&sphere, (p, dir, p), x, &mut out);
            assert_eq!(out.len(), 1);
            (out[0].1[1], planes.z_b[1])
        };
        let tilted = tilted_normal(&sphere, p, p, x);
        let ((at0, w0), z_b) = image_for(0.0);
        assert!((at0 - (p + tilted * 2.0 * z_b)).length() < 1e-12);
        assert!((w0 - mirror(dir, tilted)).length() < 1e-12);
        // Blend 1: the tangent plane at p (normal n = p on the unit sphere), the direction reversed.
        let ((at1, w1), _) = image_for(1.0);
        assert!((at1 - (p + p * 2.0 * z_b)).length() < 1e-12);
        assert!((w1 - DVec3::Y).length() < 1e-12);
        // In between, the normal turns monotonically from the tilted one to n.
        let ((at_half, _), _) = image_for(0.5);
        let normal_half = (at_half - p) / (2.0 * z_b);
        assert!((normal_half.length() - 1.0).abs() < 1e-12);
        assert!(normal_half.dot(p) > tilted.dot(p) && normal_half.dot(p) < 1.0);
    }

    /// The calibration's k per incidence angle enters as k itself would: a source at incidence cosine μ gets the
    /// images of the model with k × scale(μ), on the sphere and on every face of a box, with the Milne profile
    /// on; and the Milne profile moves a shallow receiver's image closer, by q(σt′h)/q(∞).
    #[test]
    fn incidence_scales_and_the_depth_profile_act_on_the_extrapolation_distance() {
        let scales = [1.0, 0.9, 0.8, 0.7, 0.6, 0.5];
        let (p, n) = (DVec3::Y, DVec3::Y);
        // cos θᵢ = 0.7: scale 0.85 (between the nodes 0.8 and 0.6).
        let dir = DVec3::new(0.51_f64.sqrt(), -0.7, 0.0);
        for boundary in [
            r#"{"shape": "sphere", "center": [0, 0, 0], "radius": 1.0}"#,
            r#"{"shape": "box", "min": [-1, -1, -1], "max": [1, 1, 1]}"#,
        ] {
            let s = scene(boundary);
            let images_for = |k: f64, scaled: bool| {
                let model = BoundaryModel::Images {
                    k: [k; 3],
                    blend: [0.0; 3],
                };
                let planes = ImagePlanes::new(&s, &model)
                    .unwrap()
                    .with_extrapolation(ExtrapolationProfile::Milne)
                    .with_incidence_scale(scaled.then_some([scales; 3]));
                let mut out = SignedImages::new();
                planes.images(&s, (p, dir, n), DVec3::new(0.5, 0.4, 0.3), &mut out);
                out
            };
            let (scaled, direct) = (images_for(0.6, true), images_for(0.6 * 0.85, false));
            assert_eq!(scaled.len(), direct.len());
            for (a, b) in scaled.iter().zip(&direct) {
                assert_eq!(a.0, b.0);
                for c in 0..3 {
                    assert!(
                        (a.1[c].0 - b.1[c].0).length() < 1e-12,
                        "{boundary}: {a:?} vs {b:?}"
                    );
                    assert!((a.1[c].1 - b.1[c].1).length() < 1e-12);
                }
            }
        }
        // The tangent image of a receiver on the surface sits 2 z_b q(0)/q(∞) above p, deep down 2 z_b above it.
        let s = scene(r#"{"shape": "box", "min": [-5, -5, -5], "max": [5, 1, 5]}"#);
        let planes = ImagePlanes::new(&s, &BoundaryModel::TangentImage { k: [0.6; 3] })
            .unwrap()
            .with_extrapolation(ExtrapolationProfile::Milne);
        let mut out = SignedImages::new();
        for (x, factor) in [
            (
                DVec3::new(0.3, 1.0, 0.0),
                1.0 / (3f64.sqrt() * msnet_table::boundary::HOPF_INFINITY),
            ),
            (DVec3::new(0.3, -4.0, 0.0), 1.0),
        ] {
            planes.images(&s, (p, -DVec3::Y, n), x, &mut out);
            let height = (out[0].1[1].0 - p).dot(n);
            assert!(
                (height - 2.0 * planes.z_b[1] * factor).abs() < 2e-4 * planes.z_b[1],
                "{height}"
            );
        }
    }

    #[test]
    fn box_images_are_mirrors_about_the_extrapolated_faces() {
        let s = scene(r#"{"shape": "box", "min": [-5, -1, -5], "max": [5, 1, 5]}"#);
        let model = BoundaryModel::Images {
            k: [0.5; 3],
            blend: [0.0; 3],
        };
        let planes = ImagePlanes::new(&s, &model).unwrap();
        let (p, dir) = (
            DVec3::new(0.2, 1.0, -0.3),
            DVec3::new(0.1, -0.95, 0.2).normalize(),
        );
        let mut out = SignedImages::new();
        let count = |x: DVec3, out: &mut SignedImages| {
            planes.images(&s, (p, dir, DVec3::Y), x, out);
            (out.len(), out.iter().filter(|i| i.0 < 0.0).count())
        };
        // Mid-slab: the entry (top) face and the opposite face, parallel: two images, no wedge.
        assert_eq!(count(DVec3::new(0.0, 0.5, 0.0), &mut out), (2, 2));
        // Near a side face: a right-angle wedge with the top, two images and their double image.
        assert_eq!(count(DVec3::new(4.9, 0.5, 0.0), &mut out), (3, 2));
        // Near a corner: three mutually perpendicular faces, 3 + 3 + 1 images.
        assert_eq!(count(DVec3::new(4.9, 0.5, 4.95), &mut out), (7, 4));
        count(DVec3::new(0.0, 0.5, 0.0), &mut out);
        let z_b = planes.z_b[1];
        // The entry face's image: 2 z_b above p, the direction's normal component reversed.
        let top = out
            .iter()
            .find(|i| i.0 < 0.0 && (i.1[1].0 - p - DVec3::Y * 2.0 * z_b).length() < 1e-12);
        let (_, w) = top.expect("the entry face's image").1[1];
        assert!((w - DVec3::new(dir.x, -dir.y, dir.z)).length() < 1e-12);
        // The bottom face's image: mirrored about the plane z_b below the bottom face.
        let bottom = p.y + 1.0 + z_b;
        assert!(
            out.iter()
                .any(|i| (i.1[1].0.y - (p.y - 2.0 * bottom)).abs() < 1e-12)
        );
    }

    /// A scattering vertex inside the medium: on a sphere one image about the extrapolated tangent plane at the
    /// nearest boundary point (2 (depth + z_b) outward, the normal component of the direction reversed); on a box
    /// the faces' images as for a source at that point.
    #[test]
    fn interior_sources_are_mirrored_about_the_nearest_extrapolated_boundary() {
        let model = BoundaryModel::Images {
            k: [0.5; 3],
            blend: [0.0; 3],
        };
        let ball = scene(r#"{"shape": "sphere", "center": [0, 0, 0], "radius": 2.0}"#);
        let planes = ImagePlanes::new(&ball, &model).unwrap();
        let (p, dir) = (
            DVec3::new(0.0, 1.5, 0.0),
            DVec3::new(0.3, 0.9, 0.1).normalize(),
        );
        let mut out = SignedImages::new();
        planes.interior_images(&ball, (p, dir), DVec3::new(0.2, 1.2, 0.1), &mut out);
        assert_eq!(out.len(), 1);
        let (sign, per_channel) = out[0];
        assert_eq!(sign, -1.0);
        for (c, &(q, w)) in per_channel.iter().enumerate() {
            let expected = p + DVec3::Y * (2.0 * (0.5 + planes.z_b[c]));
            assert!(
                (q - expected).length() < 1e-12,
                "channel {c}: {q} vs {expected}"
            );
            assert!((w - DVec3::new(dir.x, -dir.y, dir.z)).length() < 1e-12);
        }
        let slab = scene(r#"{"shape": "box", "min": [-5, -1, -5], "max": [5, 1, 5]}"#);
        let planes = ImagePlanes::new(&slab, &model).unwrap();
        let (p, x) = (DVec3::new(0.2, 0.3, -0.3), DVec3::new(0.0, 0.5, 0.0));
        planes.interior_images(&slab, (p, dir), x, &mut out);
        let mut entering = SignedImages::new();
        planes.images(&slab, (p, dir, DVec3::Y), x, &mut entering);
        assert_eq!(out, entering);
        // Mid-slab: the top and bottom faces' images, at 2 (depth + z_b) beyond p.
        assert_eq!(out.len(), 2);
        let z_b = planes.z_b[1];
        for (depth, n) in [(0.7, DVec3::Y), (1.3, -DVec3::Y)] {
            let expected = p + n * (2.0 * (depth + z_b));
            assert!(
                out.iter().any(|i| (i.1[1].0 - expected).length() < 1e-12),
                "{expected}"
            );
        }
    }
}
