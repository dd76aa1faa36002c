//! A render against a reference (DESIGN.md §7): the relative RMSE of the whole image, of the sum of the terms the
//! render computed, of each term against the reference's own image of it, and the mean of the image and of each
//! term per region ([`crate::regions`]), render / reference (the mean of both references where there are two). What `image.json` reports under `rel-rmse`,
//! `rel-rmse-same-terms`, `rel-rmse-per-term` and `regions`; with a second, independent reference, the same errors
//! without the references' noise (`noise-free`).

use std::collections::BTreeMap;

use msnet_artifacts::sidecar::{NoiseFreeErrors, RatioRecord, RegionRecord};

use crate::film::Accumulated;
use crate::image::{noise_free_rmse, relative_rmse};
use crate::regions::{region_masks, region_mean};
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
    /// Against both references, where a second one was given.
    pub noise_free: Option<NoiseFreeErrors>,
}

/// A reference image and its images of the render's terms (those it has).
#[derive(Debug, Clone, Copy)]
pub struct Reference<'a> {
    pub image: &'a [f64],
    pub terms: &'a TermImages,
}

/// The sum of a reference's term images.
fn sum_of(terms: &TermImages, len: usize) -> Vec<f64> {
    let mut sum = vec![0.0; len];
    for img in terms.values() {
        sum.iter_mut().zip(img).for_each(|(a, b)| *a += b);
    }
    sum
}

/// Compare `acc` (whose whole image is `total`, with `terms` rendered) with `reference` and, where given, an
/// independent second reference of the same scene (its term images are used where both references have them).
pub fn compare(
    scene: &RenderScene,
    acc: &Accumulated,
    total: &[f64],
    terms: &[Term],
    reference: &Reference,
    reference2: Option<&Reference>,
) -> Comparison {
    let reference_terms = reference.terms;
    let has_every_term = |r: &Reference| r.terms.len() == terms.len();
    let rel_rmse_same_terms = has_every_term(reference)
        .then(|| relative_rmse(total, &sum_of(reference_terms, total.len())))
        .flatten();
    let noise_free = reference2.map(|second| NoiseFreeErrors {
        rel_rmse_reference2: relative_rmse(total, second.image),
        image: noise_free_rmse(total, reference.image, second.image),
        same_terms: (has_every_term(reference) && has_every_term(second))
            .then(|| {
                noise_free_rmse(
                    total,
                    &sum_of(reference_terms, total.len()),
                    &sum_of(second.terms, total.len()),
                )
            })
            .flatten(),
        per_term: reference_terms
            .iter()
            .filter_map(|(t, img)| {
                let img2 = second.terms.get(t)?;
                Some((
                    t.name().to_string(),
                    noise_free_rmse(&acc.mean(*t), img, img2),
                ))
            })
            .collect(),
    });
    // The regions' means against both references' mean where there are two (half the noise of one), each image
    // averaged once for both regions.
    let average = |a: &[f64], b: Option<&[f64]>| -> Vec<f64> {
        match b {
            Some(b) => a.iter().zip(b).map(|(x, y)| 0.5 * (x + y)).collect(),
            None => a.to_vec(),
        }
    };
    let region_reference = average(reference.image, reference2.map(|r| r.image));
    let region_terms: Vec<(Term, Vec<f64>, Vec<f64>)> = reference_terms
        .iter()
        .map(|(t, img)| {
            let second = reference2.and_then(|r| r.terms.get(t)).map(Vec::as_slice);
            (*t, acc.mean(*t), average(img, second))
        })
        .collect();
    let masks = region_masks(scene);
    let ratio = |render: f64, reference: f64| RatioRecord {
        render,
        reference,
        ratio: Some(render / reference).filter(|r| r.is_finite()),
    };
    let mut regions = BTreeMap::new();
    for (region, mask) in &masks {
        let (ours, count) = region_mean(total, mask);
        let (theirs, _) = region_mean(&region_reference, mask);
        let mut ratios = BTreeMap::new();
        ratios.insert("total".to_string(), ratio(ours, theirs));
        for (t, render, reference) in &region_terms {
            let (ours, _) = region_mean(render, mask);
            let (theirs, _) = region_mean(reference, mask);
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
        rel_rmse: relative_rmse(total, reference.image),
        rel_rmse_same_terms,
        per_term,
        regions,
        noise_free,
    }
}
