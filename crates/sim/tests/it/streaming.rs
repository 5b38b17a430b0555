//! The streamed trajectory: `run_into` writes the same bytes as the in-memory recorder, a
//! write error is an error (never a short file taken for a whole one), and a cancelled run
//! says so.

use crate::common;
use std::io::Write;
use std::sync::atomic::AtomicBool;

use ppc_sim::{CsvRecorder, RunIntoError, run_into, simulate, trajectory_csv};

#[test]
fn streamed_files_equal_the_in_memory_run_byte_for_byte() {
    for (name, sets) in [
        ("delay1", &["sim.t_end=0.5"][..]),
        ("delay3", &["sim.t_end=0.3", "sim.record_every=7"][..]),
        ("delay2", &["sim.t_end=0.2", "sim.control_period=0.005"][..]),
    ] {
        let cfg = common::load(name, sets);
        let tmp = tempfile::tempdir().unwrap();
        let streamed = run_into(tmp.path(), &cfg, &mut [], None).unwrap();
        let memory = simulate(&cfg).unwrap();
        let csv = std::fs::read_to_string(tmp.path().join("trajectory.csv")).unwrap();
        assert_eq!(csv, trajectory_csv(&memory.recorder), "{name} {sets:?}");
        assert_eq!(streamed.rows as usize, memory.recorder.rows());
        assert_eq!(streamed.rows, cfg.trajectory_rows());
        assert_eq!(streamed.metrics, memory.metrics);
        let m = std::fs::read_to_string(tmp.path().join("metrics.json")).unwrap();
        assert_eq!(
            m,
            serde_json::to_string_pretty(&memory.metrics).unwrap() + "\n"
        );
        // The size estimate bounds the real file.
        assert!((csv.len() as f64) <= cfg.trajectory_bytes(), "{name}");
    }
}

/// A writer that accepts `left` bytes, then fails like a full disk.
struct Full {
    left: usize,
}

impl Write for Full {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.left == 0 {
            return Err(std::io::Error::other("No space left on device"));
        }
        let n = buf.len().min(self.left);
        self.left -= n;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn a_full_disk_is_an_error_not_a_short_file() {
    let cfg = common::load("delay1", &["sim.t_end=0.1"]);
    let mut sim = ppc_sim::Simulator::new(&cfg).unwrap();
    let mut rec = CsvRecorder::new(cfg.dof(), 1, Full { left: 10_000 });
    sim.run(&mut [&mut rec], None).unwrap();
    let err = rec.finish().err().expect("the write error comes back");
    assert!(err.to_string().contains("No space left"), "{err}");
}

#[test]
fn a_cancelled_run_is_reported() {
    let cfg = common::load("delay1", &["sim.t_end=2"]);
    let tmp = tempfile::tempdir().unwrap();
    let cancel = AtomicBool::new(true);
    let e = run_into(tmp.path(), &cfg, &mut [], Some(&cancel)).unwrap_err();
    assert!(matches!(e, RunIntoError::Cancelled), "{e}");
    assert!(!tmp.path().join("metrics.json").exists());
}
