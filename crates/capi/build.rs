//! Generates the C header `ppc.h` from the crate's sources with cbindgen (configuration in
//! `cbindgen.toml`) into `OUT_DIR`. The same header is kept in the repository as
//! `include/ppc.h`; `tests/header.rs` checks that the two are identical (and rewrites the
//! committed one with `PPC_BLESS=1`).

use std::path::PathBuf;

fn main() {
    let dir = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("set by cargo"));
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=cbindgen.toml");
    let config = match cbindgen::Config::from_file(dir.join("cbindgen.toml")) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: crates/capi/cbindgen.toml: {e}");
            std::process::exit(1);
        }
    };
    // `with_src` parses the crate from its root and follows `mod` declarations, without
    // running `cargo metadata` inside the build.
    match cbindgen::Builder::new()
        .with_config(config)
        .with_src(dir.join("src/lib.rs"))
        .generate()
    {
        Ok(bindings) => {
            bindings.write_to_file(out.join("ppc.h"));
        }
        Err(e) => {
            eprintln!("error: generating ppc.h with cbindgen: {e}");
            std::process::exit(1);
        }
    }
}
