//! Encode and decode cost per message type, for 2 and 7 joints (the paper's arm and a Panda),
//! and the cost of the authentication per datagram (HMAC-SHA256 tag and verification).
//!
//! `cargo bench -p ppc-net --bench codec`

use divan::{Bencher, black_box};
use ppc_net::{
    Arrays, Body, Echo, HandshakeStatus, Hello, MAX_DATAGRAM, Message, Receiver, Role, StateFlags,
    StopReason, decode, encode, encode_tagged, verify_tag,
};

fn main() {
    divan::main();
}

const KINDS: [&str; 5] = ["state", "command", "handshake", "reply", "stop"];

struct Data {
    q: Vec<f64>,
    qd: Vec<f64>,
    tau: Vec<f64>,
}

fn data(n: usize) -> Data {
    Data {
        q: (0..n).map(|i| 0.1 * i as f64).collect(),
        qd: (0..n).map(|i| -0.2 * i as f64).collect(),
        tau: (0..n).map(|i| 1.5 * i as f64).collect(),
    }
}

fn message<'a>(kind: &str, n: usize, d: &'a Data) -> Message<'a> {
    let hello = Hello {
        role: Role::Robot,
        joints: n as u16,
        state_period_ns: 1_000_000,
        control_period_ns: 1_000_000,
        scenario_hash: 42,
        origin_ns: 7,
        nonce_c: [1; 16],
        nonce_r: [2; 16],
    };
    let body = match kind {
        "state" => Body::State {
            measured_ns: 4_999_000_000,
            q: &d.q,
            qd: &d.qd,
            tau: &d.tau,
            flags: StateFlags(0),
        },
        "command" => Body::Command {
            state_seq: 9,
            state_stamp_ns: 9,
            u: &d.q,
        },
        "handshake" => Body::Handshake(hello),
        "reply" => Body::HandshakeReply {
            hello,
            status: HandshakeStatus::Accepted,
        },
        _ => Body::Stop(StopReason::Finished),
    };
    Message {
        seq: 10,
        stamp_ns: 123_456_789,
        echo: Echo {
            seq: 9,
            stamp_ns: 1,
            recv_ns: 2,
        },
        body,
    }
}

/// `encode` into a stack buffer (the CRC32 included).
#[divan::bench(consts = [2, 7], args = KINDS)]
fn encode_message<const N: usize>(b: Bencher, kind: &str) {
    let d = data(N);
    let m = message(kind, N, &d);
    let mut buf = [0u8; MAX_DATAGRAM];
    b.bench_local(|| encode(black_box(&m), black_box(&mut buf)));
}

/// `decode` of a valid datagram (checks, CRC32, payload).
#[divan::bench(consts = [2, 7], args = KINDS)]
fn decode_message<const N: usize>(b: Bencher, kind: &str) {
    let d = data(N);
    let mut buf = [0u8; MAX_DATAGRAM];
    let len = encode(&message(kind, N, &d), &mut buf).unwrap();
    let mut out = Arrays::new(N);
    b.bench_local(|| decode(black_box(&buf[..len]), black_box(&mut out)).map(|d| d.seq));
}

/// `Receiver::receive` of a fresh state (decode plus sequencing and the array swap).
#[divan::bench(consts = [2, 7])]
fn receive_state<const N: usize>(b: Bencher) {
    let d = data(N);
    let mut bufs: Vec<Vec<u8>> = Vec::new();
    for seq in 1..=1024u64 {
        let mut m = message("state", N, &d);
        m.seq = seq;
        let mut buf = [0u8; MAX_DATAGRAM];
        let len = encode(&m, &mut buf).unwrap();
        bufs.push(buf[..len].to_vec());
    }
    let mut r = Receiver::new(N);
    let mut i = 0usize;
    b.bench_local(|| {
        if i == bufs.len() {
            i = 0;
            r.restart();
        }
        i += 1;
        r.receive(black_box(&bufs[i - 1])).map(|d| d.seq)
    });
}

/// `encode_tagged` with a session key: the encoding, the HMAC-SHA256 tag, the CRC32.
#[divan::bench(consts = [2, 7, 64], args = ["state", "command"])]
fn encode_tagged_message<const N: usize>(b: Bencher, kind: &str) {
    let d = data(N);
    let m = message(kind, N, &d);
    let key = ppc_net::MacKey::new(&[7; 32]);
    let mut buf = [0u8; MAX_DATAGRAM];
    b.bench_local(|| encode_tagged(black_box(&m), Some(&key), black_box(&mut buf)));
}

/// `verify_tag` of a tagged datagram: the MAC alone, what a receiver adds to `decode`.
#[divan::bench(consts = [2, 7, 64], args = ["state", "command"])]
fn verify_tag_of<const N: usize>(b: Bencher, kind: &str) {
    let d = data(N);
    let key = ppc_net::MacKey::new(&[7; 32]);
    let mut buf = [0u8; MAX_DATAGRAM];
    let len = encode_tagged(&message(kind, N, &d), Some(&key), &mut buf).unwrap();
    b.bench_local(|| verify_tag(black_box(&buf[..len]), black_box(&key)));
}
