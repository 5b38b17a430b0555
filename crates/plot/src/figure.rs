//! Generic line-chart figures: [`Figure`] → [`Panel`]s → [`Series`], rendered
//! by [`render`] to `<stem>.png` and `<stem>.svg`.
//!
//! # Data handling
//!
//! * **Non-finite values.** A point whose `x` or `y` is NaN, ±∞ or has a
//!   magnitude above `1e300` is skipped; the line is broken there (no segment
//!   is drawn across the gap). An isolated finite point between gaps is drawn
//!   as a small dot.
//! * **Length mismatch.** A series whose `x` and `y` differ in length is an
//!   error ([`PlotError::Invalid`] naming the panel and series); nothing is
//!   truncated silently.
//! * **Ranges.** The x-range is the finite data range; the y-range is the
//!   finite data range padded by 5 % on each side. A zero-width range (a
//!   constant series, a single point) is widened by 5 % of its magnitude, or
//!   by ±1 around zero. A panel without any finite point is drawn with empty
//!   axes and the text "no data".
//! * **Decimation.** A series with more than [`DECIMATE_ABOVE`] points is
//!   reduced, for drawing only, by min/max-per-bucket decimation: the index
//!   range is cut into about [`DECIMATE_BUCKETS`] buckets and each bucket keeps
//!   the points where `y` is smallest and largest (in their original order),
//!   so peaks and the envelope survive while a 100k-point series draws
//!   quickly. Ranges are computed from the full data.
//! * **Legend.** Series with a non-empty label appear in the legend, which has
//!   a semi-opaque white background and a grey border. It goes in the upper
//!   right corner unless that corner hides more of the data than another
//!   corner (tried in the order upper right, upper left, lower right, lower
//!   left).
//!
//! Output is deterministic: the same figure gives byte-identical files.
//!
//! # Heat maps
//!
//! A panel may instead hold a [`HeatMap`] ([`Panel::heatmap`]): a grid of labelled cells,
//! each filled with the colour of its value on a fixed scale (a perceptually ordered
//! blue-green-yellow ramp, readable with the common forms of colour blindness; NaN cells are
//! light grey) and printed with its text, dark on light cells and white on dark ones. The
//! grid's shape must match its labels ([`PlotError::Invalid`] otherwise).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::PlotError;
use crate::text::TextFix;

/// Width of every figure in pixels.
pub const WIDTH: u32 = 1000;
/// Height of one panel in pixels.
pub const PANEL_HEIGHT: u32 = 320;
/// Height reserved for the figure title in pixels.
pub const TITLE_HEIGHT: u32 = 44;
/// Series with more points than this are decimated for drawing.
pub const DECIMATE_ABOVE: usize = 4000;
/// Approximate number of buckets of the min/max decimation (each keeps ≤ 2 points).
pub const DECIMATE_BUCKETS: usize = 2000;

/// Points with a larger magnitude are treated like non-finite ones.
const MAX_MAGNITUDE: f64 = 1e300;
const FONT: &str = "sans-serif";
const Y_LABEL_AREA: u32 = 78;
const X_LABEL_AREA: u32 = 48;
const MARGIN: u32 = 10;
const MARGIN_RIGHT: u32 = 28;
const CAPTION_HEIGHT: u32 = 30;
const N_X_LABELS: usize = 10;
const N_Y_LABELS: usize = 7;

/// The colour palette of [`Style::Solid`] and [`Style::Dashed`]: Okabe–Ito,
/// distinguishable with the common forms of colour blindness (yellow last,
/// as it is faint on white).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0x00, 0x72, 0xB2), // blue
    RGBColor(0xD5, 0x5E, 0x00), // vermillion
    RGBColor(0x00, 0x9E, 0x73), // bluish green
    RGBColor(0xE6, 0x9F, 0x00), // orange
    RGBColor(0xCC, 0x79, 0xA7), // reddish purple
    RGBColor(0x56, 0xB4, 0xE9), // sky blue
    RGBColor(0x00, 0x00, 0x00), // black
    RGBColor(0xF0, 0xE4, 0x42), // yellow
];

const BOUND_COLOR: RGBColor = RGBColor(0x55, 0x55, 0x55);

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Solid 2 px line in palette colour `i % PALETTE.len()`.
    Solid(usize),
    /// Dashed 2 px line in palette colour `i % PALETTE.len()` (references, estimates).
    Dashed(usize),
    /// Dark grey dashed line, for funnel bounds and other limits.
    Bound,
}

impl Style {
    fn shape(self) -> ShapeStyle {
        let color = match self {
            Style::Solid(i) | Style::Dashed(i) => PALETTE[i % PALETTE.len()],
            Style::Bound => BOUND_COLOR,
        };
        color.stroke_width(2)
    }

    /// Dash length and gap in pixels, or `None` for a solid line.
    fn dash(self) -> Option<(u32, u32)> {
        match self {
            Style::Solid(_) => None,
            Style::Dashed(_) => Some((9, 5)),
            Style::Bound => Some((6, 4)),
        }
    }
}

/// One line of a panel: points `(x[k], y[k])`.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text; an empty label keeps the series out of the legend.
    pub label: String,
    /// Abscissae (same length as `y`).
    pub x: Vec<f64>,
    /// Ordinates (same length as `x`).
    pub y: Vec<f64>,
    /// Line style.
    pub style: Style,
}

impl Series {
    /// A series from its parts.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>, style: Style) -> Self {
        Self {
            label: label.into(),
            x,
            y,
            style,
        }
    }
}

/// One chart: a title, axis labels (with units, e.g. `"t [s]"`) and series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Caption above the chart.
    pub title: String,
    /// Label of the x axis, units included.
    pub x_label: String,
    /// Label of the y axis, units included.
    pub y_label: String,
    /// The lines, drawn in order (later ones on top).
    pub series: Vec<Series>,
    /// Fixed y range `(lo, hi)` (a zoom); `None` = from the data, padded by 5 %. Lines
    /// leaving a fixed range are clipped at its edge.
    pub y_limits: Option<(f64, f64)>,
    /// A heat map drawn instead of the series (see [`Panel::heatmap`]).
    pub heatmap: Option<HeatMap>,
}

/// A grid of cells coloured by value: `values[row][column]`, rows bottom to top.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HeatMap {
    /// Column labels, left to right.
    pub columns: Vec<String>,
    /// Row labels, bottom to top.
    pub rows: Vec<String>,
    /// The values, one row per row label, one value per column; NaN: no value.
    pub values: Vec<Vec<f64>>,
    /// The text printed in each cell (same shape as `values`).
    pub text: Vec<Vec<String>>,
    /// The colour scale: `lo` is the first colour of the ramp, `hi` the last (values outside
    /// are clamped).
    pub range: (f64, f64),
}

impl Panel {
    /// An empty panel with a title and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            y_limits: None,
            heatmap: None,
        }
    }

    /// A panel holding a heat map (no series): columns along x, rows along y.
    pub fn heatmap(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        map: HeatMap,
    ) -> Self {
        Self {
            heatmap: Some(map),
            ..Self::new(title, x_label, y_label)
        }
    }

    /// This panel with a fixed y range (ignored unless `lo < hi`, both finite).
    pub fn with_y_limits(mut self, lo: f64, hi: f64) -> Self {
        self.y_limits = (lo.is_finite() && hi.is_finite() && lo < hi).then_some((lo, hi));
        self
    }

    /// This panel with one more series.
    pub fn with(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }
}

/// A figure: a title and panels stacked vertically (each with its own axes).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Figure {
    /// Title at the top of the figure.
    pub title: String,
    /// Panels, top to bottom.
    pub panels: Vec<Panel>,
}

impl Figure {
    /// An empty figure with a title.
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            panels: Vec::new(),
        }
    }

    /// This figure with one more panel.
    pub fn with(mut self, panel: Panel) -> Self {
        self.panels.push(panel);
        self
    }

    /// Size of the rendered image in pixels: [`WIDTH`] by
    /// [`TITLE_HEIGHT`] + [`PANEL_HEIGHT`] per panel (at least one).
    pub fn pixel_size(&self) -> (u32, u32) {
        let n = self.panels.len().max(1) as u32;
        (WIDTH, TITLE_HEIGHT + PANEL_HEIGHT * n)
    }
}

/// `<stem>.png` and `<stem>.svg`: the suffix is appended, so a stem that
/// already contains a dot keeps it.
pub fn output_paths(stem: &Path) -> (PathBuf, PathBuf) {
    (with_suffix(stem, ".png"), with_suffix(stem, ".svg"))
}

/// Renders `figure` to `<stem>.png` and `<stem>.svg`.
///
/// Each file is drawn under a hidden temporary name in the same directory and
/// renamed into place when complete, so an existing file is either replaced
/// whole or left untouched; the temporary file is removed on failure. The
/// SVG is written first; if the PNG then fails, the complete SVG remains.
///
/// # Errors
/// [`PlotError::Invalid`] for a series whose `x` and `y` lengths differ or a
/// stem without a file name, [`PlotError::Io`] / [`PlotError::Draw`] naming
/// the output file when writing fails (e.g. the directory does not exist).
pub fn render(figure: &Figure, stem: &Path) -> Result<(), PlotError> {
    if stem.file_name().is_none() {
        return Err(PlotError::Invalid(format!(
            "output stem '{}' has no file name",
            stem.display()
        )));
    }
    let prepared = prepare(figure)?;
    let (png_path, svg_path) = output_paths(stem);
    let svg = svg_string(figure, &prepared, &svg_path)?;
    ppc_outdir::write_atomic(&svg_path, svg.as_bytes()).map_err(|e| io_err(&svg_path, e))?;
    let png = png_bytes(figure, &prepared, &png_path)?;
    ppc_outdir::write_atomic(&png_path, &png).map_err(|e| io_err(&png_path, e))
}

/// Renders `figure` as an SVG document in memory (what [`render`] writes to
/// `<stem>.svg`).
///
/// # Errors
/// As [`render`], except that no file is touched.
pub fn render_svg_string(figure: &Figure) -> Result<String, PlotError> {
    let prepared = prepare(figure)?;
    svg_string(figure, &prepared, Path::new("<memory>"))
}

// ---------------------------------------------------------------------------
// Files

fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

fn io_err(path: &Path, source: std::io::Error) -> PlotError {
    PlotError::Io {
        path: path.to_path_buf(),
        source,
    }
}

// ---------------------------------------------------------------------------
// Fonts

/// Registers DejaVu Sans (regular and bold) as plotters' `sans-serif`, once.
fn ensure_fonts() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

// ---------------------------------------------------------------------------
// Data preparation

type Segment = Vec<(f64, f64)>;

struct PreparedSeries {
    segments: Vec<Segment>,
}

struct PreparedPanel {
    series: Vec<PreparedSeries>,
    /// Data ranges, `None` when the panel has no usable point.
    ranges: Option<((f64, f64), (f64, f64))>,
    legend: SeriesLabelPosition,
}

fn usable(v: f64) -> bool {
    v.is_finite() && v.abs() <= MAX_MAGNITUDE
}

fn prepare(figure: &Figure) -> Result<Vec<PreparedPanel>, PlotError> {
    figure
        .panels
        .iter()
        .enumerate()
        .map(|(i, panel)| prepare_panel(i, panel))
        .collect()
}

fn prepare_panel(index: usize, panel: &Panel) -> Result<PreparedPanel, PlotError> {
    if let Some(map) = &panel.heatmap {
        let (nr, nc) = (map.rows.len(), map.columns.len());
        let shape_ok = map.values.len() == nr
            && map.text.len() == nr
            && map.values.iter().all(|r| r.len() == nc)
            && map.text.iter().all(|r| r.len() == nc);
        if !shape_ok {
            return Err(PlotError::Invalid(format!(
                "panel {} ('{}'): a heat map of {nr} rows and {nc} columns needs {nr} rows of {nc} values and texts",
                index + 1,
                panel.title
            )));
        }
        if !(map.range.0.is_finite() && map.range.1.is_finite() && map.range.0 < map.range.1) {
            return Err(PlotError::Invalid(format!(
                "panel {} ('{}'): the heat map's colour range ({}, {}) must be finite with lo < hi",
                index + 1,
                panel.title,
                map.range.0,
                map.range.1
            )));
        }
        return Ok(PreparedPanel {
            series: Vec::new(),
            ranges: None,
            legend: SeriesLabelPosition::UpperRight,
        });
    }
    let mut x_range: Option<(f64, f64)> = None;
    let mut y_range: Option<(f64, f64)> = None;
    let mut series = Vec::with_capacity(panel.series.len());
    for s in &panel.series {
        if s.x.len() != s.y.len() {
            return Err(PlotError::Invalid(format!(
                "panel {} ('{}'), series '{}': x has {} points but y has {}",
                index + 1,
                panel.title,
                s.label,
                s.x.len(),
                s.y.len()
            )));
        }
        let mut segments: Vec<Segment> = Vec::new();
        let mut current: Segment = Vec::new();
        for (&x, &y) in s.x.iter().zip(&s.y) {
            if usable(x) && usable(y) {
                extend(&mut x_range, x);
                extend(&mut y_range, y);
                current.push((x, y));
            } else if !current.is_empty() {
                segments.push(std::mem::take(&mut current));
            }
        }
        if !current.is_empty() {
            segments.push(current);
        }
        if s.x.len() > DECIMATE_ABOVE {
            let bucket = s.x.len().div_ceil(DECIMATE_BUCKETS);
            segments = segments.iter().map(|seg| decimate(seg, bucket)).collect();
        }
        series.push(PreparedSeries { segments });
    }
    let ranges = match (x_range, y_range, panel.y_limits) {
        (Some(x), Some(_), Some(limits)) => Some((pad(x, 0.0), limits)),
        (Some(x), Some(y), None) => Some((pad(x, 0.0), pad(y, 0.05))),
        _ => None,
    };
    if let (Some((_, (lo, hi))), Some(_)) = (ranges, panel.y_limits) {
        // Clip to the fixed range: points outside are pulled onto its edge, so lines stay
        // inside the plotting area.
        for s in &mut series {
            for seg in &mut s.segments {
                for p in seg.iter_mut() {
                    p.1 = p.1.clamp(lo, hi);
                }
            }
        }
    }
    let legend = match ranges {
        Some((x, y)) => choose_legend_corner(panel, &series, x, y),
        None => SeriesLabelPosition::UpperRight,
    };
    Ok(PreparedPanel {
        series,
        ranges,
        legend,
    })
}

fn extend(range: &mut Option<(f64, f64)>, v: f64) {
    *range = Some(match *range {
        None => (v, v),
        Some((lo, hi)) => (lo.min(v), hi.max(v)),
    });
}

/// Pads `(lo, hi)` by `frac` of its width on each side; a (near) zero-width
/// range is widened by 5 % of its magnitude, or to ±1 around zero.
fn pad((lo, hi): (f64, f64), frac: f64) -> (f64, f64) {
    let magnitude = lo.abs().max(hi.abs());
    let span = hi - lo;
    if span > magnitude * 1e-9 && span > 1e-200 {
        let p = span * frac;
        (lo - p, hi + p)
    } else {
        let mid = 0.5 * (lo + hi);
        let p = if magnitude > 1e-200 {
            magnitude * 0.05
        } else {
            1.0
        };
        (mid - p, mid + p)
    }
}

/// Min/max-per-bucket decimation of one contiguous segment: the first and
/// last points, and in each run of `bucket` points the ones with the smallest
/// and largest `y`, in their original order.
fn decimate(seg: &[(f64, f64)], bucket: usize) -> Segment {
    if bucket <= 1 || seg.len() <= 2 {
        return seg.to_vec();
    }
    let mut out = Vec::with_capacity(2 * seg.len() / bucket + 4);
    out.push(seg[0]);
    let mut last_index = 0;
    for (c, chunk) in seg.chunks(bucket).enumerate() {
        let base = c * bucket;
        let (mut i_min, mut i_max) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[i_min].1 {
                i_min = i;
            }
            if p.1 > chunk[i_max].1 {
                i_max = i;
            }
        }
        let (a, b) = if i_min <= i_max {
            (i_min, i_max)
        } else {
            (i_max, i_min)
        };
        for i in [base + a, base + b] {
            if i > last_index {
                out.push(seg[i]);
                last_index = i;
            }
        }
    }
    if last_index != seg.len() - 1 {
        out.push(seg[seg.len() - 1]);
    }
    out
}

/// Picks the legend corner that covers the fewest drawn segments, preferring
/// upper right, then upper left, lower right, lower left.
fn choose_legend_corner(
    panel: &Panel,
    series: &[PreparedSeries],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> SeriesLabelPosition {
    let labels: Vec<&str> = panel
        .series
        .iter()
        .map(|s| s.label.as_str())
        .filter(|l| !l.is_empty())
        .collect();
    if labels.is_empty() {
        return SeriesLabelPosition::UpperRight;
    }
    // Approximate sizes in pixels (font size 14, a 28 px sample line).
    let plot_w = f64::from(WIDTH - Y_LABEL_AREA - MARGIN - MARGIN_RIGHT);
    let plot_h = f64::from(PANEL_HEIGHT - CAPTION_HEIGHT - X_LABEL_AREA - 2 * MARGIN);
    let chars = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64;
    let box_w = (chars * 8.0 + 28.0 + 24.0 + 10.0) / plot_w;
    let box_h = (labels.len() as f64 * 20.0 + 16.0) / plot_h;
    let (bw, bh) = (box_w.min(1.0), box_h.min(1.0));
    let corners = [
        (SeriesLabelPosition::UpperRight, (1.0 - bw, 1.0 - bh)),
        (SeriesLabelPosition::UpperLeft, (0.0, 1.0 - bh)),
        (SeriesLabelPosition::LowerRight, (1.0 - bw, 0.0)),
        (SeriesLabelPosition::LowerLeft, (0.0, 0.0)),
    ];
    let sx = if x1 > x0 { 1.0 / (x1 - x0) } else { 0.0 };
    let sy = if y1 > y0 { 1.0 / (y1 - y0) } else { 0.0 };
    let mut best = (usize::MAX, SeriesLabelPosition::UpperRight);
    for (pos, (u0, v0)) in corners {
        let rect = (u0, v0, u0 + bw, v0 + bh);
        let mut hits = 0usize;
        for s in series {
            for seg in &s.segments {
                let norm = |p: &(f64, f64)| ((p.0 - x0) * sx, (p.1 - y0) * sy);
                if seg.len() == 1 {
                    let p = norm(&seg[0]);
                    hits += usize::from(segment_hits_rect(p, p, rect));
                }
                for w in seg.windows(2) {
                    hits += usize::from(segment_hits_rect(norm(&w[0]), norm(&w[1]), rect));
                }
            }
        }
        if hits < best.0 {
            best = (hits, pos);
        }
        if hits == 0 {
            break;
        }
    }
    best.1
}

/// Liang–Barsky test: does the segment `a`–`b` meet the rectangle
/// `(u0, v0, u1, v1)`?
fn segment_hits_rect(a: (f64, f64), b: (f64, f64), (u0, v0, u1, v1): (f64, f64, f64, f64)) -> bool {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (p, q) in [
        (-dx, a.0 - u0),
        (dx, u1 - a.0),
        (-dy, a.1 - v0),
        (dy, v1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

// ---------------------------------------------------------------------------
// Tick labels

#[derive(Clone, Copy)]
enum NumberFormat {
    Fixed(usize),
    Scientific(usize),
}

/// A tick-label format shared by all key points of `lo..hi`: the fewest
/// decimals that show each tick exactly, scientific notation for very large
/// or very small magnitudes.
fn tick_format(lo: f64, hi: f64, n: usize) -> impl Fn(&f64) -> String {
    let ticks = RangedCoordf64::from(lo..hi).key_points(n);
    let step = ticks
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(f64::INFINITY, f64::min);
    let magnitude = ticks.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let tol = if step.is_finite() && step > 0.0 {
        step * 1e-6
    } else {
        magnitude * 1e-9
    };
    let exact = move |s: &str, v: f64| s.parse::<f64>().is_ok_and(|p| (p - v).abs() <= tol);
    let fits = |fmt: NumberFormat| ticks.iter().all(|&v| exact(&format_number(fmt, v), v));
    let scientific = magnitude >= 1e5 || (magnitude > 0.0 && magnitude < 1e-3);
    let fixed = (0..=6).map(NumberFormat::Fixed).find(|&f| fits(f));
    let format = match (scientific, fixed) {
        (false, Some(f)) => f,
        _ => (0..=8)
            .map(NumberFormat::Scientific)
            .find(|&f| fits(f))
            .unwrap_or(NumberFormat::Scientific(3)),
    };
    move |&v: &f64| {
        if matches!(format, NumberFormat::Scientific(_)) && v.abs() <= tol {
            return "0".to_string();
        }
        let s = format_number(format, v);
        let s = if exact(&s, v) { s } else { format!("{v}") };
        // Typographic minus sign.
        s.replace('-', "\u{2212}")
    }
}

fn format_number(format: NumberFormat, v: f64) -> String {
    let s = match format {
        NumberFormat::Fixed(d) => format!("{v:.d$}"),
        NumberFormat::Scientific(d) => format!("{v:.d$e}"),
    };
    // "-0.00" → "0.00"
    if s.starts_with('-') && s[1..].chars().all(|c| matches!(c, '0' | '.' | 'e')) {
        s[1..].to_string()
    } else {
        s
    }
}

// ---------------------------------------------------------------------------
// Drawing

/// A drawing failure. plotters' bitmap backend shows the I/O error of its encoder only
/// through a Rust debug value (`ImageError(IoError(Custom { .. }))`): an OS error in the
/// message (`(os error N)`, the standard library's form) becomes that I/O error, said in
/// words (a full disk is "No space left on device (os error 28)"), as [`PlotError::Io`].
fn draw_error(path: &Path, e: impl std::fmt::Display) -> PlotError {
    let message = e.to_string();
    let os = message
        .split("(os error ")
        .nth(1)
        .and_then(|rest| rest.split(')').next())
        .and_then(|n| n.parse::<i32>().ok());
    match os {
        Some(code) => PlotError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::from_raw_os_error(code),
        },
        None => PlotError::Draw {
            path: path.to_path_buf(),
            message,
        },
    }
}

fn svg_string(
    figure: &Figure,
    prepared: &[PreparedPanel],
    path: &Path,
) -> Result<String, PlotError> {
    ensure_fonts()?;
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, figure.pixel_size()).into_drawing_area();
        draw_figure(&root, figure, prepared).map_err(|e| draw_error(path, e))?;
        root.present().map_err(|e| draw_error(path, e))?;
    }
    Ok(buf)
}

/// The PNG file of `figure`: drawn into an RGB buffer in memory, encoded by the `png` crate
/// (8-bit RGB, no alpha), `path` naming it in errors. (plotters' own encoder would bring in
/// the whole `image` crate, the largest unit of the build, for this one call.)
fn png_bytes(
    figure: &Figure,
    prepared: &[PreparedPanel],
    path: &Path,
) -> Result<Vec<u8>, PlotError> {
    ensure_fonts()?;
    let (w, h) = figure.pixel_size();
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = TextFix(BitMapBackend::with_buffer(&mut rgb, (w, h))).into_drawing_area();
        draw_figure(&root, figure, prepared).map_err(|e| draw_error(path, e))?;
        root.present().map_err(|e| draw_error(path, e))?;
    }
    let mut out = Vec::with_capacity(rgb.len() / 8);
    {
        let mut encoder = png::Encoder::new(&mut out, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(|e| draw_error(path, e))?;
        writer
            .write_image_data(&rgb)
            .map_err(|e| draw_error(path, e))?;
        writer.finish().map_err(|e| draw_error(path, e))?;
    }
    Ok(out)
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: &Figure,
    prepared: &[PreparedPanel],
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let body = if figure.title.is_empty() {
        root.clone()
    } else {
        let (title, body) = root.split_vertically(TITLE_HEIGHT);
        let style = TextStyle::from((FONT, 24).into_font().style(FontStyle::Bold))
            .color(&BLACK)
            .pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            ));
        let (w, h) = title.dim_in_pixel();
        title.draw_text(&figure.title, &style, (w as i32 / 2, h as i32 / 2 + 2))?;
        body
    };
    if figure.panels.is_empty() {
        let (w, h) = body.dim_in_pixel();
        let style = TextStyle::from((FONT, 16).into_font())
            .color(&RGBColor(100, 100, 100))
            .pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            ));
        body.draw_text("no panels", &style, (w as i32 / 2, h as i32 / 2))?;
        return Ok(());
    }
    let areas = body.split_evenly((figure.panels.len(), 1));
    for ((area, panel), prep) in areas.iter().zip(&figure.panels).zip(prepared) {
        match &panel.heatmap {
            Some(map) => draw_heatmap(area, panel, map)?,
            None => draw_panel(area, panel, prep)?,
        }
    }
    Ok(())
}

/// The ramp of heat maps: anchors of a perceptually ordered dark blue - green - yellow scale
/// (viridis' end points and quartiles), interpolated linearly.
const RAMP: [(u8, u8, u8); 5] = [
    (0x44, 0x01, 0x54),
    (0x3B, 0x52, 0x8B),
    (0x21, 0x91, 0x8C),
    (0x5E, 0xC9, 0x62),
    (0xFD, 0xE7, 0x25),
];

/// The colour of `v` on the scale `(lo, hi)`; NaN is light grey.
pub fn heat_color(v: f64, (lo, hi): (f64, f64)) -> RGBColor {
    if v.is_nan() {
        return RGBColor(0xDD, 0xDD, 0xDD);
    }
    let x = ((v - lo) / (hi - lo)).clamp(0.0, 1.0) * (RAMP.len() - 1) as f64;
    let i = (x.floor() as usize).min(RAMP.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (RAMP[i], RAMP[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn draw_heatmap<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    map: &HeatMap,
) -> DrawResult<DB> {
    let (nc, nr) = (map.columns.len().max(1), map.rows.len().max(1));
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(MARGIN)
        .margin_right(MARGIN_RIGHT)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA);
    if !panel.title.is_empty() {
        builder.caption(&panel.title, (FONT, 18));
    }
    let mut chart = builder.build_cartesian_2d(0.0..nc as f64, 0.0..nr as f64)?;
    // Labels at the cells' centres: the formatter names the cell a key point falls in when it
    // is a centre, nothing otherwise.
    let label = |labels: &[String], v: f64| -> String {
        let i = v - 0.5;
        if (i - i.round()).abs() < 1e-9 && i >= 0.0 {
            labels.get(i.round() as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    let x_fmt = |v: &f64| label(&map.columns, *v);
    let y_fmt = |v: &f64| label(&map.rows, *v);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(2 * nc + 1)
        .y_labels(2 * nr + 1)
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style((FONT, 15).into_font().color(&BLACK))
        .axis_desc_style((FONT, 16).into_font().color(&BLACK))
        .axis_style(RGBColor(0x30, 0x30, 0x30))
        .draw()?;
    for (r, row) in map.values.iter().enumerate() {
        for (c, &v) in row.iter().enumerate() {
            let color = heat_color(v, map.range);
            let (x0, y0) = (c as f64, r as f64);
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x0, y0), (x0 + 1.0, y0 + 1.0)],
                color.filled(),
            )))?;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x0, y0), (x0 + 1.0, y0 + 1.0)],
                WHITE.stroke_width(1),
            )))?;
            // Dark text on light cells, white on dark ones (relative luminance).
            let lum = 0.2126 * f64::from(color.0)
                + 0.7152 * f64::from(color.1)
                + 0.0722 * f64::from(color.2);
            let ink = if lum > 140.0 { BLACK } else { WHITE };
            let style = TextStyle::from((FONT, 15).into_font()).color(&ink).pos(
                plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Center,
                ),
            );
            let text = map.text[r][c].as_str();
            if !text.is_empty() {
                chart.draw_series(std::iter::once(Text::new(
                    text.to_string(),
                    (x0 + 0.5, y0 + 0.5),
                    style,
                )))?;
            }
        }
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    prep: &PreparedPanel,
) -> DrawResult<DB> {
    let ((x0, x1), (y0, y1)) = prep.ranges.unwrap_or(((0.0, 1.0), (-1.0, 1.0)));
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(MARGIN)
        .margin_right(MARGIN_RIGHT)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA);
    if !panel.title.is_empty() {
        builder.caption(&panel.title, (FONT, 18));
    }
    let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1)?;

    let x_fmt = tick_format(x0, x1, N_X_LABELS);
    let y_fmt = tick_format(y0, y1, N_Y_LABELS);
    chart
        .configure_mesh()
        .x_labels(N_X_LABELS)
        .y_labels(N_Y_LABELS)
        .max_light_lines(4)
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style((FONT, 15).into_font().color(&BLACK))
        .axis_desc_style((FONT, 16).into_font().color(&BLACK))
        .bold_line_style(RGBColor(0xD0, 0xD0, 0xD0))
        .light_line_style(RGBColor(0xEE, 0xEE, 0xEE))
        .axis_style(RGBColor(0x30, 0x30, 0x30))
        .draw()?;

    if prep.ranges.is_none() {
        let style = TextStyle::from((FONT, 16).into_font())
            .color(&RGBColor(100, 100, 100))
            .pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            ));
        chart.draw_series(std::iter::once(Text::new(
            "no data",
            (0.5 * (x0 + x1), 0.5 * (y0 + y1)),
            style,
        )))?;
    }

    let mut any_label = false;
    for (series, prepared) in panel.series.iter().zip(&prep.series) {
        let shape = series.style.shape();
        for seg in &prepared.segments {
            if seg.len() == 1 {
                chart.draw_series(std::iter::once(Circle::new(seg[0], 2, shape.filled())))?;
                continue;
            }
            match series.style.dash() {
                None => {
                    chart.draw_series(LineSeries::new(seg.iter().copied(), shape))?;
                }
                Some((dash, gap)) => {
                    chart.draw_series(DashedLineSeries::new(
                        seg.iter().copied(),
                        dash,
                        gap,
                        shape,
                    ))?;
                }
            }
        }
        if !series.label.is_empty() {
            any_label = true;
            let anno = chart.draw_series(std::iter::empty::<Circle<(f64, f64), u32>>())?;
            anno.label(series.label.as_str());
            match series.style.dash() {
                None => {
                    anno.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 28, y)], shape));
                }
                Some((dash, gap)) => {
                    anno.legend(move |(x, y)| {
                        DashedPathElement::new(vec![(x, y), (x + 28, y)], dash, gap, shape)
                    });
                }
            }
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .position(prep.legend.clone())
            .margin(10)
            .legend_area_size(34)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(0x80, 0x80, 0x80))
            .label_font((FONT, 15).into_font().color(&BLACK))
            .draw()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_extremes_and_endpoints() {
        let seg: Segment = (0..10_000)
            .map(|i| (i as f64, if i == 4321 { 50.0 } else { (i as f64).sin() }))
            .collect();
        let d = decimate(&seg, 5);
        assert!(d.len() <= 2 * 2000 + 2);
        assert_eq!(d[0], seg[0]);
        assert_eq!(*d.last().unwrap(), seg[9999]);
        assert!(d.contains(&(4321.0, 50.0)));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "order kept");
    }

    #[test]
    fn fixed_y_limits_set_the_range_and_clip_the_points() {
        let panel = Panel::new("p", "x", "y")
            .with(Series::new(
                "s",
                vec![0.0, 1.0, 2.0],
                vec![-5.0, 0.1, 5.0],
                Style::Solid(0),
            ))
            .with_y_limits(-1.0, 1.0);
        let prepared = prepare_panel(0, &panel).unwrap();
        let (_, y) = prepared.ranges.unwrap();
        assert_eq!(y, (-1.0, 1.0));
        let ys: Vec<f64> = prepared.series[0].segments[0].iter().map(|p| p.1).collect();
        assert_eq!(ys, vec![-1.0, 0.1, 1.0]);
        assert_eq!(
            Panel::new("p", "x", "y").with_y_limits(1.0, -1.0).y_limits,
            None
        );
    }

    #[test]
    fn padding_of_degenerate_ranges() {
        assert_eq!(pad((0.0, 0.0), 0.05), (-1.0, 1.0));
        let (lo, hi) = pad((2.0, 2.0), 0.05);
        assert!(lo < 2.0 && hi > 2.0);
        let (lo, hi) = pad((0.0, 10.0), 0.05);
        assert!((lo + 0.5).abs() < 1e-12 && (hi - 10.5).abs() < 1e-12);
    }

    #[test]
    fn tick_labels_are_tidy() {
        let f = tick_format(0.0, 10.0, 10);
        assert_eq!(f(&2.0), "2");
        let f = tick_format(-0.05, 0.05, 7);
        assert_eq!(f(&0.02), "0.02");
        assert_eq!(f(&-0.0), "0.00");
        assert_eq!(f(&-0.03), "\u{2212}0.03");
        let f = tick_format(0.0, 2e-6, 7);
        assert!(f(&1e-6).contains('e'));
        assert_eq!(f(&0.0), "0");
    }

    #[test]
    fn legend_avoids_covered_corner() {
        // A line high on the right and low on the left: upper right is covered.
        let x: Vec<f64> = (0..100).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|v| v / 99.0).collect();
        let panel = Panel::new("p", "x", "y").with(Series::new("s", x, y, Style::Solid(0)));
        let prep = prepare_panel(0, &panel).unwrap();
        assert_eq!(prep.legend, SeriesLabelPosition::UpperLeft);
    }
}
