//! `cargo xtask`: the pipeline driver (DESIGN.md §1, §7, §9, §10).
//!
//! - `pipeline`: plans and runs the stage binaries for a material and scene, and writes the report;
//! - `gate`: the CI regression check of the compressed renders against the full table and a stored reference;
//! - `bless`: regenerates that stored reference (never edited by hand).
//!
//! It runs the binaries, not their libraries, so every stage stays usable alone; its own dependencies are few
//! (the contract crates: `msnet-artifacts` for the scene loader and content hashes, `msnet-medium` for the
//! presets) so that it compiles in seconds.

mod files;
mod gate;
mod options;
mod pipeline;
mod plan;
mod plot;
mod report;
mod runner;

use anyhow::Result;

const HELP: &str = "cargo xtask <task> [options]

Tasks:
  pipeline [--material NAME|FILE] [--scene FILE] [--quality quick|default|paper] [--out DIR]
           [--seconds LIST] [--size N] [--photons N] [--grid RxZxTxP]
           [--reference-spp N | --reference-seconds S]
      Plans and runs every stage for one material and scene: precompute the order >= 3 table, train the
      networks, render two independent path-traced references and, at equal wall-time budgets, path tracing, VRLs for all
      orders, VRL + full table, VRL + decoded networks and VRL + networks directly; then writes report.md, report.json and
      error_vs_time.svg. Stages a scene does not need are skipped (the plan says why); stages whose inputs are
      unchanged are not run again. Defaults: the embedded thick sphere of whole milk on its floor (fixtures/scenes/thick-sphere.json), --quality default,
      --out out/pipeline. --seconds 1,4,16,64 overrides the quality's time budgets, --size the image size,
      --photons the table's photons (default quality: as many as 5e8 scattering events take, about
      360 000 in whole milk, 58 000 in lowfat milk), --grid the table's grid RHOxZxTHETAxPHI (default
      quality 32x50x16x8, paper 64x100x32x16),
      --reference-spp each reference's samples per pixel (default quality 49152; --reference-seconds: each one's
      wall time instead). Every error is given raw, against the first reference, and noise-free, against the truth
      without the references' noise (DESIGN.md section 7); a row below the references' own noise is unresolved.
  gate [--out DIR]
      Runs the quick pipeline on the embedded scene and checks its compressed renders (decoded, network) against
      the full-table render, and the full-table render against fixtures/regression/quick-thick-sphere.json.
      Exits non-zero on a regression. Default --out: out/gate.
  bless [--out DIR]
      Regenerates fixtures/regression/quick-thick-sphere.json from independent, longer renders of the same
      quick pipeline. Run it when a change is meant to move the figures, and commit the file.

Environment: MSNET_BIN_DIR=DIR uses the stage binaries in DIR instead of building them (cargo build --release).";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result: Result<()> = match args.first().map(String::as_str) {
        Some("pipeline") => pipeline::Options::parse(&args[1..])
            .and_then(|o| o.map_or(Ok(()), |o| pipeline::run(&o).map(|_| ()))),
        Some("gate") => gate::gate(&args[1..]),
        Some("bless") => gate::bless(&args[1..]),
        Some("-h" | "--help") | None => {
            println!("{HELP}");
            Ok(())
        }
        Some(other) => Err(anyhow::anyhow!("unknown task {other:?}\n\n{HELP}")),
    };
    if let Err(e) = result {
        eprintln!("xtask: error: {e:#}");
        std::process::exit(1);
    }
}
