//! The pipeline's command line (`cargo xtask pipeline`'s flags) and its quality levels: what each level asks of
//! the stages (grid, the table's work, training steps, image size, reference, budgets).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};

use crate::files::workspace_root;

/// How many photons the table gets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TableWork {
    Photons(u64),
    /// As many photons as this many scattering events take (msnet-precompute --events): one budget for media
    /// whose walks differ in length.
    Events(f64),
}

pub struct Quality {
    pub grid: &'static str,
    pub table: TableWork,
    /// msnet-train's --iterations (`None`: its own choice, 40 000 steps of 256 cells, or of 1024 on far tables,
    /// `msnet_train::far_regime`).
    pub iterations: Option<usize>,
    pub size: u32,
    pub reference_spp: usize,
    /// Wall-time budgets of the error-against-time series, seconds.
    pub seconds: &'static [f64],
    /// Frames of each order-3+ gate render (the report's compressed-against-full-table figures; the CI gate
    /// runs the quick quality's).
    pub gate_spp: usize,
}

pub fn quality(name: &str) -> Result<Quality> {
    Ok(match name {
        "quick" => Quality {
            grid: "16x24x8x4",
            table: TableWork::Photons(4_000),
            // 2400 steps of 256 cells: the 600 × 1024 of the quick pipeline before the smaller default batch.
            iterations: Some(2400),
            size: 32,
            reference_spp: 1024,
            seconds: &[0.25, 1.0],
            gate_spp: 32,
        },
        "default" => Quality {
            grid: "32x50x16x8",
            // The table's noise is the fast method's floor: on the thick sphere in whole milk two tables of
            // 40 000 photons render order 3+ 0.049 apart and the fast method's order 3+ was 0.088 from the path
            // tracer's at 16 s; with 400 000 (0.016 apart) 0.061, and vrl+table's 16 s image matched 29 s of path
            // tracing instead of 20 s (`cargo xtask pipeline --photons 40000`, and `400000`). A budget of events
            // rather than photons: 5e8 is ~360 000 photons of whole milk (50 s) but ~58 000 of lowfat milk,
            // whose walks are six times longer and whose render did not gain from 400 000 (5.6 minutes;
            // `--material lowfatmilk --photons 400000`).
            table: TableWork::Events(5e8),
            iterations: None,
            size: 64,
            // Two references of 49 152 frames each (five to nine minutes each on 2 cores): each one's own noise
            // about 0.007 on the default scene, below the best row's noise-free error (VRL + networks with the
            // Sobol sampler at 16 s, about 0.011), so every row of the default report is resolved (DESIGN.md §7).
            // 12 288 frames (0.013) left that row unresolved, as 4 096 (0.022) had left the 16-s rows before it.
            reference_spp: 49_152,
            seconds: &[1.0, 4.0, 16.0],
            // At 64 frames the report's figure was mostly the renders' noise: lowfat milk's networks 0.0325 from
            // the full table's render on render seeds 7 and 8, of which 0.0262 noise and 0.0192 the networks'
            // own (the two seeds' noise-free estimate, docs/measurements/noise-free-rmse.py); at 512 frames
            // 0.0214 / 0.0213, the noise 0.0094 and the same 0.0192 (whole milk: 0.0240 and 0.0168, its
            // networks' own 0.0157 at both). 512 frames of order 3+ at 64^2 take 1-2 s a render.
            gate_spp: 512,
        },
        "paper" => Quality {
            grid: "64x100x32x16",
            table: TableWork::Photons(50_000),
            iterations: None,
            size: 128,
            reference_spp: 8192,
            seconds: &[1.0, 4.0, 16.0, 64.0],
            gate_spp: 512,
        },
        other => bail!("--quality {other}: expected quick, default or paper"),
    })
}

#[derive(Debug, Clone)]
pub struct Options {
    /// None: the scene's own medium (the embedded scene's is whole milk).
    pub material: Option<String>,
    pub scene: Option<PathBuf>,
    pub quality: String,
    pub out: PathBuf,
    pub seconds: Option<Vec<f64>>,
    pub size: Option<u32>,
    /// The table's photons instead of the quality's work.
    pub photons: Option<u64>,
    /// The table's grid (RHOxZxTHETAxPHI) instead of the quality's.
    pub grid: Option<String>,
    pub reference_spp: Option<usize>,
    /// Render the reference for this long instead of a sample count.
    pub reference_seconds: Option<f64>,
}

impl Options {
    pub fn with_out(out: PathBuf) -> Self {
        Self {
            material: None,
            scene: None,
            quality: "default".into(),
            out,
            seconds: None,
            size: None,
            photons: None,
            grid: None,
            reference_spp: None,
            reference_seconds: None,
        }
    }

    /// Parse the command line; `None` when it asked for help.
    pub fn parse(args: &[String]) -> Result<Option<Self>> {
        let mut o = Self::with_out(workspace_root().join("out/pipeline"));
        let mut it = args.iter();
        while let Some(a) = it.next() {
            let mut value = || {
                it.next()
                    .cloned()
                    .with_context(|| format!("{a} needs a value"))
            };
            match a.as_str() {
                "--material" => o.material = Some(value()?),
                "--scene" => o.scene = Some(PathBuf::from(value()?)),
                "--quality" => o.quality = value()?,
                "--out" => o.out = PathBuf::from(value()?),
                "--seconds" => {
                    let v = value()?;
                    let list = v
                        .split(',')
                        .map(|s| s.trim().parse::<f64>())
                        .collect::<Result<Vec<_>, _>>()
                        .ok()
                        .filter(|l| !l.is_empty() && l.iter().all(|s| *s > 0.0 && s.is_finite()))
                        .with_context(|| {
                            format!("--seconds {v:?}: expected positive numbers, e.g. 1,4,16,64")
                        })?;
                    o.seconds = Some(list);
                }
                "--size" => {
                    let v = value()?;
                    o.size = Some(
                        v.parse()
                            .ok()
                            .filter(|n| (1..=4096).contains(n))
                            .with_context(|| format!("--size {v:?}: expected 1..4096 pixels"))?,
                    );
                }
                "--photons" => {
                    let v = value()?;
                    o.photons = Some(v.parse().ok().filter(|n| *n > 0).with_context(|| {
                        format!("--photons {v:?}: expected a positive integer")
                    })?);
                }
                "--grid" => {
                    let v = value()?;
                    let sizes: Option<Vec<u32>> = v
                        .split('x')
                        .map(|n| n.parse().ok().filter(|n| *n > 0))
                        .collect();
                    if sizes.is_none_or(|s| s.len() != 4) {
                        bail!(
                            "--grid {v:?}: expected four positive sizes RHOxZxTHETAxPHI, e.g. 64x100x32x16"
                        );
                    }
                    o.grid = Some(v);
                }
                "--reference-spp" => {
                    let v = value()?;
                    o.reference_spp =
                        Some(v.parse().ok().filter(|n| *n > 0).with_context(|| {
                            format!("--reference-spp {v:?}: expected a positive integer")
                        })?);
                }
                "--reference-seconds" => {
                    let v = value()?;
                    o.reference_seconds = Some(
                        v.parse()
                            .ok()
                            .filter(|s: &f64| *s > 0.0 && s.is_finite())
                            .with_context(|| {
                                format!("--reference-seconds {v:?}: expected a positive number")
                            })?,
                    );
                }
                "-h" | "--help" => {
                    println!("{}", crate::HELP);
                    return Ok(None);
                }
                other => bail!("unknown flag {other:?}\n\n{}", crate::HELP),
            }
        }
        Ok(Some(o))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<Option<Options>> {
        Options::parse(&args.iter().map(|s| s.to_string()).collect::<Vec<_>>())
    }

    #[test]
    fn photons_override_the_quality_and_must_be_positive() {
        let o = parse(&["--photons", "400000"]).unwrap().unwrap();
        assert_eq!(o.photons, Some(400_000));
        assert_eq!(parse(&[]).unwrap().unwrap().photons, None);
        for bad in ["0", "-5", "many"] {
            let e = parse(&["--photons", bad]).unwrap_err().to_string();
            assert!(e.contains("--photons"), "{e}");
        }
    }

    #[test]
    fn grid_overrides_the_quality_and_needs_four_sizes() {
        let o = parse(&["--grid", "64x100x32x16"]).unwrap().unwrap();
        assert_eq!(o.grid.as_deref(), Some("64x100x32x16"));
        assert_eq!(parse(&[]).unwrap().unwrap().grid, None);
        for bad in [
            "64x100x32",
            "64x100x32x16x2",
            "64x0x32x16",
            "64xbigx32x16",
            "",
        ] {
            let e = parse(&["--grid", bad]).unwrap_err().to_string();
            assert!(e.contains("--grid"), "{bad}: {e}");
        }
    }
}
