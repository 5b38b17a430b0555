//! The real-time paths allocate nothing: `encode`, `decode`, `Receiver::receive` (valid and
//! rejected datagrams) and `Impairment::decide`, checked with a counting global allocator
//! (per thread, so that parallel tests do not interfere).

use ppc_link::{Direction, Impairment, JitterDistribution, LinkParams, LossModel, Trace};
use ppc_net::{
    Arrays, Body, Echo, HandshakeStatus, Hello, MAX_DATAGRAM, Message, Receiver, Role, StateFlags,
    StopReason, decode, encode,
};
use ppc_testkit::{CountingAllocator, allocations_during};

#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator;

fn allocations(f: impl FnOnce()) -> u64 {
    allocations_during(f) as u64
}

#[test]
fn the_counter_sees_allocations() {
    assert!(ppc_testkit::is_counting());
}

#[test]
fn codec_and_receiver_do_not_allocate() {
    let n = 7;
    let (q, qd, tau) = (vec![0.1; n], vec![0.2; n], vec![0.5; n]);
    let hello = Hello {
        role: Role::Robot,
        joints: n as u16,
        state_period_ns: 1,
        control_period_ns: 1,
        scenario_hash: 1,
        origin_ns: 1,
        nonce_c: [1; 16],
        nonce_r: [2; 16],
    };
    let mut r = Receiver::new(n);
    let mut out = Arrays::new(n);
    let mut buf = [0u8; MAX_DATAGRAM];
    let mut sink = 0u64;
    let a = allocations(|| {
        for seq in 1..=2000u64 {
            let body = match seq % 5 {
                0 => Body::State {
                    measured_ns: 4_999_000_000,
                    q: &q,
                    qd: &qd,
                    tau: &tau,
                    flags: StateFlags(0),
                },
                1 => Body::Command {
                    state_seq: seq,
                    state_stamp_ns: seq,
                    u: &q,
                },
                2 => Body::Handshake(hello),
                3 => Body::HandshakeReply {
                    hello,
                    status: HandshakeStatus::Accepted,
                },
                _ => Body::Stop(StopReason::Finished),
            };
            let m = Message {
                seq,
                stamp_ns: seq,
                echo: Echo::default(),
                body,
            };
            let len = encode(&m, &mut buf).unwrap();
            sink += decode(&buf[..len], &mut out).map_or(0, |d| d.seq);
            sink += r.receive(&buf[..len]).map_or(0, |d| d.seq);
            // Rejected: a duplicate, a corrupted copy, a truncated one.
            sink += r.receive(&buf[..len]).map_or(1, |d| d.seq);
            buf[60] ^= 1;
            sink += r.receive(&buf[..len]).map_or(1, |d| d.seq);
            sink += r.receive(&buf[..len - 9]).map_or(1, |d| d.seq);
        }
    });
    assert_eq!(a, 0, "allocations in the codec");
    assert!(sink > 0);
    assert_eq!(r.counters().datagrams, 8000);
}

#[test]
fn decide_does_not_allocate() {
    let mut links = vec![
        Impairment::new(
            &LinkParams {
                delay: 0.01,
                jitter: 0.002,
                distribution: Some(JitterDistribution::Pareto),
                loss_model: Some(LossModel::GilbertElliott),
                ge_p: Some(0.1),
                ge_r: Some(0.3),
                duplicate: 0.1,
                reorder: 0.1,
                corrupt: 0.1,
                rate_bps: Some(1e6),
                ..LinkParams::default()
            },
            1,
            Direction::State,
        )
        .unwrap(),
        Impairment::with_trace(
            &LinkParams {
                trace: Some("rows".into()),
                ..LinkParams::default()
            },
            Some(Trace::from_rows(&[(0.0, Some(0.01)), (0.5, None), (1.0, Some(0.02))]).unwrap()),
            1,
            Direction::Input,
        )
        .unwrap(),
    ];
    let mut sink = 0.0;
    let a = allocations(|| {
        for link in &mut links {
            for k in 0..5000 {
                sink += link.decide(k as f64 * 1e-3, 100).delay;
            }
        }
    });
    assert_eq!(a, 0, "allocations in decide");
    assert!(sink > 0.0);
}
