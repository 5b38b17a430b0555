//! CSV table reading and writing.

use std::fs;

use ppc_plot::{PlotError, Table};

#[test]
fn csv_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trajectory.csv");
    let t = vec![0.0, 0.1, 0.2, 0.30000000000000004];
    let q = vec![-0.0, 1e-300, f64::INFINITY, -1.2345678901234567e10];
    let odd = vec![f64::NAN, 0.5, -2.0, 1.0 / 3.0];
    let table = Table::from_columns(["t", "q_1", "odd, quoted \"name\""], vec![t, q, odd]).unwrap();
    table.write_csv(&path).unwrap();
    let back = Table::read_csv(&path).unwrap();
    assert_eq!(back.columns(), table.columns());
    assert_eq!(back.n_rows(), 4);
    assert_eq!(back.source(), Some(path.as_path()));
    for name in table.columns() {
        let a: Vec<u64> = table
            .column(name)
            .unwrap()
            .iter()
            .map(|v| v.to_bits())
            .collect();
        let b: Vec<u64> = back
            .column(name)
            .unwrap()
            .iter()
            .map(|v| v.to_bits())
            .collect();
        assert_eq!(a, b, "column {name}");
    }
    assert!(back.column("nope").is_none());
    // No temporary file left next to it.
    let names: Vec<_> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["trajectory.csv"]);
}

#[test]
fn reads_whitespace_and_empty_cells() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.csv");
    fs::write(&path, " t , q_1\n0, 1.5\n1e-3,\n").unwrap();
    let table = Table::read_csv(&path).unwrap();
    assert_eq!(table.columns(), ["t", "q_1"]);
    assert_eq!(table.column("t").unwrap(), [0.0, 1e-3]);
    let q = table.column("q_1").unwrap();
    assert_eq!(q[0], 1.5);
    assert!(q[1].is_nan());
}

#[test]
fn non_numeric_cell_names_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.csv");
    fs::write(&path, "t,q_1,q_2\n0,1,2\n0.1,1.1,abc\n").unwrap();
    let err = Table::read_csv(&path).unwrap_err();
    match &err {
        PlotError::NotNumeric {
            line,
            column,
            name,
            value,
            path: p,
        } => {
            assert_eq!((*line, *column), (3, 3));
            assert_eq!(name, "q_2");
            assert_eq!(value, "abc");
            assert_eq!(p, &path);
        }
        other => panic!("unexpected {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("bad.csv:3") && msg.contains("column 3") && msg.contains("q_2"),
        "{msg}"
    );
}

#[test]
fn ragged_row_and_missing_file_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ragged.csv");
    fs::write(&path, "t,q_1\n0,1\n0.1\n").unwrap();
    let err = Table::read_csv(&path).unwrap_err();
    assert!(matches!(err, PlotError::Csv { .. }), "{err:?}");
    assert!(err.to_string().contains("ragged.csv"), "{err}");

    let err = Table::read_csv(dir.path().join("absent.csv")).unwrap_err();
    assert!(matches!(err, PlotError::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("absent.csv"), "{err}");

    let dup = dir.path().join("dup.csv");
    fs::write(&dup, "t,t\n0,1\n").unwrap();
    assert!(matches!(Table::read_csv(&dup), Err(PlotError::Csv { .. })));
}

#[test]
fn from_columns_checks_shapes() {
    assert!(Table::from_columns(["a", "b"], vec![vec![1.0]]).is_err());
    assert!(Table::from_columns(["a", "b"], vec![vec![1.0], vec![1.0, 2.0]]).is_err());
    assert!(Table::from_columns(["a", "a"], vec![vec![1.0], vec![2.0]]).is_err());
    let t = Table::from_columns(Vec::<String>::new(), vec![]).unwrap();
    assert_eq!(t.n_rows(), 0);
    let err = t.require("t").unwrap_err();
    assert!(matches!(&err, PlotError::MissingColumn { column, .. } if column == "t"));
}

#[test]
fn decimated_reading_keeps_every_kth_row_and_the_last() {
    let dir = tempfile::tempdir().unwrap();
    for (rows, every, want) in [
        (7usize, 3usize, vec![0.0, 3.0, 6.0]),
        (8, 3, vec![0.0, 3.0, 6.0, 7.0]),
        (5, 1, vec![0.0, 1.0, 2.0, 3.0, 4.0]),
        (1, 10, vec![0.0]),
    ] {
        let p = dir.path().join(format!("t{rows}-{every}.csv"));
        let mut text = String::from("t,x\n");
        for i in 0..rows {
            text.push_str(&format!("{i},{}\n", 2 * i));
        }
        std::fs::write(&p, text).unwrap();
        let t = ppc_plot::Table::read_csv_every(&p, every).unwrap();
        assert_eq!(
            t.column("t").unwrap(),
            want.as_slice(),
            "{rows} rows every {every}"
        );
        let x: Vec<f64> = want.iter().map(|v| 2.0 * v).collect();
        assert_eq!(t.column("x").unwrap(), x.as_slice());
    }
}
