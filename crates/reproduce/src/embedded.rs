//! The paper's scenario, sweep and manifest files of `scenarios/paper/`, built into the
//! binary, so that an installed `ppc` (`cargo install --path crates/cli`) reproduces the paper
//! from any directory. A test checks this list against the directory, so it cannot drift.

use std::path::{Path, PathBuf};

/// Every file of `scenarios/paper/`: (file name, content).
pub const FILES: &[(&str, &str)] = &[
    (
        "chen-gain.toml",
        include_str!("../../../scenarios/paper/chen-gain.toml"),
    ),
    (
        "delay0.toml",
        include_str!("../../../scenarios/paper/delay0.toml"),
    ),
    (
        "delay1-step.toml",
        include_str!("../../../scenarios/paper/delay1-step.toml"),
    ),
    (
        "delay1.toml",
        include_str!("../../../scenarios/paper/delay1.toml"),
    ),
    (
        "delay2.toml",
        include_str!("../../../scenarios/paper/delay2.toml"),
    ),
    (
        "delay3.toml",
        include_str!("../../../scenarios/paper/delay3.toml"),
    ),
    (
        "delay4.toml",
        include_str!("../../../scenarios/paper/delay4.toml"),
    ),
    (
        "fig08-noise.toml",
        include_str!("../../../scenarios/paper/fig08-noise.toml"),
    ),
    (
        "reproduce.toml",
        include_str!("../../../scenarios/paper/reproduce.toml"),
    ),
    (
        "robustness.toml",
        include_str!("../../../scenarios/paper/robustness.toml"),
    ),
    (
        "sampling.toml",
        include_str!("../../../scenarios/paper/sampling.toml"),
    ),
    (
        "table3-k11.toml",
        include_str!("../../../scenarios/paper/table3-k11.toml"),
    ),
    (
        "table3-k12.toml",
        include_str!("../../../scenarios/paper/table3-k12.toml"),
    ),
    (
        "table3-k21.toml",
        include_str!("../../../scenarios/paper/table3-k21.toml"),
    ),
    (
        "table3-k22.toml",
        include_str!("../../../scenarios/paper/table3-k22.toml"),
    ),
];

/// The manifest's file name.
pub const MANIFEST: &str = "reproduce.toml";

/// Writes the built-in files into the existing directory `dir` and returns the manifest's
/// path there.
pub fn extract(dir: &Path) -> std::io::Result<PathBuf> {
    for (name, text) in FILES {
        std::fs::write(dir.join(name), text)?;
    }
    Ok(dir.join(MANIFEST))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_list_is_the_directory() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper");
        let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".toml"))
            .collect();
        on_disk.sort();
        let listed: Vec<String> = FILES.iter().map(|(n, _)| n.to_string()).collect();
        assert_eq!(listed, on_disk, "add every scenarios/paper file to FILES");
        for (name, text) in FILES {
            assert_eq!(
                std::fs::read_to_string(dir.join(name)).unwrap(),
                *text,
                "{name}"
            );
        }
    }
}
