//! Recorded delay traces: the one file format that `ppc net` records and that the proxy and the
//! simulator replay.
//!
//! Two layouts are read, told apart by their header line:
//!
//! - `direction,seq,sent,arrived`: one row per packet. `direction` is `state` (robot to
//!   controller) or `input` (controller to robot), `seq` the packet's sequence number (a `u64`,
//!   informational), `sent` and `arrived` seconds on the run's clock; `arrived` is empty for a
//!   lost packet. Rows of the two directions may interleave; the reader keeps the rows of the
//!   direction asked for.
//! - `t,delay`: the delay \[s\] of a packet sent at `t` \[s\]; no losses. The same table serves
//!   either direction.
//!
//! In both, the send stamps of one direction must increase strictly from row to row (sort a
//! recording by `sent` before writing it: [`DelaysWriter`] refuses rows out of order), every
//! number must be finite, and delays (`arrived - sent`, `delay`) must be in `[0, MAX_DELAY_S]`
//! (1e6 s, [`crate::MAX_DELAY_S`]). Blank lines are skipped; fields are separated by `,` and may carry spaces; there are no quotes or
//! comments.
//!
//! [`Trace::sample`] reads a trace at a send time `t` on the same clock (the proxy: seconds
//! since it started; the simulator: the simulated time):
//!
//! - `delay`: linear interpolation between the delivered rows just before and just after `t`
//!   (`d_i + (d_{i+1} - d_i) (t - t_i) / (t_{i+1} - t_i)`), held at the first and last delivered
//!   rows outside their span; lost rows do not enter the interpolation.
//! - `lost`: whether the row nearest to `t` in send time is a lost packet (on a tie, exactly
//!   midway between two rows, the earlier row decides). Before the first row and after the
//!   last one the end rows decide: a caller with a horizon longer than the trace should refuse
//!   it with [`Trace::span`].

use std::fs::File;
use std::io::{self, BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};

use crate::Direction;
use crate::params::MAX_DELAY_S;

/// The problem of a trace delay longer than [`MAX_DELAY_S`] (the number written out: a
/// static message; a test checks that it agrees).
const TOO_LONG: &str = "makes a delay longer than the longest a link may have, 1e6 s (about \
                        11.6 days: arrival times are resolved to 1 ns up to there); record the \
                        trace in seconds, on one clock";

/// Largest trace file read \[bytes\] (512 MiB: an hour of both directions at 1 kHz is about
/// 300 MB).
pub const MAX_TRACE_BYTES: u64 = 512 << 20;

/// The header of a per-packet recording.
pub const DELAYS_HEADER: &str = "direction,seq,sent,arrived";
/// The header of a two-column delay table.
pub const TABLE_HEADER: &str = "t,delay";

/// A trace read from a file, for one direction. Sampling allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// Send times of every row (delivered and lost), strictly increasing \[s\].
    sent: Vec<f64>,
    /// Whether each row is a lost packet.
    lost: Vec<bool>,
    /// Send times of the delivered rows \[s\].
    delivered_t: Vec<f64>,
    /// Delays of the delivered rows \[s\].
    delivered_delay: Vec<f64>,
}

/// A trace's value at one send time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceSample {
    /// The delay \[s\], interpolated between delivered rows.
    pub delay: f64,
    /// Whether the nearest row is a lost packet.
    pub lost: bool,
}

/// Why a trace could not be read. Each names the file, and the line and value where there is
/// one.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// The file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: io::Error,
    },
    /// The path is not a regular file.
    #[error("{path}: is a {kind}, not a regular file: give the path of a trace file")]
    NotRegular {
        /// The file.
        path: PathBuf,
        /// What it is instead (directory, FIFO, device, ...).
        kind: &'static str,
    },
    /// The file is larger than the limit.
    #[error("{path}: {size} bytes is larger than the limit of {limit} bytes: cut the trace")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size \[bytes\].
        size: u64,
        /// The limit \[bytes\].
        limit: u64,
    },
    /// The first line is not one of the two headers.
    #[error(
        "{path}: line 1: header {found:?} is not a trace header: expected \
         \"direction,seq,sent,arrived\" (a recording) or \"t,delay\" (a delay table)"
    )]
    BadHeader {
        /// The file.
        path: PathBuf,
        /// The first line as found.
        found: String,
    },
    /// A field is missing, extra, or not a valid value.
    #[error("{path}: line {line}: {field} = {value:?}: {problem}")]
    Field {
        /// The file.
        path: PathBuf,
        /// The line number (1 is the header).
        line: usize,
        /// The column's name.
        field: &'static str,
        /// The text found.
        value: String,
        /// What is wrong.
        problem: &'static str,
    },
    /// A send stamp is not after the previous one of its direction.
    #[error(
        "{path}: line {line}: {field} = {value} is not after {previous} (line {previous_line}): \
         send stamps must increase within a direction; sort the rows by {field}"
    )]
    OutOfOrder {
        /// The file.
        path: PathBuf,
        /// The line number.
        line: usize,
        /// The column (`sent` or `t`).
        field: &'static str,
        /// The stamp found.
        value: f64,
        /// The previous stamp of the direction.
        previous: f64,
        /// Its line.
        previous_line: usize,
    },
    /// No usable rows.
    #[error("{path}: {problem}")]
    Empty {
        /// The file.
        path: PathBuf,
        /// What is missing.
        problem: String,
    },
}

fn file_kind(ft: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "FIFO";
        }
        if ft.is_char_device() {
            return "character device";
        }
        if ft.is_block_device() {
            return "block device";
        }
        if ft.is_socket() {
            return "socket";
        }
    }
    if ft.is_dir() {
        "directory"
    } else {
        "special file"
    }
}

/// Splits a data line into exactly `N` trimmed fields.
fn fields<'a, const N: usize>(
    line: &'a str,
    path: &Path,
    number: usize,
    names: [&'static str; N],
) -> Result<[&'a str; N], TraceError> {
    let mut out = [""; N];
    let mut parts = line.split(',');
    for (i, slot) in out.iter_mut().enumerate() {
        *slot = parts
            .next()
            .map(str::trim)
            .ok_or_else(|| TraceError::Field {
                path: path.to_path_buf(),
                line: number,
                field: names[i],
                value: String::new(),
                problem: "missing: each row needs every column of the header",
            })?;
    }
    if let Some(extra) = parts.next() {
        return Err(TraceError::Field {
            path: path.to_path_buf(),
            line: number,
            field: names[N - 1],
            value: format!("{},{extra}", out[N - 1]),
            problem: "too many fields: each row has as many columns as the header",
        });
    }
    Ok(out)
}

fn number(text: &str, path: &Path, line: usize, field: &'static str) -> Result<f64, TraceError> {
    let bad = |problem| TraceError::Field {
        path: path.to_path_buf(),
        line,
        field,
        value: text.to_string(),
        problem,
    };
    let x: f64 = text.parse().map_err(|_| bad("not a number"))?;
    if !x.is_finite() {
        return Err(bad("must be finite"));
    }
    Ok(x)
}

impl Trace {
    /// Reads the rows of `direction` from a trace file (either layout; see the module docs),
    /// refusing files larger than [`MAX_TRACE_BYTES`] and anything but a regular file.
    pub fn from_file(path: &Path, direction: Direction) -> Result<Trace, TraceError> {
        Trace::from_file_with_limit(path, direction, MAX_TRACE_BYTES)
    }

    /// [`from_file`](Self::from_file) with a size limit of `limit` bytes.
    pub fn from_file_with_limit(
        path: &Path,
        direction: Direction,
        limit: u64,
    ) -> Result<Trace, TraceError> {
        let io_err = |source| TraceError::Io {
            path: path.to_path_buf(),
            source,
        };
        // Checked before opening: opening a FIFO for reading would block.
        let meta = std::fs::metadata(path).map_err(io_err)?;
        if !meta.is_file() {
            return Err(TraceError::NotRegular {
                path: path.to_path_buf(),
                kind: file_kind(meta.file_type()),
            });
        }
        let too_large = |size| TraceError::TooLarge {
            path: path.to_path_buf(),
            size,
            limit,
        };
        if meta.len() > limit {
            return Err(too_large(meta.len()));
        }
        let file = File::open(path).map_err(io_err)?;
        // The file may have grown (or been swapped) since: read at most one byte past the
        // limit, and check the opened file's type again.
        let meta = file.metadata().map_err(io_err)?;
        if !meta.is_file() {
            return Err(TraceError::NotRegular {
                path: path.to_path_buf(),
                kind: file_kind(meta.file_type()),
            });
        }
        let mut reader = BufReader::new(file.take(limit + 1));
        let trace = Trace::read(&mut reader, path, direction)?;
        if reader.into_inner().limit() == 0 {
            return Err(too_large(limit + 1));
        }
        Ok(trace)
    }

    /// Parses a trace from `reader`; `path` is only used in the errors.
    pub fn read<R: BufRead>(
        reader: &mut R,
        path: &Path,
        direction: Direction,
    ) -> Result<Trace, TraceError> {
        let mut lines = reader.lines();
        let io_err = |source| TraceError::Io {
            path: path.to_path_buf(),
            source,
        };
        let header = match lines.next() {
            Some(l) => l.map_err(io_err)?,
            None => String::new(),
        };
        let compact: String = header
            .trim_start_matches('\u{feff}')
            .chars()
            .filter(|c| !c.is_whitespace())
            .collect();
        let recording = match compact.as_str() {
            DELAYS_HEADER => true,
            TABLE_HEADER => false,
            _ => {
                return Err(TraceError::BadHeader {
                    path: path.to_path_buf(),
                    found: header,
                });
            }
        };
        let mut trace = Trace {
            sent: Vec::new(),
            lost: Vec::new(),
            delivered_t: Vec::new(),
            delivered_delay: Vec::new(),
        };
        let mut previous: Option<(f64, usize)> = None;
        let stamp_field = if recording { "sent" } else { "t" };
        for (i, line) in lines.enumerate() {
            let line = line.map_err(io_err)?;
            let n = i + 2;
            if line.trim().is_empty() {
                continue;
            }
            let (t, delay) = if recording {
                let [dir, seq, sent, arrived] =
                    fields(&line, path, n, ["direction", "seq", "sent", "arrived"])?;
                let dir: Direction = dir.parse().map_err(|_| TraceError::Field {
                    path: path.to_path_buf(),
                    line: n,
                    field: "direction",
                    value: dir.to_string(),
                    problem: "must be \"state\" or \"input\"",
                })?;
                seq.parse::<u64>().map_err(|_| TraceError::Field {
                    path: path.to_path_buf(),
                    line: n,
                    field: "seq",
                    value: seq.to_string(),
                    problem: "must be an unsigned integer",
                })?;
                let sent_v = number(sent, path, n, "sent")?;
                let delay = if arrived.is_empty() {
                    None
                } else {
                    let a = number(arrived, path, n, "arrived")?;
                    if a < sent_v {
                        return Err(TraceError::Field {
                            path: path.to_path_buf(),
                            line: n,
                            field: "arrived",
                            value: arrived.to_string(),
                            problem: "is before sent (a negative delay): the stamps must \
                                      come from one clock",
                        });
                    }
                    let d = a - sent_v;
                    if d > MAX_DELAY_S {
                        return Err(TraceError::Field {
                            path: path.to_path_buf(),
                            line: n,
                            field: "arrived",
                            value: arrived.to_string(),
                            problem: TOO_LONG,
                        });
                    }
                    Some(d)
                };
                if dir != direction {
                    continue;
                }
                (sent_v, delay)
            } else {
                let [t, delay] = fields(&line, path, n, ["t", "delay"])?;
                let t = number(t, path, n, "t")?;
                let d = number(delay, path, n, "delay")?;
                if d < 0.0 {
                    return Err(TraceError::Field {
                        path: path.to_path_buf(),
                        line: n,
                        field: "delay",
                        value: delay.to_string(),
                        problem: "must be >= 0 (seconds)",
                    });
                }
                if d > MAX_DELAY_S {
                    return Err(TraceError::Field {
                        path: path.to_path_buf(),
                        line: n,
                        field: "delay",
                        value: delay.to_string(),
                        problem: TOO_LONG,
                    });
                }
                (t, Some(d))
            };
            if let Some((p, pl)) = previous
                && t <= p
            {
                return Err(TraceError::OutOfOrder {
                    path: path.to_path_buf(),
                    line: n,
                    field: stamp_field,
                    value: t,
                    previous: p,
                    previous_line: pl,
                });
            }
            previous = Some((t, n));
            trace.sent.push(t);
            trace.lost.push(delay.is_none());
            if let Some(d) = delay {
                trace.delivered_t.push(t);
                trace.delivered_delay.push(d);
            }
        }
        if trace.sent.is_empty() {
            let problem = if recording {
                format!(
                    "no rows for direction {direction}: record that direction, or use the other one"
                )
            } else {
                "no rows after the header".to_string()
            };
            return Err(TraceError::Empty {
                path: path.to_path_buf(),
                problem,
            });
        }
        if trace.delivered_t.is_empty() {
            return Err(TraceError::Empty {
                path: path.to_path_buf(),
                problem: format!(
                    "every {direction} packet is lost: a trace needs at least one delivered \
                     packet to give a delay"
                ),
            });
        }
        Ok(trace)
    }

    /// A trace from in-memory rows `(sent, delay)`, `None` for a lost packet (same rules as a
    /// file: increasing finite stamps, finite delays `>= 0`, one delivered row at least).
    pub fn from_rows(rows: &[(f64, Option<f64>)]) -> Result<Trace, TraceError> {
        let mut text = String::from(DELAYS_HEADER);
        for (k, (t, d)) in rows.iter().enumerate() {
            text.push('\n');
            match d {
                Some(d) => text.push_str(&format!("state,{k},{t:?},{:?}", t + d)),
                None => text.push_str(&format!("state,{k},{t:?},")),
            }
        }
        let mut trace = Trace::read(&mut text.as_bytes(), Path::new("(rows)"), Direction::State)?;
        // Keep the delays exactly as given (t + d - t may round).
        trace.delivered_delay = rows.iter().filter_map(|r| r.1).collect();
        Ok(trace)
    }

    /// The delay and loss of a packet sent at `t` (see the module docs). A non-finite `t`
    /// reads the first row.
    pub fn sample(&self, t: f64) -> TraceSample {
        TraceSample {
            delay: self.delay_at(t),
            lost: self.lost_at(t),
        }
    }

    fn delay_at(&self, t: f64) -> f64 {
        let (ts, ds) = (&self.delivered_t, &self.delivered_delay);
        let i = ts.partition_point(|&x| x <= t);
        match (i.checked_sub(1), ts.get(i)) {
            (Some(a), Some(&t1)) => {
                let (t0, d0, d1) = (ts[a], ds[a], ds[i]);
                d0 + (d1 - d0) * ((t - t0) / (t1 - t0))
            }
            (Some(a), None) => ds[a],
            (None, _) => ds.first().copied().unwrap_or(0.0),
        }
    }

    fn lost_at(&self, t: f64) -> bool {
        let s = &self.sent;
        let j = s.partition_point(|&x| x <= t);
        let nearest = match (j.checked_sub(1), s.get(j)) {
            (Some(a), Some(&after)) => {
                if after - t < t - s[a] {
                    j
                } else {
                    a
                }
            }
            (Some(a), None) => a,
            (None, _) => 0,
        };
        self.lost.get(nearest).copied().unwrap_or(false)
    }

    /// The first and last send stamps `(t_first, t_last)` \[s\] (of every row, lost or not).
    pub fn span(&self) -> (f64, f64) {
        (
            self.sent.first().copied().unwrap_or(0.0),
            self.sent.last().copied().unwrap_or(0.0),
        )
    }

    /// Number of rows (delivered and lost).
    pub fn len(&self) -> usize {
        self.sent.len()
    }

    /// Whether the trace has no rows (never true for a trace that was read successfully).
    pub fn is_empty(&self) -> bool {
        self.sent.is_empty()
    }

    /// Number of lost rows.
    pub fn lost_count(&self) -> usize {
        self.lost.iter().filter(|&&l| l).count()
    }
}

/// One row of a `delays.csv` recording.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DelayRow {
    /// The packet's direction.
    pub direction: Direction,
    /// Its sequence number.
    pub seq: u64,
    /// Send time on the run's clock \[s\].
    pub sent: f64,
    /// Arrival time on the same clock \[s\]; `None` for a lost packet.
    pub arrived: Option<f64>,
}

/// Writes a `delays.csv` recording (header `direction,seq,sent,arrived`) that
/// [`Trace::from_file`] reads back exactly: numbers are written in Rust's shortest round-trip
/// form. Rows are refused (an `InvalidInput` error, nothing written) when a stamp is not
/// finite, `arrived < sent`, or `sent` is not after the previous row of the same direction; a
/// recorder that sees packets out of order collects them and writes them sorted with
/// [`sort_rows`].
#[derive(Debug)]
pub struct DelaysWriter<W: Write> {
    out: W,
    last: [Option<f64>; 2],
}

/// Sorts rows by direction (`state` first), then send time: the order [`DelaysWriter`] needs.
pub fn sort_rows(rows: &mut [DelayRow]) {
    rows.sort_by(|a, b| {
        (a.direction as u8)
            .cmp(&(b.direction as u8))
            .then(a.sent.total_cmp(&b.sent))
    });
}

impl<W: Write> DelaysWriter<W> {
    /// Starts a recording: writes the header line.
    pub fn new(mut out: W) -> io::Result<DelaysWriter<W>> {
        writeln!(out, "{DELAYS_HEADER}")?;
        Ok(DelaysWriter {
            out,
            last: [None, None],
        })
    }

    /// Writes one row.
    pub fn write(&mut self, row: &DelayRow) -> io::Result<()> {
        let invalid = |m: String| io::Error::new(io::ErrorKind::InvalidInput, m);
        if !row.sent.is_finite() || row.arrived.is_some_and(|a| !a.is_finite()) {
            return Err(invalid(format!(
                "delays.csv row seq {}: non-finite stamp (sent {}, arrived {:?})",
                row.seq, row.sent, row.arrived
            )));
        }
        if let Some(a) = row.arrived
            && a < row.sent
        {
            return Err(invalid(format!(
                "delays.csv row seq {}: arrived {a} is before sent {}",
                row.seq, row.sent
            )));
        }
        let slot = &mut self.last[row.direction as usize];
        if let Some(p) = *slot
            && row.sent <= p
        {
            return Err(invalid(format!(
                "delays.csv row seq {} ({}): sent {} is not after the previous {p}; sort the \
                 rows (sort_rows)",
                row.seq, row.direction, row.sent
            )));
        }
        *slot = Some(row.sent);
        match row.arrived {
            Some(a) => writeln!(
                self.out,
                "{},{},{:?},{:?}",
                row.direction, row.seq, row.sent, a
            ),
            None => writeln!(self.out, "{},{},{:?},", row.direction, row.seq, row.sent),
        }
    }

    /// Flushes and returns the writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str, direction: Direction) -> Result<Trace, TraceError> {
        Trace::read(&mut text.as_bytes(), Path::new("mem.csv"), direction)
    }

    #[test]
    fn two_column_interpolates_and_holds() {
        let t = read("t,delay\n0,0.010\n1,0.020\n3,0.000\n", Direction::State).unwrap();
        assert_eq!(t.span(), (0.0, 3.0));
        assert_eq!(t.len(), 3);
        let d = |x| t.sample(x).delay;
        assert_eq!(d(0.0), 0.010);
        assert!((d(0.5) - 0.015).abs() < 1e-15);
        assert_eq!(d(1.0), 0.020);
        assert!((d(2.0) - 0.010).abs() < 1e-15);
        assert!((d(2.5) - 0.005).abs() < 1e-15);
        // Held outside the span.
        assert_eq!(d(-5.0), 0.010);
        assert_eq!(d(10.0), 0.0);
        assert_eq!(d(f64::NAN), 0.010);
        assert!((0..100).all(|k| !t.sample(k as f64 * 0.05).lost));
        // The same table for the other direction.
        assert_eq!(
            read("t,delay\n0,0.010\n", Direction::Input).unwrap().len(),
            1
        );
    }

    #[test]
    fn recording_filters_direction_and_marks_losses() {
        let text = "direction, seq, sent, arrived\n\
                    state,1,0.000,0.004\n\
                    input,1,0.0005,0.0025\n\
                    state,2,0.001,\n\
                    state,3,0.002,0.010\n\
                    \n\
                    state,4,0.003,0.005\n";
        let s = read(text, Direction::State).unwrap();
        assert_eq!((s.len(), s.lost_count()), (4, 1));
        assert_eq!(s.span(), (0.0, 0.003));
        // Delays interpolate over delivered rows only: 0.004 at 0, 0.008 at 0.002.
        assert!((s.sample(0.001).delay - 0.006).abs() < 1e-12);
        // Nearest row in send time decides the loss; a tie goes to the earlier row.
        assert!(!s.sample(0.0004).lost);
        assert!(s.sample(0.0006).lost);
        assert!(s.sample(0.001).lost);
        assert!(
            s.sample(0.0015).lost,
            "tie at 0.0015: the earlier (lost) row decides"
        );
        assert!(!s.sample(0.0016).lost);
        let i = read(text, Direction::Input).unwrap();
        assert_eq!((i.len(), i.lost_count()), (1, 0));
        assert!((i.sample(7.0).delay - 0.002).abs() < 1e-15);
    }

    fn error(text: &str) -> String {
        read(text, Direction::State).unwrap_err().to_string()
    }

    #[test]
    fn errors_name_file_line_and_value() {
        let e = error("time,delay\n0,1\n");
        assert!(
            e.starts_with("mem.csv: line 1: header \"time,delay\""),
            "{e}"
        );
        assert!(e.contains("direction,seq,sent,arrived") && e.contains("\"t,delay\""));
        let e = error("t,delay\n0,0.1\n0.5,0.1\n0.5,0.2\n");
        assert_eq!(
            e,
            "mem.csv: line 4: t = 0.5 is not after 0.5 (line 3): send stamps must increase \
             within a direction; sort the rows by t"
        );
        let e = error("t,delay\n0,-0.1\n");
        assert!(
            e.starts_with("mem.csv: line 2: delay = \"-0.1\": must be >= 0"),
            "{e}"
        );
        let e = error("t,delay\n0,nan\n");
        assert!(e.contains("line 2: delay = \"nan\": must be finite"), "{e}");
        let e = error("t,delay\n0,abc\n");
        assert!(e.contains("delay = \"abc\": not a number"), "{e}");
        let e = error("t,delay\n0\n");
        assert!(e.contains("line 2: delay = \"\": missing"), "{e}");
        let e = error("t,delay\n0,1,2\n");
        assert!(e.contains("too many fields"), "{e}");
        let e = error("direction,seq,sent,arrived\nrobot,1,0,0.1\n");
        assert!(e.contains("direction = \"robot\""), "{e}");
        let e = error("direction,seq,sent,arrived\nstate,-1,0,0.1\n");
        assert!(e.contains("seq = \"-1\""), "{e}");
        let e = error("direction,seq,sent,arrived\nstate,1,0.2,0.1\n");
        assert!(
            e.contains("line 2: arrived = \"0.1\": is before sent"),
            "{e}"
        );
        let e = error("direction,seq,sent,arrived\ninput,1,0.2,0.3\n");
        assert!(e.contains("no rows for direction state"), "{e}");
        let e = error("direction,seq,sent,arrived\nstate,1,0.2,\n");
        assert!(e.contains("every state packet is lost"), "{e}");
        let e = error("t,delay\n");
        assert!(e.contains("no rows after the header"), "{e}");
        // Delays beyond MAX_DELAY_S, in both layouts (the message's number is the constant's).
        assert_eq!(format!("{MAX_DELAY_S:e}"), "1e6");
        let e = error("t,delay\n0,0.008\n1,1e300\n");
        assert!(
            e.contains("line 3: delay = \"1e300\"") && e.contains("1e6 s"),
            "{e}"
        );
        let e = error("direction,seq,sent,arrived\nstate,0,0,1000000.5\n");
        assert!(
            e.contains("line 2: arrived = \"1000000.5\"") && e.contains("1e6 s"),
            "{e}"
        );
        assert!(read("t,delay\n0,1e6\n", Direction::State).is_ok());
        let e = error("");
        assert!(e.contains("header \"\""), "{e}");
        // Out of order is per direction: interleaved directions are fine.
        let ok = "direction,seq,sent,arrived\nstate,1,0.2,0.3\ninput,1,0.1,0.2\nstate,2,0.3,0.4\n";
        assert_eq!(read(ok, Direction::State).unwrap().len(), 2);
    }

    #[test]
    fn from_rows_keeps_values() {
        let t = Trace::from_rows(&[(0.0, Some(0.1)), (1.0, None), (2.0, Some(0.3))]).unwrap();
        assert_eq!(
            t.sample(0.0),
            TraceSample {
                delay: 0.1,
                lost: false
            }
        );
        assert!(t.sample(1.0).lost);
        assert!((t.sample(1.0).delay - 0.2).abs() < 1e-15);
        assert_eq!(t.sample(2.0).delay, 0.3);
        assert!(Trace::from_rows(&[(0.0, Some(-1.0))]).is_err());
        assert!(Trace::from_rows(&[]).is_err());
    }

    #[test]
    fn writer_round_trips_exactly_and_refuses_bad_rows() {
        let rows = [
            DelayRow {
                direction: Direction::State,
                seq: 1,
                sent: 0.1,
                arrived: Some(0.1 + 1e-7),
            },
            DelayRow {
                direction: Direction::Input,
                seq: 1,
                sent: 0.05,
                arrived: None,
            },
            DelayRow {
                direction: Direction::Input,
                seq: 2,
                sent: 0.15,
                arrived: Some(0.2),
            },
            DelayRow {
                direction: Direction::State,
                seq: 2,
                sent: 1.0 / 3.0,
                arrived: Some(2.0 / 3.0),
            },
        ];
        let mut w = DelaysWriter::new(Vec::new()).unwrap();
        for r in &rows {
            w.write(r).unwrap();
        }
        let bytes = w.finish().unwrap();
        let text = String::from_utf8(bytes).unwrap();
        let s = read(&text, Direction::State).unwrap();
        assert_eq!(s.span(), (0.1, 1.0 / 3.0));
        assert_eq!(s.sample(1.0 / 3.0).delay, 2.0 / 3.0 - 1.0 / 3.0);
        assert_eq!(s.sample(0.0).delay, (0.1 + 1e-7) - 0.1);
        let i = read(&text, Direction::Input).unwrap();
        assert_eq!((i.len(), i.lost_count()), (2, 1));

        let mut w = DelaysWriter::new(Vec::new()).unwrap();
        w.write(&rows[3]).unwrap();
        let e = w.write(&rows[0]).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
        let nan = DelayRow {
            sent: f64::NAN,
            ..rows[0]
        };
        assert!(w.write(&nan).is_err());
        let neg = DelayRow {
            seq: 9,
            sent: 5.0,
            arrived: Some(4.0),
            ..rows[0]
        };
        assert!(w.write(&neg).is_err());
        // Refused rows wrote nothing.
        assert_eq!(
            w.finish().unwrap().iter().filter(|&&b| b == b'\n').count(),
            2
        );

        let mut shuffled = [rows[3], rows[2], rows[0], rows[1]];
        sort_rows(&mut shuffled);
        let mut w = DelaysWriter::new(Vec::new()).unwrap();
        for r in &shuffled {
            w.write(r).unwrap();
        }
        assert_eq!(shuffled[0], rows[0]);
        assert_eq!(shuffled[3], rows[2]);
    }
}
