//! A render against a reference (DESIGN.md §7): the relative RMSE of the whole image, of the sum of the terms the
//! render computed, of each term against the reference's own image of it, and the mean of the image and of each
//! term per region ([`crate::regions`]), render / reference. What `image.json` reports under `rel-rmse`,
//! `rel-rmse-same-terms`, `rel-rmse-per-term` and `regions`.

use std::collections::BTreeMap;

use msnet_artifacts::sidecar::{RatioRecord, RegionRecord};

use crate::film::Accumulated;
use crate::image::relative_rmse;
use crate::regions::{Region, classify_pixels, region_mean};
use crate::scene::RenderScene;
use crate::terms::Term;

/// Interleaved RGB images by term.
pub type TermImages = BTreeMap<Term, Vec<f64>>;

/// The figures of a render against a reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The whole image against the reference's.
    pub rel_rmse: Option<f64>,
    /// The whole image against the sum of the reference's images of the render's terms (`None` unless the
    /// reference has every one of them): the error of what the method computes, without what it leaves out.
    pub rel_rmse_same_terms: Option<f64>,
    /// Each term against the reference's own image of it: the error of that estimator alone.
    pub per_term: BTreeMap<String, Option<f64>>,
    /// Per region, the mean of the image (`total`) and of each term, render / reference.
    pub regions: BTreeMap<String, RegionRecord>,
}

/// Compare `acc` (whose whole image is `total`, with `terms` rendered) with the reference image `reference` and
/// its images of those terms that it has, `reference_terms`.
pub fn compare(
    scene: &RenderScene,
    acc: &Accumulated,
    total: &[f64],
    terms: &[Term],
    reference: &[f64],
    reference_terms: &TermImages,
) -> Comparison {
    let rel_rmse_same_terms = (reference_terms.len() == terms.len())
        .then(|| {
            let mut sum = vec![0.0; total.len()];
            for img in reference_terms.values() {
                sum.iter_mut().zip(img).for_each(|(a, b)| *a += b);
            }
            relative_rmse(total, &sum)
        })
        .flatten();
    let pixels = classify_pixels(scene);
    let ratio = |render: f64, reference: f64| RatioRecord {
        render,
        reference,
        ratio: Some(render / reference).filter(|r| r.is_finite()),
    };
    let mut regions = BTreeMap::new();
    for region in [Region::Interior, Region::Silhouette] {
        let (ours, count) = region_mean(total, &pixels, region);
        let (theirs, _) = region_mean(reference, &pixels, region);
        let mut ratios = BTreeMap::new();
        ratios.insert("total".to_string(), ratio(ours, theirs));
        for (t, img) in reference_terms {
            let (ours, _) = region_mean(&acc.mean(*t), &pixels, region);
            let (theirs, _) = region_mean(img, &pixels, region);
            ratios.insert(t.name().to_string(), ratio(ours, theirs));
        }
        regions.insert(
            region.name().to_string(),
            RegionRecord {
                pixels: count,
                ratios,
            },
        );
    }
    let per_term = reference_terms
        .iter()
        .map(|(t, img)| (t.name().to_string(), relative_rmse(&acc.mean(*t), img)))
        .collect();
    Comparison {
        rel_rmse: relative_rmse(total, reference),
        rel_rmse_same_terms,
        per_term,
        regions,
    }
}
