//! Running the stage binaries: building them (or taking `MSNET_BIN_DIR`), and the stamp-keyed stage runner that
//! skips a stage whose binary, arguments and inputs are unchanged.

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use msnet_artifacts::{content_hash, file_hash};

use crate::files::workspace_root;

/// The stage binaries, by package.
pub const BINARIES: [(&str, &str); 4] = [
    ("msnet-table", "msnet-precompute"),
    ("msnet-train", "msnet-train"),
    ("msnet-weights", "msnet-weights"),
    ("msnet-render", "msnet-render"),
];

/// The stage binaries: `MSNET_BIN_DIR` if set (the tests use the binaries cargo test built), else built here.
pub fn bin_dir() -> Result<PathBuf> {
    if let Some(dir) = std::env::var_os("MSNET_BIN_DIR") {
        return Ok(PathBuf::from(dir));
    }
    println!("xtask: building the stage binaries (release) ...");
    let mut build = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    build
        .current_dir(workspace_root())
        .args(["build", "--release", "--quiet"]);
    for (pkg, _) in BINARIES {
        build.args(["-p", pkg]);
    }
    let status = build.status().context("cannot run cargo build")?;
    if !status.success() {
        bail!("building the stage binaries failed");
    }
    Ok(workspace_root().join("target/release"))
}

pub struct Runner {
    pub bin_dir: PathBuf,
    pub out: PathBuf,
    pub plan: Vec<(String, String)>,
}

impl Runner {
    /// Run a stage unless its stamp is current. The stamp hashes the binary, the command line, the content of
    /// `inputs` and `key`; it is written only after the stage succeeded, so a killed run leaves none.
    pub fn stage(
        &mut self,
        name: &str,
        binary: &str,
        args: &[String],
        inputs: &[PathBuf],
        key: &str,
        outputs: &[PathBuf],
    ) -> Result<bool> {
        let exe = self.bin_dir.join(binary);
        let mut stamp_key = format!("{binary} {args:?} {key} {}", file_hash(&exe)?);
        for i in inputs {
            stamp_key.push_str(&file_hash(i)?);
        }
        // Stage names hold spaces and '+'; their files do not.
        let file_name = name.replace([' ', '/', '+'], "_");
        let stamp_path = self.out.join(format!(".stamp-{file_name}"));
        let stamp = content_hash(stamp_key.as_bytes());
        if outputs.iter().all(|o| o.exists())
            && std::fs::read_to_string(&stamp_path).ok().as_deref() == Some(stamp.as_str())
        {
            println!("  {name:<28} up to date (cached)");
            self.plan.push((name.into(), "up to date (cached)".into()));
            return Ok(false);
        }
        println!("  {name:<28} run: {binary} {}", args.join(" "));
        let start = Instant::now();
        let log = self.out.join(format!("{file_name}.log"));
        let output = Command::new(&exe)
            .args(args)
            .output()
            .with_context(|| format!("stage {name}: cannot start {}", exe.display()))?;
        std::fs::write(
            &log,
            [output.stdout.as_slice(), output.stderr.as_slice()].concat(),
        )?;
        if !output.status.success() {
            bail!(
                "stage {name} failed ({}): {} {}\nlog: {}\n{}",
                output.status,
                exe.display(),
                args.join(" "),
                log.display(),
                String::from_utf8_lossy(&output.stderr)
            );
        }
        // Atomically: a run killed while writing it must not leave an empty stamp (the stage would run again).
        msnet_artifacts::io::write_atomic(&stamp_path, stamp.as_bytes())?;
        println!(
            "  {:<28} done in {:.1} s",
            "",
            start.elapsed().as_secs_f64()
        );
        self.plan.push((name.into(), "run".into()));
        Ok(true)
    }

    pub fn skip(&mut self, name: &str, why: &str) {
        println!("  {name:<28} skipped: {why}");
        self.plan.push((name.into(), format!("skipped: {why}")));
    }
}
