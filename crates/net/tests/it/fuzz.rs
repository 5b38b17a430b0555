//! Property tests of the decoder: random bytes and mutations of valid datagrams (bit flips,
//! truncation, extension, field overwrites, resealed CRCs) never panic, every datagram is
//! counted exactly once, and valid messages round-trip.

use ppc_net::codec::{HEADER_LEN, offset};
use ppc_net::{
    Arrays, Body, Echo, HandshakeStatus, Hello, MAX_DATAGRAM, Message, Payload, Receiver, Reject,
    Role, StateFlags, StopReason, decode, encode,
};
use proptest::prelude::*;

const N: usize = 7;

/// A valid datagram from generated fields.
fn valid(kind: u8, seq: u64, stamp: u64, values: &[f64], code: u8) -> Vec<u8> {
    let n = N;
    let (q, qd, tau) = (&values[..n], &values[n..2 * n], &values[2 * n..3 * n]);
    // tau travels as f32: keep it in f32's range and exact in f32.
    let tau32: Vec<f64> = tau
        .iter()
        .map(|&t| f64::from(t.clamp(-1e30, 1e30) as f32))
        .collect();
    let hello = Hello {
        role: if code.is_multiple_of(2) {
            Role::Robot
        } else {
            Role::Controller
        },
        joints: n as u16,
        state_period_ns: stamp / 3,
        control_period_ns: stamp / 7,
        scenario_hash: seq ^ stamp,
        origin_ns: stamp / 2,
        nonce_c: (seq as u128 ^ 0x5555).to_le_bytes(),
        nonce_r: (stamp as u128).to_le_bytes(),
    };
    let body = match kind % 5 {
        0 => Body::State {
            measured_ns: stamp / 5,
            q,
            qd,
            tau: &tau32,
            flags: StateFlags(code as u32),
        },
        1 => Body::Command {
            state_seq: seq / 2,
            state_stamp_ns: stamp / 2,
            u: q,
        },
        2 => Body::Handshake(hello),
        3 => Body::HandshakeReply {
            hello,
            status: HandshakeStatus::from_code(code),
        },
        _ => Body::Stop(StopReason::from_code(code)),
    };
    let msg = Message {
        seq,
        stamp_ns: stamp,
        echo: Echo {
            seq: seq / 3,
            stamp_ns: stamp / 5,
            recv_ns: stamp / 11,
        },
        body,
    };
    let mut buf = [0u8; MAX_DATAGRAM];
    let len = encode(&msg, &mut buf).unwrap();
    buf[..len].to_vec()
}

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e6f64..1e6,
        Just(0.0),
        Just(-0.0),
        Just(f64::MIN_POSITIVE),
        Just(1e300)
    ]
}

#[derive(Debug, Clone)]
enum Mutation {
    FlipBit(usize),
    Truncate(usize),
    Extend(Vec<u8>),
    Overwrite {
        at: usize,
        bytes: Vec<u8>,
    },
    /// Overwrite a header field, then fix the CRC (reaches the checks after the CRC).
    OverwriteResealed {
        at: usize,
        bytes: Vec<u8>,
    },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (0usize..12_000).prop_map(Mutation::FlipBit),
        (0usize..1500).prop_map(Mutation::Truncate),
        proptest::collection::vec(any::<u8>(), 1..64).prop_map(Mutation::Extend),
        (0usize..1500, proptest::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(at, bytes)| Mutation::Overwrite { at, bytes }),
        (
            0usize..HEADER_LEN + 64,
            proptest::collection::vec(any::<u8>(), 1..9)
        )
            .prop_map(|(at, bytes)| Mutation::OverwriteResealed { at, bytes }),
    ]
}

fn apply(mut b: Vec<u8>, m: &Mutation) -> Vec<u8> {
    match m {
        Mutation::FlipBit(i) => {
            let i = i % (8 * b.len());
            b[i / 8] ^= 1 << (i % 8);
        }
        Mutation::Truncate(k) => b.truncate(k % b.len()),
        Mutation::Extend(x) => b.extend_from_slice(x),
        Mutation::Overwrite { at, bytes } | Mutation::OverwriteResealed { at, bytes } => {
            let len = b.len();
            for (j, &x) in bytes.iter().enumerate() {
                if let Some(slot) = b.get_mut((at + j) % len) {
                    *slot = x;
                }
            }
            if matches!(m, Mutation::OverwriteResealed { .. }) && b.len() >= 4 {
                let n = b.len();
                let crc = crc32fast::hash(&b[..n - 4]);
                b[n - 4..].copy_from_slice(&crc.to_le_bytes());
            }
        }
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 2000,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Arbitrary bytes: no panic; with a prefix that passes the magic and version checks,
    /// still no panic; the counters add up.
    #[test]
    fn random_bytes_never_panic(raw in proptest::collection::vec(any::<u8>(), 0..1600), prefix in any::<bool>()) {
        let mut b = raw;
        if prefix && b.len() >= 5 {
            b[..4].copy_from_slice(b"PPCW");
            b[4] = 1;
        }
        let mut r = Receiver::new(N);
        let res = r.receive(&b);
        let c = *r.counters();
        prop_assert_eq!(c.datagrams, 1);
        prop_assert_eq!(c.accepted + c.rejects.total(), 1);
        prop_assert_eq!(res.is_ok(), c.accepted == 1);
    }

    /// Valid datagrams round-trip; mutated ones never panic; a mutation that leaves the CRC
    /// valid either decodes or is rejected for a reason after the CRC; the counters add up
    /// over a whole stream.
    #[test]
    fn mutations_never_panic_and_counters_add_up(
        items in proptest::collection::vec(
            (any::<u8>(), 1u64..1_000_000, any::<u64>(), proptest::collection::vec(finite(), 3 * N), any::<u8>(),
             proptest::option::of(mutation())),
            1..40),
    ) {
        let mut r = Receiver::new(N);
        for (i, (kind, seq, stamp, values, code, m)) in items.iter().enumerate() {
            let fed = i as u64 + 1;
            let good = valid(*kind, *seq, *stamp, values, *code);
            let mut out = Arrays::new(N);
            let d = decode(&good, &mut out).expect("a valid datagram decodes");
            prop_assert_eq!(d.seq, *seq);
            prop_assert_eq!(d.stamp_ns, *stamp);
            match d.payload {
                Payload::State { flags: f, measured_ns } => {
                    prop_assert_eq!(f.0, *code as u32);
                    prop_assert_eq!(measured_ns, *stamp / 5);
                    prop_assert_eq!(&out.q[..], &values[..N]);
                    prop_assert_eq!(&out.qd[..], &values[N..2 * N]);
                }
                Payload::Command { .. } => prop_assert_eq!(&out.u[..], &values[..N]),
                Payload::Stop(s) => prop_assert_eq!(s.code(), *code),
                Payload::Handshake(h) => prop_assert_eq!(h.joints as usize, N),
                Payload::HandshakeReply { status, .. } => prop_assert_eq!(status == HandshakeStatus::Accepted, *code == 0),
            }
            let b = match m {
                Some(m) => apply(good.clone(), m),
                None => good.clone(),
            };
            let res = decode(&b, &mut out);
            if let Err(Reject::BadCrc) = res {
                prop_assert!(b != good);
            }
            if let Some(Mutation::FlipBit(_)) = m {
                // One flipped bit is always caught (by the magic, version or CRC check).
                prop_assert!(matches!(res, Err(Reject::BadCrc | Reject::BadMagic | Reject::BadVersion { .. })), "{:?}", res);
            }
            r.receive(&b).ok();
            let c = *r.counters();
            prop_assert_eq!(c.datagrams, fed);
            prop_assert_eq!(c.accepted + c.rejects.total(), fed);
        }
    }
}

/// A deterministic sweep: every single-bit flip of one state datagram is rejected.
#[test]
fn every_single_bit_flip_is_rejected() {
    let v: Vec<f64> = (0..3 * N).map(|i| i as f64 * 0.5).collect();
    let good = valid(0, 5, 123, &v, 0);
    let mut out = Arrays::new(N);
    let mut by_reason = [0usize; 3];
    for i in 0..8 * good.len() {
        let mut b = good.clone();
        b[i / 8] ^= 1 << (i % 8);
        match decode(&b, &mut out) {
            Err(Reject::BadMagic) => by_reason[0] += 1,
            Err(Reject::BadVersion { .. }) => by_reason[1] += 1,
            Err(Reject::BadCrc) => by_reason[2] += 1,
            other => panic!("bit {i}: {other:?}"),
        }
    }
    // 32 magic bits, 8 version bits, the rest caught by the CRC.
    assert_eq!(by_reason, [32, 8, 8 * good.len() - 40]);
    assert_eq!(offset::VERSION, 4);
}

/// A seeded loop of 200000 mutations of valid datagrams, resealed with a valid CRC half of
/// the time: no panic, the receiver's counters add up, and every reject reason the decoder can
/// give behind a valid CRC is reached (so the loop exercises the checks after the CRC too).
#[test]
fn seeded_mutation_loop_reaches_every_reject_reason() {
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        // xorshift64*
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        x.wrapping_mul(0x2545_f491_4f6c_dd1d)
    };
    let mut r = Receiver::new(N);
    let mut fed = 0u64;
    for i in 0..200_000u64 {
        let values: Vec<f64> = (0..3 * N).map(|j| (j as f64) - 3.0).collect();
        let mut b = valid(next() as u8, i + 1, next(), &values, next() as u8);
        let mutations = 1 + next() % 3;
        for _ in 0..mutations {
            let at = (next() as usize) % b.len();
            match next() % 6 {
                0 => b[at] ^= 1 << (next() % 8),
                1 => b.truncate(at.max(1)),
                2 => b.extend((0..next() % 16).map(|_| next() as u8)),
                3 => b[at] = next() as u8,
                // Field overwrites aimed at the header and the first payload bytes.
                4 => {
                    let at = (next() as usize) % (HEADER_LEN + 8).min(b.len());
                    b[at] = next() as u8;
                }
                _ => {
                    let at = HEADER_LEN + (next() as usize) % 64;
                    if at + 8 <= b.len() {
                        let v = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][(next() % 3) as usize];
                        b[at..at + 8].copy_from_slice(&v.to_le_bytes());
                    }
                }
            }
        }
        if next() % 2 == 0 && b.len() >= 4 {
            let n = b.len();
            let crc = crc32fast::hash(&b[..n - 4]);
            b[n - 4..].copy_from_slice(&crc.to_le_bytes());
        }
        let _ = r.receive(&b);
        fed += 1;
    }
    let c = *r.counters();
    assert_eq!(c.datagrams, fed);
    assert_eq!(c.accepted + c.rejects.total(), fed);
    let k = c.rejects;
    for (name, n) in [
        ("wrong_size", k.wrong_size),
        ("bad_magic", k.bad_magic),
        ("bad_version", k.bad_version),
        ("bad_crc", k.bad_crc),
        ("unknown_type", k.unknown_type),
        ("wrong_joint_count", k.wrong_joint_count),
        ("bad_field", k.bad_field),
        ("non_finite", k.non_finite),
        ("stale", k.stale),
    ] {
        assert!(n > 0, "{name} never reached: {k:?}");
    }
    assert!(c.accepted > 0);
}
