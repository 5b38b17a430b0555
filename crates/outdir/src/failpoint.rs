//! Fault injection: abort the process at a named step, as a SIGKILL would stop it.

use std::sync::OnceLock;

/// The environment variable that names the failpoint to abort at.
pub const FAILPOINT_ENV: &str = "PPC_FAILPOINT";

/// [`crate::Staging::commit`]: before anything (files written, nothing synced).
pub const COMMIT_BEFORE_MARKER: &str = "outdir.commit.before_marker";
/// [`crate::Staging::commit`]: the final marker written in the staging directory, not published.
pub const COMMIT_AFTER_MARKER: &str = "outdir.commit.after_marker";
/// [`crate::Staging::commit`]: target re-checked, right before the first rename or exchange.
pub const COMMIT_BEFORE_PUBLISH: &str = "outdir.commit.before_publish";
/// [`crate::Staging::commit`] over foreign content: the staging directory renamed to its
/// `old` sibling, the target not yet touched.
pub const COMMIT_ASIDE_STAGED: &str = "outdir.commit.aside_staged";
/// [`crate::Staging::commit`], fallback without `RENAME_EXCHANGE`: between its two renames
/// (the target is missing).
pub const COMMIT_FALLBACK_BETWEEN: &str = "outdir.commit.fallback_between";
/// [`crate::Staging::commit`]: the new output is in place, the previous one not yet removed
/// (or moved aside).
pub const COMMIT_AFTER_PUBLISH: &str = "outdir.commit.after_publish";
/// [`crate::recover`]: a missing target restored from its `old` sibling, nothing else cleaned.
pub const RECOVER_AFTER_RESTORE: &str = "outdir.recover.after_restore";

/// Every failpoint of this crate, in the order they can be reached.
pub const FAILPOINTS: &[&str] = &[
    COMMIT_BEFORE_MARKER,
    COMMIT_AFTER_MARKER,
    COMMIT_BEFORE_PUBLISH,
    COMMIT_ASIDE_STAGED,
    COMMIT_FALLBACK_BETWEEN,
    COMMIT_AFTER_PUBLISH,
    RECOVER_AFTER_RESTORE,
];

/// Aborts the process (`std::process::abort`: no destructor runs, like a SIGKILL) if the
/// environment variable [`FAILPOINT_ENV`] equals `name`. The variable is read once per
/// process. Commands may add their own names (e.g. `"run.mid_trajectory"`).
pub fn failpoint(name: &'static str) {
    static ARMED: OnceLock<Option<String>> = OnceLock::new();
    let armed = ARMED.get_or_init(|| std::env::var(FAILPOINT_ENV).ok());
    if armed.as_deref() == Some(name) {
        std::process::abort();
    }
}
