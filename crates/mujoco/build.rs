//! Finds MuJoCo's headers (`$PPC_MUJOCO_DIR/include`, else `target/mujoco/include` as
//! `tools/fetch-mujoco.sh` unpacks them) and compiles the field shim against them; without
//! them the crate builds with no engine (`cfg(ppc_mujoco)` unset) and says so at run time.
use std::path::PathBuf;

fn main() {
    println!("cargo::rustc-check-cfg=cfg(ppc_mujoco)");
    println!("cargo::rerun-if-env-changed=PPC_MUJOCO_DIR");
    println!("cargo::rerun-if-env-changed=CARGO_TARGET_DIR");
    println!("cargo::rerun-if-changed=csrc/shim.c");
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let dir = match std::env::var_os("PPC_MUJOCO_DIR") {
        Some(d) => PathBuf::from(d),
        None => std::env::var_os("CARGO_TARGET_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| manifest.join("../../target"))
            .join("mujoco"),
    };
    let header = dir.join("include/mujoco/mujoco.h");
    // Watch the unpacked copy only when it exists (cargo reruns a script that watches a
    // missing file on every build, which would rebuild this crate each time on a machine
    // without MuJoCo); tools/fetch-mujoco.sh touches this build script after unpacking, so
    // that a later fetch is picked up without a clean.
    if !header.is_file() {
        println!(
            "cargo::rustc-env=PPC_MUJOCO_BUILD_NOTE=no MuJoCo headers at {} when ppc-mujoco was built",
            header.display()
        );
        return;
    }
    println!("cargo::rerun-if-changed={}", header.display());
    println!("cargo::rerun-if-changed={}", dir.join("VERSION").display());
    cc::Build::new()
        .file("csrc/shim.c")
        .include(dir.join("include"))
        .warnings(true)
        .compile("ppc_mujoco_shim");
    println!("cargo::rustc-cfg=ppc_mujoco");
    let lib = dir.join("lib/libmujoco.so");
    println!("cargo::rustc-env=PPC_MUJOCO_DEFAULT_LIB={}", lib.display());
    println!(
        "cargo::rustc-env=PPC_MUJOCO_BUILD_NOTE=built against the MuJoCo headers in {}",
        dir.display()
    );
}
