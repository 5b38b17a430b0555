#!/usr/bin/env bash
# Soak of the networked loop (a measurement, not a CI test): `ppc net` on loopback for a long
# real-time run, the resident memory of the process sampled every few seconds, then a report
# from the run's metrics.json: deadline misses, wake-up lateness percentiles, and the balance of
# every datagram over each hop (sender -> proxy -> receiver, each drop with its reason).
#
#   tools/soak.sh [SECONDS] [CONTROL_PERIOD] [OUT_DIR] [-- extra ppc net arguments]
#   tools/soak.sh 1800 0.001 target/soak/1khz       # 1 kHz control, 30 minutes
#   tools/soak.sh 300 0.0001 target/soak/10khz      # 10 kHz control, 5 minutes
#
# PPC (default target/release/ppc) is the binary; SCENARIO (default the paper's Delay 1) the
# scenario; RSS_EVERY (default 5) the sampling period in seconds. Writes OUT_DIR/run (the run
# directory), OUT_DIR/rss.csv (elapsed_s,rss_kb), OUT_DIR/udp.txt (the kernel's UDP counters
# before and after: a datagram the kernel dropped for a full socket buffer shows there) and
# OUT_DIR/report.md (the figures); exits 1 if a datagram is unaccounted for. REPORT_ONLY=1
# writes the report of an earlier soak in OUT_DIR again, without running.
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-1800}
period=${2:-0.001}
out=${3:-target/soak/$(date +%Y%m%d-%H%M%S)}
shift $(($# < 3 ? $# : 3))
[ "${1:-}" = "--" ] && shift
ppc=${PPC:-target/release/ppc}
scenario=${SCENARIO:-scenarios/paper/delay1.toml}
every=${RSS_EVERY:-5}
[ -x "$ppc" ] || { echo "soak: $ppc not found (cargo build --release -p ppc-cli)" >&2; exit 2; }
if [ -z "${REPORT_ONLY:-}" ]; then
mkdir -p "$out"
rm -rf "$out/run"
udp() { grep '^Udp:' /proc/net/snmp; cat /proc/loadavg; }
udp >"$out/udp.txt"
echo "elapsed_s,rss_kb" >"$out/rss.csv"
"$ppc" net "$scenario" --set "sim.t_end=$secs" --set "sim.control_period=$period" \
  --out "$out/run" --no-plots "$@" >"$out/stdout.txt" 2>"$out/stderr.txt" &
pid=$!
start=$(date +%s.%N)
while kill -0 "$pid" 2>/dev/null; do
  rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
  [ -n "$rss" ] && echo "$(echo "$(date +%s.%N) - $start" | bc),$rss" >>"$out/rss.csv"
  sleep "$every"
done
set +e
wait "$pid"
rc=$?
set -e
udp >>"$out/udp.txt"
echo "soak: ppc net exited $rc" >&2
[ "$rc" = 0 ] || { cat "$out/stderr.txt" >&2; exit 1; }
fi
python3 - "$out" "$secs" "$period" <<'PY' | tee "$out/report.md"
import csv, json, sys

out, secs, period = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
m = json.load(open(f"{out}/run/metrics.json"))
link = m["link"]
robot, ctl, proxy = link["robot"], link["controller"], link.get("proxy")
rss = [(float(r["elapsed_s"]), int(r["rss_kb"])) for r in csv.DictReader(open(f"{out}/rss.csv"))]

# What the recording holds in memory by design (the run's outputs are written at the end):
# the robot's rows (1 + 9 n + 3 floats every record_every plant steps, while it runs), the
# controller's rows (4 + 5 n floats per update, while it commands) and the packet logs (3 u64
# per state and per command, at both ends). It grows linearly while each end records;
# everything else should stay flat: the last column.
n = len(m["joints"])
dt, record_every = 1e-4, 10
try:
    import tomllib
    sc = tomllib.load(open(f"{out}/run/scenario.toml", "rb"))
    dt = sc["sim"]["dt"]
    record_every = sc["sim"].get("record_every", record_every)
except Exception:
    pass
t_end, t_ctl = m["t_end"], ctl.get("updates", 0) * period
start = 0.6  # the start delay and the lead-in before t = 0 (no rows yet)
robot_rate = (1 / (dt * record_every)) * (1 + 9 * n + 3) * 8
ctl_rate = (1 / period) * ((4 + 5 * n) * 8 + 2 * 24)  # rows, commands sent, states received
states_rate = robot["datagrams_sent"] / max(t_end, 1e-9) * 24

def recorded(t):
    """Bytes the recording holds at elapsed time t [B]."""
    tr = min(max(t - start, 0.0), t_end)
    tc = min(max(t - start, 0.0), t_ctl)
    return tr * (robot_rate + states_rate) + tc * ctl_rate

def at(t):
    """The sample nearest to elapsed time t: (time, RSS [MB])."""
    s = min(rss, key=lambda r: abs(r[0] - t))
    return s[0], s[1] / 1024

print(f"# soak: ppc net, {secs:g} s at a {period * 1e3:g} ms control period ({1 / period:g} Hz)\n")
print(f"status {m['status']}, t_stop {m['t_stop']} s of {m['t_end']} s; the controller "
      f"commanded for {t_ctl:.1f} s ({ctl.get('updates', 0)} updates)")
if ctl.get("message"):
    print(f"({ctl['message']})")
print("\n## Resident memory\n")
print("| elapsed [s] | RSS [MB] | the recording so far [MB] | RSS minus the recording [MB] |")
print("|---|---|---|---|")
marks = sorted({at(secs * f)[0] for f in (0.01, 0.1, 0.25, 0.5, 0.75, 1.0)})
for t in marks:
    _, mb = at(t)
    rec = recorded(t) / 2**20
    print(f"| {t:.0f} | {mb:.1f} | {rec:.1f} | {mb - rec:.1f} |")
(t0, m0), (t1, m1) = at(marks[min(1, len(marks) - 1)]), at(marks[-1])
slope = (m1 - m0) / max(1e-9, t1 - t0) * 1024
rec_slope = (recorded(t1) - recorded(t0)) / max(1e-9, t1 - t0) / 1024
print(f"\nRSS grew {slope:.0f} kB/s from {t0:.0f} s to {t1:.0f} s; the recording "
      f"{rec_slope:.0f} kB/s over the same span\n")

def pct(h):
    return " / ".join(f"{h[k] * 1e6:.0f}" for k in ("p50_s", "p99_s", "p999_s", "max_s"))

print("## Timing\n")
print("| loop | count | wake-up lateness p50 / p99 / p99.9 / max [us] | misses |")
print("|---|---|---|---|")
print(f"| robot ({1 / dt:g} Hz plant) | {robot['lateness']['count']} | {pct(robot['lateness'])} | "
      f"{robot['catch_up_steps']} catch-up steps |")
print(f"| controller ({1 / period:g} Hz) | {ctl['lateness']['count']} | {pct(ctl['lateness'])} | "
      f"{ctl['deadline_misses']} deadline misses of {ctl['updates'] + ctl['deadline_misses']} |")
if proxy:
    for d in ("state", "input"):
        l = proxy[d]["lateness"]
        print(f"| proxy, {d} releases | {l['count']} | {l['p50_us']:.0f} / {l['p99_us']:.0f} / - / "
              f"{l['max_us']:.0f} | - |")

print("\n## Every datagram\n")
bad = []
def check(what, lhs, rhs):
    ok = lhs == rhs
    if not ok:
        bad.append(what)
    print(f"| {what} | {lhs} | {rhs} | {'ok' if ok else 'UNBALANCED'} |")

def inbound_total(i):
    return i["accepted"] + i["session"] + sum(i["rejects"].values()) + i["foreign"] + i["unexpected"]

print("| balance | left | right | |")
print("|---|---|---|---|")
for d, src, dst in (("state", robot, ctl), ("input", ctl, robot)):
    if proxy:
        p = proxy[d]
        dropped = sum(p["dropped"].values())
        check(f"{d}: sent by its end = received by the proxy + dropped by the kernel there",
              src["datagrams_sent"] - src["send_errors"], p["received"] + p.get("kernel_drops", 0))
        check(f"{d}: proxy received = foreign + no_peer + lost + delivered",
              p["received"], p["decided"] + p["dropped"]["foreign"] + p["dropped"]["no_peer"])
        check(f"{d}: proxy decided - lost + duplicated = forwarded + queue_full + send_error + pending",
              p["decided"] - p["lost"] + p["duplicated"],
              p["forwarded"] + p["dropped"]["queue_full"] + p["dropped"]["send_error"] + p["pending_at_exit"])
        check(f"{d}: forwarded by the proxy = arrived at its end + dropped by the kernel there",
              p["forwarded"], dst["inbound"]["datagrams"] + dst["inbound"].get("kernel_drops", 0))
    else:
        check(f"{d}: sent = arrived + dropped by the kernel there", src["datagrams_sent"] - src["send_errors"],
              dst["inbound"]["datagrams"] + dst["inbound"].get("kernel_drops", 0))
    i = dst["inbound"]
    check(f"{d}: arrived = accepted + session + rejects + foreign + unexpected", i["datagrams"], inbound_total(i))
    # The authentication's rejects (wire protocol 3) are in the rejects above; with nobody
    # forging, none but replays of late handshake copies (the proxy's duplicates) can occur.
    rj = i["rejects"]
    forged = sum(rj.get(k, 0) for k in ("unauthenticated", "bad_mac", "unexpected_mac", "out_of_window"))
    check(f"{d}: unauthenticated + bad_mac + unexpected_mac + out_of_window = 0 (auth {dst.get('auth', {}).get('mac', '?')}, "
          f"replay {rj.get('replay', 0)}, from {dst.get('auth', {}).get('sources', [])})", forged, 0)
lines = open(f"{out}/udp.txt").read().split("\n")
names = lines[0].split()[1:]
before = dict(zip(names, map(int, lines[1].split()[1:])))
after = dict(zip(names, map(int, lines[4].split()[1:])))
delta = {k: after[k] - before[k] for k in names}
print(f"\nthe kernel's UDP counters over the run (every process of the host): "
      f"{delta['InDatagrams']} datagrams in, {delta['RcvbufErrors']} dropped for a full receive "
      f"buffer, {delta['NoPorts']} to a closed port, {delta['InErrors']} in error; load average "
      f"{lines[2].split()[0]} before, {lines[5].split()[0]} after")
if bad:
    print("\nUNACCOUNTED: " + "; ".join(bad))
    sys.exit(1)
print("\nevery datagram accounted for")
PY
