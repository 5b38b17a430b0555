//! The record of a networked run: `metrics.json` (`ppc run`'s schema plus a `link` section),
//! `trajectory.csv` (`ppc run`'s columns), `delays.csv` (one row per packet, the
//! `ppc_link::DelaysWriter` format), `events.csv` and `scenario.toml`, from the robot's and
//! the controller's reports.
//!
//! # The join (`ppc net`)
//!
//! A trajectory row is a recorded robot tick at task time `t`: the true state, the reference,
//! the funnel, the applied torque, the disturbance and its estimate are the robot's; `u`,
//! `ev`, `bound2`, `z`, `sigma` and `tau_s` are those of the controller's newest update at or
//! before `t` (the simulator's rows show the controller's output held between control
//! instants the same way; zero before the first update, as the simulator's initial buffers);
//! `tau_u` is the measured one-way delay of the command in force at the robot (NaN before the
//! first). The metrics are the simulator's fold ([`ppc_sim::MetricsProbe`]) over the robot's
//! ticks under control, the true error against the reference at the robot's time, with
//! `max_abs_command` from the commands the controller sent.
//!
//! A robot-only record (`ppc robot --out`) has NaN in the controller's columns, and `u` is
//! NaN too (the robot knows the command in force, `u` delayed, not the controller's output).

use std::io::Write;
use std::path::{Path, PathBuf};

use ppc_link::{DelayRow, DelaysWriter, Direction, sort_rows};
use ppc_sim::{Config, Outcome, RunMetrics, RunStatus, column_names};
use serde::Serialize;

use crate::clock::{ClockMode, secs_between};
use crate::controller::{ControllerEnd, ControllerReport};
use crate::events::{EVENTS_HEADER, EventLog};
use crate::histogram::Summary;
use crate::packets::{Inbound, PacketLog};
use crate::proxy::ProxyStats;
use crate::robot::{ROBOT_COLUMNS, RobotEnd, RobotReport, WatchdogReport};

/// The clock of a run, as reported.
#[derive(Debug, Clone, Serialize)]
pub struct ClockReport {
    /// `shared` (one host) or `estimated`.
    pub mode: ClockMode,
    /// The robot's `CLOCK_MONOTONIC` at `t = 0` \[ns\].
    pub origin_ns: u64,
    /// The offset the controller used (robot clock minus controller clock) \[s\].
    pub offset_used_s: f64,
    /// The NTP-style estimate from the round trips (the smallest one's offset) \[s\]. On one
    /// host the true offset is 0: this is the estimate's error, `(d_out - d_back) / 2 =
    /// (tau_u - tau_s) / 2` at the controller, and a `tau_s` measured with it would be off
    /// by as much.
    pub estimated_offset_s: f64,
    /// The round trip of that sample \[s\].
    pub rtt_min_s: f64,
    /// Round trips seen.
    pub rtt_samples: u64,
}

/// One direction of the link, from both ends' records.
#[derive(Debug, Clone, Default, Serialize)]
pub struct DirectionReport {
    /// Data packets sent (states, or commands); `None` when the sender's record is not here.
    pub sent: Option<u64>,
    /// Distinct data packets that arrived.
    pub received: u64,
    /// Sent and never arrived (lost, or still in flight when the receiver stopped reading,
    /// a grace period after its end); from sequence gaps when the sender's record is not
    /// here.
    pub lost: u64,
    /// First arrivals after a packet with a higher sequence number.
    pub reordered: u64,
    /// Arrivals of a packet that had arrived.
    pub duplicated: u64,
    /// Datagrams rejected for their CRC at the receiver (corrupted).
    pub corrupt: u64,
    /// Datagrams rejected for another decoding reason at the receiver (garbage).
    pub garbage: u64,
    /// Datagrams the receiver rejected for their authentication (no tag, a tag that does not
    /// verify, a replay, an unexpected tag) or a sequence number beyond the window.
    pub forged: u64,
    /// Packets beyond a record's capacity (counted, not recorded; 0 unless the run outgrew
    /// its estimate).
    pub unrecorded: u64,
    /// The one-way delay per packet (arrival minus, for states, the measurement instant,
    /// for commands, the send stamp) \[s\].
    pub delay: Summary,
}

/// The robot's side of the run.
#[derive(Debug, Clone, Serialize)]
pub struct RobotSide {
    /// How it ended.
    pub end: RobotEnd,
    /// Ticks from `t = 0`.
    pub ticks: u64,
    /// Ticks before `t = 0` (the lead-in).
    pub lead_ticks: u64,
    /// Ticks processed more than a period late.
    pub catch_up_steps: u64,
    /// Wake-up lateness of the ticks.
    pub lateness: Summary,
    /// Deadline to the end of the tick's work.
    pub tick_cost: Summary,
    /// The watchdog.
    pub watchdog: WatchdogReport,
    /// Everything its socket read, by bucket.
    pub inbound: Inbound,
    /// Datagrams it sent.
    pub datagrams_sent: u64,
    /// Sends that failed.
    pub send_errors: u64,
    /// Commands superseded by a newer one before their tick.
    pub superseded: u64,
    /// Commands dropped from a full pending queue.
    pub pending_overflow: u64,
    /// Sequence numbers skipped by accepted commands.
    pub sequence_gaps: u64,
    /// Handshakes refused.
    pub refusals: u64,
    /// Sessions opened.
    pub sessions: u64,
    /// Arrival of a command minus the stamp of the state it used (the whole loop) \[s\].
    pub loop_delay: Summary,
    /// Events not kept (beyond the list's capacity).
    pub events_dropped: u64,
    /// The authentication: the mode, the first sources of rejected datagrams.
    pub auth: crate::auth::AuthReport,
}

/// The controller's side of the run.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerSide {
    /// How it ended.
    pub end: ControllerEnd,
    /// Why (for any end but completed).
    pub message: Option<String>,
    /// Updates done.
    pub updates: u64,
    /// Deadlines passed while late (periods skipped).
    pub deadline_misses: u64,
    /// Periods skipped: closer than a quarter period to the previous update.
    pub skipped_close: u64,
    /// Periods skipped: no state yet.
    pub skipped_no_state: u64,
    /// Periods skipped: the component refused the stamp.
    pub skipped_stamp: u64,
    /// Wake-up lateness.
    pub lateness: Summary,
    /// `ControllerComponent::update` time.
    pub compute: Summary,
    /// Deadline to the command's send.
    pub cycle: Summary,
    /// Everything its socket read, by bucket.
    pub inbound: Inbound,
    /// Datagrams it sent.
    pub datagrams_sent: u64,
    /// Sends that failed.
    pub send_errors: u64,
    /// Handshakes sent.
    pub handshakes_sent: u64,
    /// First handshake to the accepted reply \[s\].
    pub connect_s: f64,
    /// Events not kept.
    pub events_dropped: u64,
    /// The authentication: the mode, the first sources of rejected datagrams.
    pub auth: crate::auth::AuthReport,
}

/// The `link` section of `metrics.json`.
#[derive(Debug, Clone, Serialize)]
pub struct LinkReport {
    /// `proxy` (through the impairment proxy), `direct`, or `unknown` (one end's record).
    pub path: &'static str,
    /// The clock.
    pub clock: Option<ClockReport>,
    /// Robot to controller.
    pub state: DirectionReport,
    /// `tau_s = t - stamp` at the controller's updates \[s\].
    pub tau_s: Option<Summary>,
    /// Controller to robot.
    pub input: DirectionReport,
    /// The effective input delay per controlled robot tick, `t - (s + T_c)`, `s` the send
    /// stamp of the command in force \[s\].
    pub tau_u_effective: Summary,
    /// `taubar_u`, the bound the controller assumes \[s\].
    pub taubar_u_s: f64,
    /// Time under control during which the effective input delay exceeded `taubar_u` \[s\].
    pub time_above_taubar_u_s: f64,
    /// The robot.
    pub robot: Option<RobotSide>,
    /// The controller.
    pub controller: Option<ControllerSide>,
    /// The proxy's own counters (with `ppc net` through the link).
    pub proxy: Option<ProxyStats>,
}

fn robot_side(r: &RobotReport) -> RobotSide {
    RobotSide {
        end: r.end,
        ticks: r.ticks,
        lead_ticks: r.lead_ticks,
        catch_up_steps: r.catch_up_steps,
        lateness: r.lateness.summary(),
        tick_cost: r.tick_cost.summary(),
        watchdog: r.watchdog.clone(),
        inbound: r.inbound,
        datagrams_sent: r.datagrams_sent,
        send_errors: r.send_errors,
        superseded: r.superseded,
        pending_overflow: r.pending_overflow,
        sequence_gaps: r.sequence_gaps,
        refusals: r.refusals,
        sessions: r.sessions,
        loop_delay: r.loop_delay.summary(),
        events_dropped: r.events.dropped,
        auth: r.auth.clone(),
    }
}

fn controller_side(c: &ControllerReport) -> ControllerSide {
    ControllerSide {
        end: c.end,
        message: c.message.clone(),
        updates: c.updates,
        deadline_misses: c.deadline_misses,
        skipped_close: c.skipped_close,
        skipped_no_state: c.skipped_no_state,
        skipped_stamp: c.skipped_stamp,
        lateness: c.lateness.summary(),
        compute: c.compute.summary(),
        cycle: c.cycle.summary(),
        inbound: c.inbound,
        datagrams_sent: c.datagrams_sent,
        send_errors: c.send_errors,
        handshakes_sent: c.handshakes_sent,
        connect_s: c.connect_s,
        events_dropped: c.events.dropped,
        auth: c.auth.clone(),
    }
}

fn clock_report(c: &ControllerReport) -> ClockReport {
    ClockReport {
        mode: c.clock,
        origin_ns: c.time_base.origin_ns,
        offset_used_s: c.offset_used_s,
        estimated_offset_s: c.offset.offset_s,
        rtt_min_s: c.offset.rtt_min_s,
        rtt_samples: c.offset.samples,
    }
}

/// Counts of one direction: `sent` from the sender's log (if here), the rest from the
/// receiver's log and socket counters.
fn direction(
    sender: Option<&PacketLog>,
    receiver: &PacketLog,
    inbound: &Inbound,
    delay: Summary,
) -> DirectionReport {
    let lost = match sender {
        Some(s) => s
            .packets()
            .filter(|p| p.sent_ns != 0 && receiver.get(p.seq).is_none_or(|r| r.arrived_ns == 0))
            .count() as u64,
        None => gaps(receiver),
    };
    let rj = &inbound.rejects;
    DirectionReport {
        sent: sender.map(|s| s.sent_count),
        received: receiver.received,
        lost,
        reordered: receiver.reordered,
        duplicated: receiver.duplicated,
        corrupt: rj.bad_crc,
        garbage: rj.total()
            - rj.bad_crc
            - rj.duplicate
            - rj.stale
            - rj.authentication()
            - rj.out_of_window,
        forged: rj.authentication() + rj.out_of_window,
        unrecorded: receiver.unrecorded + sender.map_or(0, |s| s.unrecorded),
        delay,
    }
}

/// Sequence numbers missing between the first and the last arrival.
fn gaps(log: &PacketLog) -> u64 {
    let seqs: Vec<u64> = log
        .packets()
        .filter(|p| p.arrived_ns != 0)
        .map(|p| p.seq)
        .collect();
    match (seqs.first(), seqs.last()) {
        (Some(a), Some(b)) => (b - a + 1) - seqs.len() as u64,
        _ => 0,
    }
}

/// The link section of a run with both ends (and the proxy, if any).
pub fn link_report(
    robot: &RobotReport,
    controller: Option<&ControllerReport>,
    proxy: Option<&ProxyStats>,
    direct: bool,
) -> LinkReport {
    let (state, tau_s, ctrl) = match controller {
        Some(c) => (
            direction(
                Some(&robot.states_sent),
                &c.states_received,
                &c.inbound,
                c.state_delay.summary(),
            ),
            Some(c.tau_s.summary()),
            Some(controller_side(c)),
        ),
        None => (DirectionReport::default(), None, None),
    };
    let input = direction(
        controller.map(|c| &c.commands_sent),
        &robot.commands_received,
        &robot.inbound,
        robot.tau_u_packets.summary(),
    );
    LinkReport {
        path: match (controller.is_some(), proxy.is_some(), direct) {
            (_, true, _) => "proxy",
            (true, false, true) => "direct",
            _ => "unknown",
        },
        clock: controller.map(clock_report),
        state,
        tau_s,
        input,
        tau_u_effective: robot.tau_u_effective.summary(),
        taubar_u_s: robot.taubar_u,
        time_above_taubar_u_s: robot.time_above_taubar_u(),
        robot: Some(robot_side(robot)),
        controller: ctrl,
        proxy: proxy.cloned(),
    }
}

/// The link section of a controller-only record.
pub fn controller_link_report(c: &ControllerReport) -> LinkReport {
    LinkReport {
        path: "unknown",
        clock: Some(clock_report(c)),
        state: direction(
            None,
            &c.states_received,
            &c.inbound,
            c.state_delay.summary(),
        ),
        tau_s: Some(c.tau_s.summary()),
        input: DirectionReport {
            sent: Some(c.commands_sent.sent_count),
            ..DirectionReport::default()
        },
        tau_u_effective: Summary::default(),
        taubar_u_s: 0.0,
        time_above_taubar_u_s: 0.0,
        robot: None,
        controller: Some(controller_side(c)),
        proxy: None,
    }
}

/// The `status` of a run with both ends: the controller's end, or the robot's when it ended
/// first (`diverged`, `interrupted`), `link_lost` when the robot latched its safe state
/// without a funnel exit.
pub fn status(
    robot: &RobotReport,
    controller: Option<&ControllerReport>,
    interrupted: bool,
) -> RunStatus {
    if interrupted {
        return RunStatus::Interrupted;
    }
    if robot.end == RobotEnd::Diverged {
        return RunStatus::Diverged;
    }
    match controller {
        Some(c) => {
            let s = c.end.status();
            if s == RunStatus::Completed && robot.watchdog.safe_entries > 0 {
                RunStatus::LinkLost
            } else {
                s
            }
        }
        None => robot_status(robot),
    }
}

/// The status of a robot-only record.
pub fn robot_status(robot: &RobotReport) -> RunStatus {
    match robot.end {
        RobotEnd::Diverged => RunStatus::Diverged,
        RobotEnd::Interrupted => RunStatus::Interrupted,
        RobotEnd::Completed => {
            let funnel = robot.events.events().iter().any(|e| {
                e.kind == crate::events::EventKind::SafeState
                    && e.code == i64::from(crate::codec::StopReason::FunnelLeft.code())
            });
            if funnel {
                RunStatus::FunnelViolated
            } else if robot.watchdog.safe_entries > 0 {
                RunStatus::LinkLost
            } else {
                RunStatus::Completed
            }
        }
    }
}

/// `metrics.json`'s run part: `ppc run`'s schema from the robot's fold over the ticks under
/// control, the controller's violation and status.
pub fn run_metrics(
    cfg: &Config,
    robot: &RobotReport,
    controller: Option<&ControllerReport>,
    interrupted: bool,
) -> RunMetrics {
    let status = match controller {
        Some(_) => status(robot, controller, interrupted),
        None if interrupted => RunStatus::Interrupted,
        None => robot_status(robot),
    };
    let violation = controller.and_then(|c| c.violation);
    let clamped = controller.is_some_and(|c| c.clamped);
    let t_stop = match violation {
        Some(v) if !clamped => v.t,
        _ => robot.controlled_until,
    };
    let message = match (controller.and_then(|c| c.message.clone()), &robot.message) {
        (_, Some(m)) => Some(m.clone()),
        (Some(m), None)
            if status != RunStatus::Completed && status != RunStatus::FunnelViolated =>
        {
            Some(m)
        }
        _ => None,
    };
    let outcome = Outcome {
        status,
        violation,
        clamped,
        steps: (robot.controlled_until / cfg.dt()).round() as u64,
        t_stop,
        message,
        delays: robot.delay_report(),
    };
    let mut m = RunMetrics::new(cfg.name(), cfg.t_end(), &outcome, &robot.metrics);
    let max_u = controller.map_or(&robot.max_abs_command, |c| &c.max_abs_command);
    for (j, u) in m.joints.iter_mut().zip(max_u) {
        j.max_abs_command = *u;
    }
    m
}

/// `metrics.json`: the run metrics with the `link` section.
pub fn metrics_json(run: &RunMetrics, link: &LinkReport) -> serde_json::Result<String> {
    /// `ppc run`'s keys in their order, then `link`.
    #[derive(Serialize)]
    struct Metrics<'a> {
        #[serde(flatten)]
        run: &'a RunMetrics,
        link: &'a LinkReport,
    }
    Ok(serde_json::to_string_pretty(&Metrics { run, link })? + "\n")
}

/// The trajectory rows (`ppc_sim::column_names` order) of a run, written to `out`.
pub fn write_trajectory(
    out: &mut impl Write,
    n: usize,
    robot: &RobotReport,
    controller: Option<&ControllerReport>,
) -> std::io::Result<u64> {
    writeln!(out, "{}", column_names(n).join(","))?;
    let w = robot.width.max(1);
    let nan = vec![f64::NAN; n];
    let zero = vec![0.0; n];
    let mut row = Vec::with_capacity(ppc_sim::recorder::JOINT_COLUMNS.len() * n + 3);
    let mut line = String::new();
    let updates: Vec<&[f64]> = controller.map_or(Vec::new(), |c| c.row_slices().collect());
    let mut next = 0usize;
    let mut rows = 0u64;
    // Robot row groups (after t): q, qdot, q_ref, qdot_ref, bound, f, d, d_hat, u_in_force.
    let group = |_: &[f64], g: usize| -> std::ops::Range<usize> { 1 + g * n..1 + (g + 1) * n };
    debug_assert_eq!(ROBOT_COLUMNS.len(), 9);
    for r in robot.rows.chunks_exact(w) {
        let t = r[0];
        while next < updates.len() && updates[next][0] <= t {
            next += 1;
        }
        let ctl: Option<&[f64]> = next.checked_sub(1).map(|i| updates[i]);
        // Controller groups: u, z, sigma, ev, bound2 after t, stamp, tau_s, code.
        let cg = |g: usize| -> &[f64] {
            match ctl {
                Some(c) => &c[4 + g * n..4 + (g + 1) * n],
                None if controller.is_some() => &zero,
                None => &nan,
            }
        };
        row.clear();
        row.push(t);
        for g in 0..4 {
            row.extend_from_slice(&r[group(r, g)]);
        }
        let (q, q_ref) = (&r[group(r, 0)], &r[group(r, 2)]);
        for i in 0..n {
            row.push(q[i] - q_ref[i]);
        }
        row.extend_from_slice(&r[group(r, 4)]); // bound
        row.extend_from_slice(cg(3)); // ev
        row.extend_from_slice(cg(4)); // bound2
        row.extend_from_slice(cg(1)); // z
        row.extend_from_slice(cg(2)); // sigma
        row.extend_from_slice(cg(0)); // u
        row.extend_from_slice(&r[group(r, 5)]); // f
        row.extend_from_slice(&r[group(r, 6)]); // d
        row.extend_from_slice(&r[group(r, 7)]); // d_hat
        let tau_s = match (ctl, controller) {
            (Some(c), _) => c[2],
            (None, Some(_)) => f64::NAN,
            (None, None) => r[1 + 9 * n],
        };
        row.push(tau_s);
        row.push(r[1 + 9 * n + 1]); // tau_u of the command in force
        line.clear();
        ppc_sim::recorder::csv_line(&row, &mut line);
        out.write_all(line.as_bytes())?;
        rows += 1;
    }
    Ok(rows)
}

/// The `delays.csv` rows of a run with both ends: every data packet sent, with its arrival
/// or none. For a state, `sent` is its measurement instant (the tick it was taken at, at most
/// the robot's wake-up lateness before it left); for a command, its send stamp. Times are
/// task times (seconds from `t = 0`). Returns the rows and how many arrivals were clamped to
/// their send time (only with an estimated clock).
pub fn delay_rows(robot: &RobotReport, controller: &ControllerReport) -> (Vec<DelayRow>, u64) {
    let tb = controller.time_base;
    let mut rows = Vec::new();
    let mut clamped = 0;
    let mut push = |direction, seq, sent: f64, arrived: Option<f64>| {
        let arrived = arrived.map(|a: f64| {
            if a < sent {
                clamped += 1;
                sent
            } else {
                a
            }
        });
        rows.push(DelayRow {
            direction,
            seq,
            sent,
            arrived,
        });
    };
    for p in robot.states_sent.packets().filter(|p| p.sent_ns != 0) {
        let arrived = controller
            .states_received
            .get(p.seq)
            .filter(|r| r.arrived_ns != 0)
            .map(|r| tb.task_time(r.arrived_ns));
        push(
            Direction::State,
            p.seq,
            secs_between(p.aux_ns, tb.origin_ns),
            arrived,
        );
    }
    for p in controller
        .commands_sent
        .packets()
        .filter(|p| p.sent_ns != 0)
    {
        let arrived = robot
            .commands_received
            .get(p.seq)
            .filter(|r| r.arrived_ns != 0)
            .map(|r| secs_between(r.arrived_ns, robot.origin_ns));
        push(Direction::Input, p.seq, tb.task_time(p.sent_ns), arrived);
    }
    sort_rows(&mut rows);
    (rows, clamped)
}

/// The `delays.csv` rows of one direction seen by its receiver alone: arrivals, and the
/// sequence numbers missing between them as lost rows whose send times are interpolated
/// linearly between their neighbours' (the sender's record is not here).
pub fn received_rows(
    direction: Direction,
    log: &PacketLog,
    sent_time: impl Fn(&crate::packets::Packet) -> f64,
    arrival_time: impl Fn(u64) -> f64,
) -> Vec<DelayRow> {
    let got: Vec<crate::packets::Packet> = log.packets().filter(|p| p.arrived_ns != 0).collect();
    let mut rows = Vec::new();
    for w in got.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let (sa, sb) = (sent_time(a), sent_time(b));
        rows.push(DelayRow {
            direction,
            seq: a.seq,
            sent: sa,
            arrived: Some(arrival_time(a.arrived_ns).max(sa)),
        });
        for s in a.seq + 1..b.seq {
            let f = (s - a.seq) as f64 / (b.seq - a.seq) as f64;
            rows.push(DelayRow {
                direction,
                seq: s,
                sent: sa + f * (sb - sa),
                arrived: None,
            });
        }
    }
    if let Some(last) = got.last() {
        let s = sent_time(last);
        rows.push(DelayRow {
            direction,
            seq: last.seq,
            sent: s,
            arrived: Some(arrival_time(last.arrived_ns).max(s)),
        });
    }
    // Send stamps must increase strictly: drop any row that does not (interpolation between
    // equal stamps).
    let mut out: Vec<DelayRow> = Vec::with_capacity(rows.len());
    for r in rows {
        if out.last().is_none_or(|p| r.sent > p.sent) {
            out.push(r);
        }
    }
    out
}

/// Writes `delays.csv`.
pub fn write_delays(path: &Path, rows: &[DelayRow]) -> std::io::Result<()> {
    let f = std::fs::File::create(path)?;
    let mut w = DelaysWriter::new(std::io::BufWriter::new(f))?;
    for r in rows {
        w.write(r)?;
    }
    w.finish()?.flush()
}

/// The files of a run directory, written into `dir` (an existing directory, normally a
/// staging one): `trajectory.csv`, `metrics.json`, `delays.csv`, `events.csv`,
/// `scenario.toml`. Returns the paths written.
pub fn write_run(
    dir: &Path,
    cfg: &Config,
    robot: &RobotReport,
    controller: Option<&ControllerReport>,
    proxy: Option<&ProxyStats>,
    direct: bool,
    interrupted: bool,
) -> std::io::Result<Vec<PathBuf>> {
    let mut paths = Vec::new();
    let p = dir.join("trajectory.csv");
    let mut w = std::io::BufWriter::new(std::fs::File::create(&p)?);
    write_trajectory(&mut w, cfg.dof(), robot, controller)?;
    w.flush()?;
    paths.push(p);
    let run = run_metrics(cfg, robot, controller, interrupted);
    let link = link_report(robot, controller, proxy, direct);
    let p = dir.join("metrics.json");
    std::fs::write(
        &p,
        metrics_json(&run, &link).map_err(std::io::Error::other)?,
    )?;
    paths.push(p);
    let rows = match controller {
        Some(c) => delay_rows(robot, c).0,
        None => received_rows(
            Direction::Input,
            &robot.commands_received,
            |p| secs_between(p.sent_ns, robot.origin_ns),
            |a| secs_between(a, robot.origin_ns),
        ),
    };
    let logs: Vec<&EventLog> = std::iter::once(&robot.events)
        .chain(controller.map(|c| &c.events))
        .collect();
    write_shared(dir, cfg, &rows, &logs, &mut paths)?;
    Ok(paths)
}

/// The files every record has: `delays.csv` (`rows`), `events.csv` (the `logs` in order) and
/// the resolved `scenario.toml`; their paths are appended to `paths`.
fn write_shared(
    dir: &Path,
    cfg: &Config,
    rows: &[DelayRow],
    logs: &[&EventLog],
    paths: &mut Vec<PathBuf>,
) -> std::io::Result<()> {
    let p = dir.join("delays.csv");
    write_delays(&p, rows)?;
    paths.push(p);
    let mut ev = String::from(EVENTS_HEADER);
    ev.push('\n');
    for log in logs {
        log.csv(&mut ev);
    }
    let p = dir.join("events.csv");
    std::fs::write(&p, ev)?;
    paths.push(p);
    let p = dir.join("scenario.toml");
    std::fs::write(
        &p,
        toml::to_string(cfg.scenario()).map_err(std::io::Error::other)?,
    )?;
    paths.push(p);
    Ok(())
}

/// The files of a controller-only record: `updates.csv` (one row per update),
/// `controller.json` (its status and link section), `delays.csv` (the state direction as
/// received), `events.csv`, `scenario.toml`.
pub fn write_controller_run(
    dir: &Path,
    cfg: &Config,
    c: &ControllerReport,
) -> std::io::Result<Vec<PathBuf>> {
    let mut paths = Vec::new();
    let p = dir.join("updates.csv");
    let mut w = std::io::BufWriter::new(std::fs::File::create(&p)?);
    writeln!(w, "{}", ControllerReport::columns(cfg.dof()).join(","))?;
    let mut line = String::new();
    for r in c.row_slices() {
        line.clear();
        ppc_sim::recorder::csv_line(r, &mut line);
        w.write_all(line.as_bytes())?;
    }
    w.flush()?;
    paths.push(p);
    #[derive(Serialize)]
    struct ControllerJson<'a> {
        scenario: &'a str,
        status: RunStatus,
        t_end: f64,
        t_stop: f64,
        violation: Option<ppc_sim::metrics::ViolationJson>,
        clamped: bool,
        message: Option<String>,
        link: LinkReport,
    }
    let j = ControllerJson {
        scenario: cfg.name(),
        status: c.end.status(),
        t_end: cfg.t_end(),
        t_stop: c.t_last,
        violation: c.violation.map(|v| ppc_sim::metrics::ViolationJson {
            t: v.t,
            joint: v.joint + 1,
            stage: v.stage.as_str(),
            value: v.value,
        }),
        clamped: c.clamped,
        message: c.message.clone(),
        link: controller_link_report(c),
    };
    let p = dir.join("controller.json");
    std::fs::write(
        &p,
        serde_json::to_string_pretty(&j).map_err(std::io::Error::other)? + "\n",
    )?;
    paths.push(p);
    let tb = c.time_base;
    let rows = received_rows(
        Direction::State,
        &c.states_received,
        |p| secs_between(p.aux_ns, tb.origin_ns),
        |a| tb.task_time(a),
    );
    write_shared(dir, cfg, &rows, &[&c.events], &mut paths)?;
    Ok(paths)
}
