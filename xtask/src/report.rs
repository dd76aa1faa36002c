//! report.md, report.json and error_vs_time.svg of a pipeline run.

use std::path::{Path, PathBuf};

use anyhow::Result;
use serde_json::{Value, json};

use crate::plot::svg_plot;

/// What the reports say the concave region is (`msnet_render::regions`).
const CONCAVE_REGION: &str = "concave: where the medium sees itself, the pixel's ray entering where at least 10 % of the cosine-weighted outer hemisphere meets the medium, so that light leaves and comes back; it overlaps the others";

pub struct Input<'a> {
    pub out: &'a Path,
    pub quality: &'a str,
    pub material: &'a str,
    pub plan: &'a [(String, String)],
    pub estimate: &'a str,
    /// One per render of the error-against-time series.
    pub rows: &'a [Value],
    pub precompute_s: Option<f64>,
    pub train_s: Option<f64>,
    pub table_dir: &'a Path,
    pub weights_dir: &'a Path,
    pub gate: Option<&'a [PathBuf; 3]>,
    /// Frames of each gate render.
    pub gate_frames: usize,
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// A figure to four decimals, or "—" where the method has none (a term it does not compute).
fn figure(v: &Value) -> String {
    v.as_f64().map_or_else(|| "—".into(), |x| format!("{x:.4}"))
}

pub fn write(i: &Input) -> Result<()> {
    let table_bytes = std::fs::metadata(i.table_dir.join("table.npy"))
        .map(|m| m.len())
        .ok();
    let weights_bytes = std::fs::metadata(i.weights_dir.join("weights.msnn"))
        .map(|m| m.len())
        .ok();
    let weights_meta =
        msnet_artifacts::sidecar::read_weights_meta(&i.weights_dir.join("weights.json")).ok();
    let mut md = format!(
        "# msnet pipeline report\n\nmaterial `{}`, quality `{}`\n\n## Plan\n\n{}\n\n| stage | status |\n|---|---|\n",
        i.material, i.quality, i.estimate
    );
    for (name, status) in i.plan {
        md.push_str(&format!("| {name} | {status} |\n"));
    }
    md.push_str("\n## Sizes and times\n\n");
    if let (Some(b), Some(t)) = (table_bytes, i.precompute_s) {
        let photons = crate::files::read_typed::<msnet_artifacts::sidecar::TableMeta>(
            &i.table_dir.join("table.json"),
        )
        .map_or(String::new(), |meta| {
            let grid = meta.axes.first().map_or(String::new(), |a| {
                let [r, z, t, p] = a.shape();
                format!(" on a {r}x{z}x{t}x{p} grid")
            });
            format!("{grid} from {} photons", meta.photons)
        });
        md.push_str(&format!(
            "- full table: {:.2} MB{photons}, precomputed in {t:.1} s\n",
            b as f64 / 1e6
        ));
    }
    if let (Some(b), Some(t)) = (weights_bytes, i.train_s) {
        md.push_str(&format!(
            "- networks: {b} bytes (1623 floats), trained in {t:.1} s\n"
        ));
    }
    if let Some(c) = weights_meta
        .as_ref()
        .and_then(|w| w.boundary_calibration.as_ref())
    {
        md.push_str(&boundary_calibration_line(c));
    }
    if let Some(w) = &weights_meta {
        md.push_str("\n| channel | validation MSE (ln J) | validation rel. L2 | decoded table rel. L2 | decoded table energy rel. L1 |\n|---|---|---|---|---|\n");
        for c in &w.channels {
            md.push_str(&format!(
                "| {} | {:.3e} | {:.2} % | {:.2} % | {} |\n",
                c.channel,
                c.validation_loss_log,
                100.0 * c.validation_rel_l2_linear,
                100.0 * c.table_rel_l2_linear,
                c.table_energy_rel_l1
                    .map_or("—".to_string(), |e| format!("{:.2} %", 100.0 * e))
            ));
        }
    }
    if let Some(gate) = i.gate {
        let frames = i.gate_frames;
        md.push_str(&format!("\n### Compressed against full-table renders (order 3+ only, same seed and samples, {frames} frames)\n\n| source | relative RMSE against the full-table render |\n|---|---|\n"));
        for (name, p) in ["decoded", "network"].iter().zip(&gate[1..]) {
            let meta = crate::files::read_image_meta(p)?;
            md.push_str(&format!(
                "| {name} | {:.4} |\n",
                meta.rel_rmse_vs_compare.unwrap_or(f64::NAN)
            ));
        }
    }

    md.push_str(&reference_section(i.out, i.rows));
    let pt_fit = path_tracer_fit(i.rows);
    md.push_str("\n## Error against run time\n\nRelative RMSE after equal wall-time budgets. *Noise-free*: against the truth, without the references' noise (DESIGN.md §7: ½(e₁² + e₂²) minus the references' own noise², e₁ and e₂ the errors against the two references); *unresolved* where it is below the reference's noise (a longer reference would be needed to tell it from its own noise). *Raw*: against the first reference, its noise included. The full image has every term, the light between the planes and the medium included; *same terms* is against the sum of the references' images of the terms the method computes (the same for every method but paper+network, which leaves out the indirect term as the paper does). The order-3+ and indirect columns are each term alone against the references' images of it (noise and bias of the term's estimator), noise-free with the raw figure after it. *PT time for this error*: the wall time path tracing needs for the same noise-free full-image error, from the fit e = a/√t to the path tracer's own noise-free rows (above the budget: the method is ahead; for an unresolved row, at least the time whose error is the reference's noise).\n\n| method | budget (s) | frames | wall time (s) | noise-free rel. RMSE | raw rel. RMSE | noise-free, same terms | order 3+ noise-free (raw) | indirect noise-free (raw) | PT time for this error (s) | per-term times (s) |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for row in i.rows {
        let terms = row["terms"]
            .as_object()
            .map(|t| {
                t.iter()
                    .filter(|(_, v)| v["wall-time-s"].is_number())
                    .map(|(k, v)| format!("{k} {:.2}", f(&v["wall-time-s"])))
                    .chain(
                        row["frame-wall-time-s"]
                            .as_f64()
                            .map(|s| format!("frames' light paths and film {s:.2}")),
                    )
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default();
        let per_term = |term: &str| {
            let nf = &row["noise-free"]["per-term"][term];
            let raw = &row["rel-rmse-per-term"][term];
            if nf.is_object() {
                format!("{} ({})", noise_free_figure(nf), figure(raw))
            } else {
                figure(raw)
            }
        };
        md.push_str(&format!(
            "| {} | {} | {} | {:.2} | {} | {:.4} | {} | {} | {} | {} | {terms} |\n",
            row["method"].as_str().unwrap_or("?"),
            row["budget-s"],
            row["frames"],
            f(&row["wall-time-s"]),
            noise_free_figure(&row["noise-free"]["image"]),
            f(&row["rel-rmse"]),
            noise_free_figure(&row["noise-free"]["same-terms"]),
            per_term("order3plus"),
            per_term("indirect"),
            pt_time(pt_fit, &row["noise-free"]["image"]),
        ));
    }
    let unresolved: Vec<String> = unresolved_rows(i.rows);
    if !unresolved.is_empty() {
        md.push_str(&format!(
            "\nNot resolved by the references (their noise-free full-image error is below the reference's noise; a longer reference, `--reference-spp`, resolves them): {}.\n",
            unresolved.join(", ")
        ));
    }
    md.push_str("\n![error against run time](error_vs_time.svg)\n");

    // Figure 1 of the paper: every method at the same (largest) wall time, side by side.
    let largest = i.rows.iter().map(|r| f(&r["budget-s"])).fold(0.0, f64::max);
    let at_largest: Vec<&Value> = i
        .rows
        .iter()
        .filter(|r| f(&r["budget-s"]) == largest)
        .collect();
    md.push_str(&format!(
        "\n## Equal time ({largest} s each, as in the paper's Figure 1)\n\n| reference |"
    ));
    for r in &at_largest {
        md.push_str(&format!(" {} |", r["method"].as_str().unwrap_or("?")));
    }
    md.push_str("\n|---|");
    md.push_str(&"---|".repeat(at_largest.len()));
    md.push_str("\n| ![reference](renders/reference.png) |");
    for r in &at_largest {
        md.push_str(&format!(
            " ![{}](renders/{}) |",
            r["method"].as_str().unwrap_or("?"),
            r["image"].as_str().unwrap_or("")
        ));
    }
    md.push_str("\n| long path tracing |");
    for r in &at_largest {
        md.push_str(&format!(
            " rel. RMSE {} noise-free ({:.4} raw), {} frames |",
            noise_free_figure(&r["noise-free"]["image"]),
            f(&r["rel-rmse"]),
            r["frames"]
        ));
    }
    md.push('\n');

    // Bias of the order-3+ term by region (the infinite-medium approximation is worst near the silhouette).
    let with_regions: Vec<&&Value> = at_largest
        .iter()
        .filter(|r| r["regions"]["interior"]["order3plus"].is_object())
        .collect();
    if !with_regions.is_empty() {
        let concave = with_regions
            .iter()
            .any(|r| r["regions"]["concave"].is_object());
        let (what, header, rule) = if concave {
            (
                format!("; {CONCAVE_REGION}"),
                " concave ratio | whole image, all terms: interior | silhouette | concave |",
                "---|---|---|---|",
            )
        } else {
            (
                String::new(),
                " whole image, all terms: interior | silhouette |",
                "---|---|",
            )
        };
        md.push_str(&format!("\n## Order 3+ against the path tracer's 3+, by region\n\nMean of the term over the region's pixels, fast method / path-traced reference (interior: the pixel's ray crosses ≥ 80 % of the longest chord; silhouette: ≤ 30 %{what}). Above 1: the infinite-medium approximation adds light that a bounded medium loses through its boundary.\n\n| method | interior ratio | silhouette ratio |{header}\n|---|---|---|{rule}\n"));
        for r in with_regions {
            let g = &r["regions"];
            let cell = |region: &str, term: &str| format!(" {:.3} |", f(&g[region][term]["ratio"]));
            let mut line = format!("| {} |", r["method"].as_str().unwrap_or("?"));
            let mut order3: Vec<&str> = vec!["interior", "silhouette"];
            if concave {
                order3.push("concave");
            }
            for term in ["order3plus", "total"] {
                for region in &order3 {
                    line.push_str(&cell(region, term));
                }
            }
            md.push_str(&line);
            md.push('\n');
        }
    }
    md.push_str(&term_bias_section(i.out, &at_largest));
    std::fs::write(i.out.join("report.md"), md)?;
    let reference_noise = i
        .rows
        .iter()
        .find_map(|r| r["noise-free"]["image"]["reference-noise"].as_f64());
    std::fs::write(
        i.out.join("report.json"),
        serde_json::to_string_pretty(&json!({
            "material": i.material, "quality": i.quality, "plan": i.plan, "estimate": i.estimate,
            "precompute-s": i.precompute_s, "train-s": i.train_s, "table-bytes": table_bytes,
            "weights-bytes": weights_bytes, "weights": weights_meta,
            "reference-noise": reference_noise, "reference-noise-per-term": reference_noise_per_term(i.rows),
            "unresolved": unresolved, "error-vs-time": i.rows}))?,
    )?;
    std::fs::write(
        i.out.join("error_vs_time.svg"),
        svg_plot(i.rows, reference_noise)?,
    )?;
    Ok(())
}

/// The path tracer's error model e = a/√t fitted to its resolved noise-free rows (least squares in log space),
/// or `None` without such rows.
fn path_tracer_fit(rows: &[Value]) -> Option<f64> {
    let logs: Vec<f64> = rows
        .iter()
        .filter(|r| r["method"] == "pt" && r["resolved"] == true)
        .filter_map(|r| {
            Some((
                r["rel-rmse-noise-free"].as_f64()?,
                r["wall-time-s"].as_f64()?,
            ))
        })
        .filter(|(e, t)| *e > 0.0 && *t > 0.0)
        .map(|(e, t)| e.ln() + 0.5 * t.ln())
        .collect();
    (!logs.is_empty()).then(|| (logs.iter().sum::<f64>() / logs.len() as f64).exp())
}

/// The path-tracing time for a row's noise-free error under the fit `a`: (a / e)²; for an unresolved row a lower
/// bound, the time whose error is the reference's noise.
fn pt_time(fit: Option<f64>, nf: &Value) -> String {
    let (Some(a), Some(e), Some(noise)) =
        (fit, nf["rel-rmse"].as_f64(), nf["reference-noise"].as_f64())
    else {
        return "—".into();
    };
    if nf["resolved"] == true {
        format!("{:.2}", (a / e).powi(2))
    } else {
        format!("> {:.2}", (a / noise).powi(2))
    }
}

/// A noise-free figure to four decimals, "unresolved" after it where it is below the reference's noise; "—"
/// where there is none.
fn noise_free_figure(nf: &Value) -> String {
    match (nf["rel-rmse"].as_f64(), nf["resolved"].as_bool()) {
        (Some(e), Some(true)) => format!("{e:.4}"),
        (Some(e), _) => format!("{e:.4} unresolved"),
        _ => "—".into(),
    }
}

/// The rows whose noise-free full-image error the references do not resolve, as "method budget s".
fn unresolved_rows(rows: &[Value]) -> Vec<String> {
    rows.iter()
        .filter(|r| r["noise-free"]["image"]["resolved"] != true)
        .map(|r| {
            format!(
                "{} {} s",
                r["method"].as_str().unwrap_or("?"),
                r["budget-s"]
            )
        })
        .collect()
}

/// Each term's reference noise (one reference's relative noise in that term), from the rows that have it.
fn reference_noise_per_term(rows: &[Value]) -> serde_json::Map<String, Value> {
    let mut noise = serde_json::Map::new();
    for r in rows {
        if let Some(terms) = r["noise-free"]["per-term"].as_object() {
            for (term, nf) in terms {
                if let Some(n) = nf["reference-noise"].as_f64() {
                    noise.entry(term.clone()).or_insert(json!(n));
                }
            }
        }
    }
    noise
}

/// The references' description: frames, seeds, time, and their own noise per term.
fn reference_section(out: &Path, rows: &[Value]) -> String {
    let metas: Vec<_> = ["reference", "reference2"]
        .iter()
        .filter_map(|n| crate::files::read_image_meta(&out.join(format!("renders/{n}.json"))).ok())
        .collect();
    let noise = rows
        .iter()
        .find_map(|r| r["noise-free"]["image"]["reference-noise"].as_f64());
    let per_term = reference_noise_per_term(rows);
    let mut md = String::from("\n## References\n\n");
    for m in &metas {
        md.push_str(&format!(
            "- path tracing, {} frames (seed {}), {:.1} s\n",
            m.frames, m.seed, m.wall_time_s
        ));
    }
    if let Some(n) = noise {
        let terms = per_term
            .iter()
            .map(|(t, v)| format!("{t} {:.4}", f(v)))
            .collect::<Vec<_>>()
            .join(", ");
        md.push_str(&format!(
            "\nEach reference's own relative noise (√(½ mean (R₁ − R₂)²) / mean R): full image {n:.4}; per term: {terms}.\n"
        ));
    }
    md
}

/// The terms whose bias the report gives per method: the ones the fast method estimates rather than shares with
/// the path tracer (the surface term is the same estimator in both).
const BIAS_TERMS: [&str; 4] = ["order1", "order2", "order3plus", "indirect"];

/// Per method at the largest budget and per term: the term's mean per channel and per region against the
/// reference's own image of that term, with the boundary model and sources each method used.
fn term_bias_section(out: &Path, rows: &[&Value]) -> String {
    let Ok(mut reference) = crate::files::read_image_meta(&out.join("renders/reference.json"))
    else {
        return String::new();
    };
    // Both references' means where there are two: half the noise of one.
    if let Ok(second) = crate::files::read_image_meta(&out.join("renders/reference2.json")) {
        for (term, t) in reference.terms.iter_mut() {
            if let Some(t2) = second.terms.get(term) {
                t.mean = 0.5 * (t.mean + t2.mean);
                t.mean_rgb = std::array::from_fn(|c| 0.5 * (t.mean_rgb[c] + t2.mean_rgb[c]));
            }
        }
    }
    let mut md = String::from(
        "\n## Bias by term, channel and region\n\nEach term's mean, method / the path-traced references' own images of that term (the mean of both), per channel over the image and per region (interior: the pixel's ray crosses ≥ 80 % of the longest chord; silhouette: ≤ 30 %), at the largest budget, with the boundary model and the sources each method used. The ratios include each render's noise (compare the term's relative RMSE). For order 3+, above 1 is light that the bounded medium loses through its boundary and the model keeps; the indirect term is the light between the planes and the medium.\n\n",
    );
    md.push_str(&missing_terms(rows, &reference.terms));
    let concave = rows.iter().any(|r| r["regions"]["concave"].is_object());
    if concave {
        md.push_str(&format!("The {CONCAVE_REGION}.\n\n"));
    }
    md.push_str(&format!(
        "| method | term | boundary model | sources | orders 1-2 / indirect | R | G | B | interior | silhouette |{}\n|---|---|---|---|---|---|---|---|---|---|{}\n",
        if concave { " concave |" } else { "" },
        if concave { "---|" } else { "" },
    ));
    for r in rows.iter().filter(|r| r["method"] != "pt") {
        for term in BIAS_TERMS {
            let (Some(rgb), Some(ref_rgb)) = (
                r["terms"][term]["mean-rgb"].as_array(),
                reference.terms.get(term).map(|t| t.mean_rgb),
            ) else {
                continue;
            };
            let ratio = |c: usize| f(&rgb[c]) / ref_rgb[c];
            let g = &r["regions"];
            md.push_str(&format!(
                "| {} | {term} | {} | {} | {} / {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |{}\n",
                r["method"].as_str().unwrap_or("?"),
                r["ms-boundary"].as_str().unwrap_or("-"),
                r["ms-sources"].as_str().unwrap_or("-"),
                r["low-orders"].as_str().unwrap_or("-"),
                r["indirect"].as_str().unwrap_or("-"),
                ratio(0),
                ratio(1),
                ratio(2),
                f(&g["interior"][term]["ratio"]),
                f(&g["silhouette"][term]["ratio"]),
                if concave {
                    format!(" {:.3} |", f(&g["concave"][term]["ratio"]))
                } else {
                    String::new()
                },
            ));
        }
    }
    md
}

/// For each method that leaves a term of the reference out (paper+network: the indirect term, as the paper
/// does): which terms, and their share of the reference image (sum over channels). Empty when every method
/// computes every term.
fn missing_terms(
    rows: &[&Value],
    reference: &std::collections::BTreeMap<String, msnet_artifacts::sidecar::TermRecord>,
) -> String {
    let total: f64 = reference
        .values()
        .map(|t| t.mean_rgb.iter().sum::<f64>())
        .sum();
    let mut lines = String::new();
    for r in rows.iter().filter(|r| r["method"] != "pt") {
        let missing: Vec<String> = reference
            .iter()
            .filter(|(term, _)| !r["terms"][term.as_str()].is_object())
            .map(|(term, t)| {
                let share = t.mean_rgb.iter().sum::<f64>() / total;
                format!("{term} ({:.1} % of the reference image)", 100.0 * share)
            })
            .collect();
        if !missing.is_empty() && total > 0.0 {
            lines.push_str(&format!(
                "- {} does not compute: {}\n",
                r["method"].as_str().unwrap_or("?"),
                missing.join(", ")
            ));
        }
    }
    if lines.is_empty() {
        lines
    } else {
        format!("Terms left out (they count in the full-image error):\n\n{lines}\n")
    }
}

/// The boundary model's calibrated constants (from weights.json, a copy of table.json's), as one report line.
fn boundary_calibration_line(c: &msnet_artifacts::sidecar::BoundaryCalibrationRecord) -> String {
    let three = |v: [f64; 3], digits: usize| {
        v.iter()
            .map(|x| format!("{x:.digits$}"))
            .collect::<Vec<_>>()
            .join(" / ")
    };
    let mut line = format!(
        "- boundary calibration: k = {} (R / G / B; z_b = k / sigma_t'), exact order 3+ exitance matched {}",
        three(c.k, 3),
        three(c.reference_exitance, 4)
    );
    if let Some(e) = c.exit_position_error {
        line.push_str(&format!(
            "; on the scene's sphere: tilt blend {}, exit-position error (RMS ln model/exact) {} against {} for the tilted plane alone",
            three(c.tilt_blend, 3),
            three(e.map(|p| p[0]), 3),
            three(e.map(|p| p[1]), 3)
        ));
    }
    if let Some(p) = &c.extrapolation_profile {
        line.push_str(&format!("; extrapolation profile {p}"));
    }
    if let (Some(cos), Some(scale)) = (&c.incidence_cosines, &c.incidence_scale) {
        let row = |v: &Vec<f64>| {
            v.iter()
                .map(|x| format!("{x:.3}"))
                .collect::<Vec<_>>()
                .join(" / ")
        };
        line.push_str(&format!(
            "; k at incidence cosines {} over k: R {}, G {}, B {}",
            row(cos),
            row(&scale[0]),
            row(&scale[1]),
            row(&scale[2])
        ));
    }
    line.push('\n');
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(method: &str, seconds: f64, noise_free: f64, noise: f64) -> Value {
        let nf = json!({"rel-rmse": noise_free, "reference-noise": noise, "resolved": noise_free >= noise});
        json!({"method": method, "wall-time-s": seconds, "rel-rmse-noise-free": noise_free,
               "resolved": noise_free >= noise, "noise-free": {"image": nf}})
    }

    /// Path tracing's noise-free rows on e = 0.2/√t give back a = 0.2, so a method's row reads off the time path
    /// tracing needs for its error; an unresolved path-tracing row does not enter the fit, and an unresolved row
    /// reads as a lower bound.
    #[test]
    fn pt_time_reads_the_path_tracers_noise_free_curve() {
        let noise = 0.01;
        let rows = [
            row("pt", 1.0, 0.2, noise),
            row("pt", 4.0, 0.1, noise),
            row("pt", 400.0, 0.005, noise),
            row("vrl+network", 4.0, 0.05, noise),
        ];
        let a = path_tracer_fit(&rows).unwrap();
        assert!((a - 0.2).abs() < 1e-12, "{a}");
        assert_eq!(pt_time(Some(a), &rows[3]["noise-free"]["image"]), "16.00");
        let unresolved = row("vrl+table", 4.0, 0.004, noise);
        assert_eq!(
            pt_time(Some(a), &unresolved["noise-free"]["image"]),
            "> 400.00"
        );
        assert_eq!(
            noise_free_figure(&unresolved["noise-free"]["image"]),
            "0.0040 unresolved"
        );
        assert_eq!(unresolved_rows(&[rows[3].clone(), unresolved]).len(), 1);
    }

    /// A method without the indirect term is listed with that term's share of the reference; one that computes
    /// every term is not, and the path tracer is never.
    #[test]
    fn missing_terms_names_the_left_out_term_and_its_share() {
        let term = |m: f64| msnet_artifacts::sidecar::TermRecord {
            block_frames: None,
            file: None,
            variance_file: None,
            wall_time_s: None,
            mean: m,
            mean_rgb: [m; 3],
        };
        let reference = [("order1", 0.3), ("order3plus", 0.5), ("indirect", 0.2)]
            .map(|(k, m)| (k.to_string(), term(m)))
            .into_iter()
            .collect();
        let paper = json!({"method": "paper+network", "terms": {"order1": {}, "order3plus": {}}});
        let fast = json!({"method": "vrl+network", "terms": {"order1": {}, "order3plus": {}, "indirect": {}}});
        let pt = json!({"method": "pt", "terms": {}});
        let text = missing_terms(&[&paper, &fast, &pt], &reference);
        assert!(
            text.contains(
                "- paper+network does not compute: indirect (20.0 % of the reference image)"
            ),
            "{text}"
        );
        assert!(
            !text.contains("vrl+network") && !text.contains("- pt"),
            "{text}"
        );
        assert_eq!(missing_terms(&[&fast, &pt], &reference), "");
    }
}
