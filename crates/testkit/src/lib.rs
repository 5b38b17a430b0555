//! Test helpers shared by the workspace (a dev-dependency only, never published).
//!
//! One counting global allocator for every no-allocation test. A global allocator can exist
//! once per binary, so each test binary declares it:
//!
//! ```
//! use ppc_testkit::{CountingAllocator, allocations_during};
//!
//! #[global_allocator]
//! static ALLOC: CountingAllocator = CountingAllocator;
//!
//! # fn main() {
//! assert!(ppc_testkit::is_counting(), "the counting allocator must be installed");
//! let mut v = Vec::with_capacity(8);
//! assert_eq!(allocations_during(|| v.push(1.0)), 0); // within capacity
//! assert_eq!(allocations_during(|| drop(std::hint::black_box(vec![0u8; 64]))), 1);
//! # }
//! ```
//!
//! Counting is per thread (tests run in parallel threads and must not see each other's
//! allocations) and only inside [`allocations_during`]. Every allocation, zeroed allocation
//! and reallocation counts one; deallocations do not count.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    /// Allocations of this thread while counting is on (`None`: off). Const-initialised and
    /// without destructor, so touching it never allocates.
    static COUNT: Cell<Option<usize>> = const { Cell::new(None) };
}

/// Counts one allocation if this thread is counting.
#[inline]
fn count() {
    // `try_with`: the thread-local may already be gone while a thread exits.
    let _ = COUNT.try_with(|c| {
        if let Some(n) = c.get() {
            c.set(Some(n + 1));
        }
    });
}

/// The system allocator, counting the current thread's allocations inside
/// [`allocations_during`]. Install it with `#[global_allocator]` (see the crate docs).
#[derive(Debug, Clone, Copy, Default)]
pub struct CountingAllocator;

// SAFETY: every call is forwarded unchanged to the system allocator; the counter is a
// thread-local `Cell` that never allocates.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Runs `f` and returns how many allocations (and reallocations) this thread made meanwhile.
/// Always 0 unless [`CountingAllocator`] is the binary's global allocator: check with
/// [`is_counting`].
pub fn allocations_during(f: impl FnOnce()) -> usize {
    let outer = COUNT.with(|c| c.replace(Some(0)));
    f();
    let n = COUNT.with(|c| c.replace(outer)).unwrap_or(0);
    // A nested call's allocations also count for the enclosing one.
    if let Some(m) = outer {
        COUNT.with(|c| c.set(Some(m + n)));
    }
    n
}

/// Whether [`CountingAllocator`] is installed: a 64-byte allocation must be counted.
pub fn is_counting() -> bool {
    allocations_during(|| drop(std::hint::black_box(vec![0u8; 64]))) == 1
}

/// Whether the environment variable `require` is `1` (CI sets the `PPC_REQUIRE_*` ones).
pub fn required(require: &str) -> bool {
    std::env::var_os(require).is_some_and(|v| v == "1")
}

/// A test that cannot run here: prints `SKIPPED: why` on stderr (CI's log shows it), or
/// panics when `require` (e.g. `PPC_REQUIRE_CC`) is `1`, so that CI cannot skip it.
pub fn skip(require: &str, why: &str) {
    if required(require) {
        panic!("{require}=1 but {why}");
    }
    use std::io::Write as _;
    let _ = writeln!(std::io::stderr(), "SKIPPED: {why}");
}

/// Makes a FIFO at `path` (`mkfifoat(AT_FDCWD, path, 0o600)`, the system call, so that no
/// test depends on a `mkfifo` program and none has a reason to skip its FIFO case).
pub fn mkfifo(path: &std::path::Path) -> std::io::Result<()> {
    rustix::fs::mkfifoat(
        rustix::fs::CWD,
        path,
        rustix::fs::Mode::from_raw_mode(0o600),
    )
    .map_err(std::io::Error::from)
}

/// C compilers for tests that build C code (the C ABI's examples, plugin laws).
pub mod cc {
    use std::path::{Path, PathBuf};
    use std::process::Command;

    /// Whether `PPC_REQUIRE_CC=1` (CI): a missing compiler is then a failure, not a skip.
    pub fn required() -> bool {
        crate::required("PPC_REQUIRE_CC")
    }

    /// Prints `SKIPPED: why` (or panics when a compiler is required).
    pub fn skip(why: &str) {
        crate::skip("PPC_REQUIRE_CC", why)
    }

    /// The C compiler (`$CC` or `cc`), if it runs; otherwise prints SKIPPED (see [`skip`]).
    pub fn compiler() -> Option<String> {
        let cc = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
        let ok = Command::new(&cc)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success());
        if !ok {
            skip(&format!("no C compiler ({cc} does not run)"));
            return None;
        }
        Some(cc)
    }

    /// Compiles the C `sources` into the shared library `out` (`-shared -fPIC -O2
    /// -ffp-contract=off`, no fused multiply-add, so that C arithmetic rounds as Rust's),
    /// with the `include` directories and extra `flags` (e.g. `-DNAME=1`). Panics with the
    /// compiler's output on failure.
    pub fn shared_library(
        cc: &str,
        sources: &[&Path],
        include: &[&Path],
        flags: &[&str],
        out: &Path,
    ) -> PathBuf {
        let mut cmd = Command::new(cc);
        cmd.args([
            "-shared",
            "-fPIC",
            "-O2",
            "-ffp-contract=off",
            "-Wall",
            "-Werror",
        ]);
        cmd.args(flags);
        for dir in include {
            cmd.arg("-I").arg(dir);
        }
        cmd.args(sources).arg("-o").arg(out).arg("-lm");
        let o = cmd.output().unwrap_or_else(|e| panic!("running {cc}: {e}"));
        assert!(
            o.status.success(),
            "{cc} failed for {}:\n{}",
            out.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        out.to_path_buf()
    }
}
