//! The wire codec: round trips of every message type, the byte layout against hand-written
//! bytes, every reject reason, the receiver's sequencing, handshakes, hash and round trip.

use ppc_net::MacKey;
use ppc_net::codec::{HEADER_LEN, MIN_LEN, offset};
use ppc_net::{
    Arrays, Body, Decoded, Echo, EncodeError, HandshakeStatus, Hello, MAX_DATAGRAM, MAX_JOINTS,
    Message, MessageType, Payload, Receiver, RefuseReason, Reject, Role, RoundTrip, StateFlags,
    StopReason, check_hello, crc_ok, decode, describe_refusal, encode, encode_tagged,
    scenario_hash, verify_tag,
};

fn hello(role: Role, joints: u16) -> Hello {
    Hello {
        role,
        joints,
        state_period_ns: 1_000_000,
        control_period_ns: 2_000_000,
        scenario_hash: 0x0123_4567_89ab_cdef,
        origin_ns: 0x1122_3344_5566_7788,
        nonce_c: [0xc1; 16],
        nonce_r: [0x52; 16],
    }
}

const ECHO: Echo = Echo {
    seq: 41,
    stamp_ns: 123_456_789,
    recv_ns: 987_654_321,
};

fn bytes_of(msg: &Message<'_>) -> Vec<u8> {
    let mut buf = [0u8; MAX_DATAGRAM];
    let n = encode(msg, &mut buf).unwrap();
    buf[..n].to_vec()
}

fn msg(body: Body<'_>) -> Message<'_> {
    Message {
        seq: 42,
        stamp_ns: 5_000_000_007,
        echo: ECHO,
        body,
    }
}

fn check_header(d: &Decoded, kind: MessageType, joints: u16) {
    assert_eq!(
        (d.kind, d.joints, d.seq, d.stamp_ns, d.echo),
        (kind, joints, 42, 5_000_000_007, ECHO)
    );
}

#[test]
fn round_trip_every_message_type() {
    for n in [1usize, 2, 7, MAX_JOINTS] {
        let q: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 - 1.0 / 3.0).collect();
        let qd: Vec<f64> = (0..n).map(|i| -(i as f64) * 1e-300).collect();
        // tau travels as f32: values exactly representable in f32 come back exactly.
        let tau: Vec<f64> = (0..n).map(|i| f64::from(i as f32 * 0.25 - 3.5)).collect();
        let u: Vec<f64> = (0..n).map(|i| (i as f64).exp() * 1e-3).collect();
        let mut out = Arrays::new(n);

        let flags = StateFlags(StateFlags::SAFE_STATE | StateFlags::HOLDING);
        let b = bytes_of(&msg(Body::State {
            measured_ns: 4_999_000_000,
            q: &q,
            qd: &qd,
            tau: &tau,
            flags,
        }));
        assert_eq!(b.len(), HEADER_LEN + 8 + 20 * n + 4);
        let d = decode(&b, &mut out).unwrap();
        check_header(&d, MessageType::State, n as u16);
        assert_eq!(
            d.payload,
            Payload::State {
                flags,
                measured_ns: 4_999_000_000
            }
        );
        assert!(flags.safe_state() && flags.holding() && !StateFlags(0).safe_state());
        assert_eq!((&out.q, &out.qd, &out.tau), (&q, &qd, &tau));

        let b = bytes_of(&msg(Body::Command {
            state_seq: 40,
            state_stamp_ns: 77,
            u: &u,
        }));
        assert_eq!(b.len(), HEADER_LEN + 16 + 8 * n + 4);
        let d = decode(&b, &mut out).unwrap();
        check_header(&d, MessageType::Command, n as u16);
        assert_eq!(
            d.payload,
            Payload::Command {
                state_seq: 40,
                state_stamp_ns: 77
            }
        );
        assert_eq!(out.u, u);

        let h = hello(Role::Controller, n as u16);
        let b = bytes_of(&msg(Body::Handshake(h)));
        let d = decode(&b, &mut Arrays::new(0)).unwrap();
        check_header(&d, MessageType::Handshake, n as u16);
        assert_eq!(d.payload, Payload::Handshake(h));

        for status in [
            HandshakeStatus::Accepted,
            HandshakeStatus::Refused(RefuseReason::ScenarioHash),
            HandshakeStatus::Refused(RefuseReason::KeyMismatch),
            HandshakeStatus::Refused(RefuseReason::Other(200)),
            HandshakeStatus::Challenge,
        ] {
            let r = hello(Role::Robot, n as u16);
            let b = bytes_of(&msg(Body::HandshakeReply { hello: r, status }));
            let d = decode(&b, &mut out).unwrap();
            check_header(&d, MessageType::HandshakeReply, n as u16);
            assert_eq!(d.payload, Payload::HandshakeReply { hello: r, status });
        }
    }
    for reason in [
        StopReason::Finished,
        StopReason::Operator,
        StopReason::Watchdog,
        StopReason::SafeState,
        StopReason::ProtocolError,
        StopReason::InternalError,
        StopReason::Other(99),
    ] {
        let b = bytes_of(&msg(Body::Stop(reason)));
        assert_eq!(b.len(), MIN_LEN + 8);
        let d = decode(&b, &mut Arrays::new(3)).unwrap();
        check_header(&d, MessageType::Stop, 0);
        assert_eq!(d.payload, Payload::Stop(reason));
    }
    for c in 0..=255u8 {
        assert_eq!(HandshakeStatus::from_code(c).code(), c);
    }
    for c in 1..=255u8 {
        assert_eq!(RefuseReason::from_code(c).code(), c);
        assert_eq!(StopReason::from_code(c).code(), c);
    }
}

/// A state of 2 joints written byte by byte from the table in docs/wire-protocol.md, with the
/// CRC32 of the IEEE check value: encode must give exactly these bytes.
#[test]
fn layout_matches_the_documented_table() {
    let mut e = Vec::new();
    e.extend_from_slice(b"PPCW"); // magic
    e.push(3); // version
    e.push(3); // type: state
    e.extend_from_slice(&2u16.to_le_bytes()); // joints
    e.extend_from_slice(&1u32.to_le_bytes()); // flags: safe_state
    e.extend_from_slice(&48u32.to_le_bytes()); // payload length 8 + 20 n
    e.extend_from_slice(&42u64.to_le_bytes()); // seq
    e.extend_from_slice(&5_000_000_007u64.to_le_bytes()); // stamp
    e.extend_from_slice(&41u64.to_le_bytes()); // echo seq
    e.extend_from_slice(&123_456_789u64.to_le_bytes()); // echo stamp
    e.extend_from_slice(&987_654_321u64.to_le_bytes()); // echo recv
    assert_eq!(e.len(), HEADER_LEN);
    e.extend_from_slice(&4_999_000_000u64.to_le_bytes()); // measured
    for x in [0.5f64, -0.25, 1.0, 2.0] {
        e.extend_from_slice(&x.to_le_bytes()); // q0 q1 qd0 qd1
    }
    for x in [3.0f32, -4.0] {
        e.extend_from_slice(&x.to_le_bytes()); // tau0 tau1
    }
    let crc = crc32fast::hash(&e);
    e.extend_from_slice(&crc.to_le_bytes());
    let got = bytes_of(&msg(Body::State {
        measured_ns: 4_999_000_000,
        q: &[0.5, -0.25],
        qd: &[1.0, 2.0],
        tau: &[3.0, -4.0],
        flags: StateFlags(StateFlags::SAFE_STATE),
    }));
    assert_eq!(got, e);
    assert_eq!(&got[offset::MAGIC..4], b"PPCW");
    // The CRC is the standard CRC-32 (IEEE): its check value on "123456789" is 0xCBF43926.
    assert_eq!(crc32fast::hash(b"123456789"), 0xCBF4_3926);
    assert!(crc_ok(&got));
    assert!(!crc_ok(&got[..3]));
}

/// A handshake reply written byte by byte from the table in docs/wire-protocol.md.
#[test]
fn hello_layout_matches_the_documented_table() {
    let h = Hello {
        role: Role::Robot,
        joints: 7,
        state_period_ns: 1_000_000,
        control_period_ns: 2_000_000,
        scenario_hash: 0x0123_4567_89ab_cdef,
        origin_ns: 0x1122_3344_5566_7788,
        nonce_c: std::array::from_fn(|i| i as u8),
        nonce_r: std::array::from_fn(|i| 0xf0 - i as u8),
    };
    let mut e = Vec::new();
    e.extend_from_slice(b"PPCW");
    e.push(3); // version
    e.push(2); // type: handshake reply
    e.extend_from_slice(&7u16.to_le_bytes()); // joints
    e.extend_from_slice(&0u32.to_le_bytes()); // flags
    e.extend_from_slice(&72u32.to_le_bytes()); // payload length
    e.extend_from_slice(&42u64.to_le_bytes()); // seq
    e.extend_from_slice(&5_000_000_007u64.to_le_bytes()); // stamp
    e.extend_from_slice(&41u64.to_le_bytes()); // echo seq
    e.extend_from_slice(&123_456_789u64.to_le_bytes()); // echo stamp
    e.extend_from_slice(&987_654_321u64.to_le_bytes()); // echo recv
    e.push(1); // role: robot
    e.push(5); // status: refused, scenario hash
    e.extend_from_slice(&[0; 6]); // reserved
    e.extend_from_slice(&1_000_000u64.to_le_bytes());
    e.extend_from_slice(&2_000_000u64.to_le_bytes());
    e.extend_from_slice(&0x0123_4567_89ab_cdefu64.to_le_bytes());
    e.extend_from_slice(&0x1122_3344_5566_7788u64.to_le_bytes()); // origin
    e.extend((0..16).map(|i| i as u8)); // the controller's nonce
    e.extend((0..16).map(|i| 0xf0 - i as u8)); // the robot's nonce
    let crc = crc32fast::hash(&e);
    e.extend_from_slice(&crc.to_le_bytes());
    let got = bytes_of(&msg(Body::HandshakeReply {
        hello: h,
        status: HandshakeStatus::Refused(RefuseReason::ScenarioHash),
    }));
    assert_eq!(got, e);
}

#[test]
fn the_largest_datagram_fits_an_ethernet_frame() {
    assert_eq!(MAX_DATAGRAM, 1364);
    let z = vec![0.0; MAX_JOINTS];
    let m = msg(Body::State {
        measured_ns: 4_999_000_000,
        q: &z,
        qd: &z,
        tau: &z,
        flags: StateFlags(0),
    });
    assert_eq!(bytes_of(&m).len(), 1348);
    let mut buf = [0u8; MAX_DATAGRAM];
    let key = MacKey::new(&[9; 32]);
    assert_eq!(encode_tagged(&m, Some(&key), &mut buf), Ok(MAX_DATAGRAM));
}

/// A tagged command of 2 joints written byte by byte from docs/wire-protocol.md: flag bit 31,
/// the tag (HMAC-SHA256 of header and payload, first 16 bytes; the MAC itself is checked
/// against RFC 4231 in `ppc_net::auth`), then the CRC32 of everything before it.
#[test]
fn tagged_layout_matches_the_documented_table() {
    let key = MacKey::new(&[0x42; 32]);
    let mut e = Vec::new();
    e.extend_from_slice(b"PPCW");
    e.push(3); // version
    e.push(4); // type: command
    e.extend_from_slice(&2u16.to_le_bytes()); // joints
    e.extend_from_slice(&0x8000_0000u32.to_le_bytes()); // flags: tagged
    e.extend_from_slice(&32u32.to_le_bytes()); // payload length 16 + 8 n
    e.extend_from_slice(&42u64.to_le_bytes());
    e.extend_from_slice(&5_000_000_007u64.to_le_bytes());
    e.extend_from_slice(&41u64.to_le_bytes());
    e.extend_from_slice(&123_456_789u64.to_le_bytes());
    e.extend_from_slice(&987_654_321u64.to_le_bytes());
    e.extend_from_slice(&40u64.to_le_bytes()); // state seq
    e.extend_from_slice(&77u64.to_le_bytes()); // state stamp
    for x in [1.5f64, -2.5] {
        e.extend_from_slice(&x.to_le_bytes());
    }
    let tag = key.tag(&e);
    e.extend_from_slice(&tag);
    let crc = crc32fast::hash(&e);
    e.extend_from_slice(&crc.to_le_bytes());
    let m = msg(Body::Command {
        state_seq: 40,
        state_stamp_ns: 77,
        u: &[1.5, -2.5],
    });
    let mut buf = [0u8; MAX_DATAGRAM];
    let n = encode_tagged(&m, Some(&key), &mut buf).unwrap();
    assert_eq!(&buf[..n], &e[..]);
    let mut out = Arrays::new(2);
    let d = decode(&e, &mut out).unwrap();
    assert!(d.tagged);
    assert_eq!(d.flags, 0, "the tag flag is not a message flag");
    assert!(verify_tag(&e, &key));
    assert!(!verify_tag(&e, &MacKey::new(&[0x43; 32])));
    // A change with a recomputed CRC (what a forger can do): the tag fails.
    let mut f = e.clone();
    f[HEADER_LEN + 16] ^= 0x40;
    let end = f.len() - 4;
    let crc = crc32fast::hash(&f[..end]);
    f[end..].copy_from_slice(&crc.to_le_bytes());
    assert!(decode(&f, &mut out).is_ok());
    assert!(!verify_tag(&f, &key));
    // Untagged, the same datagram is 16 bytes shorter and has no tag to verify.
    let plain = bytes_of(&m);
    assert_eq!(plain.len() + 16, e.len());
    assert!(!decode(&plain, &mut out).unwrap().tagged);
    // Flag bit 31 without the 16 bytes (or the bytes without the flag): wrong size.
    let mut g = plain.clone();
    g[offset::FLAGS + 3] |= 0x80;
    let end = g.len() - 4;
    let crc = crc32fast::hash(&g[..end]);
    g[end..].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(decode(&g, &mut out), Err(Reject::WrongSize));
    // Every single bit flip of a tagged datagram is rejected by the CRC (or magic, version).
    for bit in 0..e.len() * 8 {
        let mut h = e.clone();
        h[bit / 8] ^= 1 << (bit % 8);
        assert!(decode(&h, &mut out).is_err(), "bit {bit}");
    }
}

#[test]
fn encode_refuses_what_cannot_be_sent() {
    let mut buf = [0u8; MAX_DATAGRAM];
    let nan = [0.0, f64::NAN];
    let ok = [0.0, 1.0];
    let e = encode(
        &msg(Body::Command {
            state_seq: 1,
            state_stamp_ns: 1,
            u: &nan,
        }),
        &mut buf,
    );
    assert_eq!(
        e,
        Err(EncodeError::NonFinite {
            field: "u",
            index: 1
        })
    );
    let e = encode(
        &msg(Body::State {
            measured_ns: 4_999_000_000,
            q: &ok,
            qd: &nan,
            tau: &ok,
            flags: StateFlags(0),
        }),
        &mut buf,
    );
    assert_eq!(
        e,
        Err(EncodeError::NonFinite {
            field: "qd",
            index: 1
        })
    );
    // A finite f64 beyond f32's range is not finite on the wire.
    let big = [1e39, 0.0];
    let e = encode(
        &msg(Body::State {
            measured_ns: 4_999_000_000,
            q: &ok,
            qd: &ok,
            tau: &big,
            flags: StateFlags(0),
        }),
        &mut buf,
    );
    assert_eq!(
        e,
        Err(EncodeError::NonFinite {
            field: "tau",
            index: 0
        })
    );
    let e = encode(
        &msg(Body::State {
            measured_ns: 4_999_000_000,
            q: &ok,
            qd: &ok,
            tau: &[0.0],
            flags: StateFlags(0),
        }),
        &mut buf,
    );
    assert!(matches!(
        e,
        Err(EncodeError::LengthMismatch {
            q: 2,
            qd: 2,
            tau: 1
        })
    ));
    let e = encode(
        &msg(Body::Command {
            state_seq: 1,
            state_stamp_ns: 1,
            u: &[],
        }),
        &mut buf,
    );
    assert_eq!(e, Err(EncodeError::JointCount { joints: 0 }));
    let many = vec![0.0; MAX_JOINTS + 1];
    let e = encode(
        &msg(Body::Command {
            state_seq: 1,
            state_stamp_ns: 1,
            u: &many,
        }),
        &mut buf,
    );
    assert_eq!(e, Err(EncodeError::JointCount { joints: 65 }));
    let e = encode(&msg(Body::Handshake(hello(Role::Robot, 0))), &mut buf);
    assert_eq!(e, Err(EncodeError::JointCount { joints: 0 }));
    let e = encode(&msg(Body::Stop(StopReason::Finished)), &mut buf[..67]);
    assert_eq!(
        e,
        Err(EncodeError::BufferTooSmall {
            needed: 68,
            have: 67
        })
    );
}

/// Re-seals a hand-modified datagram with a correct CRC.
fn reseal(b: &mut [u8]) {
    let n = b.len();
    let crc = crc32fast::hash(&b[..n - 4]);
    b[n - 4..].copy_from_slice(&crc.to_le_bytes());
}

#[test]
fn every_reject_reason() {
    let q = [0.1, 0.2];
    let state = bytes_of(&msg(Body::State {
        measured_ns: 4_999_000_000,
        q: &q,
        qd: &q,
        tau: &q,
        flags: StateFlags(0),
    }));
    let mut out = Arrays::new(2);
    let before = out.clone();
    let rej = |b: &[u8], out: &mut Arrays| decode(b, out).unwrap_err();

    assert_eq!(rej(&state[..MIN_LEN - 1], &mut out), Reject::WrongSize);
    assert_eq!(rej(&[], &mut out), Reject::WrongSize);
    assert_eq!(
        rej(&vec![0u8; MAX_DATAGRAM + 1], &mut out),
        Reject::WrongSize
    );
    let mut b = state.clone();
    b[0] = b'X';
    assert_eq!(rej(&b, &mut out), Reject::BadMagic);
    let mut b = state.clone();
    b[offset::VERSION] = 1;
    assert_eq!(rej(&b, &mut out), Reject::BadVersion { found: 1 });
    let mut b = state.clone();
    b[HEADER_LEN] ^= 0x10;
    assert_eq!(rej(&b, &mut out), Reject::BadCrc);
    // Truncated or extended: the CRC no longer sits at the end.
    assert_eq!(rej(&state[..state.len() - 1], &mut out), Reject::BadCrc);
    let mut b = state.clone();
    b[offset::TYPE] = 9;
    reseal(&mut b);
    assert_eq!(rej(&b, &mut out), Reject::UnknownType { found: 9 });
    // A state of 2 joints at a receiver of 3.
    assert_eq!(
        rej(&state, &mut Arrays::new(3)),
        Reject::WrongJointCount {
            found: 2,
            expected: 3
        }
    );
    // A consistent CRC over an inconsistent length.
    let mut b = state.clone();
    b[offset::PAYLOAD_LEN] = 49;
    reseal(&mut b);
    assert_eq!(rej(&b, &mut out), Reject::WrongSize);
    let mut b = state.clone();
    b.insert(HEADER_LEN, 0);
    reseal(&mut b);
    assert_eq!(rej(&b, &mut out), Reject::WrongSize);
    // A handshake with an unknown role.
    let mut b = bytes_of(&msg(Body::Handshake(hello(Role::Robot, 2))));
    b[HEADER_LEN] = 3;
    reseal(&mut b);
    assert_eq!(rej(&b, &mut out), Reject::BadField);
    let mut b = bytes_of(&msg(Body::Handshake(hello(Role::Robot, 2))));
    b[offset::JOINTS] = 65;
    reseal(&mut b);
    assert!(matches!(
        rej(&b, &mut out),
        Reject::WrongJointCount { found: 65, .. }
    ));
    // Non-finite values in each array: q (f64), tau (f32), u (f64).
    for at in [HEADER_LEN + 8, HEADER_LEN + 8 + 8 * 3] {
        let mut b = state.clone();
        b[at..at + 8].copy_from_slice(&f64::INFINITY.to_le_bytes());
        reseal(&mut b);
        assert_eq!(rej(&b, &mut out), Reject::NonFinite);
    }
    let mut b = state.clone();
    let at = HEADER_LEN + 8 + 32 + 4;
    b[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    reseal(&mut b);
    assert_eq!(rej(&b, &mut out), Reject::NonFinite);
    // A rejected datagram leaves the arrays untouched (the bad value was the last one).
    assert_eq!(out, before);
    let mut b = bytes_of(&msg(Body::Command {
        state_seq: 1,
        state_stamp_ns: 2,
        u: &q,
    }));
    let at = HEADER_LEN + 16 + 8;
    b[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    reseal(&mut b);
    assert_eq!(rej(&b, &mut out), Reject::NonFinite);
    assert_eq!(out, before);
}

fn state_dgram(seq: u64, x: f64) -> Vec<u8> {
    let q = [x, -x];
    bytes_of(&Message {
        seq,
        stamp_ns: seq * 1000,
        echo: Echo::default(),
        body: Body::State {
            measured_ns: 4_999_000_000,
            q: &q,
            qd: &q,
            tau: &q,
            flags: StateFlags(0),
        },
    })
}

#[test]
fn receiver_newest_wins_and_counts_gaps() {
    let mut r = Receiver::new(2);
    assert_eq!(r.receive(&state_dgram(1, 1.0)).map(|d| d.seq), Ok(1));
    assert_eq!(r.receive(&state_dgram(4, 4.0)).map(|d| d.seq), Ok(4));
    assert_eq!(r.counters().lost, 2);
    assert_eq!(r.arrays().q, [4.0, -4.0]);
    // 3 arrives late: stale, and the arrays keep the newest.
    assert_eq!(r.receive(&state_dgram(3, 3.0)), Err(Reject::Stale));
    assert_eq!(r.receive(&state_dgram(4, 4.5)), Err(Reject::Duplicate));
    assert_eq!(r.receive(&state_dgram(0, 0.0)), Err(Reject::Stale));
    assert_eq!(r.arrays().q, [4.0, -4.0]);
    let mut bad = state_dgram(9, 9.0);
    bad[60] ^= 1;
    assert_eq!(r.receive(&bad), Err(Reject::BadCrc));
    // A command does not disturb the state arrays.
    let u = [7.0, 8.0];
    let c = bytes_of(&Message {
        seq: 5,
        stamp_ns: 0,
        echo: Echo::default(),
        body: Body::Command {
            state_seq: 4,
            state_stamp_ns: 4000,
            u: &u,
        },
    });
    assert!(r.receive(&c).is_ok());
    assert_eq!(
        (r.arrays().q.as_slice(), r.arrays().u.as_slice()),
        (&[4.0, -4.0][..], &u[..])
    );
    assert_eq!(r.receive(&state_dgram(10, 10.0)).map(|d| d.seq), Ok(10));
    assert_eq!(r.arrays().u, u);
    let c = *r.counters();
    assert_eq!((c.datagrams, c.accepted, c.lost), (8, 4, 6));
    assert_eq!(
        (c.rejects.stale, c.rejects.duplicate, c.rejects.bad_crc),
        (2, 1, 1)
    );
    assert_eq!(c.accepted + c.rejects.total(), c.datagrams);
    assert_eq!(c.rejects.get(Reject::Stale), 2);
    // A new session starts from 1 again.
    r.restart();
    assert!(r.receive(&state_dgram(1, 1.0)).is_ok());
    assert_eq!(r.newest_seq(), 1);
}

#[test]
fn handshake_checks_and_explains() {
    let robot = hello(Role::Robot, 7);
    let ctrl = hello(Role::Controller, 7);
    assert_eq!(check_hello(&robot, &ctrl), Ok(()));
    assert_eq!(check_hello(&ctrl, &robot), Ok(()));
    assert_eq!(check_hello(&robot, &robot), Err(RefuseReason::Role));
    let cases = [
        (
            Hello { joints: 2, ..ctrl },
            RefuseReason::JointCount,
            "this robot has 7, the controller 2",
        ),
        (
            Hello {
                state_period_ns: 2,
                ..ctrl
            },
            RefuseReason::StatePeriod,
            "1000000 ns here, 2 ns",
        ),
        (
            Hello {
                control_period_ns: 3,
                ..ctrl
            },
            RefuseReason::ControlPeriod,
            "2000000 ns here, 3 ns",
        ),
        (
            Hello {
                scenario_hash: 1,
                ..ctrl
            },
            RefuseReason::ScenarioHash,
            "0123456789abcdef here, 0000000000000001",
        ),
    ];
    for (theirs, reason, text) in cases {
        assert_eq!(check_hello(&robot, &theirs), Err(reason));
        let s = describe_refusal(reason, &robot, &theirs);
        assert!(s.contains(text), "{s}");
    }
    assert!(describe_refusal(RefuseReason::Role, &robot, &robot).contains("both ends are a robot"));
}

#[test]
fn scenario_hash_is_fnv1a_64() {
    // Published FNV-1a 64-bit test vectors.
    assert_eq!(scenario_hash(b""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(scenario_hash(b"a"), 0xaf63_dc4c_8601_ec8c);
    assert_eq!(scenario_hash(b"foobar"), 0x8594_4171_f739_67e8);
}

#[test]
fn round_trip_and_offset_from_four_stamps() {
    // Our clock t, theirs t + theta; out delay d1, back delay d2, held h at the other side.
    let (theta, d1, d2, h) = (5_000_000_000i64, 3_000_000i64, 1_000_000i64, 250_000i64);
    let t1 = 10_000_000_000i64;
    let t2 = t1 + d1 + theta;
    let t3 = t2 + h;
    let t4 = t3 - theta + d2;
    let echo = Echo {
        seq: 1,
        stamp_ns: t1 as u64,
        recv_ns: t2 as u64,
    };
    let rt = RoundTrip::from_echo(&echo, t3 as u64, t4 as u64).unwrap();
    assert!((rt.rtt - (d1 + d2) as f64 * 1e-9).abs() < 1e-15);
    // Exact only for symmetric delays: off by (d1 - d2) / 2.
    let expected = (theta as f64 + (d1 - d2) as f64 / 2.0) * 1e-9;
    assert!(
        (rt.offset - expected).abs() < 1e-12,
        "{} vs {expected}",
        rt.offset
    );
    assert_eq!(RoundTrip::from_echo(&Echo::default(), 1, 2), None);
}
