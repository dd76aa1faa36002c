//! report.md, report.json and error_vs_time.svg of a pipeline run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Result;
use plotters::prelude::*;
use serde_json::{Value, json};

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
        let photons = crate::pipeline::read_typed::<msnet_artifacts::sidecar::TableMeta>(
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
            let meta = crate::pipeline::read_image_meta(p)?;
            md.push_str(&format!(
                "| {name} | {:.4} |\n",
                meta.rel_rmse_vs_compare.unwrap_or(f64::NAN)
            ));
        }
    }

    let pt_fit = path_tracer_fit(i.rows);
    md.push_str("\n## Error against run time\n\nRelative RMSE after equal wall-time budgets against the long path-traced reference: against its full image (every term, the light between the planes and the medium included), and against the sum of its images of the terms the method computes (the same for every method but paper+network, which leaves out the indirect term as the paper does). The order-3+ and indirect columns are each term alone against the reference's image of it (noise and bias of the term's estimator). *PT time for this error*: the wall time path tracing needs for the same full-image error, from the fit e = a/√t to the path tracer's rows (a speed-up above the budget means the method is ahead).\n\n| method | budget (s) | frames | wall time (s) | rel. RMSE | rel. RMSE, same terms | order 3+ rel. RMSE | indirect rel. RMSE | PT time for this error (s) | per-term times (s) |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for row in i.rows {
        let terms = row["terms"]
            .as_object()
            .map(|t| {
                t.iter()
                    .filter(|(_, v)| v["wall-time-s"].is_number())
                    .map(|(k, v)| format!("{k} {:.2}", f(&v["wall-time-s"])))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default();
        let equal = pt_fit.map_or(f64::NAN, |a| (a / f(&row["rel-rmse"])).powi(2));
        md.push_str(&format!(
            "| {} | {} | {} | {:.2} | {:.4} | {:.4} | {} | {} | {:.2} | {terms} |\n",
            row["method"].as_str().unwrap_or("?"),
            row["budget-s"],
            row["frames"],
            f(&row["wall-time-s"]),
            f(&row["rel-rmse"]),
            f(&row["rel-rmse-same-terms"]),
            figure(&row["rel-rmse-per-term"]["order3plus"]),
            figure(&row["rel-rmse-per-term"]["indirect"]),
            equal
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
            " rel. RMSE {:.4} ({:.4} on its own terms), {} frames |",
            f(&r["rel-rmse"]),
            f(&r["rel-rmse-same-terms"]),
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
        md.push_str("\n## Order 3+ against the path tracer's 3+, by region\n\nMean of the term over the region's pixels, fast method / path-traced reference (interior: the pixel's ray crosses ≥ 80 % of the longest chord; silhouette: ≤ 30 %). Above 1: the infinite-medium approximation adds light that a bounded medium loses through its boundary.\n\n| method | interior ratio | silhouette ratio | whole image, all terms: interior | silhouette |\n|---|---|---|---|---|\n");
        for r in with_regions {
            let g = &r["regions"];
            md.push_str(&format!(
                "| {} | {:.3} | {:.3} | {:.3} | {:.3} |\n",
                r["method"].as_str().unwrap_or("?"),
                f(&g["interior"]["order3plus"]["ratio"]),
                f(&g["silhouette"]["order3plus"]["ratio"]),
                f(&g["interior"]["total"]["ratio"]),
                f(&g["silhouette"]["total"]["ratio"])
            ));
        }
    }
    md.push_str(&term_bias_section(i.out, &at_largest));
    std::fs::write(i.out.join("report.md"), md)?;
    std::fs::write(
        i.out.join("report.json"),
        serde_json::to_string_pretty(&json!({
            "material": i.material, "quality": i.quality, "plan": i.plan, "estimate": i.estimate,
            "precompute-s": i.precompute_s, "train-s": i.train_s, "table-bytes": table_bytes,
            "weights-bytes": weights_bytes, "weights": weights_meta, "error-vs-time": i.rows}))?,
    )?;
    std::fs::write(i.out.join("error_vs_time.svg"), svg_plot(i.rows)?)?;
    Ok(())
}

/// The path tracer's error model e = a/√t fitted to its rows (least squares in log space), or `None` without rows.
fn path_tracer_fit(rows: &[Value]) -> Option<f64> {
    let logs: Vec<f64> = rows
        .iter()
        .filter(|r| r["method"] == "pt")
        .filter_map(|r| Some((r["rel-rmse"].as_f64()?, r["wall-time-s"].as_f64()?)))
        .filter(|(e, t)| *e > 0.0 && *t > 0.0)
        .map(|(e, t)| e.ln() + 0.5 * t.ln())
        .collect();
    (!logs.is_empty()).then(|| (logs.iter().sum::<f64>() / logs.len() as f64).exp())
}

/// The terms whose bias the report gives per method: the ones the fast method estimates rather than shares with
/// the path tracer (the surface term is the same estimator in both).
const BIAS_TERMS: [&str; 4] = ["order1", "order2", "order3plus", "indirect"];

/// Per method at the largest budget and per term: the term's mean per channel and per region against the
/// reference's own image of that term, with the boundary model and sources each method used.
fn term_bias_section(out: &Path, rows: &[&Value]) -> String {
    let Ok(reference) = crate::pipeline::read_image_meta(&out.join("renders/reference.json"))
    else {
        return String::new();
    };
    let mut md = String::from(
        "\n## Bias by term, channel and region\n\nEach term's mean, method / path-traced reference's own image of that term, per channel over the image and per region (interior: the pixel's ray crosses ≥ 80 % of the longest chord; silhouette: ≤ 30 %), at the largest budget, with the boundary model and the sources each method used. The ratios include each render's noise (compare the term's relative RMSE). For order 3+, above 1 is light that the bounded medium loses through its boundary and the model keeps; the indirect term is the light between the planes and the medium.\n\n",
    );
    md.push_str(&missing_terms(rows, &reference.terms));
    md.push_str("| method | term | boundary model | sources | orders 1-2 / indirect | R | G | B | interior | silhouette |\n|---|---|---|---|---|---|---|---|---|---|\n");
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
                "| {} | {term} | {} | {} | {} / {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |\n",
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

/// Whole decades [10^floor(min), 10^ceil(max)] covering positive values, at least one decade wide ([1, 10] when
/// there are none).
fn decade_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let logs: Vec<f64> = values.filter(|v| *v > 0.0).map(f64::log10).collect();
    let lo = logs.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = logs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() || !hi.is_finite() {
        return (1.0, 10.0);
    }
    (
        10f64.powf(lo.floor()),
        10f64.powf(hi.ceil().max(lo.floor() + 1.0)),
    )
}

/// One point of a method's curve: wall time, error against the full reference, error on its own terms.
type Point = (f64, f64, Option<f64>);

/// A log-log plot of relative RMSE against wall time with plotters, one colour per method, a marker per budget:
/// solid against the full reference, dashed against the reference's images of the method's own terms (drawn
/// only where they differ).
fn svg_plot(rows: &[Value]) -> Result<String> {
    let mut methods: BTreeMap<String, Vec<Point>> = BTreeMap::new();
    for r in rows {
        let (Some(name), Some(t), Some(e)) = (
            r["method"].as_str(),
            r["wall-time-s"].as_f64(),
            r["rel-rmse"].as_f64(),
        ) else {
            continue;
        };
        let same = r["rel-rmse-same-terms"].as_f64().map(|v| v.max(1e-6));
        methods
            .entry(name.to_string())
            .or_default()
            .push((t.max(1e-3), e.max(1e-6), same));
    }
    let all = || methods.values().flatten();
    let (x0, x1) = decade_range(all().map(|p| p.0));
    let (y0, y1) = decade_range(all().flat_map(|p| [Some(p.1), p.2]).flatten());
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 460)).into_drawing_area();
        let plot_error = |e: &dyn std::fmt::Display| anyhow::anyhow!("error_vs_time.svg: {e}");
        root.fill(&WHITE).map_err(|e| plot_error(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| plot_error(&e))?;
        chart
            .configure_mesh()
            .x_desc(
                "wall time (s); dashed: against the reference's images of the method's own terms",
            )
            .y_desc("relative RMSE")
            .x_label_formatter(&|v| format!("{v}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(|e| plot_error(&e))?;
        for (i, (name, points)) in methods.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            chart
                .draw_series(LineSeries::new(
                    points.iter().map(|p| (p.0, p.1)),
                    color.stroke_width(2),
                ))
                .map_err(|e| plot_error(&e))?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(
                    points
                        .iter()
                        .map(|p| Circle::new((p.0, p.1), 3, color.filled())),
                )
                .map_err(|e| plot_error(&e))?;
            let differs = points
                .iter()
                .any(|p| p.2.is_some_and(|v| (v / p.1 - 1.0).abs() > 1e-9));
            if differs {
                chart
                    .draw_series(DashedLineSeries::new(
                        points.iter().filter_map(|p| Some((p.0, p.2?))),
                        6,
                        4,
                        color.stroke_width(2),
                    ))
                    .map_err(|e| plot_error(&e))?;
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| plot_error(&e))?;
        root.present().map_err(|e| plot_error(&e))?;
    }
    Ok(svg)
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
