//! Deterministic PNG and SVG line charts of simulation runs, on top of
//! [plotters](https://docs.rs/plotters).
//!
//! The crate knows nothing about the simulator: it draws plain data.
//!
//! * [`Figure`] / [`Panel`] / [`Series`] / [`Style`] and [`render`]: a
//!   figure is a title and panels stacked vertically, each with a caption,
//!   axis labels (units included by the caller, e.g. `"t [s]"`), a grid and
//!   a legend; [`render`] writes `<stem>.png` and `<stem>.svg` atomically.
//!   How non-finite values, degenerate ranges and very long series are
//!   handled is described in the [`figure`] module. A panel may hold a [`HeatMap`]
//!   instead ([`Panel::heatmap`]): labelled cells coloured by value, each with its text.
//! * [`Table`]: named numeric columns read from a CSV file with a header row,
//!   e.g. a run's `trajectory.csv`.
//! * [`run_figures`] / [`render_run`]: the standard figures of one run
//!   (tracking, position and velocity funnels, torques, disturbance, delays)
//!   from such a table.
//!
//! Text is measured and rasterised with DejaVu Sans, embedded from the
//! `dejavu` crate (no system fonts are used), so Greek letters and
//! subscripts such as `λ₁₂`, `σ`, `τᵤ` render everywhere. Output is
//! byte-for-byte reproducible.
//!
//! # Example
//!
//! ```
//! use ppc_plot::{Figure, Panel, Series, Style, render};
//!
//! let t: Vec<f64> = (0..=200).map(|k| k as f64 * 0.01).collect();
//! let q: Vec<f64> = t.iter().map(|t| (2.0 * t).sin()).collect();
//! let q_ref: Vec<f64> = t.iter().map(|t| (2.0 * t - 0.1).sin()).collect();
//! let figure = Figure::new("Joint tracking").with(
//!     Panel::new("Joint 1", "t [s]", "q₁ [rad]")
//!         .with(Series::new("q₁ actual", t.clone(), q, Style::Solid(0)))
//!         .with(Series::new("q₁ reference", t, q_ref, Style::Dashed(1))),
//! );
//! let stem = std::env::temp_dir().join(format!("ppc_plot_doc_{}", std::process::id()));
//! render(&figure, &stem)?;
//! let (png, svg) = ppc_plot::output_paths(&stem);
//! assert!(png.exists() && svg.exists());
//! # std::fs::remove_file(png)?;
//! # std::fs::remove_file(svg)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
pub mod figure;
mod run;
mod table;
mod text;

pub use error::PlotError;
pub use figure::{
    Figure, HeatMap, PALETTE, Panel, Series, Style, heat_color, output_paths, render,
    render_svg_string,
};
pub use run::{RUN_STEMS, render_run, run_figures};
pub use table::Table;
