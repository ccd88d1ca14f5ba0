//! `srl-sweep compare A B`: sweep B against sweep A, cell by cell.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::report::{self, between};
use crate::sweep::SweepDir;
use crate::world::Worlds;

/// Arguments of `srl-sweep compare`.
#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// The reference sweep's directory (A).
    pub a: PathBuf,
    /// The sweep compared with it (B): differences are B − A.
    pub b: PathBuf,
    /// Where compare.md and compare.csv go (default reports/compare-A-vs-B/, by sweep name).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `srl-sweep compare`.
pub fn compare(args: &CompareArgs, worlds: &Worlds) -> Result<()> {
    let load = |path: &Path| -> Result<(report::ReportInputs, crate::sweep::lock::Lock)> {
        let dir = SweepDir::new(path);
        if !dir.spec_path().exists() {
            return Err(Error::Input(format!(
                "{}: no spec.toml; is this a sweep directory?",
                path.display()
            )));
        }
        let lock = dir.lock_shared(Duration::ZERO)?;
        Ok((report::load(&dir, worlds)?, lock))
    };
    let (a, _lock_a) = load(&args.a)?;
    let (b, _lock_b) = load(&args.b)?;
    let result = between::compare_sweeps(&a, &b)?;
    if result.rows.is_empty() {
        return Err(Error::Input(format!(
            "no cell of {} has the parameters of a cell of {}: nothing to compare",
            args.b.display(),
            args.a.display()
        )));
    }
    let out = args.out.clone().unwrap_or_else(|| {
        Path::new("reports").join(format!("compare-{}-vs-{}", result.names.0, result.names.1))
    });
    if SweepDir::new(&out).spec_path().exists() {
        return Err(Error::Input(format!(
            "--out {}: a sweep directory; write the comparison elsewhere",
            out.display()
        )));
    }
    std::fs::create_dir_all(&out)
        .map_err(|e| Error::io(format!("creating {}", out.display()), e))?;
    write_atomic(&out.join("compare.csv"), &between::csv(&result)?)?;
    write_atomic(
        &out.join("compare.md"),
        between::markdown(&result).as_bytes(),
    )?;
    eprintln!(
        "compared {} matched cells × metrics: {}",
        result.rows.len(),
        out.join("compare.md").display()
    );
    Ok(())
}
