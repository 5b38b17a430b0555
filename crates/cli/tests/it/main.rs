//! The integration tests of `ppc-cli` in one binary (each test binary links the whole
//! dependency graph: one link instead of one per file); net.rs, net_processes.rs, slurm.rs, two_hosts.rs keep
//! their own binaries (a counting global allocator, or timing-sensitive loops that must
//! not share the process with other tests).

mod cli;
#[path = "../common/mod.rs"]
mod common;
mod delays;
mod dynamics;
mod full_disk;
mod hostile;
mod hostile_limits;
mod init;
mod margin_tune;
mod output_safety;
mod plugin;
mod sweep;
mod sweep_shards;
