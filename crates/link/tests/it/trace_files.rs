//! Trace files on disk: the shipped examples, the file checks and a recording round trip.

use std::path::{Path, PathBuf};

use ppc_link::{DelayRow, DelaysWriter, Direction, Impairment, LinkParams, Trace, TraceError};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/traces")
        .join(name)
}

#[test]
fn test_fixtures_read_with_the_documented_semantics() {
    let t = Trace::from_file(&data("table.csv"), Direction::Input).unwrap();
    assert_eq!((t.len(), t.lost_count(), t.span()), (5, 0, (0.0, 2.0)));
    assert!((t.sample(0.75).delay - 0.020).abs() < 1e-15);
    assert!((t.sample(1.25).delay - 0.0195).abs() < 1e-15);
    let s = Trace::from_file(&data("delays.csv"), Direction::State).unwrap();
    assert_eq!((s.len(), s.lost_count(), s.span()), (4, 1, (0.0, 0.003)));
    // Delivered delays 8, 10, (lost), 6 ms at 0, 1, 3 ms: at 2 ms, (10 + 6) / 2.
    assert!((s.sample(0.002).delay - 0.008).abs() < 1e-12);
    assert!(s.sample(0.002).lost && !s.sample(0.0026).lost);
    let i = Trace::from_file(&data("delays.csv"), Direction::Input).unwrap();
    assert_eq!((i.len(), i.lost_count()), (4, 1));
    assert!(i.sample(0.0012).lost);
    assert!((i.sample(0.0012).delay - 0.005).abs() < 1e-12);
}

#[test]
fn shipped_examples_read() {
    let t = Trace::from_file(&shipped("example-table.csv"), Direction::State).unwrap();
    assert_eq!(t.len(), 101);
    assert_eq!(t.lost_count(), 0);
    let (a, b) = t.span();
    assert!(a == 0.0 && (b - 2.0).abs() < 1e-12);
    for dir in Direction::ALL {
        let r = Trace::from_file(&shipped("example-delays.csv"), dir).unwrap();
        assert_eq!(r.len(), 200);
        assert!(
            r.lost_count() > 0 && r.lost_count() < 100,
            "{dir}: {}",
            r.lost_count()
        );
    }
    // And they drive an impairment.
    let p = LinkParams {
        trace: Some(shipped("example-delays.csv")),
        ..LinkParams::default()
    };
    let mut link = Impairment::new(&p, 1, Direction::State).unwrap();
    let d: Vec<_> = (0..200)
        .map(|k| link.decide(k as f64 * 1e-3, 100))
        .collect();
    assert!(d.iter().filter(|d| !d.lost).all(|d| d.delay >= 0.008));
}

#[test]
fn refuses_devices_directories_and_large_files() {
    let e = Trace::from_file(Path::new("/dev/null"), Direction::State).unwrap_err();
    assert!(
        matches!(
            e,
            TraceError::NotRegular {
                kind: "character device",
                ..
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string()
            .starts_with("/dev/null: is a character device, not a regular file")
    );
    let dir = tempfile::tempdir().unwrap();
    let e = Trace::from_file(dir.path(), Direction::State).unwrap_err();
    assert!(
        matches!(
            e,
            TraceError::NotRegular {
                kind: "directory",
                ..
            }
        ),
        "{e}"
    );
    let e = Trace::from_file_with_limit(&data("table.csv"), Direction::State, 20).unwrap_err();
    assert!(matches!(e, TraceError::TooLarge { limit: 20, .. }), "{e}");
    let e = Trace::from_file(&dir.path().join("missing.csv"), Direction::State).unwrap_err();
    assert!(
        matches!(e, TraceError::Io { .. }) && e.to_string().contains("missing.csv"),
        "{e}"
    );
}

#[cfg(unix)]
#[test]
fn refuses_a_fifo_without_blocking() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.csv");
    ppc_testkit::mkfifo(&fifo).unwrap();
    let e = Trace::from_file(&fifo, Direction::State).unwrap_err();
    assert!(
        matches!(e, TraceError::NotRegular { kind: "FIFO", .. }),
        "{e}"
    );
}

#[test]
fn a_written_recording_reads_back_through_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("delays.csv");
    let mut w = DelaysWriter::new(std::fs::File::create(&path).unwrap()).unwrap();
    let mut expected = Vec::new();
    for k in 0..50u64 {
        let sent = k as f64 * 0.001;
        let arrived = (k % 7 != 3).then(|| sent + 0.004 + (k as f64).sin().abs() * 1e-3);
        w.write(&DelayRow {
            direction: Direction::State,
            seq: k + 1,
            sent,
            arrived,
        })
        .unwrap();
        expected.push((sent, arrived.map(|a| a - sent)));
    }
    w.finish().unwrap();
    let t = Trace::from_file(&path, Direction::State).unwrap();
    assert_eq!(
        t,
        Trace::from_rows(&expected)
            .unwrap_or_else(|e| panic!("{e}"))
            .clone()
    );
    for (sent, d) in &expected {
        let s = t.sample(*sent);
        assert_eq!(s.lost, d.is_none());
        if let Some(d) = d {
            assert_eq!(s.delay, *d);
        }
    }
}
