//! The log of a runtime: every session and watchdog transition, stamped with the task time,
//! kept in a preallocated list (written as `events.csv`) and printed as it happens.

use std::io::Write as _;

use serde::Serialize;

/// Most events kept (later ones are counted and printed, not kept).
pub const MAX_EVENTS: usize = 65_536;
/// Hold transitions printed per run (all are counted and kept).
pub const PRINTED_HOLDS: u64 = 5;

/// What happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// A session was opened (value: the session number).
    Connected,
    /// A handshake was refused (code: the refusal reason).
    Refused,
    /// A datagram of another protocol version was refused (code: its version).
    VersionRefused,
    /// No fresh command for the hold time: the last one is held (value: its age \[s\]).
    HoldBegin,
    /// A fresh command ended a hold (value: the hold's length \[s\]).
    HoldEnd,
    /// The safe state was latched (value: the age of the last command \[s\]; code: the stop
    /// reason that caused it, 0 for the watchdog).
    SafeState,
    /// The first command of a new session released the safe state.
    SafeCleared,
    /// The peer ended its session (code: the stop reason).
    StopReceived,
    /// This end ended the session (code: the stop reason).
    StopSent,
    /// The controller's normalised error reached its funnel (value: the normalised error;
    /// joint, stage 1 position / 2 velocity in code).
    FunnelLeft,
    /// The controller had no fresh state for its timeout (value: the newest state's age \[s\]).
    StateTimeout,
    /// The robot reported its safe state to the controller.
    RobotSafe,
    /// The plant or a component produced a non-finite value.
    Diverged,
    /// The run reached `t_end`.
    Finished,
    /// Stopped by the operator (Ctrl-C).
    Interrupted,
    /// A datagram was rejected by the authentication (code: 1 unauthenticated, 2 bad MAC,
    /// 3 replay, 4 unexpected MAC, 5 out of the sequence window).
    AuthRejected,
}

impl EventKind {
    /// The name in `events.csv`.
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::Connected => "connected",
            EventKind::Refused => "refused",
            EventKind::VersionRefused => "version_refused",
            EventKind::HoldBegin => "hold_begin",
            EventKind::HoldEnd => "hold_end",
            EventKind::SafeState => "safe_state",
            EventKind::SafeCleared => "safe_cleared",
            EventKind::StopReceived => "stop_received",
            EventKind::StopSent => "stop_sent",
            EventKind::FunnelLeft => "funnel_left",
            EventKind::StateTimeout => "state_timeout",
            EventKind::RobotSafe => "robot_safe",
            EventKind::Diverged => "diverged",
            EventKind::Finished => "finished",
            EventKind::Interrupted => "interrupted",
            EventKind::AuthRejected => "auth_rejected",
        }
    }
}

/// One event.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Event {
    /// Task time \[s\] (the tick's time at the robot, the update's at the controller).
    pub t: f64,
    /// `CLOCK_MONOTONIC` when it was logged \[ns\].
    pub wall_ns: u64,
    /// What happened.
    pub kind: EventKind,
    /// A number (see [`EventKind`]).
    pub value: f64,
    /// A code (see [`EventKind`]), a joint (1-based) for a funnel exit.
    pub code: i64,
}

/// The event list of one end.
#[derive(Debug, Clone)]
pub struct EventLog {
    side: &'static str,
    print: bool,
    events: Vec<Event>,
    /// Events not kept (beyond [`MAX_EVENTS`]).
    pub dropped: u64,
    holds_printed: u64,
}

impl EventLog {
    /// A log for `side` (`robot` or `controller`), printing to stderr when `print`.
    pub fn new(side: &'static str, print: bool) -> EventLog {
        EventLog {
            side,
            print,
            events: Vec::with_capacity(1024),
            dropped: 0,
            holds_printed: 0,
        }
    }

    /// The events kept.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// Records `e` and prints `message` (a hold transition only for the first
    /// [`PRINTED_HOLDS`]). Allocates only when the list grows past its first 1024 entries.
    pub fn push(&mut self, e: Event, message: std::fmt::Arguments<'_>) {
        if self.events.len() < MAX_EVENTS {
            self.events.push(e);
        } else {
            self.dropped += 1;
        }
        if !self.print {
            return;
        }
        let hold = matches!(e.kind, EventKind::HoldBegin | EventKind::HoldEnd);
        if hold {
            self.holds_printed += 1;
            if self.holds_printed > PRINTED_HOLDS {
                return;
            }
        }
        let mut err = std::io::stderr().lock();
        if e.t.is_finite() {
            let _ = writeln!(err, "{}: t = {:.4} s: {message}", self.side, e.t);
        } else {
            let _ = writeln!(err, "{}: before the session: {message}", self.side);
        }
        if hold && self.holds_printed == PRINTED_HOLDS {
            let _ = writeln!(
                err,
                "{}: (further hold transitions are counted and recorded, not printed)",
                self.side
            );
        }
    }

    /// Prints a line that is not an event (start-up, summary).
    pub fn note(&self, message: std::fmt::Arguments<'_>) {
        if self.print {
            let _ = writeln!(std::io::stderr().lock(), "{}: {message}", self.side);
        }
    }

    /// The events as CSV text (`side,t,wall_ns,event,value,code`).
    pub fn csv(&self, out: &mut String) {
        use std::fmt::Write as _;
        // Not finite (`t` before a session's time base, a value with no meaning): empty.
        let field = |x: f64| {
            if x.is_finite() {
                format!("{x:?}")
            } else {
                String::new()
            }
        };
        for e in &self.events {
            let _ = writeln!(
                out,
                "{},{},{},{},{},{}",
                self.side,
                field(e.t),
                e.wall_ns,
                e.kind.as_str(),
                field(e.value),
                e.code
            );
        }
    }
}

/// The header of `events.csv`.
pub const EVENTS_HEADER: &str = "side,t,wall_ns,event,value,code";
