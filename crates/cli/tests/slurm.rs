//! A sharded sweep on a real Slurm cluster: a single-node cluster started for the test
//! (munged, slurmctld and slurmd from Debian's packages, everything under a temporary
//! directory, free ports on 127.0.0.1, stopped with `scontrol shutdown` and killed on drop,
//! every wait bounded) runs `scenarios/sweeps/slurm/submit.sh`: the shards as a job array, the
//! merge as a job that depends on it. The merged directory must be the unsharded `ppc sweep`'s,
//! byte for byte.
//!
//! Without Slurm (or not as root, which the minimal configuration needs) the test prints a
//! visible SKIPPED line; `PPC_REQUIRE_SLURM=1` makes that a failure (CI installs Slurm).

mod common;

use std::io::{Read as _, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{repo, snapshot, text};

const BINARIES: [&str; 6] = [
    "munged",
    "slurmctld",
    "slurmd",
    "sbatch",
    "scontrol",
    "sinfo",
];

fn skip(why: &str) {
    if std::env::var_os("PPC_REQUIRE_SLURM").is_some_and(|v| v == "1") {
        panic!("PPC_REQUIRE_SLURM=1 but {why}");
    }
    let _ = writeln!(std::io::stderr(), "SKIPPED: {why}");
}

/// `name` on PATH (or in /usr/sbin, where Debian puts the daemons).
fn find(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin".into(), "/usr/bin".into(), "/sbin".into()])
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| text(&o.stdout).trim() == "0")
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Waits until `done()` or `limit`; false on timeout.
fn wait_for(limit: Duration, mut done: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        if done() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    done()
}

/// The cluster: its directory, its configuration and the daemons (children of the test).
struct Cluster {
    dir: tempfile::TempDir,
    conf: PathBuf,
    bin: std::collections::BTreeMap<&'static str, PathBuf>,
    daemons: Vec<(&'static str, Child)>,
}

impl Cluster {
    fn start(bin: std::collections::BTreeMap<&'static str, PathBuf>) -> Cluster {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        for sub in ["munge", "state", "spool/ppcnode", "log"] {
            std::fs::create_dir_all(d.join(sub)).unwrap();
        }
        // A fresh munge key of 1024 random bytes, readable by its owner only.
        let mut key = vec![0u8; 1024];
        std::fs::File::open("/dev/urandom")
            .unwrap()
            .read_exact(&mut key)
            .unwrap();
        let key_path = d.join("munge/munge.key");
        std::fs::write(&key_path, &key).unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&key_path, std::fs::Permissions::from_mode(0o600)).unwrap();
        std::fs::set_permissions(d.join("munge"), std::fs::Permissions::from_mode(0o700)).unwrap();
        let socket = d.join("munge/munge.sock");
        let mut cluster = Cluster {
            conf: d.join("slurm.conf"),
            dir,
            bin,
            daemons: Vec::new(),
        };
        let munged = Command::new(&cluster.bin["munged"])
            .arg("--foreground")
            .arg("--force")
            .arg(format!("--socket={}", socket.display()))
            .arg(format!("--key-file={}", key_path.display()))
            .arg(format!(
                "--log-file={}",
                cluster.path("log/munged.log").display()
            ))
            .arg(format!(
                "--pid-file={}",
                cluster.path("munge/munged.pid").display()
            ))
            .arg(format!(
                "--seed-file={}",
                cluster.path("munge/munged.seed").display()
            ))
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(cluster.path("log/munged.out")).unwrap())
            .spawn()
            .expect("munged starts");
        cluster.daemons.push(("munged", munged));
        assert!(
            wait_for(Duration::from_secs(10), || socket.exists()),
            "munged did not create its socket:\n{}",
            cluster.logs()
        );

        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .unwrap_or_else(|_| "localhost".into())
            .trim()
            .split('.')
            .next()
            .unwrap_or("localhost")
            .to_string();
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let (ctld_port, d_port) = (free_port(), free_port());
        let p = |s: &str| cluster.path(s).display().to_string();
        let conf = format!(
            "ClusterName=ppctest\n\
             SlurmctldHost={host}(127.0.0.1)\n\
             SlurmctldPort={ctld_port}\n\
             SlurmdPort={d_port}\n\
             SlurmUser=root\n\
             SlurmdUser=root\n\
             AuthType=auth/munge\n\
             AuthInfo=socket={socket}\n\
             CredType=cred/munge\n\
             StateSaveLocation={state}\n\
             SlurmdSpoolDir={spool}/%n\n\
             SlurmctldPidFile={ctld_pid}\n\
             SlurmdPidFile={d_pid}\n\
             SlurmctldLogFile={ctld_log}\n\
             SlurmdLogFile={d_log}\n\
             ProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\n\
             JobAcctGatherType=jobacct_gather/none\n\
             AccountingStorageType=accounting_storage/none\n\
             SchedulerType=sched/backfill\n\
             SelectType=select/cons_tres\n\
             SelectTypeParameters=CR_Core\n\
             MpiDefault=none\n\
             ReturnToService=2\n\
             SlurmctldTimeout=30\n\
             SlurmdTimeout=30\n\
             InactiveLimit=0\n\
             MinJobAge=300\n\
             KillWait=5\n\
             Waittime=0\n\
             NodeName=ppcnode NodeAddr=127.0.0.1 NodeHostname={host} CPUs={cpus} State=UNKNOWN\n\
             PartitionName=ppc Nodes=ppcnode Default=YES MaxTime=INFINITE State=UP\n",
            socket = socket.display(),
            state = p("state"),
            spool = p("spool"),
            ctld_pid = p("slurmctld.pid"),
            d_pid = p("slurmd.pid"),
            ctld_log = p("log/slurmctld.log"),
            d_log = p("log/slurmd.log"),
        );
        std::fs::write(&cluster.conf, conf).unwrap();
        for (name, args) in [
            ("slurmctld", vec!["-D"]),
            ("slurmd", vec!["-D", "-N", "ppcnode"]),
        ] {
            let child = Command::new(&cluster.bin[name])
                .args(&args)
                .arg("-f")
                .arg(&cluster.conf)
                .env("SLURM_CONF", &cluster.conf)
                .stdout(Stdio::null())
                .stderr(std::fs::File::create(cluster.path(&format!("log/{name}.out"))).unwrap())
                .spawn()
                .unwrap_or_else(|e| panic!("{name} starts: {e}"));
            cluster.daemons.push((name, child));
            std::thread::sleep(Duration::from_millis(500));
        }
        let idle = wait_for(Duration::from_secs(60), || {
            cluster
                .command("sinfo")
                .args(["-h", "-n", "ppcnode", "-o", "%T"])
                .output()
                .is_ok_and(|o| text(&o.stdout).trim() == "idle")
        });
        assert!(idle, "the node did not come up idle:\n{}", cluster.logs());
        cluster
    }

    fn path(&self, rel: &str) -> PathBuf {
        self.dir.path().join(rel)
    }

    /// A Slurm client command on this cluster.
    fn command(&self, name: &str) -> Command {
        let mut c = Command::new(&self.bin[name]);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    /// Every log of the daemons, for a failure message.
    fn logs(&self) -> String {
        let mut out = String::new();
        for f in [
            "munged.out",
            "munged.log",
            "slurmctld.out",
            "slurmctld.log",
            "slurmd.out",
            "slurmd.log",
        ] {
            if let Ok(t) = std::fs::read_to_string(self.path(&format!("log/{f}"))) {
                let tail: Vec<&str> = t.lines().rev().take(25).collect();
                out.push_str(&format!("--- {f} (last lines)\n"));
                for l in tail.iter().rev() {
                    out.push_str(l);
                    out.push('\n');
                }
            }
        }
        out
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = self
            .command("scontrol")
            .arg("shutdown")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status();
        // The Slurm daemons stop on the shutdown; munged (and any that did not) is killed.
        let deadline = Instant::now() + Duration::from_secs(15);
        for (name, child) in self.daemons.iter_mut().rev() {
            while *name != "munged" && Instant::now() < deadline {
                if let Ok(Some(_)) = child.try_wait() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(100));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// The files of the jobs' output (`ppc-*.out`) in `dir`, for a failure message.
fn job_logs(dir: &Path) -> String {
    let mut out = String::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|r| r.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    files.sort();
    for f in files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with("ppc-") && name.ends_with(".out") {
            out.push_str(&format!(
                "--- {name}\n{}\n",
                std::fs::read_to_string(&f).unwrap_or_default()
            ));
        }
    }
    out
}

#[test]
fn a_sharded_sweep_on_slurm_merges_into_the_unsharded_sweep() {
    if !cfg!(target_os = "linux") {
        return skip("the single-node Slurm test runs on Linux only");
    }
    let mut bin = std::collections::BTreeMap::new();
    for b in BINARIES {
        match find(b) {
            Some(p) => {
                bin.insert(b, p);
            }
            None => {
                return skip(&format!(
                    "Slurm is not installed (no `{b}`): apt-get install -y slurmd slurmctld slurm-client munge"
                ));
            }
        }
    }
    if !is_root() {
        return skip(
            "the single-node Slurm of this test runs its daemons as root (SlurmUser=root)",
        );
    }
    let cluster = Cluster::start(bin);

    let work = tempfile::tempdir().unwrap();
    let base = repo().join("scenarios/paper/delay1.toml");
    std::fs::write(
        work.path().join("sweep.toml"),
        format!(
            "base = \"{}\"\nname = \"slurm\"\nseeds = 2\nset = [\"sim.t_end=0.3\", \"noise.position_std=1e-3\"]\n[[axis]]\nkey = \"controller.k_position\"\nvalues = [[2.0, 0.25], [2.5, 0.25], [3.0, 0.25]]\n",
            base.display()
        ),
    )
    .unwrap();
    let ppc = env!("CARGO_BIN_EXE_ppc");
    let submit = repo().join("scenarios/sweeps/slurm/submit.sh");
    // Four shards of six runs, queued as a job array; the merge waits for them (WAIT=1).
    let mut child = Command::new("bash")
        .arg(&submit)
        .args(["sweep.toml", "4", "shards", "merged"])
        .current_dir(work.path())
        .env("SLURM_CONF", &cluster.conf)
        .env("PPC", ppc)
        .env("WAIT", "1")
        .env(
            "PATH",
            format!(
                "{}:{}",
                cluster.bin["sbatch"].parent().unwrap().display(),
                std::env::var("PATH").unwrap_or_default()
            ),
        )
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let finished = wait_for(Duration::from_secs(240), || {
        matches!(child.try_wait(), Ok(Some(_)))
    });
    if !finished {
        let _ = child.kill();
    }
    let out = child.wait_with_output().unwrap();
    assert!(
        finished && out.status.success(),
        "submit.sh {}:\n{}{}\n{}{}",
        if finished {
            "failed"
        } else {
            "timed out after 240 s"
        },
        text(&out.stdout),
        text(&out.stderr),
        job_logs(work.path()),
        cluster.logs()
    );
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains("shards: job array") && stdout.contains("merge: job"),
        "{stdout}"
    );
    // Every task ran its shard.
    for i in 0..4 {
        let d = work.path().join(format!("shards/{i}"));
        let info = std::fs::read_to_string(d.join("shard.toml"))
            .unwrap_or_else(|e| panic!("{}: {e}\n{}", d.display(), job_logs(work.path())));
        assert!(
            info.contains(&format!("index = {i}\ncount = 4\n")),
            "{info}"
        );
    }

    // The same sweep on one machine.
    let o = common::ppc(&["sweep", "sweep.toml", "--out", "whole"], work.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    let merged = work.path().join("merged");
    let whole = work.path().join("whole");
    assert_eq!(
        std::fs::read(merged.join("results.csv")).unwrap(),
        std::fs::read(whole.join("results.csv")).unwrap(),
        "results.csv merged from the Slurm shards differs from the unsharded sweep's"
    );
    assert_eq!(snapshot(&merged), snapshot(&whole));
    let rows = std::fs::read_to_string(merged.join("results.csv")).unwrap();
    assert_eq!(rows.lines().count(), 7, "a header and six runs");
    let _ = writeln!(
        std::io::stderr(),
        "slurm: 4 shards as a job array and a dependent merge, results.csv identical to ppc sweep's"
    );
}
