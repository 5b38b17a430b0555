//! Packetised delays: one direction of the link as packets, each with its own delay or lost,
//! and a receiver that keeps the newest by stamp (see the crate docs for the semantics).
//!
//! A [`PacketLink`] is the same code in the simulator's tick (with payloads: the robot's
//! state, the controller's command) and in the validator's dry run (no payload), which runs
//! the link alone over the whole horizon before anything is simulated: the packets' fates do
//! not depend on the plant (the delays, losses and the send times are fixed by the model, the
//! seed and the grid), so the dry run gives the exact largest age of the newest packet (the
//! controller's `max_state_delay`), the exact peak number of packets in flight (the buffer's
//! capacity) and the age histogram's size. Nothing allocates after [`PacketLink::new`].
//!
//! ```text
//! send(k):    at a control instant t_k = k dt (k a multiple of control_every), packet k is
//!             stamped t_k and carries the payload sampled then; the model decides it:
//!             lost, corrupted (the receiver's CRC rejects it: lost too), or delivered after
//!             `delay` (and a copy after `duplicate`), arriving at a = t_k + delay
//! seen at:    the first tick j with t_j >= a - 1 ns      (arrival quantised to the plant step)
//! receive(k): every packet seen by tick k, in arrival order (then send order), against the
//!             newest stamp held, m:   stamp > m: accepted (it becomes the newest);
//!                                     stamp = m: duplicate;   stamp < m: stale (out of order)
//! age(k)   =  t_k - stamp of the newest packet held        (the effective tau at tick k)
//! ```
//!
//! Before `t = 0` the sender has been sending the pre-history (the initial state, or the zero
//! command) every control period, each of those packets delivered with the delay of packet 0
//! and never lost: at `t = 0` the receiver holds the newest of them that has arrived and the
//! younger ones are in flight. So a constant delay that is a whole number of control periods
//! gives the same ages as the continuous constant model, from `t = 0` on. Pre-history packets
//! are not counted in [`LinkCounters`].

use ppc_link::{Decision, Direction, Impairment};

/// Most corrections of the pre-history's floating-point estimate (the rounding of `k / rate`
/// and the 1 ns tolerance move it by a step or two).
const MAX_CORRECTIONS: u32 = 16;

/// Queries within this of a tick count as at the tick \[s\] (1 ns, the delay lines' tolerance).
pub const ARRIVAL_TOLERANCE: f64 = 1e-9;

/// Largest number of bins of an age histogram: ages of more ticks are binned by a width of
/// several ticks (percentiles then exact to that width).
pub const MAX_HISTOGRAM_BINS: usize = 1 << 20;

/// Bytes of a state datagram of `n` joints in the `ppc net` wire format (header 56, payload
/// `20 n`, CRC 4; `docs/wire-protocol.md`): what `rate_bps` serialises.
pub const fn state_datagram_len(n: usize) -> usize {
    56 + 20 * n + 4
}

/// Bytes of a command datagram of `n` joints in the `ppc net` wire format (header 56, payload
/// `16 + 8 n`, CRC 4).
pub const fn command_datagram_len(n: usize) -> usize {
    56 + 16 + 8 * n + 4
}

/// What happened to one direction's packets (the pre-history not counted). At any time
/// `sent + duplicated = lost + corrupted + accepted + duplicate + stale + in_flight`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct LinkCounters {
    /// Packets sent.
    pub sent: u64,
    /// Dropped by the loss model.
    pub lost: u64,
    /// Rejected by the receiver's CRC (a flipped bit).
    pub corrupted: u64,
    /// Second copies made by the link.
    pub duplicated: u64,
    /// Arrivals newer than the newest held: used.
    pub accepted: u64,
    /// Arrivals with the newest's stamp: discarded.
    pub duplicate: u64,
    /// Arrivals older than the newest (out of order): discarded.
    pub stale: u64,
    /// Still on the link (including those that arrive after the run's last tick).
    pub in_flight: u64,
}

/// The clock of the grid: tick `k` is at `k / rate` when `1 / dt` is a whole number `rate`
/// (as the simulator's `time_of`), else `k dt`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clock {
    /// Plant step \[s\].
    pub dt: f64,
    /// `1 / dt` when whole, else 0.
    pub rate: f64,
}

impl Clock {
    /// The clock of step `dt`.
    pub fn new(dt: f64) -> Clock {
        let rate = (1.0 / dt).round();
        let rate = if (rate * dt - 1.0).abs() < 1e-12 {
            rate
        } else {
            0.0
        };
        Clock { dt, rate }
    }

    /// The time of tick `k` (negative before the start) \[s\].
    #[inline]
    pub fn time(&self, k: i64) -> f64 {
        if self.rate > 0.0 {
            k as f64 / self.rate
        } else {
            k as f64 * self.dt
        }
    }

    /// The first tick at or after `t - ARRIVAL_TOLERANCE`.
    #[inline]
    pub fn tick_at_or_after(&self, t: f64) -> i64 {
        let x = t - ARRIVAL_TOLERANCE;
        let ticks = if self.rate > 0.0 {
            x * self.rate
        } else {
            x / self.dt
        };
        // Saturating: a delay beyond any horizon becomes i64::MAX.
        ticks.ceil() as i64
    }
}

/// One packet on the link.
#[derive(Debug, Clone, Copy)]
struct InFlight {
    /// Arrival time, unquantised \[s\] (orders the arrivals of one tick).
    arrival: f64,
    /// The tick at which it is seen.
    tick: i64,
    /// The send tick (its stamp is the time of that tick).
    sent: i64,
    /// 0 for the original, 1 for the link's copy.
    copy: u8,
    /// A pre-history packet (not counted).
    prehistory: bool,
    /// Payload slot.
    slot: u32,
}

impl InFlight {
    /// Arrival order: by arrival time, then by send order, the original before its copy.
    fn before(&self, other: &InFlight) -> bool {
        (self.arrival, self.sent, self.copy) < (other.arrival, other.sent, other.copy)
    }
}

/// A histogram of the ages of the newest packet, one count per tick.
#[derive(Debug, Clone)]
pub struct AgeHistogram {
    counts: Vec<u64>,
    width: u64,
    total: u64,
    max: u64,
}

impl AgeHistogram {
    /// Room for ages up to `max_ticks` (bins of one tick while that is at most
    /// [`MAX_HISTOGRAM_BINS`], else wider).
    pub fn new(max_ticks: u64) -> AgeHistogram {
        let width = (max_ticks / MAX_HISTOGRAM_BINS as u64 + 1).max(1);
        let bins = (max_ticks / width + 1) as usize;
        AgeHistogram {
            counts: vec![0; bins],
            width,
            total: 0,
            max: 0,
        }
    }

    /// Counts one tick of age `ticks` (beyond the room: the last bin).
    #[inline]
    pub fn add(&mut self, ticks: u64) {
        let i = ((ticks / self.width) as usize).min(self.counts.len() - 1);
        self.counts[i] += 1;
        self.total += 1;
        self.max = self.max.max(ticks);
    }

    /// Ticks counted.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// The largest age counted \[ticks\].
    pub fn max(&self) -> u64 {
        self.max
    }

    /// The nearest-rank `p`-quantile (`0 < p <= 1`) \[ticks\]: the smallest age `a` with at
    /// least `ceil(p N)` of the `N` ticks at age `<= a` (the upper edge of its bin when bins
    /// are wider than a tick). 0 when nothing was counted.
    pub fn quantile(&self, p: f64) -> u64 {
        if self.total == 0 {
            return 0;
        }
        let rank = ((p * self.total as f64).ceil() as u64).clamp(1, self.total);
        let mut seen = 0;
        for (i, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return ((i as u64 + 1) * self.width - 1).min(self.max);
            }
        }
        self.max
    }

    /// Forgets the counts (allocation-free).
    pub fn clear(&mut self) {
        self.counts.fill(0);
        self.total = 0;
        self.max = 0;
    }
}

/// Why a packet could not be put on the link: more packets in flight than the capacity the
/// dry run found (a bug: the dry run and the run are the same code).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("more than {capacity} packets in flight: the link's buffer was sized too small")]
pub struct LinkOverflow {
    /// The capacity.
    pub capacity: usize,
}

/// Most plant steps the pre-history may reach back (`2^52`: tick numbers stay exact in
/// `f64` and far from `i64`'s limits).
pub const MAX_PREHISTORY_TICKS: f64 = 4_503_599_627_370_496.0;

/// Why a link could not be built.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum LinkSetupError {
    /// The pre-history did not fit in the capacity.
    #[error(transparent)]
    Overflow(#[from] LinkOverflow),
    /// Packet 0's delay (the pre-history's) is beyond what the grid can place: longer than
    /// [`ppc_link::MAX_DELAY_S`] or [`MAX_PREHISTORY_TICKS`] plant steps.
    #[error(
        "its first packet's delay is {delay_s} s (the base delay, the jitter's draw and the serialisation together), more than the {limit_s} s the link's pre-history can reach back on this grid"
    )]
    FirstDelay {
        /// Packet 0's delay \[s\].
        delay_s: f64,
        /// The longest allowed on this grid \[s\].
        limit_s: f64,
    },
}

/// One direction of a packetised link (see the module docs).
#[derive(Debug, Clone)]
pub struct PacketLink {
    impairment: Impairment,
    direction: Direction,
    len: usize,
    width: usize,
    every: u64,
    clock: Clock,
    last_tick: i64,
    capacity: usize,
    /// A binary min-heap in arrival order.
    heap: Vec<InFlight>,
    payload: Vec<f64>,
    free: Vec<u32>,
    held: Vec<f64>,
    held_tick: i64,
    first: Option<Decision>,
    counters: LinkCounters,
    beyond: u64,
    peak: usize,
    histogram: AgeHistogram,
}

impl PacketLink {
    /// A link of `direction` sending every `every` ticks of `clock` up to tick `last_tick`,
    /// datagrams of `len` bytes with `initial.len()` payload values (the pre-history's
    /// payload), room for `capacity` packets in flight (`None`: a buffer that grows, for the
    /// dry run) and an age histogram up to `max_age_ticks`. Packet 0 is decided here (its
    /// delay is the pre-history's). Everything is allocated here.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        impairment: Impairment,
        direction: Direction,
        len: usize,
        initial: &[f64],
        every: u64,
        clock: Clock,
        last_tick: u64,
        capacity: Option<usize>,
        max_age_ticks: u64,
    ) -> Result<PacketLink, LinkSetupError> {
        let width = initial.len();
        // Without payload (the dry run) the buffer grows as needed up to its capacity; with
        // one it is allocated whole here.
        let (capacity, reserve) = match capacity {
            Some(c) if width > 0 => (c.max(1), c.max(1)),
            Some(c) => (c.max(1), 0),
            None => (usize::MAX, 0),
        };
        let slots = if width > 0 { reserve } else { 0 };
        let mut link = PacketLink {
            impairment,
            direction,
            len,
            width,
            every: every.max(1),
            clock,
            last_tick: last_tick.min(i64::MAX as u64) as i64,
            capacity,
            heap: Vec::with_capacity(reserve),
            payload: vec![0.0; slots * width],
            free: (0..slots as u32).rev().collect(),
            held: initial.to_vec(),
            held_tick: 0,
            first: None,
            counters: LinkCounters::default(),
            beyond: 0,
            peak: 0,
            histogram: AgeHistogram::new(max_age_ticks),
        };
        let first = link.impairment.decide(0.0, len);
        link.first = Some(first);
        // The pre-history: packets sent at -m every (m >= 1) with packet 0's delay. The newest
        // that has arrived by tick 0 (m0) is held; the younger ones are in flight, those seen
        // after the last tick left out. m0 is the first m with -m period dt + delay <= 1 ns:
        // estimated in floating point (refused beyond the grid's reach before any conversion),
        // then corrected by the rounding of the tick arithmetic, a step or two at most.
        let period = link.every as i64;
        let limit_s = ppc_link::MAX_DELAY_S.min(MAX_PREHISTORY_TICKS * clock.dt);
        let too_far = LinkSetupError::FirstDelay {
            delay_s: first.delay,
            limit_s,
        };
        if first.delay.is_nan() || first.delay > limit_s {
            return Err(too_far);
        }
        let seen_by_start = |m: i64| link.arrival_tick(-m * period, first.delay) <= 0;
        let estimate = (first.delay / (link.every as f64 * clock.dt))
            .floor()
            .max(1.0);
        let mut m0 = estimate as i64;
        let mut corrections = 0;
        while !seen_by_start(m0) {
            m0 += 1;
            corrections += 1;
            if corrections > MAX_CORRECTIONS {
                return Err(too_far);
            }
        }
        while m0 > 1 && seen_by_start(m0 - 1) {
            m0 -= 1;
            corrections += 1;
            if corrections > MAX_CORRECTIONS {
                return Err(too_far);
            }
        }
        link.held_tick = -m0 * period;
        for m in (1..m0).rev() {
            if link.arrival_tick(-m * period, first.delay) > link.last_tick {
                break;
            }
            link.push(-m * period, first.delay, 0, true, initial)?;
        }
        Ok(link)
    }

    /// The tick at which a packet sent at tick `sent` with `delay` is seen (never before it
    /// is sent).
    fn arrival_tick(&self, sent: i64, delay: f64) -> i64 {
        let arrival = self.clock.time(sent) + delay;
        self.clock.tick_at_or_after(arrival).max(sent)
    }

    fn push(
        &mut self,
        sent: i64,
        delay: f64,
        copy: u8,
        prehistory: bool,
        payload: &[f64],
    ) -> Result<(), LinkOverflow> {
        let tick = self.arrival_tick(sent, delay);
        if tick > self.last_tick {
            if !prehistory {
                self.beyond += 1;
            }
            return Ok(());
        }
        if self.heap.len() >= self.capacity {
            return Err(LinkOverflow {
                capacity: self.capacity,
            });
        }
        // Without payload (the dry run) no slot is needed.
        let slot = match self.payload.len().checked_div(self.width) {
            Some(slots) => {
                if self.free.is_empty() {
                    // Only a buffer built without a capacity grows (a preallocated one has a
                    // free slot for every packet it may hold).
                    self.free.push(slots as u32);
                    self.payload.resize(self.payload.len() + self.width, 0.0);
                }
                let Some(slot) = self.free.pop() else {
                    return Err(LinkOverflow {
                        capacity: self.capacity,
                    });
                };
                let (w, s) = (self.width, slot as usize * self.width);
                self.payload[s..s + w].copy_from_slice(&payload[..w]);
                slot
            }
            None => 0,
        };
        let entry = InFlight {
            arrival: self.clock.time(sent) + delay,
            tick,
            sent,
            copy,
            prehistory,
            slot,
        };
        // Sift up.
        self.heap.push(entry);
        let mut i = self.heap.len() - 1;
        while i > 0 {
            let parent = (i - 1) / 2;
            if self.heap[i].before(&self.heap[parent]) {
                self.heap.swap(i, parent);
                i = parent;
            } else {
                break;
            }
        }
        self.peak = self.peak.max(self.heap.len());
        Ok(())
    }

    fn pop(&mut self) -> Option<InFlight> {
        let last = self.heap.pop()?;
        if self.heap.is_empty() {
            return Some(last);
        }
        let top = std::mem::replace(&mut self.heap[0], last);
        // Sift down.
        let n = self.heap.len();
        let mut i = 0;
        loop {
            let (l, r) = (2 * i + 1, 2 * i + 2);
            let mut best = i;
            if l < n && self.heap[l].before(&self.heap[best]) {
                best = l;
            }
            if r < n && self.heap[r].before(&self.heap[best]) {
                best = r;
            }
            if best == i {
                break;
            }
            self.heap.swap(i, best);
            i = best;
        }
        Some(top)
    }

    /// Whether tick `k` is a send instant.
    #[inline]
    pub fn sends_at(&self, k: u64) -> bool {
        k.is_multiple_of(self.every)
    }

    /// Sends the packet of tick `k` (a send instant) carrying `payload` (`width` values).
    pub fn send(&mut self, k: u64, payload: &[f64]) -> Result<(), LinkOverflow> {
        let sent = k as i64;
        let decision = if k == 0
            && let Some(d) = self.first.take()
        {
            d
        } else {
            self.impairment.decide(self.clock.time(sent), self.len)
        };
        self.counters.sent += 1;
        if decision.lost {
            self.counters.lost += 1;
        } else if decision.corrupt_bit.is_some() {
            self.counters.corrupted += 1;
        } else {
            self.push(sent, decision.delay, 0, false, payload)?;
        }
        if let Some(delay) = decision.duplicate {
            self.counters.duplicated += 1;
            self.push(sent, delay, 1, false, payload)?;
        }
        Ok(())
    }

    /// Takes every packet seen by tick `k` (see the module docs) and counts the age of the
    /// newest held at `k` in the histogram.
    pub fn receive(&mut self, k: u64) {
        let k = k as i64;
        while self.heap.first().is_some_and(|p| p.tick <= k) {
            let Some(p) = self.pop() else { break };
            let counted = !p.prehistory;
            if p.sent > self.held_tick {
                let (w, s) = (self.width, p.slot as usize * self.width);
                self.held.copy_from_slice(&self.payload[s..s + w]);
                self.held_tick = p.sent;
                if counted {
                    self.counters.accepted += 1;
                }
            } else if counted && p.sent == self.held_tick {
                self.counters.duplicate += 1;
            } else if counted {
                self.counters.stale += 1;
            }
            if self.width > 0 {
                self.free.push(p.slot);
            }
        }
        self.histogram.add((k - self.held_tick).max(0) as u64);
    }

    /// The newest payload held.
    #[inline]
    pub fn held(&self) -> &[f64] {
        &self.held
    }

    /// The stamp of the newest packet held (its send time) \[s\].
    #[inline]
    pub fn stamp(&self) -> f64 {
        self.clock.time(self.held_tick)
    }

    /// The send tick of the newest packet held (negative in the pre-history).
    pub fn stamp_tick(&self) -> i64 {
        self.held_tick
    }

    /// The counters so far (`in_flight` filled in).
    pub fn counters(&self) -> LinkCounters {
        let on_link = self.heap.iter().filter(|p| !p.prehistory).count() as u64;
        LinkCounters {
            in_flight: on_link + self.beyond,
            ..self.counters
        }
    }

    /// The most packets in flight at once so far (pre-history included).
    pub fn peak_in_flight(&self) -> usize {
        self.peak
    }

    /// The ages of the newest packet, one count per [`PacketLink::receive`].
    pub fn histogram(&self) -> &AgeHistogram {
        &self.histogram
    }

    /// The direction.
    pub fn direction(&self) -> Direction {
        self.direction
    }

    /// The capacity (packets in flight).
    pub fn capacity(&self) -> usize {
        self.capacity
    }
}

/// What the dry run of one direction found over `[0, t_end]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DryRun {
    /// The largest age of the newest packet at any tick, `t - stamp` \[s\].
    pub max_age: f64,
    /// The same in ticks.
    pub max_age_ticks: u64,
    /// The most packets in flight at once (pre-history included).
    pub peak_in_flight: usize,
    /// The stamp the controller holds at its first update, `t = 0` \[s\]: the newest of the
    /// pre-history and of the packets seen at tick 0 (0 when packet 0 has no delay).
    pub initial_stamp: f64,
    /// The counters over the whole horizon.
    pub counters: LinkCounters,
}

/// Runs the link alone over ticks `0..=steps` (sending every `every` ticks, without payload)
/// and returns what it found; the simulator's link built with the same impairment, direction,
/// length, period and clock behaves identically, tick for tick. More than `most` packets in
/// flight at once stops the dry run ([`LinkSetupError::Overflow`] with `most` as the
/// capacity), as does a first packet beyond the pre-history's reach. Its loop visits only the
/// ticks with a send or an arrival: at most two per send, whatever the delays.
pub fn dry_run(
    impairment: &Impairment,
    direction: Direction,
    len: usize,
    every: u64,
    clock: Clock,
    steps: u64,
    most: usize,
) -> Result<DryRun, LinkSetupError> {
    let overflow = LinkSetupError::Overflow(LinkOverflow { capacity: most });
    let mut link = PacketLink::new(
        impairment.clone(),
        direction,
        len,
        &[],
        every,
        clock,
        steps,
        Some(most),
        0,
    )?;
    let mut max_age = 0.0f64;
    let mut max_ticks = 0u64;
    let mut note = |link: &PacketLink, j: u64| {
        let ticks = (j as i64 - link.held_tick).max(0) as u64;
        max_ticks = max_ticks.max(ticks);
        max_age = max_age.max(link.clock.time(j as i64) - link.stamp());
    };
    // Event by event: between a tick with a send or an arrival and the next one nothing
    // changes but the age, which grows by one tick a tick, so its largest value over the gap
    // is at the gap's last tick (the same result as ticking through every step).
    let every = link.every;
    let mut k = 0u64;
    // The stamp the controller's first update sees: after tick 0's send and receive, as in
    // the simulator's tick (a packet 0 of zero delay is already held).
    let mut initial_stamp = None;
    loop {
        if link.sends_at(k) && link.send(k, &[]).is_err() {
            return Err(overflow);
        }
        link.receive(k);
        initial_stamp.get_or_insert(link.stamp());
        note(&link, k);
        let next_send = (k / every + 1).saturating_mul(every);
        let next_arrival = link.heap.first().map_or(u64::MAX, |p| p.tick.max(0) as u64);
        let next = next_send.min(next_arrival).max(k + 1);
        if next > steps {
            if k < steps {
                note(&link, steps);
            }
            break;
        }
        if next > k + 1 {
            note(&link, next - 1);
        }
        k = next;
    }
    let initial_stamp = initial_stamp.unwrap_or_else(|| link.stamp());
    Ok(DryRun {
        max_age,
        max_age_ticks: max_ticks,
        peak_in_flight: link.peak,
        initial_stamp,
        counters: link.counters(),
    })
}

/// A validated packetised delay of one direction (`kind = "trace"` or `"random"`): the link
/// model ready to run and what its dry run found.
#[derive(Debug, Clone)]
pub struct PacketDelay {
    kind: &'static str,
    params: ppc_link::LinkParams,
    seed: u64,
    direction: Direction,
    len: usize,
    impairment: Impairment,
    dry: DryRun,
    max_age: Option<f64>,
}

impl PacketDelay {
    /// Assembles a validated packet delay (the validator's job).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        kind: &'static str,
        params: ppc_link::LinkParams,
        seed: u64,
        direction: Direction,
        len: usize,
        impairment: Impairment,
        dry: DryRun,
        max_age: Option<f64>,
    ) -> PacketDelay {
        PacketDelay {
            kind,
            params,
            seed,
            direction,
            len,
            impairment,
            dry,
            max_age,
        }
    }

    /// `"trace"` or `"random"`.
    pub fn kind(&self) -> &'static str {
        self.kind
    }

    /// The link's parameters (`trace` an absolute path for the trace kind).
    pub fn params(&self) -> &ppc_link::LinkParams {
        &self.params
    }

    /// The seed of the link's draws (`delay.*.seed`, or `noise.seed`).
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The direction.
    pub fn direction(&self) -> Direction {
        self.direction
    }

    /// The datagram length \[bytes\].
    pub fn datagram_len(&self) -> usize {
        self.len
    }

    /// What the dry run over the scenario's horizon found.
    pub fn dry_run(&self) -> &DryRun {
        &self.dry
    }

    /// The watchdog `delay.state.max_age`, if given \[s\].
    pub fn max_age(&self) -> Option<f64> {
        self.max_age
    }

    /// The largest age the controller accepts: the watchdog, or the dry run's largest age
    /// \[s\].
    pub fn age_limit(&self) -> f64 {
        self.max_age.unwrap_or(self.dry.max_age)
    }

    /// A fresh link (the seeded model from its first packet) with the pre-history payload
    /// `initial`, sized by the dry run.
    pub fn link(
        &self,
        initial: &[f64],
        every: u64,
        clock: Clock,
        steps: u64,
    ) -> Result<PacketLink, LinkSetupError> {
        PacketLink::new(
            self.impairment.clone(),
            self.direction,
            self.len,
            initial,
            every,
            clock,
            steps,
            Some(self.dry.peak_in_flight.max(1)),
            self.dry.max_age_ticks,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ppc_link::LinkParams;

    #[test]
    fn quantiles_match_a_sort_and_wide_bins_round_up() {
        // Pseudo-random ages (an LCG), against the nearest rank of the sorted list.
        let mut x = 12345u64;
        let ages: Vec<u64> = (0..5000)
            .map(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (x >> 33) % 300
            })
            .collect();
        let mut h = AgeHistogram::new(299);
        for &a in &ages {
            h.add(a);
        }
        let mut sorted = ages.clone();
        sorted.sort();
        for p in [0.01, 0.5, 0.9, 0.99, 1.0] {
            let rank = ((p * 5000.0f64).ceil() as usize).max(1);
            assert_eq!(h.quantile(p), sorted[rank - 1], "p = {p}");
        }
        assert_eq!(h.max(), *sorted.last().unwrap());
        assert_eq!(h.total(), 5000);
        // Bins of several ticks: the quantile is the bin's upper edge, never below the truth.
        let big = (MAX_HISTOGRAM_BINS as u64) * 3;
        let mut w = AgeHistogram::new(big);
        assert!(w.counts.len() <= MAX_HISTOGRAM_BINS);
        for a in [1u64, 2, 3, big] {
            w.add(a);
        }
        assert_eq!(w.quantile(0.5), 3);
        assert_eq!(w.quantile(1.0), big);
        w.clear();
        assert_eq!((w.total(), w.quantile(0.5)), (0, 0));
    }

    fn link(params: &LinkParams, every: u64, steps: u64) -> PacketLink {
        let imp = Impairment::new(params, 9, Direction::State).unwrap();
        PacketLink::new(
            imp,
            Direction::State,
            100,
            &[0.0],
            every,
            Clock::new(1e-3),
            steps,
            None,
            10_000,
        )
        .unwrap()
    }

    #[test]
    fn the_heap_delivers_in_arrival_order_and_the_newest_wins() {
        // Heavy jitter: many packets overtake each other. Receiving tick by tick, the held
        // stamp never decreases, and every arrival is accepted, a duplicate or stale as its
        // stamp compares with the newest held.
        let params = LinkParams {
            delay: 0.01,
            jitter: 0.02,
            distribution: Some(ppc_link::JitterDistribution::Pareto),
            duplicate: 0.2,
            reorder: 0.1,
            ..LinkParams::default()
        };
        // A send every 3 ticks: the dry run's event-driven walk skips the ticks between.
        let mut l = link(&params, 3, 5000);
        let mut held = l.stamp_tick();
        let mut max_age = 0i64;
        for k in 0..=5000u64 {
            if l.sends_at(k) {
                l.send(k, &[k as f64]).unwrap();
            }
            l.receive(k);
            assert!(l.stamp_tick() >= held);
            held = l.stamp_tick();
            max_age = max_age.max(k as i64 - held);
            // The payload is the one sent with that stamp.
            if held >= 0 {
                assert_eq!(l.held()[0], held as f64);
            }
        }
        let c = l.counters();
        assert_eq!(
            c.sent + c.duplicated,
            c.lost + c.corrupted + c.accepted + c.duplicate + c.stale + c.in_flight
        );
        assert!(c.stale > 100 && c.duplicate > 10, "{c:?}");
        // The same link, dry: the same counters, peak and largest age.
        let imp = Impairment::new(&params, 9, Direction::State).unwrap();
        let dry = dry_run(
            &imp,
            Direction::State,
            100,
            3,
            Clock::new(1e-3),
            5000,
            1 << 20,
        )
        .unwrap();
        assert_eq!(dry.counters, c);
        assert_eq!(dry.peak_in_flight, l.peak_in_flight());
        assert_eq!(dry.max_age_ticks, max_age as u64);
        assert_eq!(l.histogram().max(), max_age as u64);
        assert!(max_age > 10, "{max_age}");
    }

    #[test]
    fn the_prehistory_is_held_and_in_flight_at_the_start() {
        // A constant 7.5 ms on a 2 ms period (1 ms grid): packet 0's delay for the
        // pre-history; at t = 0 the newest arrived is the one sent at -8 ms (arrived at
        // -0.5 ms); those sent at -6, -4, -2 ms arrive at 1.5, 3.5, 5.5 ms (ticks 2, 4, 6).
        let params = LinkParams {
            delay: 0.0075,
            ..LinkParams::default()
        };
        let mut l = link(&params, 2, 100);
        assert_eq!(l.stamp_tick(), -8);
        let mut seen = Vec::new();
        for k in 0..=8u64 {
            if l.sends_at(k) {
                l.send(k, &[1.0]).unwrap();
            }
            l.receive(k);
            seen.push(l.stamp_tick());
        }
        assert_eq!(seen, [-8, -8, -6, -6, -4, -4, -2, -2, 0]);
        // The pre-history is not counted; packet 0 (sent at 0) was accepted at tick 8.
        let c = l.counters();
        assert_eq!((c.sent, c.accepted), (5, 1));
        // The pre-history's payload is the initial one.
        assert_eq!(l.held(), [1.0]);
    }

    #[test]
    fn an_exceeded_capacity_is_an_error_not_a_panic() {
        let params = LinkParams {
            delay: 0.05,
            ..LinkParams::default()
        };
        let imp = Impairment::new(&params, 1, Direction::Input).unwrap();
        // 50 packets in flight (the pre-history alone) do not fit in 10.
        let e = PacketLink::new(
            imp,
            Direction::Input,
            80,
            &[0.0, 0.0],
            1,
            Clock::new(1e-3),
            1000,
            Some(10),
            100,
        )
        .unwrap_err();
        assert_eq!(e, LinkSetupError::Overflow(LinkOverflow { capacity: 10 }));
    }

    #[test]
    fn the_first_delay_is_bounded_before_any_loop() {
        // Beyond the longest delay (a Pareto draw can be): refused, at once, whatever its
        // size; at the longest, the pre-history is found in a few corrections.
        let first = |delay: f64, rate_bps: Option<f64>| {
            let params = LinkParams {
                delay,
                rate_bps,
                ..LinkParams::default()
            };
            let imp = Impairment::new(&params, 1, Direction::State).unwrap();
            dry_run(
                &imp,
                Direction::State,
                100,
                10,
                Clock::new(1e-4),
                1000,
                1 << 20,
            )
        };
        // The longest base delay and the slowest rate: 1e6 s + 800 s for 100 bytes.
        let e = first(ppc_link::MAX_DELAY_S, Some(ppc_link::MIN_RATE_BPS)).unwrap_err();
        assert!(
            matches!(e, LinkSetupError::FirstDelay { limit_s, .. } if limit_s == ppc_link::MAX_DELAY_S),
            "{e}"
        );
        assert!(
            e.to_string().contains("first packet's delay is 1000800 s"),
            "{e}"
        );
        let dry = first(ppc_link::MAX_DELAY_S, None).unwrap();
        // Held at t = 0: the pre-history packet sent one delay (rounded up to a period) ago.
        assert!(
            (-dry.initial_stamp - ppc_link::MAX_DELAY_S).abs() < 1e-3,
            "{dry:?}"
        );
        assert!(dry.max_age >= ppc_link::MAX_DELAY_S);
        // A grid so fine that the delay is more than 2^52 steps: refused too.
        let params = LinkParams {
            delay: 1.0,
            ..LinkParams::default()
        };
        let imp = Impairment::new(&params, 1, Direction::State).unwrap();
        let e = dry_run(
            &imp,
            Direction::State,
            100,
            1,
            Clock::new(1e-17),
            10,
            1 << 20,
        )
        .unwrap_err();
        assert!(matches!(e, LinkSetupError::FirstDelay { .. }), "{e}");
    }

    #[test]
    fn a_zero_delay_packet_is_held_at_its_own_tick() {
        // The stamp the controller sees at t = 0 is packet 0's own (sent and received at tick
        // 0), and the largest age is a control period less one step: what the history is
        // sized for, and what the controller's first update meets.
        let imp = Impairment::new(&LinkParams::default(), 1, Direction::State).unwrap();
        let dry = dry_run(
            &imp,
            Direction::State,
            100,
            10,
            Clock::new(1e-4),
            1000,
            1 << 20,
        )
        .unwrap();
        assert_eq!(dry.initial_stamp, 0.0);
        assert_eq!(dry.max_age_ticks, 9);
        assert!((dry.max_age - 9e-4).abs() < 1e-15, "{}", dry.max_age);
    }

    #[test]
    fn arrivals_are_seen_at_the_first_tick_at_or_after_them() {
        let c = Clock::new(1e-4);
        assert_eq!(c.tick_at_or_after(0.0008), 8);
        assert_eq!(c.tick_at_or_after(0.00080001), 9);
        // Rounding of t + delay does not push a whole number of steps to the next tick.
        assert_eq!(c.tick_at_or_after(0.1 + 0.008), 1080);
        assert_eq!(c.tick_at_or_after(-0.0005), -5);
        let odd = Clock::new(3e-4);
        assert_eq!(odd.rate, 0.0);
        assert_eq!(odd.tick_at_or_after(0.0009), 3);
        assert_eq!(state_datagram_len(2), 100);
        assert_eq!(command_datagram_len(2), 92);
    }
}
