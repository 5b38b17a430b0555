//! "Robustness to the link": the proposed PPC, Bechlioulis's PPC and PD + gravity over a grid
//! of random links (`scenarios/paper/robustness.toml`: jitter x loss rate x burstiness, several
//! seeds per cell), as heat maps of the fraction of runs that kept the funnel and of their
//! RMSE, a table of the largest loss rate and jitter every seed survived, and verdicts
//! computed from the runs.
//!
//! A run *kept the funnel* when it completed (no violation of the controller's funnel, no
//! divergence, no lost link) and the true error stayed inside `lambda_i1` on every joint
//! (`max_error_over_bound < 1`): the same yardstick for the PPC laws and for PD + gravity,
//! which has no funnel of its own.
//!
//! A cell's link is read from its sweep point (the state direction's keys; the sweep file
//! impairs both directions alike): the jitter, and the Gilbert-Elliott chain `(ge_p, ge_r)`:
//! loss rate `ge_p / (ge_p + ge_r)`, i.i.d. when `ge_p + ge_r = 1`, else bursts of `1 / ge_r`
//! packets on average.

use ppc_plot::{Figure, HeatMap, Panel};
use ppc_sim::RunMetrics;

use crate::ReproduceError;
use crate::figures::FigureSpec;
use crate::report::Doc;
use crate::runner::Results;
use crate::tables::{TextTable, completed};

/// The study's sweeps (manifest ids) and how the report names their controllers.
pub const CONTROLLERS: [(&str, &str); 3] = [
    ("robust_ppc", "proposed PPC"),
    ("robust_bechlioulis", "Bechlioulis's PPC"),
    ("robust_pd_gravity", "PD + gravity"),
];

/// How losses come.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Burst {
    /// Independent losses.
    Iid,
    /// Bursts of this many packets on average.
    Mean(f64),
}

impl Burst {
    /// `"i.i.d. loss"` or `"bursts of 20"`.
    pub fn label(self) -> String {
        match self {
            Burst::Iid => "i.i.d. loss".into(),
            Burst::Mean(b) => format!("bursts of {}", short(b)),
        }
    }

    fn order(self) -> f64 {
        match self {
            Burst::Iid => 0.0,
            Burst::Mean(b) => b,
        }
    }
}

/// One cell of the grid for one controller: its seeds' runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// Jitter scale \[s\].
    pub jitter: f64,
    /// Stationary loss rate.
    pub loss: f64,
    /// Burstiness.
    pub burst: Burst,
    /// Runs (seeds).
    pub runs: usize,
    /// Runs that kept the funnel.
    pub kept: usize,
    /// Mean joint-1 RMSE of the runs that kept it \[rad\].
    pub rmse: Option<f64>,
    /// Mean fraction of the run with `tau_u > taubar_u`.
    pub above_bound: f64,
}

/// One controller's grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// Manifest id of its sweep.
    pub id: String,
    /// How the report names the controller.
    pub label: String,
    /// The cells, in the sweep's order.
    pub cells: Vec<Cell>,
    /// Runs that completed but whose true error left `lambda_i1` (PD + gravity has no funnel
    /// of its own to stop it).
    pub completed_outside: usize,
    /// Mean fraction of time with `tau_u > taubar_u` over the runs that kept the funnel and
    /// over those that did not (`None` without such runs).
    pub above_bound_kept: Option<f64>,
    /// The same over the runs that lost it.
    pub above_bound_lost: Option<f64>,
    /// The runs' horizon \[s\].
    pub t_end: f64,
}

/// Whether a run kept the funnel (see the module docs).
pub fn kept(m: &RunMetrics) -> bool {
    completed(m) && m.joints.iter().all(|j| j.max_error_over_bound < 1.0)
}

fn short(x: f64) -> String {
    ppc_sim::config::fmt(x)
}

/// Rounds a loss rate recovered from `(ge_p, ge_r)` to 9 decimals (the file's values are
/// rounded to 12 digits).
fn tidy(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Reads one controller's sweep into its grid.
pub fn study(r: &Results, id: &str, label: &str) -> Result<Study, ReproduceError> {
    let sw = r.sweep(id)?;
    let key = |name: &str| {
        sw.keys
            .iter()
            .position(|k| k == name)
            .ok_or_else(|| {
                ReproduceError::Input(format!(
                    "sweep `{id}` has no axis `{name}`: the robustness study reads the state link's jitter, ge_p and ge_r from its axes (scenarios/paper/robustness.toml)"
                ))
            })
    };
    let (kj, kp, kr) = (
        key("delay.state.jitter")?,
        key("delay.state.ge_p")?,
        key("delay.state.ge_r")?,
    );
    let value = |values: &[String], k: usize| -> Result<f64, ReproduceError> {
        values[k].parse::<f64>().map_err(|_| {
            ReproduceError::Input(format!(
                "sweep `{id}`: axis value `{}` is not a number",
                values[k]
            ))
        })
    };
    let mut cells = Vec::new();
    let (mut outside, mut kept_above, mut lost_above) = (0, Vec::new(), Vec::new());
    for (values, pts) in sw.groups() {
        let (jitter, p, q) = (value(values, kj)?, value(values, kp)?, value(values, kr)?);
        let loss = if p + q > 0.0 { tidy(p / (p + q)) } else { 0.0 };
        let burst = if (p + q - 1.0).abs() < 1e-9 {
            Burst::Iid
        } else {
            Burst::Mean(tidy(1.0 / q))
        };
        let ok: Vec<&&crate::runner::Point> = pts.iter().filter(|p| kept(&p.metrics)).collect();
        outside += pts
            .iter()
            .filter(|p| completed(&p.metrics) && !kept(&p.metrics))
            .count();
        for p in &pts {
            let f = p.metrics.input_delay.fraction_above_bound;
            if kept(&p.metrics) {
                kept_above.push(f);
            } else {
                lost_above.push(f);
            }
        }
        let rmse: Vec<f64> = ok.iter().map(|p| p.metrics.joints[0].rmse).collect();
        let above: Vec<f64> = pts
            .iter()
            .map(|p| p.metrics.input_delay.fraction_above_bound)
            .collect();
        cells.push(Cell {
            jitter,
            loss,
            burst,
            runs: pts.len(),
            kept: ok.len(),
            rmse: mean(&rmse),
            above_bound: mean(&above).unwrap_or(0.0),
        });
    }
    Ok(Study {
        id: id.to_string(),
        label: label.to_string(),
        cells,
        completed_outside: outside,
        above_bound_kept: mean(&kept_above),
        above_bound_lost: mean(&lost_above),
        t_end: sw.points.first().map_or(0.0, |p| p.metrics.t_end),
    })
}

/// Every controller's grid.
pub fn studies(r: &Results) -> Result<Vec<Study>, ReproduceError> {
    CONTROLLERS
        .iter()
        .map(|(id, label)| study(r, id, label))
        .collect()
}

/// The sorted distinct values of `f` over the cells.
fn levels<T: Copy + PartialEq>(
    cells: &[Cell],
    f: impl Fn(&Cell) -> T,
    key: impl Fn(T) -> f64,
) -> Vec<T> {
    let mut out: Vec<T> = Vec::new();
    for c in cells {
        let v = f(c);
        if !out.contains(&v) {
            out.push(v);
        }
    }
    out.sort_by(|a, b| key(*a).total_cmp(&key(*b)));
    out
}

impl Study {
    /// The jitter levels, ascending.
    pub fn jitters(&self) -> Vec<f64> {
        levels(&self.cells, |c| c.jitter, |x| x)
    }

    /// The loss levels, ascending.
    pub fn losses(&self) -> Vec<f64> {
        levels(&self.cells, |c| c.loss, |x| x)
    }

    /// The burstiness levels, i.i.d. first, then by burst length.
    pub fn bursts(&self) -> Vec<Burst> {
        levels(&self.cells, |c| c.burst, Burst::order)
    }

    /// The cell at `(burst, jitter, loss)`, if the grid has it.
    pub fn cell(&self, burst: Burst, jitter: f64, loss: f64) -> Option<&Cell> {
        self.cells
            .iter()
            .find(|c| c.burst == burst && c.jitter == jitter && c.loss == loss)
    }

    /// Runs, and runs that kept the funnel, over the whole grid (or one burstiness level).
    pub fn totals(&self, burst: Option<Burst>) -> (usize, usize) {
        self.cells
            .iter()
            .filter(|c| burst.is_none_or(|b| c.burst == b))
            .fold((0, 0), |(n, k), c| (n + c.runs, k + c.kept))
    }

    /// Whether every seed of the cell kept the funnel (a missing cell does not count).
    fn all_kept(&self, burst: Burst, jitter: f64, loss: f64) -> bool {
        self.cell(burst, jitter, loss)
            .is_some_and(|c| c.kept == c.runs && c.runs > 0)
    }

    /// The largest loss rate `L` of the grid such that every cell at `jitter` with a loss
    /// rate up to `L` kept the funnel in every seed.
    pub fn largest_loss_at(&self, burst: Burst, jitter: f64) -> Option<f64> {
        self.losses()
            .into_iter()
            .take_while(|&l| self.all_kept(burst, jitter, l))
            .last()
    }

    /// The largest jitter `J` of the grid such that every cell without loss and a jitter up
    /// to `J` kept the funnel in every seed.
    pub fn largest_jitter_without_loss(&self, burst: Burst) -> Option<f64> {
        let zero = *self.losses().first()?;
        self.jitters()
            .into_iter()
            .take_while(|&j| self.all_kept(burst, j, zero))
            .last()
    }

    /// The largest loss rate `L` such that every cell with a loss rate up to `L`, at every
    /// jitter of the grid, kept the funnel in every seed.
    pub fn largest_loss_at_every_jitter(&self, burst: Burst) -> Option<f64> {
        self.losses()
            .into_iter()
            .take_while(|&l| self.jitters().iter().all(|&j| self.all_kept(burst, j, l)))
            .last()
    }
}

fn pct(x: f64) -> String {
    format!("{} %", short(100.0 * x))
}

fn ms(x: f64) -> String {
    format!("{} ms", short(1e3 * x))
}

/// A fraction of time as a percentage with one decimal.
fn share(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

/// A limit found on the grid: `none` when even the first level failed, "at least X (the
/// grid's largest)" when the last level held (the limit lies beyond the grid).
fn limit(x: Option<f64>, top: Option<f64>, f: fn(f64) -> String) -> String {
    match x {
        None => "none".into(),
        Some(v) if Some(v) == top => format!("at least {} (the grid's largest)", f(v)),
        Some(v) => f(v),
    }
}

/// The table per controller and burstiness: runs kept, the largest loss rate without
/// jitter, the largest jitter without loss, and the largest loss rate at every jitter.
pub fn limits_table(studies: &[Study]) -> TextTable {
    let mut t = TextTable {
        header: [
            "controller",
            "losses",
            "runs kept",
            "largest loss rate, no jitter",
            "largest jitter, no loss",
            "largest loss rate at every jitter",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        rows: Vec::new(),
    };
    for s in studies {
        let first_jitter = s.jitters().first().copied().unwrap_or(0.0);
        let (top_loss, top_jitter) = (s.losses().last().copied(), s.jitters().last().copied());
        for b in s.bursts() {
            let (n, k) = s.totals(Some(b));
            t.rows.push(vec![
                s.label.clone(),
                b.label(),
                format!("{k}/{n}"),
                limit(s.largest_loss_at(b, first_jitter), top_loss, pct),
                limit(s.largest_jitter_without_loss(b), top_jitter, ms),
                limit(s.largest_loss_at_every_jitter(b), top_loss, pct),
            ]);
        }
    }
    t
}

/// Every cell of every controller, for `robustness.csv`.
pub fn cells_table(studies: &[Study]) -> TextTable {
    let mut t = TextTable {
        header: [
            "controller",
            "burst_mean_packets",
            "jitter [s]",
            "loss_rate",
            "runs",
            "kept",
            "rmse_1_kept_mean [rad]",
            "fraction_above_bound_mean",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        rows: Vec::new(),
    };
    for s in studies {
        for c in &s.cells {
            t.rows.push(vec![
                s.id.trim_start_matches("robust_").to_string(),
                match c.burst {
                    Burst::Iid => "iid".into(),
                    Burst::Mean(b) => short(b),
                },
                short(c.jitter),
                short(c.loss),
                c.runs.to_string(),
                c.kept.to_string(),
                c.rmse.map(|x| format!("{x:?}")).unwrap_or_default(),
                format!("{:?}", c.above_bound),
            ]);
        }
    }
    t
}

/// The two heat-map figures: the fraction of runs that kept the funnel, and the mean
/// joint-1 RMSE of those that did, one panel per controller and burstiness.
pub fn figures(studies: &[Study]) -> Vec<FigureSpec> {
    let mut kept_fig = Figure::new("Robustness: runs that kept the funnel, per link");
    let mut rmse_fig = Figure::new("Robustness: joint-1 RMSE of the runs that kept the funnel");
    // One colour scale for every RMSE panel: log10 over the grid.
    let all: Vec<f64> = studies
        .iter()
        .flat_map(|s| s.cells.iter().filter_map(|c| c.rmse))
        .filter(|x| *x > 0.0)
        .collect();
    let lo = all.iter().copied().fold(f64::INFINITY, f64::min).log10();
    let hi = all
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max)
        .log10();
    let range = if lo.is_finite() && hi.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (lo.min(0.0) - 1.0, lo.max(0.0) + 1.0)
    };
    for s in studies {
        let (jitters, losses) = (s.jitters(), s.losses());
        let columns: Vec<String> = losses.iter().map(|l| short(100.0 * l)).collect();
        let rows: Vec<String> = jitters.iter().map(|j| short(1e3 * j)).collect();
        for b in s.bursts() {
            let grid = |f: &dyn Fn(&Cell) -> (f64, String)| -> (Vec<Vec<f64>>, Vec<Vec<String>>) {
                let mut values = Vec::new();
                let mut text = Vec::new();
                for &j in &jitters {
                    let (v, t): (Vec<f64>, Vec<String>) = losses
                        .iter()
                        .map(|&l| match s.cell(b, j, l) {
                            Some(c) => f(c),
                            None => (f64::NAN, String::new()),
                        })
                        .unzip();
                    values.push(v);
                    text.push(t);
                }
                (values, text)
            };
            let (values, text) = grid(&|c| {
                (
                    c.kept as f64 / c.runs.max(1) as f64,
                    format!("{}/{}", c.kept, c.runs),
                )
            });
            kept_fig = kept_fig.with(Panel::heatmap(
                format!("{}, {}", s.label, b.label()),
                "loss rate [%]",
                "jitter [ms]",
                HeatMap {
                    columns: columns.clone(),
                    rows: rows.clone(),
                    values,
                    text,
                    range: (0.0, 1.0),
                },
            ));
            let (values, text) = grid(&|c| match c.rmse {
                Some(x) => (x.log10(), format!("{:.3}", 1e3 * x)),
                None => (f64::NAN, "lost".into()),
            });
            rmse_fig = rmse_fig.with(Panel::heatmap(
                format!("{}, {} (RMSE in mrad)", s.label, b.label()),
                "loss rate [%]",
                "jitter [ms]",
                HeatMap {
                    columns: columns.clone(),
                    rows: rows.clone(),
                    values,
                    text,
                    range,
                },
            ));
        }
    }
    vec![
        FigureSpec {
            stem: "robustness-funnel".into(),
            figure: kept_fig,
            caption: "Seeds that kept the funnel (completed, and the true error inside lambda_i1 on every joint) per cell of jitter (rows) and loss rate (columns), for each controller and burstiness; yellow: all, dark: none.".into(),
        },
        FigureSpec {
            stem: "robustness-rmse".into(),
            figure: rmse_fig,
            caption: "Mean joint-1 RMSE [mrad] of the seeds that kept the funnel (\"lost\": none did), one colour scale (logarithmic) for every panel.".into(),
        },
    ]
}

/// The burst level with the longest bursts, if the grid has one.
fn longest_bursts(s: &Study) -> Option<Burst> {
    s.bursts()
        .into_iter()
        .rfind(|b| matches!(b, Burst::Mean(_)))
}

/// The section's verdicts, each computed from the runs.
pub fn verdicts(studies: &[Study]) -> Vec<String> {
    let mut out = Vec::new();
    let mut ranked: Vec<&Study> = studies.iter().collect();
    // Most runs kept first (a stable sort: ties keep the manifest's order).
    ranked.sort_by_key(|s| std::cmp::Reverse(s.totals(None).1));
    let totals: Vec<String> = ranked
        .iter()
        .map(|s| {
            let (n, k) = s.totals(None);
            format!("{} {k} of {n}", s.label)
        })
        .collect();
    out.push(format!(
        "Runs that kept the funnel, most first: {}.",
        totals.join(", ")
    ));
    // The proposed law against the delay-unaware one, level by level.
    if let (Some(p), Some(b)) = (studies.first(), studies.get(1)) {
        let mut more = Vec::new();
        let mut fewer = Vec::new();
        let mut same = Vec::new();
        for burst in p.bursts() {
            let (kp, kb) = (p.totals(Some(burst)).1, b.totals(Some(burst)).1);
            let entry = format!("{} ({kp} against {kb})", burst.label());
            match kp.cmp(&kb) {
                std::cmp::Ordering::Greater => more.push(entry),
                std::cmp::Ordering::Less => fewer.push(entry),
                std::cmp::Ordering::Equal => same.push(entry),
            }
        }
        let mut parts = Vec::new();
        if !more.is_empty() {
            parts.push(format!("more runs under {}", more.join(", ")));
        }
        if !same.is_empty() {
            parts.push(format!("as many under {}", same.join(", ")));
        }
        if !fewer.is_empty() {
            parts.push(format!("fewer under {}", fewer.join(", ")));
        }
        out.push(format!(
            "Against {}, the {} kept the funnel in {}.",
            b.label,
            p.label,
            parts.join("; ")
        ));
    }
    // What bursts do to each controller's largest safe loss rate.
    for s in studies {
        let Some(long) = longest_bursts(s) else {
            continue;
        };
        let (iid, bursty) = (
            s.largest_loss_at_every_jitter(Burst::Iid),
            s.largest_loss_at_every_jitter(long),
        );
        let top = s.losses().last().copied();
        let text = if iid == bursty {
            format!(
                "{}: the largest loss rate kept by every seed at every jitter is {} with i.i.d. losses and with {} alike.",
                s.label,
                limit(iid, top, pct),
                long.label()
            )
        } else {
            format!(
                "{}: the largest loss rate kept by every seed at every jitter is {} with i.i.d. losses, {} with {}.",
                s.label,
                limit(iid, top, pct),
                limit(bursty, top, pct),
                long.label()
            )
        };
        out.push(text);
    }
    // The paper's assumption tau_u <= taubar_u, where the funnel was lost and where not.
    for s in studies {
        match (s.above_bound_lost, s.above_bound_kept) {
            (Some(lost), Some(kept)) => out.push(format!(
                "{}: in the runs that lost the funnel tau_u exceeded taubar_u for {} of the time on average, in those that kept it for {}.",
                s.label,
                share(lost),
                share(kept)
            )),
            (None, Some(kept)) => out.push(format!(
                "{}: every run kept the funnel, tau_u above taubar_u for {} of the time on average.",
                s.label,
                share(kept)
            )),
            (Some(lost), None) => out.push(format!(
                "{}: no run kept the funnel; tau_u exceeded taubar_u for {} of the time on average.",
                s.label,
                share(lost)
            )),
            (None, None) => {}
        }
    }
    for s in studies {
        if s.completed_outside > 0 {
            out.push(format!(
                "{}: {} runs completed with the true error outside lambda_i1 (no funnel of its own stops the run), counted as not kept.",
                s.label, s.completed_outside
            ));
        }
    }
    out
}

/// Writes the section into `doc` (the figures are rendered by the caller and passed in).
pub fn section(
    studies: &[Study],
    doc: &mut Doc,
    figures: Vec<crate::report::Block>,
) -> Vec<String> {
    doc.h(2, "Robustness to the link");
    let grid = studies.first().map(|s| {
        let j: Vec<String> = s.jitters().iter().map(|x| short(1e3 * x)).collect();
        let l: Vec<String> = s.losses().iter().map(|x| short(100.0 * x)).collect();
        let b: Vec<String> = s.bursts().iter().map(|b| b.label()).collect();
        let seeds = s.cells.iter().map(|c| c.runs).max().unwrap_or(0);
        format!(
            "jitter {} ms x loss rate {} % x {} ({} cells, {} seeds each, {} s each run)",
            j.join(", "),
            l.join(", "),
            b.join(", "),
            s.cells.len(),
            seeds,
            short(s.t_end)
        )
    });
    doc.p(format!(
        "The paper's arm and gains over the random links of `scenarios/paper/robustness.toml` (packetised: one packet per control period each way, the newest used and held; both directions impaired alike, the drives torque-limited; its comments give the link's base delay, jitter law and loss chain): {}. A run kept the funnel when it completed with the true error inside lambda_i1 on every joint. Edit the sweep file to study another link; the maps and the table follow the grid it holds.",
        grid.unwrap_or_else(|| "(empty)".into())
    ));
    doc.blocks.extend(figures);
    doc.table(limits_table(studies));
    let v = verdicts(studies);
    doc.list(v.clone());
    v
}
