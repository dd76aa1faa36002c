//! error_vs_time.svg: the error-against-run-time curves of a pipeline run (DESIGN.md §7), drawn with plotters.

use std::collections::BTreeMap;

use anyhow::Result;
use plotters::prelude::*;
use serde_json::Value;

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

/// One point of a method's curve.
struct Point {
    seconds: f64,
    /// Against the truth, without the references' noise (DESIGN.md §7); floored for the log axis.
    noise_free: f64,
    /// Against the first reference.
    raw: f64,
    resolved: bool,
}

/// A log-log plot of relative RMSE against wall time, one colour per method, a marker per budget: solid, the
/// error against the truth without the references' noise (an open marker where it is not resolved); dotted, the
/// raw error against the first reference; a black dashed line at the references' own noise.
pub fn svg_plot(rows: &[Value], reference_noise: Option<f64>) -> Result<String> {
    let mut methods: BTreeMap<String, Vec<Point>> = BTreeMap::new();
    for r in rows {
        let (Some(name), Some(seconds), Some(raw)) = (
            r["method"].as_str(),
            r["wall-time-s"].as_f64(),
            r["rel-rmse"].as_f64(),
        ) else {
            continue;
        };
        methods.entry(name.to_string()).or_default().push(Point {
            seconds: seconds.max(1e-3),
            noise_free: r["rel-rmse-noise-free"].as_f64().unwrap_or(raw).max(1e-6),
            raw: raw.max(1e-6),
            resolved: r["resolved"].as_bool().unwrap_or(false),
        });
    }
    let all = || methods.values().flatten();
    let (x0, x1) = decade_range(all().map(|p| p.seconds));
    let (y0, y1) = decade_range(
        all()
            .flat_map(|p| [p.noise_free, p.raw])
            .chain(reference_noise),
    );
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
            .x_desc("wall time (s); solid: against the truth (noise-free), dotted: against the reference")
            .y_desc("relative RMSE")
            .x_label_formatter(&|v| format!("{v}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(|e| plot_error(&e))?;
        for (i, (name, points)) in methods.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            chart
                .draw_series(LineSeries::new(
                    points.iter().map(|p| (p.seconds, p.noise_free)),
                    color.stroke_width(2),
                ))
                .map_err(|e| plot_error(&e))?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(points.iter().map(|p| {
                    let style = if p.resolved {
                        color.filled()
                    } else {
                        color.stroke_width(1)
                    };
                    Circle::new((p.seconds, p.noise_free), 3, style)
                }))
                .map_err(|e| plot_error(&e))?;
            chart
                .draw_series(DashedLineSeries::new(
                    points.iter().map(|p| (p.seconds, p.raw)),
                    2,
                    3,
                    color.stroke_width(1),
                ))
                .map_err(|e| plot_error(&e))?;
        }
        if let Some(noise) = reference_noise.filter(|n| *n > 0.0) {
            chart
                .draw_series(DashedLineSeries::new(
                    [(x0, noise), (x1, noise)],
                    8,
                    4,
                    BLACK.stroke_width(1),
                ))
                .map_err(|e| plot_error(&e))?
                .label("reference noise")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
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
