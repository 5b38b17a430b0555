//! `ppc reproduce`: every figure and table of the paper, with the report.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use ppc_reproduce::{Options, ReproduceError};

use crate::Failure;

/// The local manifest, used when it exists in the working directory.
const LOCAL_MANIFEST: &str = "scenarios/paper/reproduce.toml";

/// Arguments of `ppc reproduce`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Output directory.
    #[arg(long, default_value = "runs/reproduce")]
    out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Shorten every run to 2 s (a quick look; the numbers are then not the paper's).
    #[arg(long)]
    quick: bool,
    /// Write into an output directory that holds other files.
    #[arg(long)]
    force: bool,
    /// The manifest of runs [default: scenarios/paper/reproduce.toml if it exists here, else
    /// the paper's files built into ppc].
    #[arg(long)]
    manifest: Option<PathBuf>,
}

pub(crate) fn reproduce(args: &Args) -> Result<(), Failure> {
    // The built-in copy is extracted into a temporary directory removed on return.
    let mut builtin: Option<TempDir> = None;
    let (manifest, label) = match &args.manifest {
        Some(m) => (m.clone(), None),
        None if Path::new(LOCAL_MANIFEST).is_file() => (PathBuf::from(LOCAL_MANIFEST), None),
        None => {
            let dir = TempDir::new().map_err(|e| {
                Failure::internal(format!("cannot extract the built-in scenario files: {e}"))
            })?;
            let m = ppc_reproduce::embedded::extract(&dir.0).map_err(|e| {
                Failure::internal(format!("cannot extract the built-in scenario files: {e}"))
            })?;
            builtin = Some(dir);
            eprintln!(
                "no {LOCAL_MANIFEST} here: using the paper's scenario files built into ppc {} (pass --manifest to use your own)",
                env!("CARGO_PKG_VERSION")
            );
            (
                m,
                Some(format!(
                    "{LOCAL_MANIFEST} as built into ppc {}",
                    env!("CARGO_PKG_VERSION")
                )),
            )
        }
    };
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = cancel.clone();
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    let mut opts = Options::new(manifest, args.out.clone());
    opts.jobs = args.jobs;
    opts.quick = args.quick;
    opts.force = args.force;
    opts.cancel = Some(cancel);
    opts.manifest_label = label;
    let started = Instant::now();
    let summary = ppc_reproduce::reproduce(&opts);
    drop(builtin);
    let summary = summary.map_err(|e| match e {
        ReproduceError::Input(m) => Failure::input(m),
        ReproduceError::Internal(m) => Failure::internal(m),
        ReproduceError::Interrupted => Failure {
            code: 130,
            message: e.to_string(),
        },
    })?;
    for note in &summary.notes {
        eprintln!("note: {note}");
    }
    println!(
        "reproduced the paper: {} runs in {:.1} s{}",
        summary.runs,
        started.elapsed().as_secs_f64(),
        if args.quick {
            " (--quick: 2 s horizon)"
        } else {
            ""
        }
    );
    println!("\nTable 2 (RMSE)");
    print_table(&summary.table2);
    println!(
        "\nlargest stable sampling period: {} (paper: unstable from 0.008 s)",
        summary
            .largest_stable_period
            .map(|v| format!("{v} s"))
            .unwrap_or_else(|| "none".into())
    );
    println!(
        "\ndifferences from the paper ({}):",
        summary.differences.len()
    );
    for d in &summary.differences {
        println!("  - {}", d.what);
    }
    let phases: Vec<String> = summary
        .timings
        .iter()
        .map(|(n, t)| format!("{n} {t:.1} s"))
        .collect();
    println!("\ntime: {}", phases.join(", "));
    println!(
        "wrote {} files; open {}",
        summary.files.len(),
        args.out.join("report.html").display()
    );
    Ok(())
}

fn print_table(t: &ppc_reproduce::tables::TextTable) {
    let widths: Vec<usize> = (0..t.header.len())
        .map(|j| {
            t.rows
                .iter()
                .map(|r| r[j].chars().count())
                .chain([t.header[j].chars().count()])
                .max()
                .unwrap_or(0)
                .min(40)
        })
        .collect();
    let line = |cells: &[String]| {
        cells
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{c:<w$}", w = w))
            .collect::<Vec<_>>()
            .join("  ")
    };
    println!("{}", line(&t.header));
    for r in &t.rows {
        println!("{}", line(r));
    }
}

/// A uniquely named directory under the system's temporary directory, removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> std::io::Result<TempDir> {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.subsec_nanos())
            .unwrap_or(0);
        let dir = std::env::temp_dir().join(format!("ppc-paper-{}-{nanos}", std::process::id()));
        std::fs::create_dir(&dir)?;
        Ok(TempDir(dir))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
