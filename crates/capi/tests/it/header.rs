//! The committed header `include/ppc.h` is the one cbindgen generates from the sources
//! (`build.rs` writes it into `OUT_DIR`). `PPC_BLESS=1 cargo test -p ppc-capi --test header`
//! rewrites the committed one.

const GENERATED: &str = include_str!(concat!(env!("OUT_DIR"), "/ppc.h"));
const COMMITTED_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/include/ppc.h");

#[test]
fn the_committed_header_is_the_generated_one() {
    if std::env::var_os("PPC_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(COMMITTED_PATH, GENERATED).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(COMMITTED_PATH)
        .unwrap_or_else(|e| panic!("cannot read {COMMITTED_PATH}: {e}"));
    if committed != GENERATED {
        let line = committed
            .lines()
            .zip(GENERATED.lines())
            .position(|(a, b)| a != b)
            .map_or(
                committed.lines().count().min(GENERATED.lines().count()),
                |i| i,
            );
        panic!(
            "crates/capi/include/ppc.h differs from the header generated from the sources (first at line {}):\n  committed: {:?}\n  generated: {:?}\n  fix: PPC_BLESS=1 cargo test -p ppc-capi --test header, then commit include/ppc.h",
            line + 1,
            committed.lines().nth(line).unwrap_or("(end of file)"),
            GENERATED.lines().nth(line).unwrap_or("(end of file)"),
        );
    }
}

/// Every exported function is declared, lengths are `size_t`, and the enum constants carry
/// their enum's name (`PPC_STATUS_OK`, not a bare `Ok`).
#[test]
fn the_header_declares_the_api_with_c_types() {
    let h = GENERATED;
    for f in [
        "ppc_status_name(uint32_t code)",
        "ppc_version(void)",
        "ppc_abi_version(void)",
        "ppc_controller_new(",
        "ppc_controller_from_scenario(",
        "ppc_controller_destroy(",
        "ppc_controller_activate(",
        "ppc_controller_deactivate(",
        "ppc_controller_reset(",
        "ppc_controller_update(",
        "ppc_controller_command(",
        "ppc_controller_reference(",
        "ppc_controller_dof(",
        "ppc_observer_new(",
        "ppc_observer_from_scenario(",
        "ppc_observer_destroy(",
        "ppc_observer_activate(",
        "ppc_observer_deactivate(",
        "ppc_observer_reset(",
        "ppc_observer_update(",
        "ppc_observer_estimate(",
        "ppc_observer_dof(",
    ] {
        assert!(h.contains(f), "the header lacks {f}");
    }
    for c in [
        "PPC_STATUS_OK = 0",
        "PPC_STATUS_WRONG_LENGTH = 9",
        "PPC_STATUS_PERIOD_MISMATCH = 14",
        "PPC_STATUS_NULL_POINTER = 100",
        "PPC_STATUS_PANIC = 103",
        "PPC_LAW_PROPOSED = 0",
        "PPC_ON_VIOLATION_CLAMP = 1",
        "PPC_OBSERVER_KIND_SUPER_TWISTING = 1",
        "#define PPC_ABI_VERSION 1",
        "typedef struct PpcController PpcController;",
        "typedef struct PpcObserver PpcObserver;",
    ] {
        assert!(h.contains(c), "the header lacks {c}");
    }
    assert!(h.contains("size_t n_q,"), "lengths must be size_t");
    assert!(
        !h.contains("uintptr_t"),
        "usize must be size_t, not uintptr_t"
    );
    assert!(
        h.contains("extern \"C\" {"),
        "C++ needs the extern \"C\" guard"
    );
    // The status record is the component's layout: u32, i32, u32, f64.
    let record = h
        .split("typedef struct PpcStatusRecord {")
        .nth(1)
        .and_then(|s| s.split("} PpcStatusRecord;").next())
        .expect("the record's struct");
    let fields: Vec<&str> = record
        .lines()
        .map(str::trim)
        .filter(|l| l.ends_with(';'))
        .collect();
    assert_eq!(
        fields,
        [
            "uint32_t code;",
            "int32_t joint;",
            "uint32_t stage;",
            "double value;"
        ]
    );
}
