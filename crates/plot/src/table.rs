//! A minimal numeric table, read from (and written to) CSV files such as a
//! run's `trajectory.csv`.

use std::path::{Path, PathBuf};

use crate::PlotError;

/// Named numeric columns of equal length (stored column-major).
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    columns: Vec<String>,
    data: Vec<Vec<f64>>,
    source: Option<PathBuf>,
}

impl Table {
    /// A table from column names and the columns' values.
    ///
    /// # Errors
    /// [`PlotError::Invalid`] when the number of names and columns differ,
    /// the columns differ in length, or a name appears twice.
    pub fn from_columns<S: Into<String>>(
        names: impl IntoIterator<Item = S>,
        columns: Vec<Vec<f64>>,
    ) -> Result<Self, PlotError> {
        let names: Vec<String> = names.into_iter().map(Into::into).collect();
        if names.len() != columns.len() {
            return Err(PlotError::Invalid(format!(
                "{} column names for {} columns",
                names.len(),
                columns.len()
            )));
        }
        if let Some(first) = columns.first() {
            for (name, col) in names.iter().zip(&columns) {
                if col.len() != first.len() {
                    return Err(PlotError::Invalid(format!(
                        "column '{name}' has {} rows, column '{}' has {}",
                        col.len(),
                        names[0],
                        first.len()
                    )));
                }
            }
        }
        check_unique(&names).map_err(PlotError::Invalid)?;
        Ok(Self {
            columns: names,
            data: columns,
            source: None,
        })
    }

    /// Reads a CSV file with a header row of column names and one numeric
    /// cell per column in every other row.
    ///
    /// Cells and names are trimmed of surrounding white space. Cells are
    /// parsed as `f64` (so `NaN`, `inf` and `-inf` are accepted); an empty
    /// cell reads as NaN, which the figures show as a gap.
    ///
    /// # Errors
    /// [`PlotError::Io`] if the file cannot be read, [`PlotError::NotNumeric`]
    /// naming the file, line and column of a cell that is not a number,
    /// [`PlotError::Csv`] for a malformed file (e.g. a row with the wrong
    /// number of cells, or a repeated column name).
    pub fn read_csv(path: impl AsRef<Path>) -> Result<Self, PlotError> {
        Self::read_csv_every(path, 1)
    }

    /// [`Table::read_csv`] keeping every `every`-th data row and the last one (for plotting
    /// a long trajectory in bounded memory); `every = 1` keeps every row.
    ///
    /// # Errors
    /// As [`Table::read_csv`]; every row is still checked.
    pub fn read_csv_every(path: impl AsRef<Path>, every: usize) -> Result<Self, PlotError> {
        let every = every.max(1);
        let path = path.as_ref();
        let file = std::fs::File::open(path).map_err(|source| PlotError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .from_reader(std::io::BufReader::new(file));
        let csv_err = |e: csv::Error| PlotError::Csv {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let columns: Vec<String> = reader
            .headers()
            .map_err(csv_err)?
            .iter()
            .map(str::to_string)
            .collect();
        check_unique(&columns).map_err(|message| PlotError::Csv {
            path: path.to_path_buf(),
            message: format!("line 1: {message}"),
        })?;
        let mut data = vec![Vec::new(); columns.len()];
        let mut record = csv::StringRecord::new();
        // The last row read, kept until it is known whether it is the last of the file.
        let mut last: Vec<f64> = Vec::with_capacity(columns.len());
        let mut last_kept = true;
        for index in 0.. {
            match reader.read_record(&mut record) {
                Ok(true) => {}
                Ok(false) => break,
                Err(e) => return Err(csv_err(e)),
            }
            let line = record.position().map_or(0, csv::Position::line);
            last.clear();
            for (j, cell) in record.iter().enumerate() {
                let value = if cell.is_empty() {
                    f64::NAN
                } else {
                    cell.parse::<f64>().map_err(|_| PlotError::NotNumeric {
                        path: path.to_path_buf(),
                        line,
                        column: j + 1,
                        name: columns[j].clone(),
                        value: cell.to_string(),
                    })?
                };
                last.push(value);
            }
            last_kept = index % every == 0;
            if last_kept {
                for (col, v) in data.iter_mut().zip(&last) {
                    col.push(*v);
                }
            }
        }
        if !last_kept {
            for (col, v) in data.iter_mut().zip(&last) {
                col.push(*v);
            }
        }
        Ok(Self {
            columns,
            data,
            source: Some(path.to_path_buf()),
        })
    }

    /// Writes the table as CSV (header row, then one row per sample, numbers
    /// in Rust's shortest round-trip notation), atomically: to a temporary
    /// file in the same directory, then renamed into place.
    ///
    /// # Errors
    /// [`PlotError::Io`] naming `path` if writing fails.
    pub fn write_csv(&self, path: impl AsRef<Path>) -> Result<(), PlotError> {
        let path = path.as_ref();
        let io = |source: std::io::Error| PlotError::Io {
            path: path.to_path_buf(),
            source,
        };
        let csv_io = |e: csv::Error| {
            let text = e.to_string();
            match e.into_kind() {
                csv::ErrorKind::Io(source) => source,
                _ => std::io::Error::other(text),
            }
        };
        ppc_outdir::write_atomic_with(path, |tmp| {
            let file = std::fs::File::create(tmp)?;
            let mut writer = csv::Writer::from_writer(std::io::BufWriter::new(file));
            writer.write_record(&self.columns).map_err(csv_io)?;
            let mut row = Vec::with_capacity(self.columns.len());
            for i in 0..self.n_rows() {
                row.clear();
                row.extend(self.data.iter().map(|c| c[i].to_string()));
                writer.write_record(&row).map_err(csv_io)?;
            }
            let buf = writer.into_inner().map_err(|e| e.into_error())?;
            buf.into_inner().map_err(|e| e.into_error())?;
            Ok(())
        })
        .map_err(io)
    }

    /// The column names, in file order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// The values of column `name`, if present.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .position(|c| c == name)
            .map(|i| self.data[i].as_slice())
    }

    /// The values of column `name`.
    ///
    /// # Errors
    /// [`PlotError::MissingColumn`] naming the column (and the file the table
    /// was read from, if any).
    pub fn require(&self, name: &str) -> Result<&[f64], PlotError> {
        self.column(name).ok_or_else(|| PlotError::MissingColumn {
            column: name.to_string(),
            file: self.source.clone(),
        })
    }

    /// Number of rows (0 for a table without columns).
    pub fn n_rows(&self) -> usize {
        self.data.first().map_or(0, Vec::len)
    }

    /// The file the table was read from, if it was read from one.
    pub fn source(&self) -> Option<&Path> {
        self.source.as_deref()
    }
}

fn check_unique(names: &[String]) -> Result<(), String> {
    for (i, name) in names.iter().enumerate() {
        if names[..i].contains(name) {
            return Err(format!("column name '{name}' appears twice"));
        }
    }
    Ok(())
}
